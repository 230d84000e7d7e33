"""A fused frame's stage times say what they measure: the fused pipeline's one compiled call
(lighting and shadow rays in one pass) is booked to ``shading+shadow``, not to ``shading``."""

import time

import numpy as np
import pytest
from scene_builders import camera, plane, scene, scene_doc, sphere

from raylab.render import fused, render
from raylab.render.timer import SHADING_AND_SHADOW
from raylab.report import run as report_run
from raylab.trace import packets_available

pytestmark = pytest.mark.skipif(not packets_available(), reason="Embree 4 packet library not found")

PAUSE = 0.08  # seconds added inside the fused call: far above a 32x32 frame's own stage times


def _doc():
    objects = [{"name": "floor", "shape": plane([6.0, 6.0])},
               {"name": "ball", "shape": sphere(0.5, 2), "translate": [0.0, 0.5, 0.0]}]
    return scene_doc(objects, [{"position": [1.0, 3.0, 2.0, 1.0]}], camera=camera((0.0, 1.5, 3.5), width=32, height=32),
                     render={"backend": "packets", "threads": 1})


def test_the_fused_call_is_booked_to_shading_and_shadow(monkeypatch):
    """A pause inside the fused call lands in ``shading+shadow`` and in no other stage; the
    frame books no ``shadow`` (its shadow rays are cast in that call); the stages still add up."""
    real = fused._shade_kernel

    def slow(*args):
        time.sleep(PAUSE)
        return real(*args)

    render(scene(_doc()))  # warm
    monkeypatch.setattr(fused, "_shade_kernel", slow)
    seconds = render(scene(_doc())).stats["seconds"]
    assert seconds[SHADING_AND_SHADOW] >= PAUSE
    assert "shadow" not in seconds
    assert seconds["shading"] < PAUSE / 2
    assert sum(v for k, v in seconds.items() if k != "total") == pytest.approx(seconds["total"], rel=1e-9)


def test_an_unfused_frame_books_shading_and_shadow_apart(monkeypatch):
    """The same scene on the unfused path: ``shading`` and ``shadow``, no fused stage."""
    monkeypatch.setattr(fused, "covers", lambda frame: False)
    seconds = render(scene(_doc())).stats["seconds"]
    assert seconds["shadow"] > 0 and seconds["shading"] > 0
    assert SHADING_AND_SHADOW not in seconds


def test_the_report_reads_the_stage_by_the_renderers_name():
    """The report names the stage as the renderer books it (two modules, one name: a test holds
    them equal, since the report reads only a run's files and imports no renderer)."""
    assert report_run.SHADING_AND_SHADOW == SHADING_AND_SHADOW


def test_a_sweep_of_shading_and_shadow_sums_an_unfused_rows_parts():
    """``stage_seconds(row, "shading+shadow")``: the fused row's stage plus what it booked outside
    the call; the unfused row's shading plus shadow; other stages as they are; NaN where absent."""
    fused_row = {"seconds.shading": 0.001, "seconds.shading+shadow": 0.004, "seconds.camera": 0.002}
    unfused_row = {"seconds.shading": 0.003, "seconds.shadow": 0.002}
    assert report_run.stage_seconds(fused_row, SHADING_AND_SHADOW) == pytest.approx(0.005)
    assert report_run.stage_seconds(unfused_row, SHADING_AND_SHADOW) == pytest.approx(0.005)
    assert report_run.stage_seconds(fused_row, "camera") == 0.002
    assert np.isnan(report_run.stage_seconds(unfused_row, "camera"))
    assert np.isnan(report_run.stage_seconds({}, SHADING_AND_SHADOW))
