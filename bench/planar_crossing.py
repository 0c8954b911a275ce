"""The transition across the ramp against the best fixed gait (issue 30, docs/transition.md):
``mjworm gaits`` on planar_crossing and on variants of its heading, slopes and lateral
friction, each gait at its f_max with the same heading control, along the course, 80 s per
run, the speed over the last 20 s.

    python bench/planar_crossing.py [--backend ode] [--out runs/planar_crossing.json]

Prints, per case and slope, the best fixed gait, the transition's final gait and the ratio of
their speeds, and whether the transition ended in a gait that holds. About a minute per case
and slope on this machine (2 cores), with the ODE engine.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from mjworm.errors import SimulationDiverged
from mjworm.sim.scenario import load
from mjworm.studies import gaits as study

#: (label, overrides of planar_crossing)
CASES = (
    ("planar_crossing", ()),
    ("heading 30 deg", ("worm.heading_deg=30",)),
    ("heading 60 deg", ("worm.heading_deg=60",)),
    # at the scenario's dt a fixed gait's gain passes the explicit step's limit at 45 deg
    ("mu_lateral 1, dt 2.5e-5", ("ground.mu_lateral=1.0", "integration.dt=2.5e-5")),
    ("slopes 20 -> 35 deg", ("ramp.slope_deg=20",
                             "ramp.changes=[{at_mean_distance = 10.0, slope_deg = 35.0}]")),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="ode", choices=("ode", "mujoco"))
    parser.add_argument("--out", type=Path, help="a JSON file for the rows")
    args = parser.parse_args()
    rows = []
    for label, overrides in CASES:
        sc = load("planar_crossing", list(overrides))
        try:
            slopes = study.study(sc, args.backend).slopes
        except SimulationDiverged as exc:  # a gait of the batch, or the transition, diverged
            print(f"{label:<22} diverged: {exc}", flush=True)
            rows.append({"case": label, "error": str(exc)})
            continue
        for result in slopes:
            best = study.best_row(result.rows)
            moving = result.transition
            ratio = moving["speed"] / best["speed"] if best else float("nan")
            row = {"case": label, "slope_deg": result.slope_deg,
                   "best_a": best["a"] if best else None,
                   "best_speed": best["speed"] if best else None,
                   "transition_a": moving["a"], "transition_speed": moving["speed"],
                   "ratio": ratio, "transition_holds": moving["holds"],
                   "sliding_gaits": [r["a"] for r in result.rows if not r["holds"]]}
            rows.append(row)
            print(f"{label:<22} {result.slope_deg:4.0f} deg: best a = {row['best_a']} "
                  f"{row['best_speed']:.3f} m/s, transition a = {moving['a']} "
                  f"{moving['speed']:.3f} m/s, {ratio:.2f} x, holds {moving['holds']}, "
                  f"sliding back: {row['sliding_gaits']}", flush=True)
    if args.out:
        args.out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
