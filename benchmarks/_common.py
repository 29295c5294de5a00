"""Set-up shared by the benchmarks: the plant and its operating point."""

from __future__ import annotations

import time

from pyrotwin.plant.pyro import Plant
from pyrotwin.solve import plant_api
from pyrotwin.solve.results import OperatingPoint


def plant_and_op(resolution: str, op_path: str | None = None):
    """Build the plant and take the operating point from ``op_path`` (``OperatingPoint.save``)
    or solve the steady state from the built-in guess; print what was done and how long it took."""
    t0 = time.perf_counter()
    plant = Plant(resolution=resolution)
    print(f"  plant: {plant.n_x} + {plant.n_y} states, built in {time.perf_counter() - t0:.2f} s")
    t0 = time.perf_counter()
    if op_path:
        o = OperatingPoint.load(op_path)
        op = plant_api.operating_point(plant, o.x_array, o.y_array, o.u_array, o.d_array)
        print(f"  operating point read from {op_path}")
    else:
        op = plant_api.steady_state(plant)
        print(f"  steady state from the built-in guess: {time.perf_counter() - t0:.2f} s")
    return plant, op
