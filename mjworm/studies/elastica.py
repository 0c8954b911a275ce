"""PyElastica's continuum snake beside mjworm's planar chain: the same cases on both, for the
comparison table of docs/planar.md and the speed ratios of ``mjworm bench --planar``.

PyElastica (``pip install "mjworm[elastica]"``, version 1.0) is optional: every function that
runs it imports it on the call and says how to install it when it is missing. The case is
PyElastica 1.0.0's ``examples/ContinuumSnakeCase`` (set up here with its public API): a Cosserat
rod of 50 elements, 0.35 m, radius 0.011 L, density 1000, E = 1e6 Pa, shear modulus E / 1.5;
gravity along the plane's normal; the spline muscle torques (6 values, wave length 1 body
length, ramped up over a period); the Froude-number anisotropic friction (``mu = L / (T^2 g
Fr)``, Fr = 0.1, kinetic ``[1, 1.5, 2] mu``, no static friction); its linear damper (2e-3 1/s);
position Verlet at 1e-4 s for 11.01 periods. Both sides report the centre of mass's
displacement over the last 5 full periods divided by their duration, along the rod's initial
direction (``forward_speed``) and across it to the left (``lateral_speed``).
"""

from __future__ import annotations

import contextlib
import io
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mjworm.core.geometry import SPEED_PERIODS, speed_window
from mjworm.core.params import Scenario
from mjworm.sim import scenario as scenarios

#: The rod of the case (PyElastica's example).
LENGTH = 0.35  # m
RADIUS = 0.011 * LENGTH  # m
DENSITY = 1000.0  # kg/m^3
YOUNGS_MODULUS = 1e6  # Pa
POISSON_RATIO = 0.5
GRAVITY = 9.80665  # m/s^2
FROUDE = 0.1
TORQUE_COEFFICIENTS = (3.4e-3, 3.3e-3, 4.2e-3, 2.6e-3, 3.6e-3, 3.5e-3)  # N m
WAVE_LENGTH = 1.0  # body lengths
DAMPING_CONSTANT = 2e-3  # 1/s
PERIODS = 11.01  # the run's length in periods
ELASTICA_DT = 1e-4  # s, the example's step
INSTALL = 'pip install "mjworm[elastica]"  (PyElastica 1.0)'


def froude_mu(period: float) -> float:
    """-, the example's friction coefficient ``L / (T^2 g Fr)`` for the period T (s)."""
    return LENGTH / (period * period * GRAVITY * FROUDE)


@dataclass(frozen=True, kw_only=True)
class SnakeCase:
    """A variant of the case: its period, friction and torque amplitude."""

    name: str
    period: float = 2.0  # s, of the torque wave
    mu_ratio: tuple[float, float, float] = (1.0, 1.5, 2.0)  # -, forward, backward, lateral
    mu: float | None = None  # -, the base coefficient; None: froude_mu(period)
    torque_scale: float = 1.0  # -, factor on the torque amplitudes

    @property
    def coefficients(self) -> tuple[float, float, float]:
        """-, the kinetic coefficients forward, backward and lateral."""
        mu = froude_mu(self.period) if self.mu is None else self.mu
        return tuple(mu * r for r in self.mu_ratio)

    def duration(self, dt: float) -> float:
        """s, the run's length: 11.01 periods, as a whole number of steps of ``dt``."""
        return round(PERIODS * self.period / dt) * dt

    def overrides(self, dt: float) -> list[str]:
        """``--set`` assignments that make tasks/elastica_snake.toml this case."""
        forward, backward, lateral = self.coefficients
        return [f"duration={self.duration(dt)!r}", f"gait.frequency={1.0 / self.period!r}",
                f"ground.mu_forward={forward!r}", f"ground.mu_backward={backward!r}",
                f"ground.mu_lateral={lateral!r}", f"gait.torque_scale={self.torque_scale!r}"]


#: The cases of the comparison: the base case and variants of period, friction, torque.
CASES = (
    SnakeCase(name="base"),
    SnakeCase(name="period 1.5 s", period=1.5),
    SnakeCase(name="period 3 s", period=3.0),
    SnakeCase(name="friction 1 : 2 : 3", mu_ratio=(1.0, 2.0, 3.0), mu=froude_mu(2.0)),
    SnakeCase(name="friction 1 : 1.5 : 4", mu_ratio=(1.0, 1.5, 4.0), mu=froude_mu(2.0)),
    SnakeCase(name="torque x 0.7", torque_scale=0.7),
    SnakeCase(name="torque x 1.4", torque_scale=1.4),
)


def mjworm_scenario(case: SnakeCase, overrides: Sequence[str] = ()) -> Scenario:
    """tasks/elastica_snake.toml as ``case`` (and further overrides)."""
    base = scenarios.load("elastica_snake", list(overrides))
    return scenarios.load("elastica_snake", [*case.overrides(base.integration.dt),
                                             *overrides])


def run_mjworm(case: SnakeCase, backend: str = "ode",
               overrides: Sequence[str] = ()) -> dict[str, Any]:
    """The case on mjworm's chain: its speeds and the wall time of the steps."""
    from mjworm.sim.run import simulate

    result = simulate(mjworm_scenario(case, overrides), backend)
    summary = result.summary
    if result.error:
        raise RuntimeError(f"{case.name} [{backend}]: {result.error}")
    return {"forward_speed": summary["forward_speed"], "lateral_speed": summary["lateral_speed"],
            "wall_time_s": summary["simulation_time_s"], "simulated_time_s": summary["t_end"]}


def pyelastica_version() -> str | None:
    """PyElastica's version, or None when it is not installed."""
    try:
        from importlib.metadata import PackageNotFoundError, version
        return version("pyelastica")
    except PackageNotFoundError:
        return None


def _elastica():
    try:
        import elastica
    except ImportError:
        raise ImportError(f"PyElastica is not installed; {INSTALL}") from None
    return elastica


def run_pyelastica(case: SnakeCase, *, dt: float = ELASTICA_DT) -> dict[str, Any]:
    """The case on PyElastica: its speeds and the wall time of ``integrate``."""
    ea = _elastica()

    class Snake(ea.BaseSystemCollection, ea.Constraints, ea.Forcing, ea.Damping,
                ea.CallBacks, ea.Contact):
        pass

    class CentreOfMass(ea.CallBackBaseClass):
        def __init__(self, every: int, store: list) -> None:
            super().__init__()
            self.every, self.store = every, store

        def make_callback(self, system, time, current_step: int) -> None:
            if current_step % self.every == 0:
                self.store.append((float(time), *system.compute_position_center_of_mass()))

    simulation = Snake()
    normal = np.array([0.0, 1.0, 0.0])
    rod = ea.CosseratRod.straight_rod(
        50, np.zeros(3), np.array([0.0, 0.0, 1.0]), normal, LENGTH, RADIUS, DENSITY,
        youngs_modulus=YOUNGS_MODULUS, shear_modulus=YOUNGS_MODULUS / (POISSON_RATIO + 1.0))
    simulation.append(rod)
    simulation.add_forcing_to(rod).using(ea.GravityForces,
                                         acc_gravity=np.array([0.0, -GRAVITY, 0.0]))
    simulation.add_forcing_to(rod).using(
        ea.MuscleTorques, base_length=LENGTH,
        b_coeff=case.torque_scale * np.array(TORQUE_COEFFICIENTS), period=case.period,
        wave_number=2.0 * math.pi / WAVE_LENGTH, phase_shift=0.0,
        rest_lengths=rod.rest_lengths, ramp_up_time=case.period, direction=normal,
        with_spline=True)
    plane = ea.Plane(plane_origin=np.array([0.0, -RADIUS, 0.0]), plane_normal=normal)
    simulation.append(plane)
    simulation.detect_contact_between(rod, plane).using(
        ea.RodPlaneContactWithAnisotropicFriction, k=1.0, nu=1e-6, slip_velocity_tol=1e-8,
        static_mu_array=np.zeros(3), kinetic_mu_array=np.array(case.coefficients))
    simulation.dampen(rod).using(ea.AnalyticalLinearDamper,
                                 damping_constant=DAMPING_CONSTANT, time_step=dt)
    final_time = PERIODS * case.period
    steps = int(final_time / dt)
    store: list = []
    simulation.collect_diagnostics(rod).using(CentreOfMass,
                                              every=max(1, round(0.01 / (final_time / steps))),
                                              store=store)
    start = rod.position_collection.copy()
    forward = start[:, -1] - start[:, 0]
    forward /= np.linalg.norm(forward)
    left = np.cross(normal, forward)  # the rod's left, seen from above (+y up)
    simulation.finalize()
    stepper = ea.PositionVerlet()
    with contextlib.redirect_stdout(io.StringIO()):  # it prints the final time
        began = time.perf_counter()
        t = ea.integrate(stepper, simulation, final_time, steps, progress_bar=False)
        wall = time.perf_counter() - began
    samples = np.array(store)
    low, high = speed_window(final_time, 1.0 / case.period, SPEED_PERIODS)
    at = np.array([[np.interp(s, samples[:, 0], samples[:, 1 + k]) for k in range(3)]
                   for s in (low, high)])
    shift = at[1] - at[0]
    return {"forward_speed": float(shift @ forward / (high - low)),
            "lateral_speed": float(shift @ left / (high - low)), "wall_time_s": wall,
            "simulated_time_s": float(t), "steps": steps}


def warm_up_pyelastica() -> None:
    """Compile PyElastica's numba kernels (its cache) with a few steps, outside the timings."""
    run_pyelastica(SnakeCase(name="warm-up", period=0.01))


def compare(cases: Sequence[SnakeCase] = CASES, backends: Sequence[str] = ("ode", "mujoco"),
            report=None) -> list[dict[str, Any]]:
    """Each case on PyElastica and on mjworm's engines: one row per case with the speeds,
    the ratios to PyElastica's forward speed and the wall times."""
    rows = []
    for case in cases:
        row: dict[str, Any] = {"case": case.name, "period_s": case.period,
                               "mu": list(case.coefficients), "torque_scale": case.torque_scale,
                               "pyelastica": run_pyelastica(case)}
        for backend in backends:
            row[backend] = run_mjworm(case, backend)
            row[backend]["forward_ratio"] = (row[backend]["forward_speed"]
                                             / row["pyelastica"]["forward_speed"])
        rows.append(row)
        if report is not None:
            report(format_row(row, backends))
    return rows


def format_row(row: dict[str, Any], backends: Sequence[str]) -> str:
    """One line of the comparison table (markdown)."""
    cells = [row["case"], f"{row['pyelastica']['forward_speed']:.5f}"]
    for backend in backends:
        cells.append(f"{row[backend]['forward_speed']:.5f} ({row[backend]['forward_ratio']:.3f})")
    cells.append(f"{row['pyelastica']['lateral_speed']:+.5f}")
    cells.extend(f"{row[b]['lateral_speed']:+.5f}" for b in backends)
    return "| " + " | ".join(cells) + " |"


#: Chains of the resolution study, each with a step below its stability limit that divides
#: the record interval: N points -> dt (s).
RESOLUTIONS = {16: 5e-4, 21: 4e-4, 26: 2.5e-4, 51: 1e-4}


def resolution_rows(backend: str = "ode", case: SnakeCase = CASES[0]) -> list[dict[str, Any]]:
    """The case on chains of several resolutions (:data:`RESOLUTIONS`, the rod's values from
    :func:`mjworm.core.planar_body.rod_chain`): the forward speed and the wall time of each."""
    from mjworm.core.planar_body import rod_chain

    rows = []
    for n, dt in RESOLUTIONS.items():
        worm = rod_chain(n, length=LENGTH, radius=RADIUS, density=DENSITY,
                         youngs_modulus=YOUNGS_MODULUS)
        overrides = [f"worm.{key}={value!r}" if not isinstance(value, str)
                     else f'worm.{key}="{value}"' for key, value in worm.items()]
        overrides.append(f"integration.dt={dt!r}")
        result = run_mjworm(case, backend, overrides)
        rows.append({"n": n, "dt_s": dt, **result})
    return rows
