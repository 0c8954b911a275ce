"""A 1000 s run of Example 1: wall time, peak memory against a 100 s run, backward motion.

Each duration runs in a fresh process so that peak RSS compares like with like::

    .venv/bin/python bench/long_run.py            # 100 s and 1000 s, ODE backend
    .venv/bin/python bench/long_run.py --backend mujoco --durations 1000
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time


def one(duration: float, backend: str) -> dict:
    """Run Example 1 for ``duration`` s in this process, streaming to a temporary folder."""
    import numpy as np

    from mjworm.sim import run as runner
    from mjworm.sim import scenario

    sc = scenario.load("example1", [f"duration={duration}"])
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        result = runner.simulate(sc, backend, stream_dir=f"{folder}/stream")
        wall = time.perf_counter() - start
        x, v = result.trajectory["x"], result.trajectory["v"]
        return {
            "duration_s": duration, "backend": backend, "wall_s": round(wall, 2),
            "error": result.error, "samples": len(result.trajectory["t"]),
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "finite": bool(all(np.isfinite(a).all() for a in result.trajectory.values())),
            "max_backward_step_m": float(max(0.0, -np.diff(x, axis=0).min())),
            "min_velocity": float(v.min()),
            "head_distance_m": result.summary["head_distance"],
            "gain_range_after_7s": [float(result.trajectory["gain"][result.trajectory["t"] > 7]
                                          .min()), result.summary["gain_max"]],
        }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="ode")
    parser.add_argument("--durations", type=float, nargs="+", default=[100.0, 1000.0])
    parser.add_argument("--one", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one is not None:
        print(json.dumps(one(args.one, args.backend)))
        return
    for duration in args.durations:
        done = subprocess.run([sys.executable, __file__, "--one", str(duration),
                               "--backend", args.backend], capture_output=True, text=True,
                              check=True)
        print(done.stdout.strip())


if __name__ == "__main__":
    main()
