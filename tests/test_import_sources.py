"""Small source datasets written in each dataset's exact published layout (used by the import tests).

Nothing is downloaded: the writers below produce a few images each, with grasps known to the
tests, in the files, names, separators and headers the datasets' authors distribute.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
from PIL import Image

from graspclip.grasp import Grasp

CORNELL_SHAPE = (480, 640)  # rows, columns: the readme's 640 x 480 images
JACQUARD_SIZE = 1024
OCID_SHAPE = (480, 640)


def smooth_image(shape: tuple[int, int], seed: int) -> np.ndarray:
    """A gradient with a blob: cheap to encode, distinct per seed."""
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w]
    r = (xx * 255 // max(w - 1, 1)).astype(np.uint8)
    g = (yy * 255 // max(h - 1, 1)).astype(np.uint8)
    b = np.full((h, w), (seed * 53) % 256, np.uint8)
    return np.stack([r, g, b], axis=2)


def save_png(path: Path, array: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(array).save(path, compress_level=1)


def quad(g: Grasp, wobble: float = 0.0) -> np.ndarray:
    """Cornell-order corners of ``g``, the last corner nudged: hand-drawn rectangles are rarely exact."""
    c = np.round(g.corners, 1)
    c[3] += wobble
    return c


# ---- Cornell ---------------------------------------------------------------------------------
CORNELL_IMAGES = {  # number -> (positive grasps, negative grasps)
    100: ([Grasp(320, 240, 0.3, 60, 25), Grasp(300, 250, -1.2, 45, 20)], [Grasp(340, 230, 1.0, 80, 20)]),
    101: ([Grasp(330, 235, 0.9, 55, 22)], []),
    200: ([Grasp(310, 260, -0.4, 50, 24), Grasp(290, 240, 1.4, 40, 18)], [Grasp(300, 300, 0.0, 30, 10)]),
    201: ([Grasp(315, 255, 0.0, 52, 21)], []),
}
CORNELL_NAN_RECTANGLE_IN = 100  # its cpos file also holds a rectangle with one NaN line
CORNELL_WITHOUT_CLOUD = 201
CORNELL_OBJECTS = {100: (0, "mug"), 101: (0, "mug"), 200: (1, "knife"), 201: (2, "bowl")}


def cornell_rect_text(grasps: list[Grasp], wobble: float) -> str:
    return "".join(f"{x:g} {y:g}\n" for g in grasps for x, y in quad(g, wobble))


def cornell_points(number: int) -> list[tuple[int, int, float, float, float]]:
    """(row, col, x, y, z) of a few cloud points; millimetres from the robot base."""
    rng = np.random.default_rng(number)
    pts = []
    for k in range(40):
        row, col = int(rng.integers(0, CORNELL_SHAPE[0])), int(rng.integers(0, CORNELL_SHAPE[1]))
        pts.append((row, col, 1500.0 + k, -600.0 + col, -100.0 - row * 0.5))
    return pts


def write_pcd(path: Path, points) -> None:
    h, w = CORNELL_SHAPE
    header = ["# .PCD v.7 - Point Cloud Data file format", "FIELDS x y z rgb index", "SIZE 4 4 4 4 4",
              "TYPE F F F F U", "COUNT 1 1 1 1 1", f"WIDTH {len(points)}", "HEIGHT 1", f"POINTS {len(points)}",
              "DATA ascii"]
    rows = [f"{x:.4f} {y:.4f} {z:.4f} 4.2108e+06 {r * w + c}" for r, c, x, y, z in points]
    path.write_text("\n".join(header + rows) + "\n")


def make_cornell(root: Path, with_object_map: bool = False) -> Path:
    for number, (pos, neg) in CORNELL_IMAGES.items():
        folder = root / f"{number // 100:02d}"
        folder.mkdir(parents=True, exist_ok=True)
        stem = folder / f"pcd{number:04d}"
        save_png(Path(f"{stem}r.png"), smooth_image(CORNELL_SHAPE, number))
        text = cornell_rect_text(pos, wobble=0.3)
        if number == CORNELL_NAN_RECTANGLE_IN:
            text += "250 250\nNaN NaN\n260 270\n250 270\n"
        Path(f"{stem}cpos.txt").write_text(text)
        Path(f"{stem}cneg.txt").write_text(cornell_rect_text(neg, wobble=0.0))
        if number != CORNELL_WITHOUT_CLOUD:
            write_pcd(Path(f"{stem}.txt"), cornell_points(number))
    if with_object_map:
        (root / "z.txt").write_text("".join(f"{n} {o} {name}\n" for n, (o, name) in CORNELL_OBJECTS.items()))
    return root


# ---- Jacquard --------------------------------------------------------------------------------
JACQUARD_OBJECTS = {"1a2b3c": 2, "9f8e7d": 1}  # ShapeNet-style id -> views
JACQUARD_MASKED = "0_1a2b3c"


def jacquard_grasps(prefix: str) -> list[str]:
    """Jacquard lines: x;y;theta_deg;w;h, one pose repeated with two jaw sizes as in the dataset."""
    k = sum(map(ord, prefix)) % 7
    return [f"{500 + k}.25;{480 - k}.5;{-35.5 + 10 * k};{60 + k}.125;20", f"{500 + k}.25;{480 - k}.5;"
            f"{-35.5 + 10 * k};{60 + k}.125;30", f"{420 + k};{510};{90 - k * 25};{44.75};{15.5}", "610;400;-90;50;20"]


def make_jacquard(root: Path) -> Path:
    for obj, views in JACQUARD_OBJECTS.items():
        for view in range(views):
            prefix = f"{view}_{obj}"
            folder = root / obj
            save_png(folder / f"{prefix}_RGB.png", smooth_image((JACQUARD_SIZE, JACQUARD_SIZE), view + len(obj)))
            depth = np.full((JACQUARD_SIZE, JACQUARD_SIZE), 1.5, np.float32)
            depth[400:600, 380:640] = 1.4235
            Image.fromarray(depth, "F").save(folder / f"{prefix}_perfect_depth.tiff")
            Image.fromarray(depth + 0.01, "F").save(folder / f"{prefix}_stereo_depth.tiff")
            (folder / f"{prefix}_grasps.txt").write_text("\n".join(jacquard_grasps(prefix)) + "\n")
            if prefix == JACQUARD_MASKED:
                mask = np.zeros((JACQUARD_SIZE, JACQUARD_SIZE), np.uint8)
                mask[400:600, 380:640] = 255
                save_png(folder / f"{prefix}_mask.png", mask)
    return root


# ---- OCID-VLG --------------------------------------------------------------------------------
OCID_SCENES = ("ARID20/table/top/seq08,result_2018-08-21-14-44-31.png",
               "YCB10/floor/bottom/seq03,result_2018-08-20-11-22-33.png")


def ocid_corners(g: Grasp) -> list[list[float]]:
    """OCID-VLG's corner order: the opening from corner 0 to 3 (Cornell order (0, 3, 2, 1))."""
    c = g.corners
    return [[float(v) for v in c[i]] for i in (0, 3, 2, 1)]


OCID_OBJECTS = {  # (scene, answer) -> target label, box, grasps
    (0, 3): ("bowl_2", [100, 120, 80, 60], [Grasp(140, 150, 0.2, 40, 15), Grasp(120, 140, 1.3, 35, 12)]),
    (0, 5): ("coffee_mug_1", [300, 200, 60, 50], [Grasp(350, 225, 0.0, 30, 12), Grasp(320, 225, 1.5, 28, 10)]),
    (1, 2): ("apple_1", [400, 300, 40, 40], [Grasp(420, 320, -0.7, 25, 10)]),
}
OCID_ITEMS = [  # (version, side, scene, answer, question, grasp indices)
    ("multiple", "train", 0, 3, "Pick the bowl on the left.", [0, 1]),
    ("multiple", "train", 0, 5, "Grab the mug.", [0, 1]),
    ("multiple", "test", 1, 2, "The red apple.", [0]),
    ("unique", "val", 0, 5, "Grab the mug.", [0, 1]),
    ("unique", "train", 0, 5, "The mug right of the bowl.", [1]),
    ("novel-instances", "test", 0, 3, "Pick the bowl on the left.", [0, 1]),
    ("novel-classes", "train", 1, 2, "The red apple.", [0]),
]


def ocid_item(scene: int, answer: int, question: str, grasps: list[int], index: int) -> dict:
    target, box, gs = OCID_OBJECTS[(scene, answer)]
    return {"question_index": index, "question": question, "image_filename": OCID_SCENES[scene], "box": box,
            "grasps": [ocid_corners(gs[i]) for i in grasps], "answer": answer, "target": target,
            "program": [{"type": "scene", "inputs": []}], "scene_id": OCID_SCENES[scene]}


def make_ocid_vlg(root: Path) -> Path:
    files: dict[tuple[str, str], list] = {(v, s): [] for v in ("multiple", "unique", "novel-instances",
                                                                 "novel-classes") for s in ("train", "val", "test")}
    for i, (version, side, scene, answer, question, grasps) in enumerate(OCID_ITEMS):
        files[(version, side)].append(ocid_item(scene, answer, question, grasps, i))
    for (version, side), items in files.items():
        path = root / "refer" / version / f"{side}_expressions.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"data": items}, indent=1))
    for k, name in enumerate(OCID_SCENES):
        seq, im = name.split(",")
        save_png(root / seq / "rgb" / im, smooth_image(OCID_SHAPE, 10 + k))
        depth = np.full(OCID_SHAPE, 812 + k, np.uint16)
        depth[100:200, 100:200] = 655
        save_png(root / seq / "depth" / im, depth)
    return root


def png_bytes(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG")
    return buf.getvalue()


# ---- the fixtures are in the published formats --------------------------------------------
def test_cornell_fixture_layout(tmp_path):
    root = make_cornell(tmp_path / "cornell", with_object_map=True)
    assert sorted(p.name for p in (root / "01").iterdir()) == [
        "pcd0100.txt", "pcd0100cneg.txt", "pcd0100cpos.txt", "pcd0100r.png",
        "pcd0101.txt", "pcd0101cneg.txt", "pcd0101cpos.txt", "pcd0101r.png"]
    lines = (root / "01" / "pcd0100cpos.txt").read_text().splitlines()
    assert len(lines) % 4 == 0 and "NaN NaN" in lines and all(len(line.split()) == 2 for line in lines)
    cloud = (root / "01" / "pcd0100.txt").read_text().splitlines()
    assert cloud[1] == "FIELDS x y z rgb index" and cloud[8] == "DATA ascii"
    assert Image.open(root / "01" / "pcd0100r.png").size == (640, 480)


def test_jacquard_and_ocid_fixture_layout(tmp_path):
    jq = make_jacquard(tmp_path / "jq")
    assert (jq / "1a2b3c" / "1_1a2b3c_grasps.txt").read_text().splitlines()[0].count(";") == 4
    assert Image.open(jq / "1a2b3c" / "0_1a2b3c_perfect_depth.tiff").mode == "F"
    ocid = make_ocid_vlg(tmp_path / "ocid")
    data = json.loads((ocid / "refer" / "unique" / "val_expressions.json").read_text())["data"]
    assert set(data[0]) >= {"image_filename", "box", "grasps", "answer", "target", "question"}
    assert np.asarray(data[0]["grasps"]).shape[1:] == (4, 2)
    # OCID-VLG's loader: width = |p1 - p4| is the opening
    p = np.asarray(data[0]["grasps"][0])
    assert math.isclose(float(np.hypot(*(p[3] - p[0]))), OCID_OBJECTS[(0, 5)][2][0].width)
