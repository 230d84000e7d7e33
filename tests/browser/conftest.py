"""One headless Chromium for the browser tests, restarted when a test leaves it hung or crashed
(see browser_env.py for when the tests skip and where screenshots go)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from browser_env import chromium_or_skip  # noqa: E402
from cdp import Browser  # noqa: E402


class _Shared:
    def __init__(self, executable: str):
        self.executable = executable
        self.browser: Browser | None = None

    def get(self) -> Browser:
        if self.browser is None or self.browser.dead:
            if self.browser is not None:
                self.browser.close()
            self.browser = Browser(self.executable)
        return self.browser


@pytest.fixture(scope="session")
def _shared_browser():
    shared = _Shared(chromium_or_skip())
    yield shared
    if shared.browser is not None:
        shared.browser.close()


@pytest.fixture
def browser(_shared_browser) -> Browser:
    """A live headless Chromium (one per session, replaced if it died)."""
    return _shared_browser.get()
