"""Would a second look at the top-K peaks pick better? Step 1: collect the candidates.

    .venv/bin/python benchmarks/rerank_collect.py --model src/graspclip/assets/model --data data/rerank \
        --limit 6000 --out /tmp/candidates.npz

For each sample (evenly spaced, scene split, ``--side``): the model's top-K grasps, whether each passes
the metric, features read bilinearly at each centre (the visual levels at /16 and /32, tuned where the
model tunes them; the fusion's v_high, v_cog and v_fag; the target-part head) and the sentence vector.
``benchmarks/rerank_fit.py`` fits a reranker on them (docs/training.md, Study 17).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import torch
import torch.nn.functional as F

os.environ.setdefault("MUJOCO_GL", "egl")


def point(fmap: torch.Tensor, xy: np.ndarray, size: int) -> torch.Tensor:
    """(C, h, w) map read bilinearly at (K, 2) input-pixel centres -> (K, C)."""
    grid = torch.as_tensor(xy, dtype=torch.float32) / size * 2 - 1
    return F.grid_sample(fmap[None], grid[None, :, None], align_corners=False)[0, :, :, 0].T


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--side", default="train")
    p.add_argument("--limit", type=int)
    p.add_argument("--k", type=int, default=8, help="candidates per sample")
    p.add_argument("--out", required=True, help=".npz file to write")
    p.add_argument("--threads", type=int, default=2)
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    from torch.utils.data import DataLoader, Subset

    from graspclip.data.dataset import GraspDataset, collate_grasp_batch, has_masks
    from graspclip.evaluate import EVAL_SEED, evenly_spaced, input_encodings
    from graspclip.grasp import Grasp
    from graspclip.inference import decode_grasps
    from graspclip.metrics import grasp_success
    from graspclip.models import GraspCLIP
    from graspclip.models.features import VisualFeatures

    model = GraspCLIP.from_pretrained(a.model).eval()
    size = model.config.input_size
    ds = GraspDataset(a.data, "scene", side=a.side, image_size=size, seed=EVAL_SEED, fit="letterbox",
                      with_masks=has_masks(a.data, "scene", a.side))
    loader = DataLoader(Subset(ds, evenly_spaced(len(ds), a.limit)), batch_size=8, collate_fn=collate_grasp_batch)
    rows = {key: [] for key in ("feats", "q", "ok", "sent", "scene")}
    widths, start = None, time.time()
    with torch.inference_mode():
        for bi, batch in enumerate(loader):
            encodings = model._encode_images(input_encodings(model, batch["image"], None, batch.get("letterbox")))
            visual = VisualFeatures.cat([e.visual for e in encodings])
            text = model.encode_text(list(batch["instruction"]))
            fused = model.fusion(visual, text)
            out = model.decoder(fused["v_fag"])
            quality, width = (torch.sigmoid(out[h][:, 0]).numpy() for h in ("quality", "width"))
            angle = out["angle"].numpy()
            for i, enc in enumerate(encodings):
                ranked = decode_grasps(model.codec, enc.transform, quality[i], angle[i], width[i], a.k)
                gts = [Grasp.from_array(r) for r in batch["grasps"][i].tolist()]
                xy = np.array([[g.x, g.y] for g in ranked] or [[0.0, 0.0]])
                parts = {"mid": visual.mid[i], "high": visual.high[i], "vhigh": fused["v_high"][i],
                         "vcog": fused["v_cog"][i], "vfag": fused["v_fag"][i]}
                if "target" in out:
                    parts["tgt"] = torch.sigmoid(out["target"][i])
                read = {name: point(fmap, xy, size) for name, fmap in parts.items()}
                widths = {name: f.shape[1] for name, f in read.items()}
                feats = np.zeros((a.k, sum(widths.values())), np.float32)
                feats[:len(ranked)] = torch.cat(list(read.values()), 1).numpy()[:len(ranked)]
                q, ok = np.full(a.k, -1.0, np.float32), np.zeros(a.k, bool)  # q = -1: no candidate
                q[:len(ranked)] = [g.score for g in ranked]
                ok[:len(ranked)] = [grasp_success(g, gts) for g in ranked]
                for key, value in (("feats", feats), ("q", q), ("ok", ok), ("sent", text.sentence[i].numpy()),
                                   ("scene", batch["meta"][i]["scene_id"])):
                    rows[key].append(value)
            if bi % 50 == 0:
                ok = np.stack(rows["ok"])
                print(f"{len(ok)} samples, {time.time() - start:.0f} s: top-1 {ok[:, 0].mean():.3f}, "
                      f"any {ok.any(1).mean():.3f}", flush=True)
    np.savez_compressed(a.out, part_names=np.array(list(widths)), part_widths=np.array(list(widths.values())),
                        **{key: np.stack(v) if key != "scene" else np.array(v) for key, v in rows.items()})
    print(f"{a.out}: {len(rows['ok'])} samples, {time.time() - start:.0f} s")


if __name__ == "__main__":
    main()
