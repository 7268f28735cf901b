"""The install works as a whole: rendering and the deep-learning stack in one process."""

import os
import subprocess
import sys

import pytest

SCRIPT = """
import mujoco
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><light pos="0 0 1"/><geom type="box" size=".1 .1 .1"/></worldbody></mujoco>')
r = mujoco.Renderer(m, 32, 32)
d = mujoco.MjData(m)
mujoco.mj_forward(m, d)
r.update_scene(d)
assert r.render().shape == (32, 32, 3)
import torchvision.ops  # imports torch._dynamo; with triton installed this segfaulted next to Mesa
import timm
print("ok")
"""


@pytest.mark.slow  # a fresh interpreter imports the whole stack, ~14 s
def test_render_then_import_torch_stack():
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "ok"
