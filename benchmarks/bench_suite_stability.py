"""How stable are the reports' times and fronts? The default suite run N times on fresh folders.

For each run: the suite's wall time; then, per variant, the spread of its median time over the
runs (max / min - 1), the spread of its time as a ratio to its group's reference (what the
report's comparisons rest on: the host's speed changes between runs, and interleaving cancels
it within a group, not across runs), and whether its front membership changed. Goal (issue 14): no membership
change, medians within ±10%, the suite under 3 minutes. Writes results/bench_suite_stability.json.

    python benchmarks/bench_suite_stability.py [--runs 3] [EXPERIMENT.toml ...]
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

from raylab.experiment import default_experiment_paths, run_suite


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("experiments", nargs="*", type=Path)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--keep", action="store_true", help="keep the run folders (printed)")
    args = parser.parse_args(argv)
    paths = args.experiments or default_experiment_paths()
    runs, walls = [], []
    for i in range(args.runs):
        root = Path(tempfile.mkdtemp(prefix=f"raylab-stability-{i}-"))
        t0 = time.perf_counter()
        run_dirs = run_suite(paths, results_root=root, progress=False, report=False)
        walls.append(time.perf_counter() - t0)
        tables = {d.parent.name: json.loads((d / "table.json").read_text()) for d in run_dirs}
        runs.append({name: {r["variant"]: r for r in t["rows"]} for name, t in tables.items()})
        print(f"run {i + 1}: {walls[-1]:.1f} s ({root})", flush=True)
        if not args.keep:
            shutil.rmtree(root)
    report = {"suite_seconds": walls, "experiments": {}}
    changed_total, variants_total, within, ratio_within = 0, 0, 0, 0
    for name in runs[0]:
        rows = {}
        for variant in runs[0][name]:
            medians = [run[name][variant]["seconds_median"] for run in runs]
            ratios = [run[name][variant]["seconds_median"] / run[name][run[name][variant]["group"]]["seconds_median"]
                      for run in runs]
            fronts = [run[name][variant]["on_front"] for run in runs]
            repeats = [run[name][variant]["seconds_repeats"] for run in runs]
            spread = max(medians) / min(medians) - 1.0
            rows[variant] = {"medians": medians, "spread": spread, "ratios": ratios,
                             "ratio_spread": max(ratios) / min(ratios) - 1.0, "front": fronts, "repeats": repeats}
            changed_total += len(set(fronts)) > 1
            variants_total += 1
            within += spread <= 0.10 * 2  # +-10% around the centre is a max/min spread of ~20%
            ratio_within += rows[variant]["ratio_spread"] <= 0.10 * 2
        report["experiments"][name] = rows
        spreads = sorted(r["spread"] for r in rows.values())
        ratio_spreads = sorted(r["ratio_spread"] for r in rows.values())
        changed = [v for v, r in rows.items() if len(set(r["front"])) > 1]
        print(f"{name:13s} {len(rows):3d} variants: median-time spread {100 * spreads[len(spreads) // 2]:.1f}% "
              f"(max {100 * spreads[-1]:.1f}%), ratio-to-reference spread {100 * ratio_spreads[len(spreads) // 2]:.1f}% "
              f"(max {100 * ratio_spreads[-1]:.1f}%); front changes {len(changed)}"
              f"{': ' + ', '.join(changed) if changed else ''}")
    print(f"front membership changed for {changed_total} of {variants_total} variants; "
          f"{within} of {variants_total} medians and {ratio_within} ratios to the reference within +-10% "
          f"(max/min - 1 <= 20%); "
          f"suite {', '.join(f'{w:.1f}' for w in walls)} s")
    out = Path("results") / "bench_suite_stability.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
