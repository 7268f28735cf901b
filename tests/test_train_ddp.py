"""Distributed data-parallel training: 2 CPU processes on gloo under torchrun."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

TESTS = Path(__file__).parent
TIMEOUT_S = 120

WORKER = textwrap.dedent("""
    import hashlib, os, sys
    sys.path.insert(0, {tests!r})
    import torch
    torch.set_num_threads(1)
    from helpers.train import FakeGraspDataset, tiny_model
    from graspclip.train import TrainConfig, Trainer

    out, cache = sys.argv[1:3]
    model = tiny_model(seed=0)
    cfg = TrainConfig(out=out, steps=4, batch_size=2, checkpoint_every=2, log_every=1, eval_every=0,
                      cache=cache, seed=1)
    data = FakeGraspDataset(7, model=model)
    result = Trainer(cfg, model=model, train_data=data, validate=False, progress=False).run()
    h = hashlib.sha256()
    for k, v in sorted(model.trainable_state_dict().items()):
        h.update(k.encode() + v.numpy().tobytes())
    # one file per rank: the two processes share torchrun's stdout, where their lines can interleave
    with open(os.path.join(sys.argv[3], "rank" + os.environ["RANK"]), "w") as fh:
        fh.write(f"RANK {{os.environ['RANK']}} STEP {{result.step}} READS {{sorted(data.reads)}} WEIGHTS {{h.hexdigest()}}")
""")


@pytest.mark.slow
def test_two_process_torchrun_trains_identical_replicas(tmp_path):
    script = tmp_path / "worker.py"
    script.write_text(WORKER.format(tests=str(TESTS)))
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2",
           str(script), str(out), str(tmp_path / "cache"), str(tmp_path)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    reports = "\n".join(p.read_text() for p in sorted(tmp_path.glob("rank*")))
    lines = dict(re.findall(r"RANK (\d) (STEP .*)", reports))
    assert set(lines) == {"0", "1"}, reports
    weights = {r: line.split("WEIGHTS ")[1] for r, line in lines.items()}
    assert weights["0"] == weights["1"]  # gradients were averaged: the replicas never diverge
    reads = {r: json.loads(line.split("READS ")[1].split(" WEIGHTS")[0]) for r, line in lines.items()}
    assert all(line.startswith("STEP 4 ") for line in lines.values())
    # each rank read its own shard (7 samples padded to 8, 4 each, one epoch per 2 steps)
    assert set(reads["0"]) | set(reads["1"]) == set(range(7)) and set(reads["0"]) != set(reads["1"])
    state = json.loads((out / "checkpoint" / "state.json").read_text())
    assert state["train"]["step"] == 4 and state["train"]["world_size"] == 2
    rows = (out / "metrics.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["1", "2", "3", "4"]  # written once, by rank 0
    assert (out / "final" / "model.safetensors").is_file()
