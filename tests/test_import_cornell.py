"""Cornell: import from the published layout, export back, no grasp changed."""

from pathlib import Path

import numpy as np
import pytest

from graspclip.data import format as fmt
from graspclip.data.export import export_dataset
from graspclip.data.importers import derive, import_dataset, store
from graspclip.data.importers.cornell import read_pcd_depth
from graspclip.data.reader import DatasetReader
from graspclip.grasp import Grasp
from test_import_sources import (CORNELL_IMAGES, CORNELL_NAN_RECTANGLE_IN, CORNELL_OBJECTS, CORNELL_SHAPE,
                                 CORNELL_WITHOUT_CLOUD, cornell_points, make_cornell)


def corner_values(path: Path) -> list[list[float]]:
    return [[float(v) for v in line.split()] for line in path.read_text().splitlines() if line.strip()]


@pytest.fixture
def cornell(tmp_path):
    src = make_cornell(tmp_path / "src")
    report = import_dataset("cornell", src, tmp_path / "ds", seed=0)
    return src, tmp_path / "ds", report


def test_import_counts_negatives_nan_and_report(cornell):
    src, out, report = cornell
    assert report.images == len(CORNELL_IMAGES)
    assert report.positive == sum(len(p) for p, _ in CORNELL_IMAGES.values())
    assert report.negative == sum(len(n) for _, n in CORNELL_IMAGES.values())
    assert (report.skipped_nan_lines, report.skipped_nan_rectangles) == (1, 1)
    assert any("NaN" in w and "cpos.txt:" in w for w in report.warnings)  # names the file and line
    assert (report.with_depth, report.without_depth) == (3, 1)
    saved = fmt.read_json(out / store.IMPORT_REPORT)
    assert saved["skipped_nan_lines"] == 1 and any("no task labels" in t for t in saved["cannot_train"])
    ds = store.load(out)
    negatives = [r for line in ds.annotations for r in line["grasps"] if r["negative"]]
    assert len(negatives) == 2 and all(not r["tasks"] for r in negatives)
    # negatives are never ground truth
    s0 = next(s for s in ds.samples if s["scene"] == 0)
    assert len(store.ground_truth(ds, s0)) == len(CORNELL_IMAGES[100][0])


def test_grasps_are_the_source_rectangles(cornell):
    src, out, _ = cornell
    ds = store.load(out)
    for line in ds.annotations:
        number = int(line["source"]["name"][-4:])
        stored = [store.record_grasp(r) for r in line["grasps"] if not r["negative"]]
        rects = np.array(corner_values(src / line["source"]["grasps"])).reshape(-1, 4, 2)
        rects = [r for r in rects if np.all(np.isfinite(r))]
        assert len(stored) == len(rects) == len(CORNELL_IMAGES[number][0])
        for g, corners in zip(stored, rects):
            expect = Grasp.from_corners(corners)
            assert np.allclose(g.to_array(), expect.to_array(), atol=1e-9)


def test_round_trip_reproduces_the_files(cornell, tmp_path):
    src, out, _ = cornell
    report = export_dataset(out, tmp_path / "exported", "cornell")
    assert report.files == 2 * len(CORNELL_IMAGES)
    for number in CORNELL_IMAGES:
        rel = f"{number // 100:02d}/pcd{number:04d}"
        for kind in ("cpos", "cneg"):
            original = corner_values(src / f"{rel}{kind}.txt")
            if number == CORNELL_NAN_RECTANGLE_IN and kind == "cpos":
                original = original[:-4]  # the NaN rectangle is not imported
            assert corner_values(tmp_path / "exported" / f"{rel}{kind}.txt") == original


def test_depth_from_point_cloud(cornell):
    _, out, _ = cornell
    reader = DatasetReader(out)  # a version-1 reader opens an imported dataset
    assert reader.verify_all() > 0
    depth = reader.depth(0)
    assert depth.shape == CORNELL_SHAPE
    row, col, x, y, z = cornell_points(100)[0]
    assert abs(depth[row, col] - np.linalg.norm([x, y, z]) / 1000) < 0.0006  # stored in whole mm
    no_cloud = next(line["scene"] for line in reader.annotations
                    if line["source"]["name"].endswith(str(CORNELL_WITHOUT_CLOUD)))
    assert "depth.png" not in reader.manifest["scenes"][no_cloud]["sha256"]


def test_pcd_reading_checks_index_column(tmp_path):
    path = tmp_path / "pcd0100.txt"
    path.write_text("FIELDS x y z rgb index\nPOINTS 1\nDATA ascii\n1 2 2 0 641\n")
    depth = read_pcd_depth(path, CORNELL_SHAPE)
    assert depth[1, 1] == pytest.approx(0.003)  # index 641 = row 1, col 1 of a 640-wide image
    path.write_text("FIELDS x y z index rgb\nPOINTS 1\nDATA ascii\n1 2 2 641 0\n")
    with pytest.raises(Exception, match="pixel index last"):
        read_pcd_depth(path, CORNELL_SHAPE)


def test_splits_are_recorded_and_object_wise_keeps_objects_together(tmp_path):
    src = make_cornell(tmp_path / "src", with_object_map=True)
    import_dataset("cornell", src, tmp_path / "ds", seed=3)
    ds = store.load(tmp_path / "ds")
    assert set(ds.manifest["splits"]) == {"image_wise", "object_wise"}
    side_of: dict[str, set] = {}
    for s in ds.samples:
        line = ds.annotations[s["scene"]]
        side_of.setdefault(line["objects"][0]["instance_id"], set()).add(s["splits"]["object_wise"])
        assert set(s["splits"]) == {"image_wise", "object_wise"}
    assert all(len(v) == 1 for v in side_of.values())
    assert len(side_of) == len({o for o, _ in CORNELL_OBJECTS.values()})
    assert {line["objects"][0]["category"] for line in ds.annotations} == {n for _, n in CORNELL_OBJECTS.values()}
    assert derive.check_splits(ds) == []


def test_same_seed_same_bytes(tmp_path):
    src = make_cornell(tmp_path / "src")
    for name in ("a", "b"):
        import_dataset("cornell", src, tmp_path / name, seed=1)
    for f in (fmt.MANIFEST, fmt.ANNOTATIONS, fmt.SAMPLES):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()
