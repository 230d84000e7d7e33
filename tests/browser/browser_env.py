"""Where the browser tests find Chromium and put screenshots (shared by conftest.py and the tests).

No Chromium on the machine: the tests are skipped, with the reason, except under ``CI=true``,
where it is a failure (``.ci/run`` installs ``chromium``) unless ``.ci/run`` tried and could not
install it (``$RAYLAB_NO_CHROMIUM`` holds why): then they skip with that reason. ``$RAYLAB_CHROMIUM`` names the
executable explicitly. Screenshots of the checked pages go to ``$RAYLAB_BROWSER_SCREENSHOTS``
when set, else to a ``screenshots`` folder beside the pages (named in failure messages).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from cdp import CANDIDATES, find_chromium


def under_ci() -> bool:
    """``$CI`` is set to anything but empty, 0, false or no."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def chromium_or_skip() -> str:
    """The Chromium executable; skip the test (fail it under CI) when there is none."""
    executable = find_chromium()
    if executable is None:
        explicit = os.environ.get("RAYLAB_CHROMIUM")
        looked = f"$RAYLAB_CHROMIUM={explicit!r}" if explicit else ", ".join(CANDIDATES) + " on PATH"
        cannot = os.environ.get("RAYLAB_NO_CHROMIUM")
        if cannot:
            pytest.skip(f"no Chromium could be installed ({cannot}); looked for {looked}")
        if under_ci():
            pytest.fail(f"CI is set but no Chromium is installed (looked for {looked}): .ci/run must "
                        "install it (apt-get install -y chromium)", pytrace=False)
        pytest.skip(f"no Chromium to run the browser tests (looked for {looked}; Debian: "
                    "apt-get install -y chromium)")
    return executable


def screenshot_dir(default: Path) -> Path:
    """``$RAYLAB_BROWSER_SCREENSHOTS`` if set, else ``default``."""
    return Path(os.environ.get("RAYLAB_BROWSER_SCREENSHOTS") or default)
