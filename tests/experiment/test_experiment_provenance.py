"""Provenance names files relative to the project, resolved, and says which machine timed the run."""

from pathlib import Path

import raylab
from raylab.experiment import load_experiment
from raylab.experiment.provenance import project_path, provenance

ROOT = Path(raylab.__file__).resolve().parent.parent


def test_paths_are_relative_to_the_project_and_resolved():
    detour = ROOT / "configs" / "experiments" / ".." / "default.toml"
    assert project_path(detour) == "configs/default.toml"
    assert project_path("/") == "/"  # outside the project (and the current folder): absolute


def test_provenance_of_a_suite_experiment():
    exp = load_experiment(ROOT / "configs" / "experiments" / ".." / "experiments" / "spot.toml")
    prov = provenance(exp, "0" * 64, threads=2)
    assert prov["experiment_file"] == "configs/experiments/spot.toml"
    assert prov["scene_file"] == "configs/scenes/spot_floor.toml"
    assert ".." not in prov["experiment_file"] + prov["scene_file"]
    assert prov["machine"]["cpu_model"] and prov["threads"] == 2
