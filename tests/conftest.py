"""Fixtures shared by several test modules."""

from __future__ import annotations

from pathlib import Path

import pytest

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
