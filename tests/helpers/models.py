"""Shared by the model tests: the offline encoder loaded once per session, one torch thread, synthetic
scenes. (No tests here; the ``offline`` and ``one_torch_thread`` fixtures are in conftest.py.)"""

import contextlib
import functools
import math

import numpy as np
import torch

from graspclip.grasp import Grasp
from graspclip.models import create_encoder

COLOURS = {"red": (220, 30, 30), "green": (30, 180, 40), "blue": (30, 60, 220), "yellow": (230, 210, 30)}
BACKGROUND = (110, 110, 105)


@functools.cache
def offline_encoder():
    """The default encoder, loaded once for every test module (it is frozen, so sharing is safe)."""
    return create_encoder("offline")


@contextlib.contextmanager
def one_thread():
    """Run torch single-threaded for a while. On a shared 2-core machine, two OpenMP threads
    competing with other processes spin at every barrier: a training step measured ~9x slower
    than with one thread (2.1 s vs 0.24 s), while on an idle machine one thread costs < 2x."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def block_scene(rng: np.random.Generator, colours, size: int, jaw: float):
    """A ``size`` px image of coloured blocks on a grey table, and per colour its grasps.

    Each block is a 0.31 x 0.12 (of ``size``) rectangle in one quadrant at one of four
    orientations; its grasps (jaw size ``jaw`` px, the model's) close across the short side at
    three points along the long one.
    """
    from PIL import Image, ImageDraw

    image = Image.new("RGB", (size, size), BACKGROUND)
    draw = ImageDraw.Draw(image)
    quadrants = rng.permutation([(0.27, 0.27), (0.71, 0.71), (0.27, 0.71), (0.71, 0.27)])
    length, thickness = 0.31 * size, 0.12 * size
    grasps = {}
    for (qx, qy), name in zip(quadrants, colours):
        centre = np.array([qx, qy]) * size + rng.uniform(-0.04, 0.04, 2) * size
        phi = float(rng.choice([0.0, math.pi / 4, math.pi / 2, -math.pi / 4]))  # long axis, CCW on screen
        along = np.array([math.cos(phi), -math.sin(phi)])
        across = np.array([-along[1], along[0]])
        corners = [centre + a * along * length / 2 + b * across * thickness / 2
                   for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        draw.polygon([tuple(c) for c in corners], fill=COLOURS[name])
        grasps[name] = [Grasp(*(centre + t * along * length), theta=phi + math.pi / 2, width=1.5 * thickness,
                              height=jaw) for t in (-0.2, 0.0, 0.2)]
    return np.asarray(image), grasps
