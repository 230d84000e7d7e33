"""Rewrite the stored reference renders of tests/reference_renders/ (see README.md there).

Only for an intended change of the images, named in the commit message; never to make a
refactoring pass. Run from the repository root::

    python tests/reference_renders/regenerate.py             # every case
    python tests/reference_renders/regenerate.py NAME ...    # only these cases
    python -m tests.reference_renders.regenerate [NAME ...]  # the same

Each case is rendered with every ``(backend, threads)`` pair of its runs; the runs must agree
with each other (bit for bit, or within the case's stated tolerance) before anything is written.
Prints, per case, whether its stored file was new, changed (and how) or unchanged; files of
cases no longer in the table are listed, not deleted.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import cases as reference
import numpy as np


def main(argv=None) -> int:
    names = list(sys.argv[1:] if argv is None else argv)
    known = {case.name: case for case in reference.CASES}
    unknown = [name for name in names if name not in known]
    if unknown:
        print(f"unknown case(s): {', '.join(unknown)}; cases: {', '.join(known)}", file=sys.stderr)
        return 2
    chosen = [known[name] for name in names] if names else reference.CASES
    renders = {}
    for case in chosen:  # render (and cross-check) everything before writing anything
        first_run, *other_runs = case.runs
        first = reference.render_case(case, *first_run)
        for run in other_runs:
            problems = reference.compare(case, reference.render_case(case, *run), first)
            if problems:
                print(f"{case.name}: run {run} disagrees with run {first_run}: " + "; ".join(problems),
                      file=sys.stderr)
                return 1
        renders[case.name] = first
    for case in chosen:
        path = reference.stored_path(case)
        got = renders[case.name]
        if path.exists():
            problems = reference.compare(reference.Case(case.name, case.scene), got, reference.load_stored(case))
            status = "changed: " + "; ".join(problems) if problems else "unchanged"
        else:
            status = "new"
        if status != "unchanged":
            np.savez_compressed(path, **got)
        print(f"{case.name}: {status}")
    stale = sorted(p.name for p in reference.HERE.glob("*.npz") if p.stem not in known)
    if stale:
        print(f"not in the case table (delete by hand if intended): {', '.join(stale)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
