"""The fixed category table: names, parts and instance counts.

The ontology (``graspclip.ontology``) uses the same list; this is the objects module's copy of it,
kept in one place so builders, the library and the tests agree.
"""

from __future__ import annotations

# (category, parts, number of instances). Order is the library's order of categories.
_TABLE: tuple[tuple[str, tuple[str, ...], int], ...] = (
    ("knife", ("handle", "blade"), 4),
    ("cleaver", ("handle", "blade"), 3),
    ("fork", ("handle", "head"), 4),
    ("spoon", ("handle", "bowl"), 4),
    ("ladle", ("handle", "bowl"), 4),
    ("spatula", ("handle", "head"), 4),
    ("whisk", ("handle", "head"), 3),
    ("tongs", ("handle", "tips"), 3),
    ("scissors", ("handle", "blade"), 4),
    ("peeler", ("handle", "head"), 3),
    ("mug", ("handle", "body"), 4),
    ("cup", ("body", "rim"), 3),
    ("bowl", ("body", "rim"), 3),
    ("pan", ("handle", "body"), 4),
    ("pot", ("handle", "body"), 3),
    ("kettle", ("handle", "body"), 3),
    ("pitcher", ("handle", "body"), 3),
    ("bottle", ("neck", "body"), 4),
    ("scrub_brush", ("handle", "bristles"), 3),
    ("toothbrush", ("handle", "head"), 3),
    ("paintbrush", ("handle", "bristles"), 3),
    ("hammer", ("handle", "head"), 4),
    ("screwdriver", ("handle", "shaft"), 4),
    ("wrench", ("handle", "head"), 4),
    ("trowel", ("handle", "blade"), 3),
    ("rolling_pin", ("handle", "body"), 3),
    ("grater", ("handle", "body"), 3),
    ("scoop", ("handle", "bowl"), 3),
)

CATEGORY_PARTS: dict[str, tuple[str, ...]] = {name: parts for name, parts, _ in _TABLE}
INSTANCE_COUNTS: dict[str, int] = {name: count for name, _, count in _TABLE}

# Containers stand upright; every other category lies flat on the table.
UPRIGHT_CATEGORIES: frozenset[str] = frozenset({"mug", "cup", "bowl", "pan", "pot", "kettle", "pitcher"})
