"""A generator-1.0 dataset with its object samples merged by generator 1.1's rule, on the same scenes.

    .venv/bin/python benchmarks/relabel_objects.py --data data/v10-val --out /tmp/val-relabelled
    .venv/bin/graspclip eval --data data/v10-val --side train --limit 1500
    .venv/bin/graspclip eval --data /tmp/val-relabelled --side train --limit 1500

Generator 1.0 made one object sample per (object, task), that object its only target; 1.1 makes one
per (category, task) whose targets are every object of the category with valid grasps
(``graspclip.data.splits.object_sample_targets``). Regenerating with 1.1 also re-plans the scenes, so
this copy is how the label change is measured alone: the same scenes (``scenes/`` is a link to the
original's), the same annotations, the object samples merged. A merged sample keeps a split's side
only where all its parts had it. Task-only samples are kept as they are.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def merged_samples(samples: list[dict], annotations: list[dict]) -> list[dict]:
    from graspclip.data.splits import object_sample_targets

    by_scene: dict[int, list[dict]] = {}
    for s in samples:
        if s["kind"] == "object":
            by_scene.setdefault(s["scene"], []).append(s)
    out, done = [], set()
    for s in samples:
        if s["kind"] != "object":
            out.append(dict(s))
            continue
        if s["scene"] in done:
            continue
        done.add(s["scene"])
        parts = {(p["objects"][0], p["task"]): p for p in by_scene[s["scene"]]}
        cats = {o["index"]: o["category"] for o in annotations[s["scene"]]["objects"]}
        for task, objs in object_sample_targets({o: cats[o] for o, _ in parts}, parts):
            sides = [parts[(o, task)]["splits"] for o in objs]
            splits = {k: v for k, v in sides[0].items() if all(x.get(k) == v for x in sides)}
            out.append({**parts[(objs[0], task)], "objects": objs, "splits": splits})
    return [{**s, "id": i} for i, s in enumerate(out)]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--data", required=True, help="a generated dataset (generator 1.0)")
    p.add_argument("--out", required=True, help="a new directory for the relabelled copy")
    args = p.parse_args(argv)

    from graspclip import fileio
    from graspclip.data import format as fmt

    src, out = Path(args.data).resolve(), Path(args.out)
    if out.exists():
        raise SystemExit(f"{out} exists; give a new directory")
    manifest = fmt.read_manifest(src)
    annotations = list(fmt.read_jsonl(src / fmt.ANNOTATIONS, manifest["files"][fmt.ANNOTATIONS]))
    samples = list(fmt.read_jsonl(src / fmt.SAMPLES, manifest["files"][fmt.SAMPLES]))
    relabelled = merged_samples(samples, annotations)
    data = fileio.dumps_jsonl(relabelled)
    manifest["files"][fmt.SAMPLES] = fmt.sha256_bytes(data)
    out.mkdir(parents=True)
    os.symlink(src / fmt.SCENES_DIR, out / fmt.SCENES_DIR)
    fileio.write_bytes_atomic(out / fmt.ANNOTATIONS, (src / fmt.ANNOTATIONS).read_bytes())
    fileio.write_bytes_atomic(out / fmt.SAMPLES, data)
    fileio.write_bytes_atomic(out / fmt.MANIFEST, fileio.dumps_json(manifest))
    multi = sum(1 for s in relabelled if s["kind"] == "object" and len(s["objects"]) > 1)
    print(f"{out}: {len(samples)} samples -> {len(relabelled)}; {multi} object samples now have several targets",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
