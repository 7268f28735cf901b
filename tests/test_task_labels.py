"""Task labels from a YAML mapping: the rule language, its errors, applying it, the journaled commit."""

import math
from pathlib import Path

import pytest

from graspclip import fileio
from graspclip.data import format as fmt
from graspclip.data import store
from graspclip.data.importers import import_dataset
from graspclip.data.task_labels import Rule, label_dataset, load_mapping
from graspclip.data.reader import DatasetReader
from graspclip.errors import DataError
from graspclip.grasp import Grasp
from graspclip.ontology import load_ontology
from test_import_sources import make_ocid_vlg

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "labels" / "ocid_vlg_kitchen.yaml"
BOX = [100.0, 100.0, 200.0, 150.0]  # 100 wide, 50 tall


@pytest.fixture(scope="module")
def ontology():
    return load_ontology()


def mapping_error(tmp_path, text, ontology) -> str:
    path = tmp_path / "m.yaml"
    path.write_text(text)
    with pytest.raises(DataError) as exc:
        load_mapping(path, ontology)
    return str(exc.value)


@pytest.mark.parametrize("text, expected", [
    ("rules:\n  - {class: mug, part: handle}\n  - class: mug\n    regoin: [0, 0, 1, 1]\n    part: body\n",
     "line 3: rule 2: unknown key 'regoin'"),
    ("rules:\n  - {class: teapot, part: handle}\n", "'teapot' is not an ontology category"),
    ("rules:\n  - {class: mug, part: blade}\n", "mug has no part 'blade'"),
    ("rules:\n  - {class: mug, part: handle, tasks: [fly]}\n", "unknown task 'fly'"),
    ("rules:\n  - {class: mug, part: handle, region: [0, 0, 2, 1]}\n", "region [x0, y0, x1, y1] must satisfy"),
    ("rules:\n  - {class: mug}\n", "missing 'part'"),
    ("classes: {cup_a: teacup}\nrules: []\n", "'teacup' is not an ontology category"),
    ("rules:\n  - {class: mug, part: handle\n", "m.yaml:3: not valid YAML"),
])
def test_mapping_errors_name_file_and_rule(tmp_path, ontology, text, expected):
    assert expected in mapping_error(tmp_path, text, ontology)


def rule(**kw) -> Rule:
    return Rule(1, None, ("mug",), "handle", None, **kw)


def test_conditions():
    g = lambda x, y, deg=0.0, w=30.0: Grasp(x, y, math.radians(deg), w, 10)  # noqa: E731
    right = rule(region=(0.75, 0.0, 1.0, 1.0))
    assert right.matches(g(190, 120), BOX) and not right.matches(g(150, 120), BOX)
    assert rule(region=(0.75, 0.0, 1.0, 1.0), within_px=26).matches(g(150, 120), BOX)
    assert not rule(region=(0.75, 0.0, 1.0, 1.0)).matches(g(190, 120), None)  # no box: no position rule
    assert rule(along=(0.0, 0.3)).matches(g(120, 140), BOX)  # along the wide box's x
    assert not rule(along=(0.0, 0.3)).matches(g(120, 140), [100, 100, 150, 200])  # tall box: along y
    assert rule(angle=(60, -60)).matches(g(150, 120, 85), BOX)  # wraps through +-90
    near_vertical, across, narrow = rule(angle=(60, -60)), rule(across=(60, 90)), rule(width_px=(0, 20))
    assert near_vertical.matches(g(150, 120, -80), BOX) and not near_vertical.matches(g(150, 120, 0), BOX)
    assert across.matches(g(150, 120, 90), BOX) and not across.matches(g(150, 120, 10), BOX)
    assert narrow.matches(g(150, 120, w=15), BOX) and not narrow.matches(g(150, 120), BOX)


@pytest.fixture
def ocid_ds(tmp_path):
    import_dataset("ocid-vlg", make_ocid_vlg(tmp_path / "src"), tmp_path / "ds")
    return tmp_path / "ds"


def grasps_of(ds, category):
    return [(r, line) for line in ds.annotations for r in line["grasps"]
            if line["objects"][r["object"]]["category"] == category]


def test_example_mapping_labels_ocid(ocid_ds, ontology):
    report = label_dataset(ocid_ds, EXAMPLE)
    ds = store.load(ocid_ds)
    mug = {tuple(round(v) for v in r["rect"][:2]): r for r, _ in grasps_of(ds, "mug")}
    assert mug[(350, 225)]["part"] == "handle" and mug[(320, 225)]["part"] == "body"
    assert mug[(350, 225)]["tasks"] == list(ontology.tasks_for_part("mug", "handle"))
    bowl = {tuple(round(v) for v in r["rect"][:2]): r for r, _ in grasps_of(ds, "bowl")}
    assert bowl[(140, 150)]["part"] == "body" and bowl[(120, 140)]["tasks"] == ["handover"]
    assert report.labelled == 4 and report.no_category == 1  # the apple is no ontology category
    assert all(line["objects"][1]["source_class"] == "coffee_mug_1" for line in ds.annotations[:1])
    # version-1 readers see ordinary task samples with their ground truth
    reader = DatasetReader(ocid_ds)
    pour = next(s for s in reader.samples if s["kind"] == "object" and s["task"] == "pour")
    assert [g.x for g in reader.ground_truth(pour)] == [350.0]
    # per split, the side all the scene's sentences in that split share (they disagree in `unique`)
    assert pour["splits"] == {"multiple": "train", "novel_instances": "test"}
    assert ds.manifest["capabilities"]["task_labels"] is True
    before = (ocid_ds / fmt.ANNOTATIONS).read_bytes()
    label_dataset(ocid_ds, EXAMPLE)
    assert (ocid_ds / fmt.ANNOTATIONS).read_bytes() == before  # idempotent


def test_hand_labels_are_kept(ocid_ds):
    ds = store.load(ocid_ds)
    rec, _ = grasps_of(ds, "coffee_mug")[0]
    rec.update(part="body", tasks=["crush"], label=store.LABEL_MANUAL)
    store.commit(ds)
    report = label_dataset(ocid_ds, EXAMPLE)
    kept = next(r for r, _ in grasps_of(store.load(ocid_ds), "mug") if r["id"] == rec["id"])
    assert kept["tasks"] == ["crush"] and report.manual_kept == 1
    label_dataset(ocid_ds, EXAMPLE, include_manual=True)
    relabelled = next(r for r, _ in grasps_of(store.load(ocid_ds), "mug") if r["id"] == rec["id"])
    assert relabelled["label"] == store.LABEL_RULE


def _journal_an_edit(root):
    """Write an edit (the first grasp's tasks -> drink) into the journal, without its commit mark."""
    ds = store.load(root)
    ds.annotations[0]["grasps"][0]["tasks"] = ["drink"]
    pending = root / store.JOURNAL_DIR
    for name, data in store.index_bytes(ds).items():
        fileio.write_bytes_atomic(pending / name, data)
    return ds, pending


def test_journal_finishes_or_drops_an_interrupted_commit(ocid_ds):
    ds, pending = _journal_an_edit(ocid_ds)
    before = (ocid_ds / fmt.ANNOTATIONS).read_bytes()
    store.recover(ocid_ds)
    assert store.load(ocid_ds).annotations[0]["grasps"][0]["tasks"] == []  # no mark: dropped
    assert not pending.exists() and (ocid_ds / fmt.ANNOTATIONS).read_bytes() == before
    for name, data in store.index_bytes(ds).items():
        fileio.write_bytes_atomic(pending / name, data)
    fileio.write_bytes_atomic(pending / store.COMMIT_MARK, b"")
    (pending / fmt.ANNOTATIONS).replace(ocid_ds / fmt.ANNOTATIONS)  # crashed after the first move
    store.recover(ocid_ds)
    assert store.load(ocid_ds).annotations[0]["grasps"][0]["tasks"] == ["drink"]
    assert not pending.exists() and DatasetReader(ocid_ds).verify_all() > 0


def test_reading_an_interrupted_commit_writes_nothing(ocid_ds):
    ds, pending = _journal_an_edit(ocid_ds)
    fileio.write_bytes_atomic(pending / store.COMMIT_MARK, b"")
    (pending / fmt.ANNOTATIONS).replace(ocid_ds / fmt.ANNOTATIONS)  # crashed after the first move

    def tree():
        return {p: p.read_bytes() for p in sorted(ocid_ds.rglob("*")) if p.is_file()}

    before = tree()
    assert store.load(ocid_ds).annotations[0]["grasps"][0]["tasks"] == ["drink"]  # the committed state
    assert DatasetReader(ocid_ds).verify_all() > 0
    assert tree() == before and (pending / store.COMMIT_MARK).exists()  # the journal is the edit's to finish


def test_labelled_object_samples_target_every_object_of_the_category():
    from graspclip.data.importers.derive import _task_samples

    line = {"scene": 3, "objects": [{"index": 0, "category": "mug"}, {"index": 1, "category": "bowl"},
                                    {"index": 2, "category": "mug"}],
            "tasks": [{"object": 0, "task": "drink"}, {"object": 1, "task": "handover"},
                      {"object": 2, "task": "drink"}]}
    rows = _task_samples(line, {"multiple": "train"})
    assert [(r["kind"], r["task"], r["objects"]) for r in rows] == [
        ("object", "drink", [0, 2]), ("object", "handover", [1]), ("task_only", "drink", [0, 2]),
        ("task_only", "handover", [1])]
