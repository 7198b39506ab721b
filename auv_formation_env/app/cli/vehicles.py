"""``maneuver`` and ``autopilot``: the 6-DoF vehicle against Fossen's manoeuvres, and the
autopilots' step responses.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .common import CliError, check_output_file, write_csv


def cmd_maneuver(args: argparse.Namespace) -> int:
    import dataclasses

    from ...dynamics.maneuver import MANEUVER_COLUMNS, MAX_CURRENT, run_maneuver
    from ...dynamics.vehicles import get_vehicle

    spec = get_vehicle(args.vehicle)
    if args.crossflow is not None:
        spec = dataclasses.replace(spec, crossflow=args.crossflow)
    for flag, value in (("--current-north", args.current_north),
                        ("--current-east", args.current_east)):
        if abs(value) > MAX_CURRENT:
            raise CliError(f"auv-formation maneuver: error: {flag}: got {value:g} m/s; allowed: "
                           f"-{MAX_CURRENT:g} to {MAX_CURRENT:g} m/s (and a current speed of at "
                           f"most {MAX_CURRENT:g} m/s)")
    if args.csv:
        check_output_file("--csv", Path(args.csv), args.overwrite)
    result = run_maneuver(
        spec, args.rpm, args.rudder, args.stern, args.duration, args.dt,
        current_ned=(args.current_north, args.current_east, 0.0),
    )
    if args.csv:
        write_csv(Path(args.csv), MANEUVER_COLUMNS, result.table)
    summary = {
        "vehicle": spec.name, "rpm": args.rpm, "rudder_deg": args.rudder,
        "stern_deg": args.stern, "crossflow": spec.crossflow, "duration": args.duration,
        "dt": args.dt, **result.metrics,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        for key, value in summary.items():
            print(f"{key:>20}: {value if not isinstance(value, float) else f'{value:.4g}'}")
    return 0


# --- autopilot step responses ---------------------------------------------------------------

def cmd_autopilot(args: argparse.Namespace) -> int:
    from ...dynamics.maneuver import STEP_TESTS, step_responses
    from ...dynamics.vehicles import get_vehicle

    spec = get_vehicle(args.vehicle)
    loops = list(STEP_TESTS) if args.loop == "all" else [args.loop]
    rows = step_responses(spec, loops, duration=args.duration)
    if args.json:
        print(json.dumps({"vehicle": spec.name, "responses": rows}))
        return 0
    print(f"{spec.name} autopilot step responses")
    print(f"{'loop':<12} {'step':>10} {'rise 10-90% s':>14} {'overshoot %':>12} "
          f"{'steady error %':>15} {'settle 5% s':>12}")
    for r in rows:
        fmt = lambda v: "never" if v is None else f"{v:.2f}"  # noqa: E731
        print(f"{r['loop']:<12} {r['step']:>6.3g} {r['unit']:<4}{fmt(r['rise_time_s']):>13} "
              f"{r['overshoot_percent']:>12.1f} {r['steady_error_percent']:>15.2f} "
              f"{fmt(r['settling_time_5pct_s']):>12}")
    return 0


# --- demo: the main job until the evaluation harness lands ----------------------------------
