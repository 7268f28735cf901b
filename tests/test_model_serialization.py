"""Model files are reproducible: equal weights and metadata give equal ``model.safetensors`` bytes.

A resumed training run's weights file differed from an uninterrupted run's only by the order of
its metadata keys (safetensors keeps them in a Rust HashMap, whose order changes per map).
"""

import json
import struct

import torch
from safetensors.torch import load_file

from graspclip.models.serialization import canonical_safetensors, save_safetensors_atomic

TENSORS = {"b.weight": torch.arange(6, dtype=torch.float32).reshape(2, 3), "a.bias": torch.ones(3)}
METADATA = {"format": "pt", "graspclip_version": "0.1.0", "note": "three keys: 6 orders to draw from"}


def header(data: bytes) -> tuple[int, bytes]:
    (length,) = struct.unpack("<Q", data[:8])
    return length, data[8:8 + length]


def test_equal_weights_give_equal_files(tmp_path):
    files = set()
    for i, meta in enumerate([METADATA, dict(reversed(list(METADATA.items())))] * 10):
        path = tmp_path / f"m{i}.safetensors"
        save_safetensors_atomic(TENSORS, path, meta)
        files.add(path.read_bytes())
    assert len(files) == 1  # 20 saves, two insertion orders, one file
    data = files.pop()
    length, text = header(data)
    assert length % 8 == 0 and list(json.loads(text)["__metadata__"]) == sorted(METADATA)
    loaded = load_file(str(tmp_path / "m0.safetensors"))
    assert all(torch.equal(loaded[k], v) for k, v in TENSORS.items())


def test_canonical_form_keeps_the_tensor_bytes():
    from safetensors.torch import save

    raw = save(TENSORS, metadata=METADATA)
    fixed = canonical_safetensors(raw)
    assert canonical_safetensors(fixed) == fixed  # idempotent
    (raw_len, _), (fixed_len, _) = header(raw), header(fixed)
    assert raw[8 + raw_len:] == fixed[8 + fixed_len:]  # only the header may move


def test_a_model_saved_twice_gives_the_same_files(tmp_path):
    from helpers.serve import tiny_model_copy

    model = tiny_model_copy()
    saved = [model.save_pretrained(tmp_path / str(i)) for i in range(8)]  # 2 metadata keys: 1 in 128 by luck
    for name in ("model.safetensors", "config.json"):
        assert len({(d / name).read_bytes() for d in saved}) == 1, name
