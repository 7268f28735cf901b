"""The benchmark matrix's memory across sittings: one small JSON record per finished (method, split) cell.

    OUT/records/<method>__<split>__<key>.json

``<key>`` hashes the result settings (``BenchmarkConfig.result_settings``) together with the dataset's
manifest sha256 (the manifest lists every dataset file's sha256). A record holds:

    format, method, split, network, key, settings, manifest_sha256, dataset (the path as given)
    training      the network's trained step, its wall time in all, and per training session the steps it
                  trained, its seconds, hardware and git commit (read from the run's SESSIONS_FILE)
    evaluations   per template set ("train", "heldout"): graspclip.evaluate's JSON (with failure modes),
                  its seconds, hardware, git commit and when it finished

A record is rewritten (atomically) after each of its evaluations; a cell is done when its record
holds every asked template set. Records are committed with the report, so a later invocation, on
another machine from a fresh clone, skips the done cells without their run directories, and
``--report-only`` builds the tables from the records alone. The settings and the manifest hash are
checked on reading, not only the name: a regenerated dataset never reuses a record.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
from collections import Counter
from datetime import datetime, timezone
from pathlib import Path

from ..errors import GraspclipError
from ..fileio import write_json_atomic
from .defaults import SPLIT_LABELS
from .layout import Layout, read_json

RECORD_FORMAT = 1
KEY_CHARS = 12  # hex digits of the key in names (48 bits; the content is checked as well)
SESSIONS_FILE = "benchmark_sessions.json"  # in a run directory: what each training session took, and where
CPU_INFO = Path("/proc/cpuinfo")
SECONDS_DIGITS = 3  # recorded durations, to the millisecond: a tiny run's two steps can take under 0.05 s


def settings_key(settings: dict, manifest: str) -> str:
    """The key of what ``settings`` make from the dataset with manifest sha256 ``manifest``."""
    blob = json.dumps({"settings": settings, "manifest_sha256": manifest}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:KEY_CHARS]


def record_path(layout: Layout, method: str, split: str, key: str) -> Path:
    return layout.records / f"{method}__{SPLIT_LABELS[split]}__{key}.json"


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else what the platform says."""
    try:
        for line in CPU_INFO.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def hardware(device) -> dict:
    """What a session ran on: the GPU's name on CUDA, else the CPU model; with the torch thread count."""
    import torch

    kind = getattr(device, "type", str(device or "cpu"))
    name = torch.cuda.get_device_name(device) if kind == "cuda" else cpu_model()
    return {"device": kind, "name": name, "torch_threads": torch.get_num_threads(), "cpu_count": os.cpu_count()}


def matches(record: dict | None, settings: dict, manifest: str | None = None) -> bool:
    """Whether ``record`` was made with ``settings`` (and from the dataset ``manifest``, when given)."""
    return (record is not None and record.get("format") == RECORD_FORMAT and record.get("settings") == settings
            and (manifest is None or record.get("manifest_sha256") == manifest))


def read_record(layout: Layout, method: str, split: str, settings: dict, manifest: str) -> dict | None:
    """The record of (method, split) for these settings and this dataset, or None."""
    record = read_json(record_path(layout, method, split, settings_key(settings, manifest)))
    return record if matches(record, settings, manifest) else None


def add_evaluation(layout: Layout, *, method: str, split: str, network: str, settings: dict, manifest: str,
                   dataset: str, training: dict, templates: str, evaluation: dict, new: bool = False) -> Path:
    """Write (method, split)'s record with ``evaluation`` for ``templates`` added (to a record begun anew if
    ``new``: the others were of another training); the training part refreshed."""
    key = settings_key(settings, manifest)
    record = (None if new else read_record(layout, method, split, settings, manifest)) or {
        "format": RECORD_FORMAT, "method": method, "split": SPLIT_LABELS[split], "network": network, "key": key,
        "settings": settings, "manifest_sha256": manifest, "dataset": dataset, "evaluations": {}}
    record["training"] = training
    record["evaluations"][templates] = evaluation
    path = record_path(layout, method, split, key)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, record)
    return path


def scan(layout: Layout, settings: dict) -> list[dict]:
    """Every record under OUT/records/ made with ``settings``, from any dataset."""
    found = (read_json(p) for p in sorted(layout.records.glob("*.json"))) if layout.records.is_dir() else ()
    return [r for r in found if matches(r, settings)]


def other_records(layout: Layout, settings: dict, manifest: str | None) -> Counter:
    """How many records under OUT/records/ were not made with ``settings`` from ``manifest`` (key ""), and
    per setting (or ``manifest_sha256``) in how many of them it differs: e.g. the records of an older
    recipe, whose settings lack the schedule, so a report can say what it leaves out and why."""
    found = [read_json(p) for p in sorted(layout.records.glob("*.json"))] if layout.records.is_dir() else []
    counts: Counter = Counter()
    for record in found:
        if record is None or matches(record, settings, manifest):
            continue
        theirs = record.get("settings") if isinstance(record.get("settings"), dict) else {}
        counts[""] += 1
        counts.update(k for k in sorted(set(settings) | set(theirs)) if settings.get(k) != theirs.get(k))
        if manifest is not None and record.get("manifest_sha256") != manifest:
            counts["manifest_sha256"] += 1
    return counts


def choose_manifest(records: list[dict], wanted: str | None = None) -> str | None:
    """The dataset whose records to report: ``wanted`` (a manifest sha256 or its prefix), else the only one."""
    counts = Counter(r["manifest_sha256"] for r in records)
    if wanted:
        hits = [m for m in counts if m.startswith(wanted.lower())]
        if len(hits) != 1:
            raise GraspclipError(f"{len(hits)} datasets' records match manifest {wanted!r}; "
                                 f"present: {', '.join(sorted(counts)) or 'none'}")
        return hits[0]
    if len(counts) > 1:
        listed = "; ".join(f"{m} ({n} records)" for m, n in counts.most_common())
        raise GraspclipError(f"records of {len(counts)} datasets have these settings: {listed}. Give --data DIR "
                             "or --manifest SHA256 to say which to report")
    return next(iter(counts), None)


# ---- training sessions, kept in the run directory ---------------------------------------------
def add_training_session(run_dir: Path, session: dict) -> None:
    sessions = (read_json(run_dir / SESSIONS_FILE) or {}).get("sessions", [])
    write_json_atomic(run_dir / SESSIONS_FILE, {"sessions": [*sessions, session]})


def training_summary(run_dir: Path, network: str, trained_step: int | None) -> dict:
    """A record's training part; seconds None when a session was not timed (a run from before records)."""
    sessions = (read_json(run_dir / SESSIONS_FILE) or {}).get("sessions", [])
    # Timed in all when every step was trained in a recorded session: a killed session leaves a gap.
    starts, ends = [s["from_step"] for s in sessions], [0] + [s["to_step"] for s in sessions]
    timed = bool(sessions) and all(start <= end for start, end in zip(starts, ends))
    return {"network": network, "trained_step": trained_step,
            "seconds": round(sum(s["seconds"] for s in sessions), SECONDS_DIGITS) if timed else None, "sessions": sessions}
