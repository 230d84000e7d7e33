"""Process-wide state has one owner (raylab.runtime): the allocator is an explicit opt-in, pools
and caches are registered there, numba's thread count is restored after a render."""

import resource
from dataclasses import replace
from pathlib import Path

import numba
import pytest

from raylab import runtime
from raylab.config import load_scene
from raylab.render import render

ROOT = Path(__file__).resolve().parents[1]


def test_glibc_takes_the_thresholds_once():
    first = runtime.keep_freed_memory()
    if not first:
        pytest.skip("not glibc: the C library's defaults stay")
    assert runtime.keep_freed_memory() is True  # idempotent


def test_a_repeated_frame_reuses_its_memory():
    """About 13,000 minor faults per 512x512 frame with glibc's defaults (measured); a few
    hundred at most once freed blocks are kept (numba's and Embree's own first touches)."""
    if not runtime.keep_freed_memory():
        pytest.skip("not glibc")
    scene = load_scene(ROOT / "benchmarks" / "scenes" / "direct.toml")
    scene = replace(scene, camera=replace(scene.camera, width=512, height=512)).with_render(threads=1)
    render(scene)
    render(scene)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    render(scene)
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    assert faults < 2000, faults


def test_render_leaves_numba_threads_as_it_found_them():
    scene = load_scene(ROOT / "configs" / "default.toml")
    scene = replace(scene, camera=replace(scene.camera, width=32, height=32))
    before = numba.get_num_threads()
    for threads in (1, 2):
        render(scene.with_render(threads=threads))
        assert numba.get_num_threads() == before


def test_numba_threads_are_set_for_the_block_and_restored():
    before = numba.get_num_threads()
    with runtime.numba_threads(1):
        assert numba.get_num_threads() == 1
    assert numba.get_num_threads() == before


def test_one_pool_per_purpose_and_size():
    a = runtime.thread_pool("test", 1)
    assert runtime.thread_pool("test", 1) is a
    assert runtime.thread_pool("test", 2) is not a
    assert runtime.thread_pool("other", 1) is not a
    assert a.submit(lambda: 42).result() == 42


def test_clear_caches_clears_every_registered_cache():
    """The render's geometry cache is registered; clear_caches empties it, so the next render
    builds its Embree scene again."""
    scene = load_scene(ROOT / "configs" / "default.toml")
    scene = replace(scene, camera=replace(scene.camera, width=16, height=16))
    assert "render geometry" in runtime.cache_names()
    render(scene)
    assert render(scene).stats["geometry"]["source"] == "cached"
    cleared = []
    runtime.register_cache("test cache", lambda: cleared.append(True))
    runtime.clear_caches()
    assert cleared == [True]
    assert render(scene).stats["geometry"]["source"] == "built"


def test_render_never_touches_the_allocator_and_the_cli_opts_in(monkeypatch, tmp_path):
    """Keeping freed memory is the application's choice: ``render`` never asks for it, ``raylab
    render`` does (once, before its frame)."""
    from raylab import cli

    calls = []
    monkeypatch.setattr(runtime, "keep_freed_memory", lambda: calls.append("kept") or True)
    scene = load_scene(ROOT / "configs" / "default.toml")
    render(replace(scene, camera=replace(scene.camera, width=16, height=16)))
    assert calls == []
    assert cli.main(["render", str(ROOT / "configs" / "default.toml"), "-o", str(tmp_path / "out.png"),
                     "--width", "16", "--height", "16"]) == 0
    assert calls == ["kept"]
