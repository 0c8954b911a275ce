"""The friction study of docs/friction.md: mean speed and backward slip of Example 1 on Coulomb
friction against mu_backward and the slope (mu_forward = 0.1), as a heat map.

    mjworm sweep example1_coulomb --backend ode --workers 2 --out runs/friction_study \\
        --grid "ground.mu_backward=0.5,1,2,4,8,16" --grid "ramp.slope_deg=5,10,20,30"
    python bench/friction_study.py runs/friction_study docs/friction_study.png

24 runs of 40 s; about 2 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mjworm.sim import scenario
from mjworm.viz.friction import plot_friction_map


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dir", type=Path, help="the folder of mjworm sweep")
    parser.add_argument("out", type=Path, help="the PNG to write")
    parser.add_argument("--scenario", default="example1_coulomb",
                        help="the swept scenario (for N, a and mu_forward)")
    args = parser.parse_args()
    sc = scenario.load(args.scenario)
    path = plot_friction_map(args.sweep_dir / "sweep.csv", args.out, n=sc.worm.n, a=sc.gait.a,
                             mu_forward=sc.ground.mu_forward)
    print(path)


if __name__ == "__main__":
    main()
