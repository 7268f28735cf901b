"""The web page end to end in headless Chromium: choose a scene, type an instruction, and see the
grasps drawn on the canvas (checked pixel by pixel), listed, and equal to the API's answer.

GRASPCLIP_SCREENSHOT=docs/serve.png saves the screenshot there (it is how docs/serve.png is made).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

pytest.importorskip("fastapi")

from graspclip.serve.app import create_app  # noqa: E402
from helpers.serve import EXAMPLES, GIF, example, post_form, serving, tiny_models  # noqa: E402

pytestmark = [pytest.mark.usefixtures("one_torch_thread"),  # conftest.py
              pytest.mark.slow]  # headless Chromium, ~10 s

TIMEOUT_MS = 20_000
BEST = (230, 30, 30)  # graspclip.viz.BEST_COLOR
COLOR_TOL = 40  # anti-aliased line pixels are blended with what lies beneath


@pytest.fixture
def page(chromium):
    context = chromium.new_context(viewport={"width": 1500, "height": 900})
    page = context.new_page()
    page.set_default_timeout(TIMEOUT_MS)
    page.errors = []
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    yield page
    context.close()


def canvas_pixels(page) -> np.ndarray:
    flat = page.evaluate("""() => { const c = document.getElementById('canvas');
        return Array.from(c.getContext('2d').getImageData(0, 0, c.width, c.height).data); }""")
    h, w = page.evaluate("[document.getElementById('canvas').height, document.getElementById('canvas').width]")
    return np.asarray(flat, np.uint8).reshape(h, w, 4)[:, :, :3]


def red_near(pixels: np.ndarray, x: float, y: float, radius: int = 2) -> bool:
    h, w = pixels.shape[:2]
    c, r = int(x), int(y)
    window = pixels[max(r - radius, 0):min(r + radius + 1, h), max(c - radius, 0):min(c + radius + 1, w)].astype(int)
    return bool((np.abs(window - BEST).max(axis=-1) <= COLOR_TOL).any())


def side_midpoints(g: dict) -> list[tuple[float, float]]:
    """Midpoints of the two red edges (along the closing axis, half the jaw size from the centre)."""
    nx, ny = math.sin(g["theta"]) * g["height"] / 2, math.cos(g["theta"]) * g["height"] / 2  # normal to the axis
    return [(g["x"] - nx, g["y"] - ny), (g["x"] + nx, g["y"] + ny)]


def test_choose_a_scene_type_an_instruction_and_see_the_grasps(page, tmp_path):
    with serving(create_app(tiny_models())) as base:
        page.goto(base + "/")
        page.wait_for_selector("body[data-state='ready'][data-scene='kitchen']")  # the first example, preselected
        page.click("#examples button[data-example='workshop']")
        page.wait_for_selector("body[data-state='ready'][data-scene='workshop']")
        before = canvas_pixels(page)
        assert before.shape == (320, 320, 3)
        suggestions = page.locator("#suggestions button").all_text_contents()
        assert len(suggestions) >= 2 and any("hammer" in s for s in suggestions)

        page.fill("#instruction", "use the hammer to pound the nail")
        page.fill("#top-k", "3")
        page.click("#predict")
        page.wait_for_selector("body[data-state='done']")

        result = page.evaluate("window.graspDemo.result")
        status, direct = post_form(base, {"instruction": "use the hammer to pound the nail", "top_k": "3"},
                                   {"image": ("workshop.png", example("workshop"))})
        assert status == 200 and result["grasps"] == direct["grasps"]  # the page asked what the API answers
        assert page.locator("#grasp-list li").count() == 3
        assert '"heatmap_png_b64"' in page.text_content("#json")

        after = canvas_pixels(page)
        best = result["grasps"][0]
        for x, y in side_midpoints(best):
            if 0 <= x < 320 and 0 <= y < 320:
                assert red_near(after, x, y) and not red_near(before, x, y), (x, y)
        assert np.abs(after.astype(int) - before).max() > 0  # the heatmap tinted the image
        page.screenshot(path=os.environ.get("GRASPCLIP_SCREENSHOT") or str(tmp_path / "serve.png"), full_page=True)

        # an example instruction is one click: it fills the box and asks at once
        page.evaluate("window.graspDemo.result = null")
        page.click("#suggestions button >> nth=0")
        page.wait_for_function("text => window.graspDemo.result !== null && document.body.dataset.state === 'done' "
                               "&& document.getElementById('instruction').value === text", arg=suggestions[0])
    assert page.errors == []


def test_upload_an_image_and_see_the_services_refusal(page, tmp_path):
    gif = tmp_path / "scene.gif"
    gif.write_bytes(GIF)
    with serving(create_app(tiny_models())) as base:
        page.goto(base + "/")
        page.wait_for_selector("body[data-state='ready']")
        page.set_input_files("#upload", str(EXAMPLES / "sink.png"))
        page.wait_for_selector("body[data-state='ready'][data-scene='upload']")
        page.fill("#instruction", "hand me the cup")
        page.click("#predict")
        page.wait_for_selector("body[data-state='done']")
        assert page.locator("#grasp-list li").count() == 3

        page.set_input_files("#upload", str(gif))  # the browser shows a GIF; the service takes PNG / JPEG
        page.wait_for_selector("body[data-state='ready'][data-scene='upload']")
        page.click("#predict")
        page.wait_for_selector("body[data-state='error']")
        assert "unsupported_media_type" in page.text_content("#status")
        assert "error" in page.get_attribute("#status", "class")
    assert page.errors == []
