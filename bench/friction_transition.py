"""The transition on friction of docs/friction.md: its speed over the best fixed gait's, with
and without the slip-aware rules, over mu_backward and the slope, as two heat maps.

    mjworm sweep example2_coulomb --study gaits --backend ode --workers 2 \\
        --out runs/friction_transition --grid "transition.slip_rules=false,true" \\
        --grid "ground.mu_backward=0.75,1,1.5,2,3,5,8" --grid "ramp.slope_deg=10,20,30,45,60"
    python bench/friction_transition.py runs/friction_transition docs/friction_transition.png

70 studies (each: the nine gaits at f_max and the transition, 80 s); a few minutes on 2 cores.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mjworm.viz.friction import plot_transition_map


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dir", type=Path, help="the folder of mjworm sweep --study gaits")
    parser.add_argument("out", type=Path, help="the PNG to write")
    args = parser.parse_args()
    print(plot_transition_map(args.sweep_dir / "sweep.csv", args.out))


if __name__ == "__main__":
    main()
