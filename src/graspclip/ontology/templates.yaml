# Instruction templates (graspclip.ontology): 11 base templates, as in the paper, grown to
# 106 by paraphrase. Two kinds:
#   object     names the tool: "Use the knife to cut the bread."   (needs {obj})
#   task_only  names only the task: "Use something to cut the bread." (no {obj})
# Slots:
#   {obj}      the tool, with its article ("the knife", "the scrub brush")
#   {it}       a pronoun for the tool ("it", "them" for plural nouns)
#   {task}     the task as a bare verb phrase ("cut the bread", "hand it over to me")
#   {task_ing} the same in -ing form ("cutting the bread")
#   {use}      "use", or the task's own verb for employing the tool ("take" for handover)
# Each template works for every task, handover included: the tool is either employed via
# {use} or simply held, picked up or grasped before the task. The first letter of a
# rendered instruction is capitalised, so templates may start with a slot.
#
# `base` is the id of the base template a paraphrase grew from (a base names itself).
# `heldout: true` marks the 16 templates never used in training: the benchmark measures
# wording the model has not seen with them.

templates:
  # --- object: employ the tool ---------------------------------------------------------
  - {id: use-00, kind: object, base: use-00, text: "{use} {obj} to {task}."}
  - {id: use-01, kind: object, base: use-00, text: "Please {use} {obj} to {task}."}
  - {id: use-02, kind: object, base: use-00, text: "Could you {use} {obj} to {task}?"}
  - {id: use-03, kind: object, base: use-00, text: "I want you to {use} {obj} to {task}."}
  - {id: use-04, kind: object, base: use-00, text: "{use} {obj} in order to {task}."}
  - {id: use-05, kind: object, base: use-00, text: "Can you {use} {obj} to {task}, please?"}
  - {id: use-06, kind: object, base: use-00, text: "I'd like you to {use} {obj} to {task}."}
  - {id: use-07, kind: object, base: use-00, text: "Go ahead and {use} {obj} to {task}."}
  - {id: use-08, kind: object, base: use-00, text: "Try to {use} {obj} to {task}.", heldout: true}
  - {id: use-09, kind: object, base: use-00, text: "You should {use} {obj} to {task}.", heldout: true}
  # --- object: hold it and do the task (the paper's example) ---------------------------
  - {id: hold-00, kind: object, base: hold-00, text: "Hold {obj} in your hand and {task}."}
  - {id: hold-01, kind: object, base: hold-00, text: "Hold {obj} and {task}."}
  - {id: hold-02, kind: object, base: hold-00, text: "Keep {obj} in your hand and {task}."}
  - {id: hold-03, kind: object, base: hold-00, text: "Take {obj} in your hand and {task}."}
  - {id: hold-04, kind: object, base: hold-00, text: "With {obj} in your hand, {task}."}
  - {id: hold-05, kind: object, base: hold-00, text: "Hold {obj} in your gripper and {task}."}
  - {id: hold-06, kind: object, base: hold-00, text: "Please hold {obj} and {task}."}
  - {id: hold-07, kind: object, base: hold-00, text: "Hold on to {obj} and {task}."}
  - {id: hold-08, kind: object, base: hold-00, text: "Holding {obj}, {task}."}
  - {id: hold-09, kind: object, base: hold-00, text: "Take hold of {obj} and then {task}.", heldout: true}
  # --- object: pick it up and do the task ------------------------------------------------
  - {id: pick-00, kind: object, base: pick-00, text: "Pick up {obj} and {task}."}
  - {id: pick-01, kind: object, base: pick-00, text: "Pick {obj} up and {task}."}
  - {id: pick-02, kind: object, base: pick-00, text: "Please pick up {obj} and {task}."}
  - {id: pick-03, kind: object, base: pick-00, text: "Lift {obj} and {task}."}
  - {id: pick-04, kind: object, base: pick-00, text: "Pick up {obj}, then {task}."}
  - {id: pick-05, kind: object, base: pick-00, text: "Could you pick up {obj} and {task}?"}
  - {id: pick-06, kind: object, base: pick-00, text: "First pick up {obj}, then {task}."}
  - {id: pick-07, kind: object, base: pick-00, text: "Pick up {obj} so you can {task}."}
  - {id: pick-08, kind: object, base: pick-00, text: "Raise {obj} off the table and {task}.", heldout: true}
  - {id: pick-09, kind: object, base: pick-00, text: "Get {obj} off the table and {task}.", heldout: true}
  # --- object: grasp it so that the task can be done -------------------------------------
  - {id: grasp-00, kind: object, base: grasp-00, text: "Grasp {obj} so that you can {task}."}
  - {id: grasp-01, kind: object, base: grasp-00, text: "Grasp {obj} so you can {task}."}
  - {id: grasp-02, kind: object, base: grasp-00, text: "Grip {obj} so that you are able to {task}."}
  - {id: grasp-03, kind: object, base: grasp-00, text: "Grasp {obj} in a way that lets you {task}."}
  - {id: grasp-04, kind: object, base: grasp-00, text: "Grab {obj} in order to {task}."}
  - {id: grasp-05, kind: object, base: grasp-00, text: "Take {obj} so that you can {task}."}
  - {id: grasp-06, kind: object, base: grasp-00, text: "Grip {obj} properly so you can {task}."}
  - {id: grasp-07, kind: object, base: grasp-00, text: "Get a grip on {obj} so you can {task}."}
  - {id: grasp-08, kind: object, base: grasp-00, text: "Grasp {obj} the right way to {task}."}
  - {id: grasp-09, kind: object, base: grasp-00, text: "Hold {obj} the way you would to {task}.", heldout: true}
  # --- object: grab it before doing the task ---------------------------------------------
  - {id: before-00, kind: object, base: before-00, text: "Grab {obj} before {task_ing}."}
  - {id: before-01, kind: object, base: before-00, text: "Grab {obj} first, before {task_ing}."}
  - {id: before-02, kind: object, base: before-00, text: "Pick up {obj} before you start {task_ing}."}
  - {id: before-03, kind: object, base: before-00, text: "Take {obj} before {task_ing}."}
  - {id: before-04, kind: object, base: before-00, text: "Grasp {obj} ahead of {task_ing}."}
  - {id: before-05, kind: object, base: before-00, text: "Please grab {obj} before {task_ing}."}
  - {id: before-06, kind: object, base: before-00, text: "Get hold of {obj} prior to {task_ing}."}
  - {id: before-07, kind: object, base: before-00, text: "Grab {obj}; you will be {task_ing} next."}
  - {id: before-08, kind: object, base: before-00, text: "Hold {obj} and get ready for {task_ing}."}
  - {id: before-09, kind: object, base: before-00, text: "Make sure you hold {obj} before {task_ing}.", heldout: true}
  # --- object: get it ready for the task -------------------------------------------------
  - {id: ready-00, kind: object, base: ready-00, text: "Get {obj} ready to {task}."}
  - {id: ready-01, kind: object, base: ready-00, text: "Get {obj} ready so you can {task}."}
  - {id: ready-02, kind: object, base: ready-00, text: "Prepare {obj} to {task}."}
  - {id: ready-03, kind: object, base: ready-00, text: "Have {obj} ready to {task}."}
  - {id: ready-04, kind: object, base: ready-00, text: "Pick up {obj} when you are ready to {task}."}
  - {id: ready-05, kind: object, base: ready-00, text: "Get hold of {obj}, ready to {task}."}
  - {id: ready-06, kind: object, base: ready-00, text: "Take {obj} and get ready to {task}."}
  - {id: ready-07, kind: object, base: ready-00, text: "Grab {obj} and prepare to {task}."}
  - {id: ready-08, kind: object, base: ready-00, text: "Lift {obj} and be ready to {task}."}
  - {id: ready-09, kind: object, base: ready-00, text: "Bring {obj} into position to {task}.", heldout: true}
  # --- task only: employ something (the paper's task-only example) -----------------------
  - {id: use_any-00, kind: task_only, base: use_any-00, text: "{use} something to {task}."}
  - {id: use_any-01, kind: task_only, base: use_any-00, text: "Please {use} something to {task}."}
  - {id: use_any-02, kind: task_only, base: use_any-00, text: "Could you {use} something to {task}?"}
  - {id: use_any-03, kind: task_only, base: use_any-00, text: "{use} a suitable object to {task}."}
  - {id: use_any-04, kind: task_only, base: use_any-00, text: "{use} whatever you can find to {task}."}
  - {id: use_any-05, kind: task_only, base: use_any-00, text: "I want you to {use} something to {task}."}
  - {id: use_any-06, kind: task_only, base: use_any-00, text: "{use} an appropriate tool to {task}."}
  - {id: use_any-07, kind: task_only, base: use_any-00, text: "Can you {use} something to {task}, please?"}
  - {id: use_any-08, kind: task_only, base: use_any-00, text: "{use} one of the objects to {task}.", heldout: true}
  - {id: use_any-09, kind: task_only, base: use_any-00, text: "{use} something on the table to {task}.", heldout: true}
  # --- task only: hold something and do the task -----------------------------------------
  - {id: hold_any-00, kind: task_only, base: hold_any-00, text: "Hold something in your hand and {task}."}
  - {id: hold_any-01, kind: task_only, base: hold_any-00, text: "Hold something and {task}."}
  - {id: hold_any-02, kind: task_only, base: hold_any-00, text: "Take something in your hand and {task}."}
  - {id: hold_any-03, kind: task_only, base: hold_any-00, text: "With something in your hand, {task}."}
  - {id: hold_any-04, kind: task_only, base: hold_any-00, text: "Hold a suitable object and {task}."}
  - {id: hold_any-05, kind: task_only, base: hold_any-00, text: "Hold an appropriate tool and {task}."}
  - {id: hold_any-06, kind: task_only, base: hold_any-00, text: "Keep something in your gripper and {task}.", heldout: true}
  - {id: hold_any-07, kind: task_only, base: hold_any-00, text: "Holding something suitable, {task}.", heldout: true}
  # --- task only: pick something up and do the task --------------------------------------
  - {id: pick_any-00, kind: task_only, base: pick_any-00, text: "Pick up a suitable tool and {task}."}
  - {id: pick_any-01, kind: task_only, base: pick_any-00, text: "Pick up something and {task}."}
  - {id: pick_any-02, kind: task_only, base: pick_any-00, text: "Pick up the right object and {task}."}
  - {id: pick_any-03, kind: task_only, base: pick_any-00, text: "Please pick up a suitable tool and {task}."}
  - {id: pick_any-04, kind: task_only, base: pick_any-00, text: "Lift something suitable and {task}."}
  - {id: pick_any-05, kind: task_only, base: pick_any-00, text: "Pick up whichever tool fits and {task}."}
  - {id: pick_any-06, kind: task_only, base: pick_any-00, text: "Pick something up, then {task}."}
  - {id: pick_any-07, kind: task_only, base: pick_any-00, text: "Choose a fitting object, pick it up and {task}.", heldout: true}
  - {id: pick_any-08, kind: task_only, base: pick_any-00, text: "Find a tool, pick it up and {task}.", heldout: true}
  # --- task only: grasp whatever lets you do the task ------------------------------------
  - {id: lets_any-00, kind: task_only, base: lets_any-00, text: "Grasp whatever lets you {task}."}
  - {id: lets_any-01, kind: task_only, base: lets_any-00, text: "Grab anything that lets you {task}."}
  - {id: lets_any-02, kind: task_only, base: lets_any-00, text: "Grasp an object that lets you {task}."}
  - {id: lets_any-03, kind: task_only, base: lets_any-00, text: "Grasp something so that you can {task}."}
  - {id: lets_any-04, kind: task_only, base: lets_any-00, text: "Grip something that allows you to {task}."}
  - {id: lets_any-05, kind: task_only, base: lets_any-00, text: "Take hold of whatever helps you {task}."}
  - {id: lets_any-06, kind: task_only, base: lets_any-00, text: "Grasp something so you can {task}."}
  - {id: lets_any-07, kind: task_only, base: lets_any-00, text: "Get a grip on something so you can {task}."}
  - {id: lets_any-08, kind: task_only, base: lets_any-00, text: "Grasp an item in a way that lets you {task}.", heldout: true}
  # --- task only: grab something before doing the task -----------------------------------
  - {id: before_any-00, kind: task_only, base: before_any-00, text: "Grab something before {task_ing}."}
  - {id: before_any-01, kind: task_only, base: before_any-00, text: "Pick up something before you start {task_ing}."}
  - {id: before_any-02, kind: task_only, base: before_any-00, text: "Take something before {task_ing}."}
  - {id: before_any-03, kind: task_only, base: before_any-00, text: "Grab a suitable tool before {task_ing}."}
  - {id: before_any-04, kind: task_only, base: before_any-00, text: "Please grab something before {task_ing}."}
  - {id: before_any-05, kind: task_only, base: before_any-00, text: "Get hold of something prior to {task_ing}."}
  - {id: before_any-06, kind: task_only, base: before_any-00, text: "Grasp something ahead of {task_ing}."}
  - {id: before_any-07, kind: task_only, base: before_any-00, text: "Hold something and get ready for {task_ing}."}
  - {id: before_any-08, kind: task_only, base: before_any-00, text: "Grab something; you will be {task_ing} next."}
  - {id: before_any-09, kind: task_only, base: before_any-00, text: "Make sure you hold something before {task_ing}.", heldout: true}
