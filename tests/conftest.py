"""Fixtures shared by several test modules (shared helpers without fixtures: tests/helpers/)."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.register_assert_rewrite("helpers")  # their asserts explain failures as a test's own do

CHROMIUM = Path("/usr/bin/chromium")  # Debian's chromium: `playwright install` is never run
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def chromium():
    """A headless Chromium driven by Playwright; skips where either is missing (CI installs both).

    Module scope, not session: Playwright's sync API cannot start while another instance runs in
    the same thread, and tests that start their own (test_annotate_browser.py) may follow."""
    sync_api = pytest.importorskip("playwright.sync_api")
    if not CHROMIUM.exists():
        pytest.skip("needs Debian's chromium at /usr/bin/chromium (apt-get install -y chromium)")
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS, headless=True)
        try:
            yield browser
        finally:
            browser.close()


@pytest.fixture(autouse=True)
def _subnormals_back_on():
    """Loading a model flushes subnormal floats process-wide (graspclip.models.runtime, for CPU
    speed); Hypothesis refuses to run with them flushed, so every test starts with them on."""
    yield
    import sys

    if "torch" in sys.modules:  # never import torch for a test that did not
        sys.modules["torch"].set_flush_denormal(False)


@pytest.fixture(scope="module")
def one_torch_thread():
    """Torch on one thread for a whole module, restored after (``helpers.models.one_thread`` says
    why; ``graspclip serve`` also gives each worker one). A module asks for it with
    ``pytestmark = pytest.mark.usefixtures("one_torch_thread")``."""
    from helpers.models import one_thread

    with one_thread():
        yield


@pytest.fixture(scope="module")
def offline():
    """The offline encoder, loaded once per session and shared (it is frozen)."""
    from helpers.models import offline_encoder

    return offline_encoder()


@pytest.fixture
def tiny_loading(monkeypatch):
    """Saved models load with the tiny encoder of helpers.train instead of the offline one."""
    from graspclip.models import GraspCLIP
    from graspclip.models.encoders import FrozenEncoder
    from helpers.train import TinyText, TinyVisual

    original = GraspCLIP.from_pretrained.__func__

    def from_pretrained(cls, directory=None, **kwargs):
        return original(cls, directory, encoder=FrozenEncoder(TinyVisual(), TinyText()))

    monkeypatch.setattr(GraspCLIP, "from_pretrained", classmethod(from_pretrained))
