# Object categories and their named parts: the one source of truth (graspclip.ontology).
#
# `parts` fixes the order of every part name: a part's index here is its id in part
# segmentation maps, so append new parts at the end and never reorder.
#
# Per category:
#   parts     the named parts of the category, each one of `parts` above
#   display   what instructions call it (default: the name with "_" as spaces)
#   synonyms  other names an instruction may use for it (sampled with a random generator)
#   plural    true for plural-only nouns ("the scissors ... hand them over")
# The 3D library (graspclip.objects) owns the instances of each category.

parts: [handle, blade, head, bowl, tips, body, rim, neck, bristles, shaft]

categories:
  knife: {parts: [handle, blade], synonyms: [kitchen knife]}
  cleaver: {parts: [handle, blade], synonyms: [meat cleaver]}
  fork: {parts: [handle, head], synonyms: [dinner fork]}
  spoon: {parts: [handle, bowl], synonyms: [tablespoon]}
  ladle: {parts: [handle, bowl], synonyms: [soup ladle]}
  spatula: {parts: [handle, head], synonyms: [turner]}
  whisk: {parts: [handle, head], synonyms: [balloon whisk]}
  tongs: {parts: [handle, tips], plural: true, synonyms: [kitchen tongs]}
  scissors: {parts: [handle, blade], plural: true, synonyms: [kitchen scissors]}
  peeler: {parts: [handle, head], synonyms: [vegetable peeler]}
  mug: {parts: [handle, body], synonyms: [coffee mug]}
  cup: {parts: [body, rim], synonyms: [plastic cup]}
  bowl: {parts: [body, rim], synonyms: [mixing bowl]}
  pan: {parts: [handle, body], synonyms: [frying pan, skillet]}
  pot: {parts: [handle, body], synonyms: [saucepan, cooking pot]}
  kettle: {parts: [handle, body], synonyms: [teakettle]}
  pitcher: {parts: [handle, body], synonyms: [jug]}
  bottle: {parts: [neck, body], synonyms: [water bottle]}
  scrub_brush: {parts: [handle, bristles], synonyms: [scrubbing brush, cleaning brush]}
  toothbrush: {parts: [handle, head], synonyms: []}
  paintbrush: {parts: [handle, bristles], synonyms: [paint brush]}
  hammer: {parts: [handle, head], synonyms: [claw hammer]}
  screwdriver: {parts: [handle, shaft], synonyms: []}
  wrench: {parts: [handle, head], synonyms: [spanner]}
  trowel: {parts: [handle, blade], synonyms: [garden trowel]}
  rolling_pin: {parts: [handle, body], synonyms: []}
  grater: {parts: [handle, body], synonyms: [cheese grater]}
  scoop: {parts: [handle, bowl], synonyms: [ice cream scoop]}
