"""Cost of the vehicle dynamics per vehicle-step, for each model, at 1, 64 and 4,096 vehicles.

Run: ``python -m auv_formation_env.app.benchmarks.dynamics [--json]``. One "vehicle-step" is one RK4
step (four derivative evaluations) of one vehicle, with the integrator's finiteness check and,
for the 6-DoF model, its quaternion projection. The figure is the best of several repeats, since
these machines are shared; run it on an idle machine with one thread (``OMP_NUM_THREADS=1``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from auv_formation_env.dynamics import double_integrator, fossen6dof, kinematic
from auv_formation_env.dynamics.integrate import rk4_step
from auv_formation_env.dynamics.vehicles import REMUS100
from auv_formation_env.util.runtime import keep_freed_memory


def _setup(model: str, n: int, rng: np.random.Generator):
    if model == "double_integrator":
        state = rng.normal(size=(1, n, 6))
        return double_integrator.derivative, state, 0.05 * rng.normal(size=(1, n, 3)), None, None
    if model == "kinematic":
        params = kinematic.KinematicParams.uniform(n)
        state = kinematic.STATE.zeros((1, n))
        state[..., kinematic.STATE.index("v")] = 2.0
        state[..., kinematic.STATE.index("psi")] = rng.uniform(-np.pi, np.pi, size=(1, n))
        command = 0.05 * rng.normal(size=(1, n, 3))
        return kinematic.hand_point_derivative, state, command, params, None
    params = fossen6dof.Fossen6DofParams.from_specs([REMUS100] * n)
    state = fossen6dof.initial_state((1, n), surge=1.5, rpm=1200.0)
    command = np.tile(np.array([0.1, -0.05, 1300.0]), (1, n, 1))
    return fossen6dof.derivative, state, command, params, fossen6dof.normalise


def measure(model: str, n: int, dt: float = 0.05, min_time: float = 0.3, repeats: int = 5) -> dict:
    """Best-of-``repeats`` vehicle-steps per second of one model at ``n`` vehicles."""
    rng = np.random.default_rng(0)
    derivative, state, command, params, project = _setup(model, n, rng)
    state = rk4_step(derivative, state, command, params, dt, 1, project)
    steps = 1
    while True:  # calibrate the number of steps to run for about min_time seconds
        start = time.perf_counter()
        x = state
        for _ in range(steps):
            x = rk4_step(derivative, x, command, params, dt, 1, project)
        if time.perf_counter() - start > min_time / 4 or steps > 1 << 20:
            break
        steps *= 4
    best = float("inf")
    for _ in range(repeats):
        x = state
        start = time.perf_counter()
        for _ in range(steps):
            x = rk4_step(derivative, x, command, params, dt, 1, project)
        best = min(best, (time.perf_counter() - start) / steps)
    return {
        "model": model,
        "vehicles": n,
        "seconds_per_step": best,
        "vehicle_steps_per_second": n / best,
        "microseconds_per_vehicle_step": best / n * 1e6,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 4096])
    args = parser.parse_args(argv)
    keep_freed_memory()
    rows = [
        measure(model, n)
        for model in ("double_integrator", "kinematic", "fossen6dof")
        for n in args.sizes
    ]
    machine = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "keep_freed_memory": keep_freed_memory(),
    }
    if args.json:
        print(json.dumps({"machine": machine, "results": rows}, indent=2))
        return 0
    print(f"machine: {machine}")
    print(f"{'model':<18} {'vehicles':>8} {'vehicle-steps/s':>16} {'us/vehicle-step':>16}")
    for row in rows:
        print(
            f"{row['model']:<18} {row['vehicles']:>8} {row['vehicle_steps_per_second']:>16,.0f}"
            f" {row['microseconds_per_vehicle_step']:>16.3f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
