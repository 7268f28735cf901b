"""Load test of `graspclip serve`: latency percentiles and failures under concurrent requests.

    .venv/bin/python benchmarks/bench_serve_load.py --requests 200 --concurrency 8

Starts the real command (`python -m graspclip.cli serve`) on 127.0.0.1 and a free port, waits
for /v1/health, sends a few warm-up requests, then ``--requests`` multipart requests (the
bundled example scenes and instructions, round robin) with ``--concurrency`` in flight, through
``graspclip.client`` without retries, so every 503/504 counts as a failure. Stops the server
with Ctrl-C when done; the whole run is bounded by ``--deadline`` seconds and stops by itself.
Without ``--model`` it saves an untrained-but-seeded model of the ``cpu`` preset (224 px, the
'random' encoder: the offline architecture, so the cost is the real one) to a temporary folder.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "src" / "graspclip" / "serve" / "static" / "examples"
WARMUP_REQUESTS = 4
START_TIMEOUT_S = 120
STOP_TIMEOUT_S = 20


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def make_model(directory: Path, encoder: str) -> Path:
    import torch

    from graspclip.models import GraspCLIP, ModelConfig

    torch.manual_seed(0)
    return GraspCLIP(ModelConfig.from_preset("cpu", encoder=encoder)).eval().save_pretrained(directory / "model")


def wait_healthy(base: str, proc: subprocess.Popen) -> dict:
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"graspclip serve exited with {proc.returncode}")
        try:
            with urllib.request.urlopen(base + "/v1/health", timeout=2) as r:
                return json.loads(r.read())
        except OSError:
            time.sleep(0.25)
    raise SystemExit("graspclip serve did not come up in time")


def percentile(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q / 100 * (len(s) - 1))))]


def run_load(base: str, requests: int, concurrency: int, deadline_s: float, top_k: int) -> dict:
    from graspclip.client import GraspClient

    manifest = json.loads((EXAMPLES / "examples.json").read_text())
    jobs = [((EXAMPLES / e["file"]).read_bytes(), text) for e in manifest for text in e["instructions"]]
    client = GraspClient(base, timeout=deadline_s, retries=0)
    for image, text in jobs[:WARMUP_REQUESTS]:
        client.predict(image, text, top_k=top_k)

    def one(i: int) -> tuple[float, str | None]:
        image, text = jobs[i % len(jobs)]
        t0 = time.perf_counter()
        try:
            grasps = client.predict(image, text, top_k=top_k)
            error = None if len(grasps) >= 1 else "no grasps"
        except Exception as exc:  # noqa: BLE001 - counted, reported by type
            error = f"{type(exc).__name__}: {exc}"
        return time.perf_counter() - t0, error

    latencies, errors = [], []
    start = time.perf_counter()
    with ThreadPoolExecutor(concurrency) as ex:
        futures = [ex.submit(one, i) for i in range(requests)]
        try:
            for f in as_completed(futures, timeout=deadline_s):
                seconds, error = f.result()
                latencies.append(seconds)
                if error:
                    errors.append(error)
        except TimeoutError:
            for f in futures:
                f.cancel()
            errors.append(f"deadline of {deadline_s:g} s reached after {len(latencies)} requests")
    wall = time.perf_counter() - start
    ms = [s * 1000 for s in latencies]
    return {"requests": requests, "completed": len(latencies), "failures": len(errors), "errors": errors[:5],
            "concurrency": concurrency, "wall_s": round(wall, 2), "throughput_rps": round(len(latencies) / wall, 2),
            "p50_ms": round(percentile(ms, 50), 1), "p90_ms": round(percentile(ms, 90), 1),
            "p99_ms": round(percentile(ms, 99), 1), "max_ms": round(max(ms), 1)}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", help="model directory (default: a seeded untrained cpu-preset model)")
    p.add_argument("--encoder", default="random", help="encoder of the generated model (random | offline)")
    p.add_argument("--requests", type=int, default=200)
    p.add_argument("--concurrency", type=int, default=8)
    p.add_argument("--workers", type=int, default=None, help="server workers (default: graspclip serve's)")
    p.add_argument("--top-k", type=int, default=3)
    p.add_argument("--deadline", type=float, default=600.0, help="seconds for the whole load phase")
    p.add_argument("--json", help="also write the report here")
    args = p.parse_args()

    with tempfile.TemporaryDirectory(prefix="bench-serve-") as tmp:
        model = args.model or str(make_model(Path(tmp), args.encoder))
        port = free_port()
        cmd = [sys.executable, "-m", "graspclip.cli", "serve", "--model", model, "--host", "127.0.0.1",
               "--port", str(port), "--queue", str(max(16, 2 * args.concurrency))]
        if args.workers:
            cmd += ["--workers", str(args.workers)]
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        base = f"http://127.0.0.1:{port}"
        try:
            health = wait_healthy(base, proc)
            load_before = os.getloadavg()
            report = run_load(base, args.requests, args.concurrency, args.deadline, args.top_k)
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
    report.update({"server_workers": health["workers"], "threads_per_worker": health["threads_per_worker"],
                   "encoder": health["encoder"], "preset": health["preset"], "input_size": health["input_size"],
                   "cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                   "loadavg_before": [round(v, 2) for v in load_before],
                   "loadavg_after": [round(v, 2) for v in os.getloadavg()], "python": platform.python_version()})
    print(json.dumps(report, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0 if report["failures"] == 0 and report["completed"] == args.requests else 1


if __name__ == "__main__":
    sys.exit(main())
