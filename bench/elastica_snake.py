"""PyElastica's continuum snake beside mjworm's planar chain, case by case.

Runs each case of :data:`mjworm.studies.elastica.CASES` (the base case and variants of period,
friction ratios and torque amplitude) on PyElastica 1.0 and on both of mjworm's engines, prints
the comparison table of docs/planar.md and writes it as JSON. Needs PyElastica:
``pip install "mjworm[elastica]"``. About 3 minutes.

    python bench/elastica_snake.py [--out docs/elastica_comparison.json]
"""

from __future__ import annotations

import argparse
import json
import platform

from mjworm.studies import elastica


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="write the rows as JSON here")
    args = parser.parse_args()
    version = elastica.pyelastica_version()
    if version is None:
        raise SystemExit(f"PyElastica is not installed: {elastica.INSTALL}")
    elastica.warm_up_pyelastica()
    backends = ("ode", "mujoco")
    print("| case | PyElastica forward (m/s) | ODE (ratio) | MuJoCo (ratio) | PyElastica "
          "lateral | ODE lateral | MuJoCo lateral |")
    print("|---|---|---|---|---|---|---|")
    rows = elastica.compare(backends=backends, report=print)
    worst = max(abs(row[b]["forward_ratio"] - 1) for row in rows for b in backends)
    engines = max(abs(row["mujoco"]["forward_speed"] / row["ode"]["forward_speed"] - 1)
                  for row in rows)
    print(f"largest forward-speed difference to PyElastica: {100 * worst:.1f} %; "
          f"between the engines: {100 * engines:.2f} %")
    base = rows[0]["pyelastica"]["forward_speed"]
    print("\n| points N | dt (s) | forward speed (m/s) | over PyElastica | wall time (s) |")
    print("|---|---|---|---|---|")
    resolutions = elastica.resolution_rows()
    for row in resolutions:
        print(f"| {row['n']} | {row['dt_s']:g} | {row['forward_speed']:.5f} | "
              f"{row['forward_speed'] / base:.3f} | {row['wall_time_s']:.2f} |")
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            json.dump({"pyelastica_version": version, "python": platform.python_version(),
                       "rows": rows, "resolutions": resolutions}, f, indent=2)
            f.write("\n")


if __name__ == "__main__":
    main()
