# Task labels for OCID-VLG's kitchen objects:
#   graspclip data label data/ocid-vlg --mapping examples/labels/ocid_vlg_kitchen.yaml
#
# The rule language is documented in docs/importing.md ("Task labels"). Per positive grasp the
# FIRST rule whose class and conditions match gives its part; its tasks are the ontology's for
# that part unless the rule lists them. Positions are relative to the object's box (fractions,
# x right, y down); angles in degrees, counter-clockwise on screen, modulo 180.
version: 1

classes:              # dataset class (OCID target without its _N suffix) -> ontology category
  coffee_mug: mug
  bowl: bowl

rules:
  # OCID's mugs mostly stand with the handle to the right of the body in the image: a grasp in
  # the right quarter of the box (or within 5 px of it) holds the handle. Check a few images
  # with `graspclip annotate` before trusting such a rule on your data.
  - class: mug
    region: [0.75, 0.0, 1.0, 1.0]
    within_px: 5
    part: handle
  - class: mug
    part: body
  # A bowl held in the middle of its box is held by the body; near the box edge, by the rim.
  - class: bowl
    region: [0.3, 0.3, 0.7, 0.7]
    part: body
  - class: bowl
    part: rim
    tasks: [handover]  # an explicit list instead of the ontology's tasks for (bowl, rim)
