"""CPU latency of ONNX Runtime beside PyTorch, measured in one run on the same inputs.

    .venv/bin/python benchmarks/bench_onnx.py --iterations 30 --threads 1 2

Builds an untrained-but-seeded model (``cpu`` preset, 224 px; ``--encoder random`` is the
offline architecture with random weights, so the cost is the real one; ``--encoder offline``
uses the pretrained encoders) or loads ``--model``, exports it with ``graspclip.onnx``, and
for each thread count times, interleaved so machine load hits both alike:

* ``predict``: image + instruction -> grasps (letterbox, visual encoder, text encoder, fusion +
  decoder, peak decoding), the ``graspclip predict`` path;
* ``reuse``: a new instruction on an already encoded image (text + fusion + decoding);
* ``look`` (with ``--second-look``, which needs ``--model``): ``predict`` with the model's second look
  (``SecondLook.predict`` beside ``OnnxSecondLook.predict``), and whether their top-1 agree.

PyTorch's text-feature cache is cleared before every call so both engines encode the text.
Reports median and p90 in ms, and whether the top-1 grasps agree.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "src" / "graspclip" / "serve" / "static" / "examples"
WARMUP = 3


def load_inputs() -> list[tuple[np.ndarray, str]]:
    from PIL import Image

    manifest = json.loads((EXAMPLES / "examples.json").read_text())
    return [(np.asarray(Image.open(EXAMPLES / e["file"]).convert("RGB")), text)
            for e in manifest for text in e["instructions"][:2]]


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) * 1000


def summary(ms: list[float]) -> dict:
    return {"median_ms": round(statistics.median(ms), 1), "p90_ms": round(float(np.percentile(ms, 90)), 1)}


def same(a, b) -> bool:
    return abs(a.x - b.x) < 1e-3 and abs(a.y - b.y) < 1e-3 and a.theta == b.theta


def bench(torch_model, onnx_model, inputs, iterations: int, looks=None) -> dict:
    def torch_predict(image, text):
        torch_model.clear_text_cache()
        return torch_model.predict(image, text, top_k=1)

    def torch_look(image, text):
        torch_model.clear_text_cache()
        return looks[0].predict(torch_model, image, text)

    times = {k: [] for k in ("torch_predict", "onnx_predict", "torch_reuse", "onnx_reuse")
             + (("torch_look", "onnx_look") if looks else ())}
    encoded = [(torch_model.encode_image(im), onnx_model.encode_image(im)) for im, _ in inputs]
    agree = agree_look = 0
    for i in range(WARMUP + iterations):
        image, text = inputs[i % len(inputs)]
        enc_t, enc_o = encoded[i % len(inputs)]
        other = inputs[(i + 1) % len(inputs)][1]  # a different instruction on the same image
        sample = {"torch_predict": timed(lambda: torch_predict(image, text)),
                  "onnx_predict": timed(lambda: onnx_model.predict(image, text)),
                  "torch_reuse": timed(lambda: torch_predict(enc_t, other)),
                  "onnx_reuse": timed(lambda: onnx_model.predict(enc_o, other))}
        if looks:
            sample["torch_look"] = timed(lambda: torch_look(image, text))
            sample["onnx_look"] = timed(lambda: looks[1].predict(onnx_model, image, text))
        if i >= WARMUP:
            for k, v in sample.items():
                times[k].append(v)
            agree += same(torch_predict(image, text)[0], onnx_model.predict(image, text)[0])
            if looks:
                agree_look += same(torch_look(image, text)[0], looks[1].predict(onnx_model, image, text)[0])
    out = {k: summary(v) for k, v in times.items()}
    out["top1_agree"] = f"{agree}/{iterations}"
    if looks:
        out["top1_agree_look"] = f"{agree_look}/{iterations}"
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", help="model directory (default: a seeded untrained cpu-preset model)")
    p.add_argument("--encoder", default="random", help="encoder of the generated model (random | offline)")
    p.add_argument("--iterations", type=int, default=30)
    p.add_argument("--threads", type=int, nargs="+", default=[1, os.cpu_count() or 1])
    p.add_argument("--json", help="also write the report here")
    p.add_argument("--second-look", action="store_true", help="also time the model's second look (needs --model)")
    args = p.parse_args()
    if args.second_look and not args.model:
        p.error("--second-look needs --model (a directory with second_look.json)")

    import torch

    from graspclip.onnx.export import export_onnx
    from graspclip.onnx.runtime import OnnxGraspModel, OnnxSecondLook
    from graspclip.models import GraspCLIP, ModelConfig
    from graspclip.models.second_look import SecondLook

    if args.model:
        model = GraspCLIP.from_pretrained(args.model)
    else:
        torch.manual_seed(0)
        model = GraspCLIP(ModelConfig.from_preset("cpu", encoder=args.encoder)).eval()
    inputs = load_inputs()
    report = {"model": args.model or f"seeded untrained, cpu preset, {args.encoder} encoder",
              "input_size": model.config.input_size, "iterations": args.iterations,
              "cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
              "torch": torch.__version__, "loadavg_before": [round(v, 2) for v in os.getloadavg()], "runs": {}}
    with tempfile.TemporaryDirectory(prefix="bench-onnx-") as tmp:
        t0 = time.perf_counter()
        look = SecondLook.from_pretrained(args.model) if args.second_look else None
        export_onnx(model, tmp, look=look)
        report["export_s"] = round(time.perf_counter() - t0, 1)
        import onnxruntime

        report["onnxruntime"] = onnxruntime.__version__
        for threads in args.threads:
            torch.set_num_threads(threads)
            onnx_model = OnnxGraspModel.load(tmp, threads=threads)
            looks = (look, OnnxSecondLook.load(tmp, threads=threads)) if look is not None else None
            report["runs"][f"{threads}_threads"] = bench(model, onnx_model, inputs, args.iterations, looks)
    report["loadavg_after"] = [round(v, 2) for v in os.getloadavg()]
    print(json.dumps(report, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
