"""Tests for graspclip.ontology: the data's invariants, the queries, instructions, validation."""

from __future__ import annotations

import re
import shutil
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
import yaml

from graspclip.errors import GraspclipError
from graspclip.ontology import HANDOVER, OBJECT, TASK_ONLY, load_ontology
from graspclip.ontology.loader import PACKAGE_DIR

# The fixed category list other engineers build 3D models against (from the issue).
SPEC_CATEGORIES = {
    "knife": ("handle", "blade"), "cleaver": ("handle", "blade"), "fork": ("handle", "head"),
    "spoon": ("handle", "bowl"), "ladle": ("handle", "bowl"), "spatula": ("handle", "head"),
    "whisk": ("handle", "head"), "tongs": ("handle", "tips"), "scissors": ("handle", "blade"),
    "peeler": ("handle", "head"), "mug": ("handle", "body"), "cup": ("body", "rim"),
    "bowl": ("body", "rim"), "pan": ("handle", "body"), "pot": ("handle", "body"),
    "kettle": ("handle", "body"), "pitcher": ("handle", "body"), "bottle": ("neck", "body"),
    "scrub_brush": ("handle", "bristles"), "toothbrush": ("handle", "head"),
    "paintbrush": ("handle", "bristles"), "hammer": ("handle", "head"),
    "screwdriver": ("handle", "shaft"), "wrench": ("handle", "head"), "trowel": ("handle", "blade"),
    "rolling_pin": ("handle", "body"), "grater": ("handle", "body"), "scoop": ("handle", "bowl"),
}
SPEC_PARTS = ("handle", "blade", "head", "bowl", "tips", "body", "rim", "neck", "bristles", "shaft")
YAML_FILES = ("categories.yaml", "tasks.yaml", "affordances.yaml", "templates.yaml")


@pytest.fixture(scope="module")
def ont():
    return load_ontology()


# --- the data ---------------------------------------------------------------------------
def test_counts_and_fixed_categories(ont):
    assert (len(ont.categories), len(ont.tasks), len(ont.templates)) == (28, 38, 106)
    assert {n: c.parts for n, c in ont.categories.items()} == SPEC_CATEGORIES
    assert ont.parts == SPEC_PARTS
    assert [ont.part_id(p) for p in SPEC_PARTS] == list(range(len(SPEC_PARTS)))


def test_display_names(ont):
    assert ont.categories["knife"].display == "knife"
    assert ont.categories["scrub_brush"].display == "scrub brush"
    assert all("_" not in name for c in ont.categories.values() for name in c.names)


def test_every_task_is_afforded_by_two_categories(ont):
    for task in ont.tasks:
        assert len(ont.categories_for_task(task)) >= 2, task


def test_handover_gives_the_receiver_the_handle(ont):
    for name, cat in ont.categories.items():
        parts = ont.affordance(name, HANDOVER)
        assert parts, name
        if "handle" in cat.parts:
            assert "handle" not in parts, name


def test_paper_examples(ont):
    assert ont.affordance("knife", "cut") == ("handle",)
    assert ont.affordance("knife", "handover") == ("blade",)
    assert ont.affordance("mug", "drink") == ("handle",)
    assert ont.affordance("mug", "handover") == ("body",)
    assert ont.affordance("knife", "drink") == ()


def test_many_categories_need_different_parts_for_different_tasks(ont):
    def parts_used(c: str) -> set[str]:
        return {p for t in ont.tasks_for(c) for p in ont.affordance(c, t)}

    varied = [c for c in ont.categories if len(parts_used(c)) >= 2]
    assert len(varied) >= 10


def test_queries_agree_with_the_table(ont):
    for cat_name, cat in ont.categories.items():
        tasks = ont.tasks_for(cat_name)
        assert set(tasks) == {t for t in ont.tasks if ont.affordance(cat_name, t)}
        by_part = {t for p in cat.parts for t in ont.tasks_for_part(cat_name, p)}
        assert by_part == set(tasks)
        for t in tasks:
            assert cat_name in ont.categories_for_task(t)
    assert "blade" not in ont.categories["mug"].parts
    assert ont.tasks_for_part("knife", "blade") == (HANDOVER,)


@pytest.mark.parametrize(
    "call",
    [
        lambda o: o.affordance("knive", "cut"),
        lambda o: o.affordance("knife", "cutt"),
        lambda o: o.tasks_for("sword"),
        lambda o: o.tasks_for_part("mug", "blade"),
        lambda o: o.categories_for_task("juggle"),
        lambda o: o.part_id("lid"),
        lambda o: o.template("nope-00"),
    ],
)
def test_unknown_names_raise(ont, call):
    with pytest.raises(GraspclipError, match="unknown|has no part"):
        call(ont)


def test_unknown_name_suggests_the_closest(ont):
    with pytest.raises(GraspclipError, match="did you mean 'knife'"):
        ont.affordance("knive", "cut")


def test_task_objects_do_not_name_a_tool_doing_the_task(ont):
    for task in ont.tasks.values():
        nouns = [n for c in ont.categories_for_task(task.name) for n in ont.categories[c].names]
        for obj in task.objects:
            assert not any(re.search(rf"\b{n}\b", obj) for n in nouns), obj


# --- instructions ---------------------------------------------------------------------
def _assert_natural(text: str) -> None:
    assert "{" not in text and "}" not in text, text
    assert "  " not in text and text == text.strip(), text
    assert text[0].isupper() and text[-1] in ".?!", text
    assert not re.search(r"\s[,.?!;]", text), text
    assert not re.search(r"\b(\w+) \1\b", text.lower()), text  # "the the"


def test_every_template_renders_for_every_task(ont):
    rng = np.random.default_rng(1)
    for task in ont.tasks:
        users = ont.categories_for_task(task)
        for i, template in enumerate(ont.templates):
            category = users[i % len(users)] if template.kind == OBJECT else None
            for r in (None, rng):
                text = ont.instruction(template, task, category, rng=r)
                _assert_natural(text)
                if category is None:
                    nouns = [n for c in users for n in ont.categories[c].names]
                    # the verb may be a tool's name ("whisk the eggs"), a noun phrase may not
                    assert not any(re.search(rf"\b(the|a|an) {n}\b", text) for n in nouns), text
                else:
                    assert any(f"the {n}" in text for n in ont.categories[category].names), text


def test_default_wording_and_pronouns(ont):
    assert ont.instruction("use-00", "cut", "knife") == "Use the knife to cut the bread."
    assert ont.instruction("hold-00", "cut", "scrub_brush").startswith("Hold the scrub brush in your hand")
    scissors = ont.instruction("pick-00", HANDOVER, "scissors")
    assert "them" in scissors and " it " not in scissors
    assert " it " in ont.instruction("pick-00", HANDOVER, "knife")
    assert "something" in ont.instruction("use_any-00", "dig")


def test_instruction_kind_mismatch_raises(ont):
    with pytest.raises(GraspclipError, match="give a category"):
        ont.instruction("use-00", "cut")
    with pytest.raises(GraspclipError, match="task-only"):
        ont.instruction("use_any-00", "cut", "knife")


def test_templates_grow_from_eleven_bases(ont):
    bases = {t.base for t in ont.templates}
    assert len(bases) == 11
    assert all(ont.template(b).base == b for b in bases)
    assert all(ont.template(t.base).kind == t.kind for t in ont.templates)


def test_heldout_templates_cover_both_kinds_and_never_train(ont):
    heldout = {t.id for t in ont.templates if t.heldout}
    assert 12 <= len(heldout) <= 20
    for kind in (OBJECT, TASK_ONLY):
        train_ids = {t.id for t in ont.templates_for(kind)}
        held_ids = {t.id for t in ont.templates_for(kind, heldout=True)}
        assert train_ids and held_ids and not train_ids & held_ids
    rng = np.random.default_rng(2)
    for i in range(300):
        task = list(ont.tasks)[i % len(ont.tasks)]
        category = ont.categories_for_task(task)[0] if i % 2 else None
        train_id, _ = ont.sample_instruction(rng, task, category)
        held_id, _ = ont.sample_instruction(rng, task, category, heldout=True)
        assert train_id not in heldout and held_id in heldout
        expected_kind = OBJECT if category else TASK_ONLY
        assert ont.template(train_id).kind == ont.template(held_id).kind == expected_kind


def _samples(seed: int, ont) -> list[tuple[str, str]]:
    rng = np.random.default_rng(seed)
    return [ont.sample_instruction(rng, "cut", "knife" if i % 2 else None) for i in range(40)]


def test_sampling_is_deterministic_with_a_seed(ont):
    assert _samples(7, ont) == _samples(7, ont)
    assert _samples(7, ont) != _samples(8, ont)
    assert len({text for _, text in _samples(7, ont)}) > 10  # the generator varies the wording


def test_load_is_cached_and_read_only(ont):
    assert load_ontology() is ont
    with pytest.raises(TypeError):
        ont.categories["sword"] = ont.categories["knife"]  # type: ignore[index]


# --- validation -------------------------------------------------------------------------
def _templates(d: dict) -> list:
    return d["templates"]


MUTATIONS: list[tuple[str, Callable[[dict], None], str]] = [
    ("categories.yaml", lambda d: d["categories"]["knife"]["parts"].append("spike"), "unknown part 'spike'"),
    ("categories.yaml", lambda d: d["categories"]["knife"].update(prts=["handle"]), "unknown key 'prts'"),
    ("categories.yaml", lambda d: d["categories"].pop("scoop"), "expected 28 categories, found 27"),
    ("tasks.yaml", lambda d: d["tasks"].pop("dust"), "expected 38 tasks, found 37"),
    ("tasks.yaml", lambda d: d["tasks"]["cut"]["objects"].append("{what}"), "unknown slot {what}"),
    ("tasks.yaml", lambda d: d["tasks"]["cut"]["objects"].append("the knife"), "names 'knife'"),
    ("affordances.yaml", lambda d: d["affordances"]["knife"].update(cut=["head"]),
     "knife -> cut: 'knife' has no part 'head'"),
    ("affordances.yaml", lambda d: d["affordances"]["knife"].update(juggle=["handle"]),
     "unknown task 'juggle'"),
    ("affordances.yaml", lambda d: d["affordances"]["cleaver"].pop("chop"),
     "task 'chop' is afforded by 1 category (knife)"),
    ("affordances.yaml", lambda d: d["affordances"]["mug"].pop("handover"),
     "'mug' must afford 'handover'"),
    ("affordances.yaml", lambda d: d["affordances"].pop("mug"), "category 'mug' has no entry"),
    ("templates.yaml", lambda d: _templates(d)[1].update(id="use-00"),
     "duplicate template id 'use-00'"),
    ("templates.yaml", lambda d: _templates(d)[0].update(text="Use it to {task}."), "needs the {obj} slot"),
    ("templates.yaml", lambda d: _templates(d)[-1].update(text="Grab {obj} before {task_ing}."),
     "must not name the object"),
    ("templates.yaml", lambda d: _templates(d)[0].update(text="Use {obj}."), "needs a task slot"),
    ("templates.yaml", lambda d: _templates(d)[0].update(text="Use {tool} to {task}."),
     "unknown slot {tool}"),
    ("templates.yaml", lambda d: _templates(d)[0].update(kind="command"), "kind must be one of"),
    ("templates.yaml", lambda d: _templates(d).pop(), "expected 106 templates, found 105"),
    ("templates.yaml", lambda d: [t.pop("heldout", None) for t in _templates(d)],
     "no held-out templates"),
]


def _copy_data(tmp_path: Path) -> Path:
    for name in YAML_FILES:
        shutil.copy(PACKAGE_DIR / name, tmp_path / name)
    return tmp_path


@pytest.mark.parametrize("file, mutate, message", MUTATIONS, ids=[m[2] for m in MUTATIONS])
def test_validation_names_file_and_entry(tmp_path, file, mutate, message):
    data_dir = _copy_data(tmp_path)
    data = yaml.safe_load((data_dir / file).read_text())
    mutate(data)
    (data_dir / file).write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(GraspclipError) as err:
        load_ontology(data_dir)
    assert file in str(err.value) and message in str(err.value)


def test_copied_data_loads_unchanged(tmp_path):
    copy = load_ontology(_copy_data(tmp_path))
    assert copy is not load_ontology() and copy.parts == SPEC_PARTS and len(copy.templates) == 106


def test_broken_yaml_and_missing_file(tmp_path):
    data_dir = _copy_data(tmp_path)
    (data_dir / "tasks.yaml").write_text("tasks: {cut: [unclosed\n")
    with pytest.raises(GraspclipError, match=r"tasks\.yaml: not valid YAML"):
        load_ontology(data_dir)
    (data_dir / "tasks.yaml").unlink()
    with pytest.raises(GraspclipError, match=r"tasks\.yaml: ontology file not found"):
        load_ontology(data_dir)
