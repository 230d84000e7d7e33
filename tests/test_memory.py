"""Freed memory is kept for the next frame (raylab._memory): a repeated frame does not page-fault
its arrays in again."""

import resource
from dataclasses import replace
from pathlib import Path

import pytest

from raylab._memory import keep_freed_memory
from raylab.config import load_scene
from raylab.render import render

ROOT = Path(__file__).resolve().parents[1]


def test_glibc_takes_the_thresholds_once():
    first = keep_freed_memory()
    if not first:
        pytest.skip("not glibc: the C library's defaults stay")
    assert keep_freed_memory() is True  # idempotent


def test_a_repeated_frame_reuses_its_memory():
    """About 13,000 minor faults per 512x512 frame with glibc's defaults (measured); a few
    hundred at most once freed blocks are kept (numba's and Embree's own first touches)."""
    if not keep_freed_memory():
        pytest.skip("not glibc")
    scene = load_scene(ROOT / "benchmarks" / "scenes" / "direct.toml")
    scene = replace(scene, camera=replace(scene.camera, width=512, height=512)).with_render(threads=1)
    render(scene)
    render(scene)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    render(scene)
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    assert faults < 2000, faults
