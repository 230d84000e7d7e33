"""The stated answers: computed from the table's numbers, so they change when the numbers do."""


import pytest

from raylab.experiment.answers import ANSWERS

SUITE = ["shading", "specular", "spot", "attenuation", "viewer", "transparency", "sampling", "precision"]


def _random(scale):
    def values(v, rng):
        err = 0.0 if v.reference == v.name else float(rng.uniform(0.01, 0.9)) * scale
        med = float(rng.uniform(0.001, 0.02)) * scale
        return (err, 0.98 * med, med, 1.02 * med)
    return values


@pytest.mark.parametrize("name", SUITE)
def test_every_suite_answer_is_stated_and_changes_with_its_numbers(synthetic_table, name):
    experiment, table, _ = synthetic_table(name, _random(1.0), seed=1)
    assert experiment.answer in ANSWERS
    assert table["answer"] and "n/a" not in table["answer"] and "missing" not in table["answer"], table["answer"]
    _, other, _ = synthetic_table(name, _random(1.0), seed=2)
    assert other["answer"] != table["answer"]


def test_transparency_answer_reads_the_sweep_ends(synthetic_table):
    def values(v, rng):
        if v.reference == v.name:
            return (0.0, 0.009, 0.01, 0.011)
        h = {"slab-h0.05": 0.05, "slab-h0.2": 0.2, "slab-h0.5": 0.5, "slab-h1.0": 1.0}.get(v.levels.get("specimen"))
        err = 0.3 * h if h is not None else 0.123  # the blend's error grows with thickness
        return (err, 0.009, 0.01, 0.011)

    _, table, _ = synthetic_table("transparency", values)
    # from 0.3 * 0.05 to 0.3 * 1.0, computed here, not by the code under test
    assert f"blend's rmse_masked grows from {0.3 * 0.05:.3g} to {0.3 * 1.0:.3g} as slab thickness h goes from 0.05 to 1" in table["answer"]


def test_precision_answer_reads_max_difference_and_cost(synthetic_table):
    def values(v, rng):
        far = v.levels["position"] == "far"
        if v.levels["precision"] == "float64":
            return (0.0, 0.009, 0.010, 0.011)
        return ((0.25 if far else 2e-6), 0.0195, 0.020, 0.0205)  # twice the time, clearly

    _, table, _ = synthetic_table("precision", values)
    assert "origin, max |difference| 2e-06, and float32 takes 2x the time of float64" in table["answer"]
    assert "far, max |difference| 0.25" in table["answer"]


def test_sampling_answer_fits_the_slope(synthetic_table):
    def values(v, rng):
        if v.reference == v.name:
            return (0.0, 0.3, 0.31, 0.32)
        spp = float(v.levels["spp"])
        return (0.2 * spp ** -0.5, 0.001 * spp, 0.00101 * spp, 0.00102 * spp)

    _, table, _ = synthetic_table("sampling", values)
    assert "a log-log slope of -0.5" in table["answer"]
    assert f"falls from {0.2:.3g} at 1 spp to {0.2 / 8:.3g} at 64 spp" in table["answer"]
    assert f"64 spp takes {64:.3g}x the time of 1 spp" in table["answer"]
