"""Benchmark: ``pyrotwin paper`` end to end (DESIGN.md §8: ≤ 5 min, stretch ≤ 60 s, 2 cores).

Runs :func:`pyrotwin.report.paper.run_paper` at the given resolution into a temporary folder
(or ``--out``) and prints the wall time of every stage. Side by side, the naive route of the
same workflow: the 28 step tests and the two closed loops integrated with SciPy
``solve_ivp(method="BDF")`` on the DAE reduced to an ODE (g = 0 solved at every call, finite-
difference Jacobian). Running it whole would take hours, so one naive step test is run for
``--naive-hours`` of plant time and the workflow's naive cost is extrapolated: (28 step tests
+ 2 closed loops of 50 h) × the measured naive cost per plant hour × their plant hours. The
printout says that it is an extrapolation.

Run: ``.venv/bin/python benchmarks/bench_paper.py [--resolution default] [--workers 2]``
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", default="default")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default=None)
    ap.add_argument("--naive-hours", type=float, default=0.5)
    ap.add_argument("--no-naive", action="store_true")
    args = ap.parse_args()

    from pyrotwin.report.paper import run_paper

    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench_paper_"))
    t0 = time.perf_counter()
    run = run_paper(out, resolution=args.resolution, workers=args.workers, log=None)
    total = time.perf_counter() - t0
    print(
        f"pyrotwin paper, resolution {args.resolution}, workers {args.workers or 'all'}: "
        f"{total:.1f} s (target ≤ 300 s, stretch ≤ 60 s); report in {out}"
    )
    print(f"{'stage':<24}{'wall [s]':>10}")
    for k, v in run.timings.items():
        print(f"{k:<24}{v:10.1f}")
    if args.no_naive:
        return

    from bench_steady_state import naive_bdf

    from pyrotwin.plant.pyro import Plant
    from pyrotwin.solve.plant_api import steady_state
    from pyrotwin.solve.results import OperatingPoint

    plant = Plant(resolution=args.resolution)
    op = (
        OperatingPoint.load(out / "operating_point.json")
        if (out / "operating_point.json").is_file()
        else steady_state(plant)
    )
    u = op.u_array.copy()
    u[plant.mv_names.index("F_f_K")] *= 1.01
    t_naive = args.naive_hours * 3600.0
    w0 = time.perf_counter()
    info = naive_bdf(plant.dae, op.x_array, op.y_array, u, op.d_array, t_naive, budget=600.0)
    wall = time.perf_counter() - w0
    reached = float(info["t_reached"])
    per_hour = wall / max(reached / 3600.0, 1e-9)
    plant_hours = 28 * 30.0 + 2 * 50.0
    est = per_hour * plant_hours
    print(
        f"\nnaive route: solve_ivp(BDF) reached {reached / 3600:.3g} h of plant time in "
        f"{wall:.1f} s ({per_hour:.1f} s per plant hour at the start of a step test, where "
        "the steps are shortest)"
    )
    print(
        f"extrapolated to the workflow's {plant_hours:.0f} plant hours: ≈ {est:.0f} s "
        f"(≈ {est / 3600:.1f} h), ratio ≈ {est / total:.0f}× (an extrapolation, not a run)"
    )


if __name__ == "__main__":
    main()
