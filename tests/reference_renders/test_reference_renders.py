"""Every reference case, rendered with each of its (backend, threads) runs, gives the stored arrays.

Bit for bit (image, depth, object_id) unless the case states a tolerance and why (cases.py).
A failure names the case and run, how many pixels differ and by how much; regenerate the stored
files only for an intended change of the images (README.md beside this file).
"""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import cases as reference


def test_case_table_is_consistent():
    names = [case.name for case in reference.CASES]
    assert len(names) == len(set(names)), "duplicate case names"
    stored = sorted(p.stem for p in reference.HERE.glob("*.npz"))
    assert stored == sorted(names), f"stored files and case table differ; run {reference.REGENERATE}"
    for case in reference.CASES:
        assert case.runs, case.name
        assert (case.atol is None) == (not case.reason), f"{case.name}: a tolerance needs its reason, and only then"


@pytest.mark.parametrize("case", reference.CASES, ids=lambda case: case.name)
def test_reference_render(case):
    want = reference.load_stored(case)
    failures = []
    for backend, threads in case.runs:
        problems = reference.compare(case, reference.render_case(case, backend, threads), want)
        if problems:
            failures.append(f"  backend={backend} threads={threads}: " + "; ".join(problems))
    if failures:
        pytest.fail(
            f"reference render '{case.name}' ({case.scene}, overrides {list(case.overrides)}) differs from "
            f"tests/reference_renders/{case.name}.npz:\n" + "\n".join(failures) + "\n"
            f"If (and only if) this change of the image is intended, regenerate it with "
            f"`{reference.REGENERATE} {case.name}` and say so in the commit message.",
            pytrace=False,
        )
