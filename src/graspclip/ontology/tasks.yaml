# The 38 tasks and how instructions phrase them (graspclip.ontology).
#
# Per task:
#   verb     the bare verb ("cut"); `verb + " " + object` is the {task} slot of a template
#   ing      its -ing form ("cutting"); `ing + " " + object` is the {task_ing} slot
#   objects  what follows the verb, one phrasing each ("the bread" -> "cut the bread");
#            the first is the default, a random generator picks among them. They must not
#            name a category that affords the task ("Use the ladle to serve the ladle");
#            {it} is the tool itself ("it", or "them" for plural nouns such as scissors).
#   use      the verb of the {use} slot ("Use the knife to cut the bread"); default "use".
#            Handover moves the tool instead of working with it, so it "takes" the tool.

tasks:
  # cutting and food preparation
  cut: {verb: cut, ing: cutting, objects: [the bread, an apple, the cheese]}
  chop: {verb: chop, ing: chopping, objects: [the onions, the carrots, some herbs]}
  slice: {verb: slice, ing: slicing, objects: [the tomato, the bread, a cucumber]}
  peel: {verb: peel, ing: peeling, objects: [the potatoes, an apple, the carrots]}
  grate: {verb: grate, ing: grating, objects: [the cheese, a carrot, some ginger]}
  zest: {verb: zest, ing: zesting, objects: [a lemon, the orange, a lime]}
  spread: {verb: spread, ing: spreading, objects: [the butter, some jam, the frosting]}
  trim: {verb: trim, ing: trimming, objects: [the herbs, the flower stems, the fat off the meat]}
  # eating and cooking
  eat: {verb: eat, ing: eating, objects: [the salad, some rice, the dessert]}
  mash: {verb: mash, ing: mashing, objects: [the potatoes, a banana, the avocado]}
  whisk: {verb: whisk, ing: whisking, objects: [the eggs, the cream, the batter]}
  stir: {verb: stir, ing: stirring, objects: [the soup, the sauce, the tea]}
  mix: {verb: mix, ing: mixing, objects: [the batter, the salad, the dough]}
  scoop: {verb: scoop, ing: scooping, objects: [some flour, the rice, the soil]}
  serve: {verb: serve, ing: serving, objects: [the food, dinner, the meal]}
  dispense: {verb: dispense, ing: dispensing, objects: [the sauce, some soup, the batter]}
  baste: {verb: baste, ing: basting, objects: [the chicken, the roast, the turkey]}
  flip: {verb: flip, ing: flipping, objects: [the pancake, the burger, the steak]}
  saute: {verb: saute, ing: sauteing, objects: [the onions, the mushrooms, the vegetables]}
  fry: {verb: fry, ing: frying, objects: [an egg, the fish, some potatoes]}
  boil: {verb: boil, ing: boiling, objects: [some water, the milk, water for tea]}
  measure: {verb: measure, ing: measuring, objects: [the flour, some sugar, the rice]}
  # drinking and liquids
  drink: {verb: drink, ing: drinking, objects: [some water, the juice, the tea]}
  pour: {verb: pour, ing: pouring, objects: [the water, some milk, the juice]}
  water: {verb: water, ing: watering, objects: [the plants, the flowers, the garden]}
  carry: {verb: carry, ing: carrying, objects: [the food to the table, some water to the table, the soup to the kitchen]}
  # cleaning
  brush: {verb: brush, ing: brushing, objects: [the crumbs off the table, the shoes, the mat]}
  clean: {verb: clean, ing: cleaning, objects: [the sink, the tiles, the mug]}
  dust: {verb: dust, ing: dusting, objects: [the shelf, the keyboard, the window sill]}
  # tools and workshop
  hammer: {verb: hammer, ing: hammering, objects: [the nail, a nail into the wall, the tent peg]}
  pound: {verb: pound, ing: pounding, objects: [the chicken breast, the meat, the steak]}
  crush: {verb: crush, ing: crushing, objects: [the garlic, the crackers, some nuts]}
  roll: {verb: roll, ing: rolling, objects: [out the dough, the dough flat, out the pastry]}
  tighten: {verb: tighten, ing: tightening, objects: [the screw, the bolt, the loose fitting]}
  loosen: {verb: loosen, ing: loosening, objects: [the screw, the bolt, the rusty nut]}
  pry: {verb: pry, ing: prying, objects: [open the paint can, the lid off the tin, open the box]}
  dig: {verb: dig, ing: digging, objects: [a hole, in the soil, up the carrots]}
  # handing the tool itself to a person
  handover:
    verb: hand
    ing: handing
    objects: ["{it} over to me", "{it} to me", "{it} over to the person next to you"]
    use: take
