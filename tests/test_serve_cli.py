"""`graspclip serve` as a user runs it: a real process on a free loopback port, stopped by Ctrl-C."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import urllib.request

import pytest

pytest.importorskip("uvicorn")

from graspclip.cli import main  # noqa: E402
from helpers.serve import example, free_port, post_form, tiny_model_dir  # noqa: E402

START_TIMEOUT_S = 90  # the process imports torch and loads the model: slow on a shared CI machine
STOP_TIMEOUT_S = 15


@pytest.mark.parametrize("argv, message", [
    (["--workers", "0"], "--workers must be >= 1"),
    (["--timeout", "0"], "--timeout must be > 0"),
    (["--queue", "0"], "--queue must be >= 1"),
    (["--port", "70000"], "--port must be in 1..65535"),
])
def test_bad_options_are_one_line_errors(argv, message, capsys):
    assert main(["serve", *argv]) == 1
    assert capsys.readouterr().err.strip() == f"graspclip: error: {message}, got {argv[1]}"


@pytest.mark.slow  # a `graspclip serve` process loads torch and a model, ~12 s
def test_serve_starts_answers_and_stops_on_ctrl_c():
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "graspclip.cli", "serve", "--model", str(tiny_model_dir()),
                             "--port", str(port), "--workers", "2", "--timeout", "20"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            assert proc.poll() is None, proc.stdout.read()
            try:
                with urllib.request.urlopen(base + "/v1/health", timeout=2) as r:
                    health = json.loads(r.read())
                break
            except OSError:
                assert time.monotonic() < deadline, "graspclip serve did not come up"
                time.sleep(0.25)
        assert health["workers"] == 2 and health["timeout_s"] == 20 and health["encoder"] == "random"
        status, doc = post_form(base, {"instruction": "pick up the mug", "top_k": "2"},
                                {"image": ("kitchen.png", example())})
        assert status == 200 and len(doc["grasps"]) == 2
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            raise
    assert proc.returncode == 0, out
    assert f"http://127.0.0.1:{port}/" in out and "2 worker(s)" in out


def test_second_look_without_one_beside_the_model_is_a_one_line_error(capsys):
    assert main(["serve", "--model", str(tiny_model_dir()), "--second-look"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "has no second look" in err and "graspclip second-look" in err
