"""Latency of GraspCLIP.predict on this machine (CPU by default).

    python benchmarks/bench_predict.py                 # cpu preset, offline encoder, 640x480 image
    python benchmarks/bench_predict.py --model DIR     # a saved model instead
    python benchmarks/bench_predict.py --model A B     # two models side by side, call by call
    python benchmarks/bench_predict.py --preset paper --repeats 10
    python benchmarks/bench_predict.py --model DIR --second-look   # also predict with DIR's second look
    python benchmarks/bench_predict.py --model DIR --variant decoder_dims=[16] decoder_upsample=[1]
                                                       # DIR beside an untrained copy of it with another decoder
                                                       # (--variant again for another copy)

Rows: ``predict`` = one image + one instruction end to end (preprocess, both encoders, fusion,
decoder, decoding; the text cache is cleared before every call so the instruction is encoded
too); ``predict(encoding)`` = a new instruction on an already-encoded image (text + fusion +
decoder + decoding; the fusion's text-free parts come with the encoding after its first instruction);
``predict(encoding), parts per call`` = the same with those parts computed for every instruction;
``predict(encoding), no short cuts`` = the same as on 2026-12-23: the plain text
encoder (not its TorchScript form), FAG computed in full (not as the constant a decayed block adds) and
the angle head over the whole map (as ``return_maps=True`` still does); with ``--second-look``, ``predict + second look`` = ``predict`` of its top-K and
their rerank from crops (graspclip.models.second_look). Then the parts. Medians over ``--repeats`` calls after warm-up; the load
average is printed because other processes on a shared machine inflate the numbers.

On a 2-core machine shared with other busy processes, run with ``--threads 1``: two OpenMP
threads then wait on each other at every op and predict takes seconds, not milliseconds
(measured 1.3-2.9 s vs 58 ms at load average ~3); the same holds for serving, so set
``torch.set_num_threads(1)`` there too.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import statistics
import time

import numpy as np
import torch

TARGETS_MS = {"predict": 100.0, "predict(encoding)": 30.0}
WARMUP = 5
INSTRUCTION = "use the mug to pour water"


def timed(fns: list, repeats: int) -> list[tuple[float, float]]:
    """(median, 90th percentile) milliseconds of each of ``fns``, called in turns (one call of each
    per round), so that a load that comes and goes hits every one alike."""
    for _ in range(WARMUP):
        for fn in fns:
            fn()
    samples = [[] for _ in fns]
    for _ in range(repeats):
        for fn, times in zip(fns, samples):
            start = time.perf_counter()
            fn()
            times.append(1000.0 * (time.perf_counter() - start))
    out = []
    for times in samples:
        times.sort()
        out.append((statistics.median(times), times[min(len(times) - 1, int(0.9 * len(times)))]))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", nargs="+", help="save_pretrained directories (default: a fresh model); "
                        "several are timed in turns, call by call, so machine load hits them alike")
    parser.add_argument("--variant", nargs="+", action="append", metavar="FIELD=JSON",
                        help="also time an untrained model with the first --model's config (or the preset's) and "
                             "these ModelConfig fields changed, e.g. decoder_dims=[16] decoder_upsample=[1] "
                             "(repeatable: one model each)")
    parser.add_argument("--preset", default="cpu")
    parser.add_argument("--encoder", default="offline")
    parser.add_argument("--image-size", default="640x480", help="WxH of the test image")
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--threads", type=int, help="torch.set_num_threads (default: torch's choice)")
    parser.add_argument("--second-look", action="store_true", help="also time each --model's second look")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)

    from graspclip.models import GraspCLIP, ModelConfig

    torch.manual_seed(0)
    if args.model:
        models = {path: GraspCLIP.from_pretrained(path) for path in args.model}
    else:  # latency does not depend on the weights' values
        models = {"fresh": GraspCLIP(ModelConfig.from_preset(args.preset, encoder=args.encoder)).eval()}
    base = next(iter(models.values()), None)
    for pairs in args.variant or []:
        models[variant_name(pairs)] = variant_model(base, pairs, args)
    w, h = (int(v) for v in args.image_size.lower().split("x"))
    image = np.random.default_rng(0).integers(0, 256, (h, w, 3), dtype=np.uint8)

    looks = dict.fromkeys(models)
    if args.second_look:
        from graspclip.models.second_look import SecondLook

        looks.update({path: SecondLook.from_pretrained(path) for path in args.model or []})
    with torch.inference_mode():
        rows = {name: model_rows(model, image, looks[name]) for name, model in models.items()}
        results = {name: {} for name in models}
        for row in next(iter(rows.values())):  # one row for every model, call by call, before the next row
            for name, result in zip(models, timed([rows[name][row] for name in models], args.repeats)):
                results[name][row] = result

    print(f"machine: {platform.platform()} | {platform.processor() or platform.machine()} | "
          f"{os.cpu_count()} CPUs | torch {torch.__version__}, {torch.get_num_threads()} threads | "
          f"load average {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    for i, (name, model) in enumerate(models.items(), 1):
        cfg = model.config
        print(f"model #{i} {name}: preset {cfg.preset}, encoder {cfg.encoder}, fusion {cfg.fusion}, "
              f"input {cfg.input_size} px, maps {cfg.map_size} px, decoder {list(cfg.decoder_dims)} x {list(cfg.decoder_upsample)}")
    print(f"image {w}x{h}; {args.repeats} repeats after {WARMUP} warm-up; median ms (p90 ms) per model")
    print(f"{'':34s} " + " ".join(f"{'#' + str(i):>24s}" for i in range(1, len(models) + 1)) + f" {'target':>8s}")
    for row in next(iter(results.values())):
        cells = []
        for name in models:
            median, p90 = results[name][row]
            target = TARGETS_MS.get(row)
            mark = "" if target is None else (" ok" if median <= target else " MISSED")
            cells.append(f"{f'{median:.1f} ({p90:.1f}){mark}':>24s}")
        target = TARGETS_MS.get(row)
        print(f"{row:34s} " + " ".join(cells) + ("" if target is None else f" {'<= ' + str(int(target)):>8s}"))


def variant_name(pairs: list[str]) -> str:
    return "variant " + " ".join(pairs)


def variant_model(base, pairs: list[str], args):
    """An untrained GraspCLIP like ``base`` (or the preset's) with the ``--variant`` fields changed:
    latency does not depend on the weights' values, only on the shapes."""
    import json
    from dataclasses import replace

    from graspclip.models import GraspCLIP, ModelConfig

    changes = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise SystemExit(f"--variant {pair!r}: expected FIELD=JSON, e.g. decoder_dims=[16]")
        changes[key] = json.loads(value)
    config = base.config if base is not None else ModelConfig.from_preset(args.preset, encoder=args.encoder)
    size = changes.pop("input_size", config.input_size)
    shape = {k: changes.pop(k) for k in ("decoder_dims", "decoder_upsample") if k in changes}
    config = replace(config, **changes)
    if shape:
        config = config.with_decoder(**shape)  # the maps follow the decoder's upsampling
    return GraspCLIP(config if size == config.input_size else config.resized(size)).eval()


@contextlib.contextmanager
def fag_in_full(model):
    """FAG blocks computed in full, never as the constant a decayed block adds (its train mode)."""
    from graspclip.models.fusion import AffordanceAttention

    blocks = [m for m in model.fusion.modules() if isinstance(m, AffordanceAttention)]
    for block in blocks:
        block.train()
    try:
        yield
    finally:
        for block in blocks:
            block.eval()


def model_rows(model, image, look=None) -> dict:
    """The timed calls of one model (and its second look), by row name."""
    encoding = model.encode_image(image)

    def uncached(fn):
        def run():
            model.clear_text_cache()
            fn()
        return run

    visual, text = encoding.visual, model.encode_text([INSTRUCTION], fast=True)
    v_fag = model.fusion(visual, text)["v_fag"]
    parts = model.fusion.prepare(visual)
    out = model.decoder(v_fag)
    q = torch.sigmoid(out["quality"][0, 0]).numpy()
    a, wm = out["angle"][0].numpy(), torch.sigmoid(out["width"][0, 0]).numpy()
    size = (model.config.input_size, model.config.input_size)

    def no_short_cuts():  # predict(encoding) as on 2026-12-23: plain text encoder, FAG in full, full angle map
        from graspclip.inference import decode_grasps

        tuned = {"high_tuned": True} if model.high_stage is not None else {}
        with fag_in_full(model):
            o = model.forward_features(encoding.visual, model.encode_text([INSTRUCTION]), **tuned)
        decode_grasps(model.codec, encoding.transform, torch.sigmoid(o["quality"][0, 0]).numpy(), o["angle"][0].numpy(),
                      torch.sigmoid(o["width"][0, 0]).numpy(), 1)

    def parts_per_call():  # the fusion's text-free parts computed again for every instruction (the path up to commit 00f73b8)
        encoding.prepared = None
        model.predict(encoding, INSTRUCTION)

    def fusion_in_full():
        with fag_in_full(model):
            model.fusion(visual, text)

    second = {}
    if look is not None:
        k = look.config.top_k
        ranked = model.predict(image, INSTRUCTION, top_k=k)
        second = {"predict + second look": uncached(lambda: look.rerank(model, image, INSTRUCTION,
                                                                        model.predict(image, INSTRUCTION, top_k=k))),
                  "  second look": lambda: look.rerank(model, image, INSTRUCTION, ranked)}
    return {
        "predict": uncached(lambda: model.predict(image, INSTRUCTION)),
        "predict(encoding)": uncached(lambda: model.predict(encoding, INSTRUCTION)),
        "predict(encoding), parts per call": uncached(parts_per_call),
        "predict(encoding), no short cuts": uncached(no_short_cuts),
        **second,
        "  preprocess": lambda: model.preprocess(image),
        "  encode_image": lambda: model.encode_image(image),
        "  encode_text": uncached(lambda: model.encode_text([INSTRUCTION], fast=True)),
        "  encode_text, plain encoder": uncached(lambda: model.encode_text([INSTRUCTION])),
        "  fusion": lambda: model.fusion(visual, text),
        "  fusion, text-free parts prepared": lambda: model.fusion(visual, text, parts),
        "  fusion, FAG in full": fusion_in_full,
        "  decoder": lambda: model.decoder(v_fag, angle_map=False),
        "  decoder, full angle map": lambda: model.decoder(v_fag),
        "  codec.decode": lambda: model.codec.decode(q, a, wm, size, 1),
    }


if __name__ == "__main__":
    main()
