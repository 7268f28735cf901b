"""The package builds, installs into a fresh virtual environment and its command runs."""

import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_installs_into_fresh_venv(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(wheels), str(ROOT)], check=True)
    (wheel,) = wheels.glob("graspclip-*.whl")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    # --no-deps: the dependencies are already in this interpreter's site-packages, made visible
    # below, so the test checks our packaging without re-downloading torch.
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True)
    env = dict(os.environ, PYTHONPATH=sysconfig.get_paths()["purelib"])
    out = subprocess.run([str(env_dir / "bin" / "graspclip"), "--help"], capture_output=True, text=True,
                         env=env, check=True, cwd=tmp_path).stdout
    assert "predict" in out and "data" in out
    # The installed copy (not the source tree) is what runs.
    where = subprocess.run([str(py), "-c", "import graspclip; print(graspclip.__file__)"], capture_output=True,
                           text=True, env=env, check=True, cwd=tmp_path).stdout
    assert str(env_dir) in where
