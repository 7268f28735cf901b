# The affordance table (graspclip.ontology): category -> task -> the part(s) a grasp must
# hold so that the task can then be done. A task a category does not list is not afforded.
# Several parts mean a grasp on any of them serves the task.
#
# Handover holds the part that is NOT the handle, so the receiver gets the handle; tools
# without a handle offer the part the receiver does not drink from or pour with.

affordances:
  knife: {cut: [handle], chop: [handle], slice: [handle], peel: [handle], zest: [handle],
          spread: [handle], trim: [handle], handover: [blade]}
  # the flat of the blade crushes garlic
  cleaver: {cut: [handle], chop: [handle], slice: [handle], crush: [handle], handover: [blade]}
  fork: {eat: [handle], mash: [handle], whisk: [handle], mix: [handle], handover: [head]}
  # prying uses the end of the handle as a lever, so the hand holds the bowl
  spoon: {eat: [handle], mash: [handle], stir: [handle], mix: [handle], scoop: [handle],
          serve: [handle], dispense: [handle], baste: [handle], measure: [handle], dig: [handle],
          pry: [bowl], handover: [bowl]}
  ladle: {stir: [handle], scoop: [handle], serve: [handle], dispense: [handle], baste: [handle],
          handover: [bowl]}
  spatula: {spread: [handle], stir: [handle], mix: [handle], serve: [handle], flip: [handle],
            saute: [handle], handover: [head]}
  whisk: {whisk: [handle], stir: [handle], mix: [handle], handover: [head]}
  tongs: {serve: [handle], flip: [handle], fry: [handle], handover: [tips]}
  scissors: {cut: [handle], trim: [handle], handover: [blade]}
  peeler: {peel: [handle], grate: [handle], zest: [handle], handover: [head]}
  # crushing presses with the mug's base, so the hand holds the body
  mug: {drink: [handle], pour: [handle], measure: [handle], carry: [handle], crush: [body],
        handover: [body]}
  # no handle: the body is held to use it; handing over holds the rim, leaving the body free
  cup: {drink: [body], pour: [body], scoop: [body], measure: [body], water: [body],
        carry: [body], handover: [rim]}
  # a bowl is steadied, poured and served from its rim; carried by either part
  bowl: {drink: [body], mix: [rim], serve: [rim], pour: [rim], carry: [body, rim],
         handover: [rim]}
  pan: {saute: [handle], fry: [handle], pour: [handle], carry: [handle], pound: [handle],
        handover: [body]}
  pot: {fry: [handle], boil: [handle], pour: [handle], carry: [handle], handover: [body]}
  kettle: {boil: [handle], pour: [handle], water: [handle], carry: [handle], handover: [body]}
  pitcher: {pour: [handle], water: [handle], measure: [handle], carry: [handle],
            handover: [body]}
  # the neck is a bottle's handle: it is carried by it and crushes with its base
  bottle: {drink: [body], pour: [body], water: [body], roll: [body], crush: [neck],
           carry: [neck], handover: [neck]}
  scrub_brush: {brush: [handle], clean: [handle], dust: [handle], handover: [bristles]}
  toothbrush: {brush: [handle], clean: [handle], handover: [head]}
  paintbrush: {brush: [handle], dust: [handle], baste: [handle], handover: [bristles]}
  hammer: {hammer: [handle], pound: [handle], crush: [handle], pry: [handle], handover: [head]}
  screwdriver: {tighten: [handle], loosen: [handle], pry: [handle], handover: [shaft]}
  wrench: {tighten: [handle], loosen: [handle], hammer: [handle], handover: [head]}
  trowel: {dig: [handle], scoop: [handle], handover: [blade]}
  rolling_pin: {roll: [handle], pound: [handle], crush: [handle], handover: [body]}
  grater: {grate: [handle], zest: [handle], handover: [body]}
  scoop: {scoop: [handle], dispense: [handle], dig: [handle], measure: [handle],
          handover: [bowl]}
