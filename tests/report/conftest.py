"""Fixtures of the report tests (helpers in report_helpers.py)."""

import pytest

from report_helpers import make_run


@pytest.fixture
def synthetic(tmp_path):
    """A complete synthetic run folder under ``tmp_path/results``."""
    return make_run(tmp_path / "results")
