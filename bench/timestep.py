"""Accuracy and stability of both integration schemes against the step size.

Example 1 (N = 10, 40 s): head distance, peak spike force, peak |u| and the gain's range after
7 s, each as its relative error against the explicit scheme at 2.5e-5 s (converged to about
1e-5); Examples 2-5: the largest shift of any gear change against the paper's reproduction
(explicit, 2e-4 s), and whether the gears are the same. Writes docs/timestep.json::

    .venv/bin/python bench/timestep.py                 # a few minutes on the ODE engine
    .venv/bin/python bench/timestep.py --out /tmp/t.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from mjworm.core import params
from mjworm.errors import ParameterError
from mjworm.sim import run as runner
from mjworm.sim import scenario

EXPLICIT_STEPS = (2e-4, 4e-4, 6e-4, 6.5e-4, 7e-4)
IMPLICIT_STEPS = (2e-4, 5e-4, 1e-3, 1.25e-3, 1.6e-3, 2e-3, 4e-3, 1e-2, 2e-2, 4e-2)
REFERENCE_STEP = 2.5e-5


def overrides(scheme: str, dt: float, name: str = "example1") -> list[str]:
    record = max(1, round(0.01 / dt)) * dt  # about 0.01 s, a whole number of steps
    # the whole number of steps at or after the scenario's duration (which must be a multiple
    # of dt), as the runner rounded it before
    duration = math.ceil(float(scenario.load_raw(name)["duration"]) / dt - 1e-9) * dt
    return [f'integration.scheme="{scheme}"', f"integration.dt={dt!r}",
            f"integration.record_dt={record!r}", f"duration={duration!r}"]


def example1_numbers(scheme: str, dt: float) -> dict:
    result = runner.simulate(scenario.load("example1", overrides(scheme, dt)), "ode")
    s = result.summary
    t, gain = result.trajectory["t"], result.trajectory["gain"]
    late = gain[t >= 7.0]
    return {"error": result.error, "head_distance": s["head_distance"],
            "max_spike_force": s["max_spike_force"],
            "max_abs_actuator_force": s["max_abs_actuator_force"],
            "gain_min_after_7s": float(late.min()) if len(late) else math.nan,
            "gain_max_after_7s": float(late.max()) if len(late) else math.nan}


def timeline_shift(k: int, scheme: str, dt: float, reference: list[dict]) -> dict:
    try:
        sc = scenario.load(f"example{k}", overrides(scheme, dt, f"example{k}"))
    except ParameterError as exc:  # the load-time check refuses the step for this example
        return {"same_gaits": False, "max_shift_s": math.nan, "refused": str(exc)}
    s = runner.simulate(sc, "ode", record=False).summary
    got = s["gait_changes"]
    same = s.get("error") is None and [g["a"] for g in got] == [g["a"] for g in reference]
    shift = (max(abs(g["t"] - h["t"]) for g, h in zip(got, reference, strict=True))
             if same else math.nan)
    return {"same_gaits": same, "max_shift_s": shift, "shifts": len(got) - 1}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="docs/timestep.json")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    reference = example1_numbers("explicit", REFERENCE_STEP)
    timelines = {k: runner.simulate(scenario.load(f"example{k}",
                                                  overrides("explicit", 2e-4, f"example{k}")),
                                    "ode", record=False).summary["gait_changes"]
                 for k in (2, 3, 4, 5)}
    sc = scenario.load("example1")
    rows = []
    for scheme, steps in (("explicit", EXPLICIT_STEPS), ("implicit", IMPLICIT_STEPS)):
        for dt in steps:
            numbers = example1_numbers(scheme, dt)
            row = {"scheme": scheme, "dt": dt, "diverged": numbers["error"] is not None}
            for key, value in numbers.items():
                if key != "error":
                    row[f"{key}_error"] = (abs(value / reference[key] - 1.0)
                                           if not row["diverged"] else math.nan)
            row["example1_max_error"] = max(v for k, v in row.items()
                                            if k.endswith("_error") and isinstance(v, float))
            if not row["diverged"]:
                for k, ref in timelines.items():
                    row[f"example{k}"] = timeline_shift(k, scheme, dt, ref)
            rows.append(row)
            print(json.dumps(row), file=sys.stderr)
    bounds = {scheme: params.max_stable_dt(sc.worm, sc.controller, 766.0, scheme)
              for scheme in ("explicit", "implicit")}
    out = {"reference": {"scheme": "explicit", "dt": REFERENCE_STEP, **reference},
           "stability_bound_at_k_766": bounds, "rows": rows,
           "wall_s": round(time.perf_counter() - start, 1)}
    with open(args.out, "w", encoding="utf-8") as handle:
        json.dump(out, handle, indent=1, allow_nan=True)
    print(f"wrote {args.out} in {out['wall_s']} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
