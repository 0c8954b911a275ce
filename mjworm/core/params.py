"""Parameter dataclasses of the worm model, its controller, gait, ramp and transition.

Defaults are the paper's Table 4 (Kraeml & Behn). Every dataclass is frozen and keyword-only,
and validates itself on construction: a bad value raises :class:`ParameterError`, whose message
names the field and the value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

from mjworm.errors import ParameterError, short_repr

GRAVITY = 9.806  # m/s^2, the paper's value of g

#: Frequency value meaning "use f_max(a) of eq. 12".
FREQUENCY_MAX = "max"


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _key(owner: str, name: str) -> str:
    return f"{owner}.{name}" if owner else name


def _check_number(owner: str, name: str, value: object) -> float:
    if not _is_number(value):
        raise ParameterError(_key(owner, name), value, "must be a number")
    try:
        number = float(value)
    except OverflowError:
        raise ParameterError(_key(owner, name), value, "is too large") from None
    if not math.isfinite(number):
        raise ParameterError(_key(owner, name), value, "must be finite")
    return number


def _check_positive(owner: str, name: str, value: object) -> None:
    if _check_number(owner, name, value) <= 0:
        raise ParameterError(_key(owner, name), value, "must be > 0")


def _check_nonnegative(owner: str, name: str, value: object) -> None:
    if _check_number(owner, name, value) < 0:
        raise ParameterError(_key(owner, name), value, "must be >= 0")


def _check_int(owner: str, name: str, value: object, minimum: int,
               maximum: int | None = None) -> None:
    if not isinstance(value, int) or isinstance(value, bool):
        raise ParameterError(_key(owner, name), value, "must be an integer")
    if value < minimum:
        raise ParameterError(_key(owner, name), value, f"must be >= {minimum}")
    if maximum is not None and value > maximum:
        raise ParameterError(_key(owner, name), value, f"must be <= {maximum}")


Body = Literal["line", "planar"]
#: The bodies: the paper's chain on the ramp's line, or a chain in the ramp's plane that bends.
BODIES = ("line", "planar")

#: Largest number of mass points accepted (a sanity limit; the paper uses 3 to 10).
MAX_POINTS = 1000


@dataclass(frozen=True, kw_only=True)
class WormParams:
    """The chain of mass points and its spring-damper links (Table 4)."""

    n: int = 10  # number of mass points, >= 2
    mass: float = 1.0  # kg, every mass point
    stiffness: float = 10.0  # N/m, spring constant c of every link
    damping: float = 5.0  # kg/s (N s/m), damping constant d of every link
    rest_length: float = 1.0  # m, detensioned spring length l0
    body: Body = "line"  # "line" (the paper's, on the ramp's line) or "planar" (in its plane)
    bending_stiffness: float = 0.0  # N m/rad, rotational spring of each bending joint (planar)
    bending_damping: float = 0.0  # N m s/rad, rotational damper of each bending joint (planar)

    def __post_init__(self) -> None:
        _check_int("worm", "n", self.n, 2, MAX_POINTS)
        for name in ("mass", "stiffness", "damping", "rest_length"):
            _check_positive("worm", name, getattr(self, name))
        if self.body not in BODIES:
            raise ParameterError("worm.body", self.body, 'must be "line" or "planar"')
        for name in ("bending_stiffness", "bending_damping"):  # the line refuses them
            _check_nonnegative("worm", name, getattr(self, name))
        if self.n < BODY_MIN_POINTS.get(self.body, 2):
            raise ParameterError("worm.n", self.n,
                                 f"a {self.body} body needs at least "
                                 f"{BODY_MIN_POINTS[self.body]} points")

    @property
    def links(self) -> int:
        """Number of links, N - 1."""
        return self.n - 1


@dataclass(frozen=True, kw_only=True)
class ControllerParams:
    """The adaptive lambda-tracking controller of eq. 5 (Table 4)."""

    lam: float = 0.05  # m, radius lambda of the tolerated tube around ||e|| = 0
    kappa: float = 1.0  # s, weight of the error velocity in u = k (e + kappa e')
    t_d: float = 2.0  # s, hold time inside the tube before k decays
    gamma: float = 500.0  # gain adaptation rate (N/m per s per m^2, as printed)
    sigma: float = 0.2  # 1/s, decay rate of k inside the tube
    k0: float = 10.0  # N/m, initial gain k(0)
    enabled: bool = True  # false: u = 0 throughout (a passive worm, to test the ground alone)

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ParameterError("controller.enabled", self.enabled, "must be true or false")
        for name in ("lam", "t_d"):
            _check_nonnegative("controller", name, getattr(self, name))
        for name in ("kappa", "gamma", "sigma", "k0"):
            _check_positive("controller", name, getattr(self, name))


Direction = Literal["l", "r"]
Reference = Literal["wave", "sinusoid", "serpenoid", "muscle_torque"]
#: The references of the line body (eq. 7, eq. 6) and the planar body's gaits: the rest-move
#: wave along the body (rectilinear), a travelling wave of bending angles (lateral undulation,
#: tracked by the controller) and PyElastica's spline-shaped muscle torques (open loop).
REFERENCES = ("wave", "sinusoid", "serpenoid", "muscle_torque")
PLANAR_REFERENCES = ("wave", "serpenoid", "muscle_torque")


@dataclass(frozen=True, kw_only=True)
class GaitParams:
    """The reference gait: resting set A0, wave direction, amplitude and frequency.

    ``start`` is A0, the resting mass points of the first interval; it must be ``a``
    consecutive indices modulo N (checked against the worm in :class:`mjworm.core.gait.Gait`).
    ``reference = "sinusoid"`` selects the paper's eq. 6 instead of the rest-move wave (eq. 7):
    link j follows ``l0 (1 + epsilon sin(2 pi f t + (j-1) pi/2))``; ``a``, ``start`` and
    ``direction`` are then unused.
    """

    a: int = 1  # number of resting mass points (active spikes) per interval
    start: tuple[int, ...] = (1,)  # A0, resting mass points in the first interval
    direction: Direction = "r"  # "r": the rest wave runs towards the head, "l": to the tail
    epsilon: float = 0.4  # relative stroke: a moving point advances epsilon*l0 per interval
    frequency: float | str = FREQUENCY_MAX  # Hz, frequency f of the A(t) sequence, or "max"
    reference: Reference = "wave"  # "wave" (eq. 7), "sinusoid" (eq. 6); planar: see REFERENCES
    # the planar body's bending gaits (docs/planar.md)
    wave_length: float = 1.0  # body lengths, of the travelling bending wave (serpenoid, torque)
    bending_amplitude: float = 0.5  # rad, amplitude of each joint's serpenoid angle
    bending_offset: float = 0.0  # rad, added to every joint's reference angle: steers (> 0 left)
    torque_coefficients: tuple[float, ...] = ()  # N m, the muscle-torque spline's control values
    torque_scale: float = 1.0  # -, factor on the muscle-torque amplitudes
    ramp_up_periods: float = 1.0  # periods over which the torques / the serpenoid ramp up

    def __post_init__(self) -> None:
        _check_int("gait", "a", self.a, 1)
        if isinstance(self.start, list):
            object.__setattr__(self, "start", tuple(self.start))
        if not isinstance(self.start, tuple) or not all(
            isinstance(i, int) and not isinstance(i, bool) for i in self.start
        ):
            raise ParameterError("gait.start", self.start, "must be a list of integers")
        if len(self.start) != self.a:
            raise ParameterError(
                "gait.start", list(self.start), f"must hold a = {self.a} mass points"
            )
        if self.direction not in ("l", "r"):
            raise ParameterError("gait.direction", self.direction, 'must be "l" or "r"')
        eps = _check_number("gait", "epsilon", self.epsilon)
        if not 0.0 < eps < 1.0:
            raise ParameterError("gait.epsilon", self.epsilon, "must lie in (0, 1)")
        if isinstance(self.frequency, str):
            if self.frequency != FREQUENCY_MAX:
                raise ParameterError(
                    "gait.frequency", self.frequency, 'must be a number in Hz or "max"'
                )
        else:
            _check_positive("gait", "frequency", self.frequency)
        if self.reference not in REFERENCES:
            raise ParameterError(
                "gait.reference", self.reference,
                "must be one of " + ", ".join(f'"{r}"' for r in REFERENCES)
            )
        _check_positive("gait", "wave_length", self.wave_length)
        _check_nonnegative("gait", "bending_amplitude", self.bending_amplitude)
        if _check_number("gait", "bending_offset", self.bending_offset) ** 2 >= math.pi ** 2:
            raise ParameterError("gait.bending_offset", self.bending_offset,
                                 "must lie in (-pi, pi) rad")
        if isinstance(self.torque_coefficients, list):
            object.__setattr__(self, "torque_coefficients", tuple(self.torque_coefficients))
        if not isinstance(self.torque_coefficients, tuple):
            raise ParameterError("gait.torque_coefficients", self.torque_coefficients,
                                 "must be a list of numbers (N m)")
        for value in self.torque_coefficients:
            _check_number("gait", "torque_coefficients", value)
        if self.reference == "muscle_torque" and len(self.torque_coefficients) < 4:
            raise ParameterError("gait.torque_coefficients", list(self.torque_coefficients),
                                 "the cubic muscle-torque spline needs at least 4 values")
        _check_nonnegative("gait", "torque_scale", self.torque_scale)
        _check_positive("gait", "ramp_up_periods", self.ramp_up_periods)


@dataclass(frozen=True, kw_only=True)
class SlopeChange:
    """A change of slope once the worm's mean position has advanced a given distance."""

    at_mean_distance: float  # m, advance of the mean position since the start
    slope_deg: float  # deg, slope from then on

    def __post_init__(self) -> None:
        _check_nonnegative("ramp.changes", "at_mean_distance", self.at_mean_distance)
        _check_slope("ramp.changes.slope_deg", self.slope_deg)


def _check_slope(key: str, value: object) -> None:
    owner, name = key.rsplit(".", 1)
    if not -90.0 < _check_number(owner, name, value) < 90.0:
        raise ParameterError(key, value, "must lie in (-90, 90) degrees")


@dataclass(frozen=True, kw_only=True)
class RampParams:
    """The ramp: its slope, and slope changes by mean distance (Examples 3-5)."""

    slope_deg: float = 30.0  # deg, slope alpha at the start; positive is uphill
    changes: tuple[SlopeChange, ...] = ()  # in order of at_mean_distance
    gravity: float = GRAVITY  # m/s^2

    def __post_init__(self) -> None:
        _check_slope("ramp.slope_deg", self.slope_deg)
        _check_positive("ramp", "gravity", self.gravity)
        changes = tuple(
            c if isinstance(c, SlopeChange) else SlopeChange(**c) for c in self.changes
        )
        object.__setattr__(self, "changes", changes)
        distances = [c.at_mean_distance for c in changes]
        if distances != sorted(distances):
            raise ParameterError(
                "ramp.changes", distances, "must be in increasing order of at_mean_distance"
            )


LoadMeasure = Literal["peak", "mean"]


@dataclass(frozen=True, kw_only=True)
class TransitionParams:
    """Frequency control and gear shifting of section 4 (DESIGN.md section 1).

    ``gaits`` lists the allowed numbers of resting points a; empty means all of 1..N-1.
    ``gait_table`` gives the gait (A0, direction) used for each a; empty means the paper's
    Tables 1-3 for N = 4, 7, 10, and :func:`mjworm.core.gait.default_gait` for other N.
    """

    enabled: bool = False
    gaits: tuple[int, ...] = ()  # allowed a; () = all of 1..N-1
    gait_table: tuple[tuple[int, tuple[int, ...], str], ...] = ()  # (a, A0, direction)
    weight_spike: float = 1.0  # w_Fz of eq. 10
    weight_actuator: float = 1.0  # w_u of eq. 10
    gain_spike: float = 0.02  # 1/N, k_p,Fz of eq. 10
    gain_actuator: float = 0.02  # 1/N, k_p,u of eq. 10
    spike_force_max: float = 100.0  # N, F_Z,max
    actuator_force_max: float = 90.0  # N, u_max
    safety_factor: float = 1.0  # s: set points are s*F_Z,max and s*u_max
    actuator_limit: float | None = None  # fraction of u_max the actuators saturate at (Ex. 4)
    load_measure: LoadMeasure = "peak"  # u_act from the interval "peak" |u_j| or "mean" u_j
    frequency_floor: float = 0.01  # Hz, lowest frequency, so that a period always ends
    # On a Coulomb ground (ground.model = "coulomb") the gears follow slip (mjworm.core.slip,
    # docs/transition.md); on the spikes these five settings change nothing.
    slip_rules: bool = True  # the slip-aware gear choice on a Coulomb ground
    hold_margin: float = 1.25  # -, factor on the quasi-static load of the holding condition
    speed_margin: float = 0.05  # -, share by which a neighbour gait must be measured faster
    settle_periods: int = 1  # periods in a new gait before its speed is measured
    explore_efficiency: float = 0.9  # -, share of its eq. 13 speed a gait must reach before
    # a faster one is explored

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ParameterError("transition.enabled", self.enabled, "must be true or false")
        gaits = tuple(self.gaits)
        for a in gaits:
            if not isinstance(a, int) or isinstance(a, bool) or a < 1:
                raise ParameterError("transition.gaits", list(gaits), "must be integers >= 1")
        if len(set(gaits)) != len(gaits):
            raise ParameterError("transition.gaits", list(gaits), "must not repeat an entry")
        object.__setattr__(self, "gaits", tuple(sorted(gaits)))
        table = []
        for i, entry in enumerate(self.gait_table):
            where = f"transition.gait_table[{i}]"
            try:
                if isinstance(entry, dict):
                    entry = (entry["a"], entry["start"], entry["direction"])
                a, start, direction = entry
                start = tuple(start)
            except (KeyError, TypeError, ValueError):
                raise ParameterError(where, entry, "entries need a, start and direction"
                                     ) from None
            try:
                GaitParams(a=a, start=start, direction=direction)
            except ParameterError as exc:
                raise ParameterError(f"{where}.{exc.key.rsplit('.', 1)[-1]}", exc.value,
                                     exc.reason) from None
            earlier = [k for k, (a_k, _, _) in enumerate(table) if a_k == a]
            if earlier:
                raise ParameterError(f"{where}.a", a, f"repeats transition.gait_table"
                                     f"[{earlier[0]}]: give one gait per a")
            table.append((a, start, direction))
        object.__setattr__(self, "gait_table", tuple(table))
        for name in ("weight_spike", "weight_actuator", "gain_spike", "gain_actuator"):
            _check_nonnegative("transition", name, getattr(self, name))
        if self.weight_spike + self.weight_actuator <= 0:
            raise ParameterError(
                "transition.weight_spike", self.weight_spike, "weights must not both be 0"
            )
        for name in ("spike_force_max", "actuator_force_max", "safety_factor", "frequency_floor"):
            _check_positive("transition", name, getattr(self, name))
        if self.actuator_limit is not None:
            _check_positive("transition", "actuator_limit", self.actuator_limit)
        if not isinstance(self.slip_rules, bool):
            raise ParameterError("transition.slip_rules", self.slip_rules,
                                 "must be true or false")
        _check_number("transition", "hold_margin", self.hold_margin)
        if not self.hold_margin >= 1:
            raise ParameterError("transition.hold_margin", self.hold_margin,
                                 "must be >= 1: the holding condition is necessary, a margin "
                                 "below 1 would jump into gaits that slip")
        _check_nonnegative("transition", "speed_margin", self.speed_margin)
        _check_int("transition", "settle_periods", self.settle_periods, 0)
        _check_nonnegative("transition", "explore_efficiency", self.explore_efficiency)
        if self.load_measure not in ("peak", "mean"):
            raise ParameterError(
                "transition.load_measure", self.load_measure, 'must be "peak" or "mean"'
            )

    @property
    def spike_force_set(self) -> float:
        """N, set point F_Z,set = s F_Z,max."""
        return self.safety_factor * self.spike_force_max

    @property
    def actuator_force_set(self) -> float:
        """N, set point u_set = s u_max."""
        return self.safety_factor * self.actuator_force_max

    @property
    def actuator_saturation(self) -> float:
        """N, the largest |u| the actuators can give (inf when unlimited)."""
        if self.actuator_limit is None:
            return math.inf
        return self.actuator_limit * self.actuator_force_max


SpikeMode = Literal["exact", "ratchet"]


@dataclass(frozen=True, kw_only=True)
class SpikeParams:
    """How the MuJoCo backend realises the ideal spikes (the ODE backend is always exact)."""

    mode: SpikeMode = "exact"  # "exact" complementarity, or "ratchet" joint limits

    def __post_init__(self) -> None:
        if self.mode not in ("exact", "ratchet"):
            raise ParameterError("spikes.mode", self.mode, 'must be "exact" or "ratchet"')


GroundModel = Literal["spikes", "coulomb"]
GroundSolver = Literal["exact", "contact"]
FrictionSet = Literal["ellipse", "box", "directional"]
FRICTION_SETS = ("ellipse", "box", "directional")


def _check_coefficient(name: str, value: object, infinite: bool) -> float:
    key = f"ground.{name}"
    if not _is_number(value):
        raise ParameterError(key, value, "must be a number")
    number = float(value)
    if math.isnan(number):
        raise ParameterError(key, value, "must be a number, not NaN")
    if number < 0:
        raise ParameterError(key, value, "must be >= 0")
    if math.isinf(number) and not infinite:
        raise ParameterError(key, value, "must be finite (only the backward coefficients may "
                                         "be inf)")
    return number


@dataclass(frozen=True, kw_only=True)
class GroundParams:
    """The ground under every mass: ideal spikes (eq. 2-3) or anisotropic Coulomb friction.

    ``model = "coulomb"``: kinetic friction ``mu_forward`` opposes motion uphill (v > 0),
    ``mu_backward`` motion downhill, with normal force ``m g cos(alpha)``; a mass at rest stays
    while the force holding it is within ``mu_static_forward`` / ``mu_static_backward`` times
    that normal force (default: the kinetic ones). ``mu_backward = inf`` forbids backward
    motion; ``mu_forward = 0, mu_backward = inf`` are the spikes (:mod:`mjworm.core.ground`).
    ``solver = "contact"`` lets MuJoCo's own contacts make the friction (symmetric only); the
    ODE backend always solves the exact law.

    A planar body (``worm.body = "planar"``) also slides across its axis, against
    ``mu_lateral`` (static ``mu_static_lateral``); ``friction_set`` says how the along and
    across parts combine (:mod:`mjworm.core.planar_ground`): ``"ellipse"`` (one Coulomb law
    of maximum dissipation whose set is two half-ellipses), ``"box"`` (each part its own 1D
    law) or ``"directional"`` (each coefficient weighs the slip direction's cosine along its
    axis: the slithering-snake law of Hu et al. and PyElastica's anisotropic plane).
    """

    model: GroundModel = "spikes"  # "spikes" (the paper) or "coulomb"
    mu_forward: float = 0.0  # -, kinetic coefficient for motion uphill/forward
    mu_backward: float = math.inf  # -, kinetic coefficient for motion downhill/back
    mu_static_forward: float | None = None  # -, static limit pushed forward (None: kinetic)
    mu_static_backward: float | None = None  # -, static limit pushed back (None: kinetic)
    solver: GroundSolver = "exact"  # MuJoCo: "exact" law via qfrc_applied, or "contact"
    mu_lateral: float | None = None  # -, kinetic coefficient across the body (planar only)
    mu_static_lateral: float | None = None  # -, static limit across the body (None: kinetic)
    friction_set: FrictionSet = "ellipse"  # planar: "ellipse", "box" or "directional"

    def __post_init__(self) -> None:
        if self.friction_set not in FRICTION_SETS:
            raise ParameterError("ground.friction_set", self.friction_set,
                                 'must be "ellipse", "box" or "directional"')
        if self.mu_lateral is not None:
            lateral = _check_coefficient("mu_lateral", self.mu_lateral, False)
            if self.mu_static_lateral is not None and _check_coefficient(
                    "mu_static_lateral", self.mu_static_lateral, False) < lateral:
                raise ParameterError("ground.mu_static_lateral", self.mu_static_lateral,
                                     f"must be >= the kinetic coefficient {lateral:g}")
        elif self.mu_static_lateral is not None:
            raise ParameterError("ground.mu_static_lateral", self.mu_static_lateral,
                                 "needs ground.mu_lateral")
        if self.model not in ("spikes", "coulomb"):
            raise ParameterError("ground.model", self.model, 'must be "spikes" or "coulomb"')
        if self.solver not in ("exact", "contact"):
            raise ParameterError("ground.solver", self.solver, 'must be "exact" or "contact"')
        forward = _check_coefficient("mu_forward", self.mu_forward, False)
        backward = _check_coefficient("mu_backward", self.mu_backward, True)
        for name, kinetic, infinite in (("mu_static_forward", forward, False),
                                        ("mu_static_backward", backward, True)):
            value = getattr(self, name)
            if value is not None and _check_coefficient(name, value, infinite) < kinetic:
                raise ParameterError(f"ground.{name}", value,
                                     f"must be >= the kinetic coefficient {kinetic:g}")
        if self.model == "spikes":
            if self.solver != "exact":
                raise ParameterError("ground.solver", self.solver,
                                     'is for ground.model = "coulomb"; the spikes in MuJoCo are '
                                     "set by spikes.mode")
            default = GroundParams.__dataclass_fields__
            for name in ("mu_forward", "mu_backward", "mu_static_forward",
                         "mu_static_backward"):  # the lateral ones: a planar body's on spikes
                if getattr(self, name) != default[name].default:
                    raise ParameterError(f"ground.{name}", getattr(self, name),
                                         'is used only with ground.model = "coulomb"')
        if self.solver == "contact" and (forward != backward
                                         or self.static_forward != forward
                                         or self.static_backward != backward):
            raise ParameterError(
                "ground.solver", self.solver,
                "MuJoCo's friction cone is symmetric along an axis, with one coefficient for "
                "sliding and sticking: it needs mu_forward == mu_backward (and static == "
                f"kinetic), got mu_forward = {forward:g}, mu_backward = {backward:g}")
        if self.solver == "contact" and math.isinf(backward):
            raise ParameterError("ground.mu_backward", self.mu_backward,
                                 'must be finite with ground.solver = "contact"')

    @property
    def static_forward(self) -> float:
        """-, the static coefficient pushed forward (the kinetic one if not given)."""
        return self.mu_forward if self.mu_static_forward is None else self.mu_static_forward

    @property
    def static_backward(self) -> float:
        """-, the static coefficient pushed backward (the kinetic one if not given)."""
        return self.mu_backward if self.mu_static_backward is None else self.mu_static_backward

    @property
    def static_lateral(self) -> float | None:
        """-, the static coefficient across the body (the kinetic one if not given)."""
        return self.mu_lateral if self.mu_static_lateral is None else self.mu_static_lateral


IntegrationScheme = Literal["explicit", "implicit"]
#: The time-stepping schemes: all link forces from the start of the step (semi-implicit
#: Euler), or their velocity terms (dampers and the controller's k kappa) implicit.
SCHEMES = ("explicit", "implicit")
#: the most steps between two record samples (record_dt / dt), far beyond any run
MAX_RECORD_STEPS = 1e15
#: Where in the step the implicit scheme takes the link forces' velocity terms: at
#: ``v + theta (v+ - v)``; 1/2 is the trapezoidal rule (second order; at dt = 1e-3 s it keeps
#: the Examples' gait timelines, which the end of the step, theta = 1, does not).
IMPLICIT_THETA = 0.5


@dataclass(frozen=True, kw_only=True)
class IntegrationParams:
    """Time stepping and recording.

    ``scheme = "explicit"`` takes every force from the start of the step; ``"implicit"`` takes
    the link forces' velocity terms (dampers ``d`` and the controller's ``k kappa``) at the
    velocity ``v + theta (v+ - v)`` (:data:`IMPLICIT_THETA` = 1/2, the trapezoidal rule),
    with the ground solved exactly inside the step (:mod:`mjworm.core.implicit`); it is
    stable and accurate at far larger steps.
    """

    dt: float = 1e-3  # s, physics step (the explicit scheme needs about 2e-4 s)
    record_dt: float = 0.01  # s, sampling interval of trajectory.npz
    scheme: IntegrationScheme = "implicit"  # "implicit" or "explicit" link damping

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            raise ParameterError("integration.scheme", self.scheme,
                                 'must be "explicit" or "implicit"')
        _check_positive("integration", "dt", self.dt)
        _check_positive("integration", "record_dt", self.record_dt)
        if self.record_dt < self.dt:
            raise ParameterError(
                "integration.record_dt", self.record_dt, f"must be >= dt = {self.dt}"
            )
        ratio = self.record_dt / self.dt  # samples fall on steps: never round it silently
        if not ratio < MAX_RECORD_STEPS:
            raise ParameterError(
                "integration.record_dt", self.record_dt,
                f"must be at most {MAX_RECORD_STEPS:.0e} steps of integration.dt = {self.dt:g} s")
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            below, above = math.floor(ratio) * self.dt, math.ceil(ratio) * self.dt
            raise ParameterError(
                "integration.record_dt", self.record_dt,
                f"must be a multiple of integration.dt = {self.dt:g} s, "
                f"e.g. {below:.6g} or {above:.6g}")

    @property
    def record_every(self) -> int:
        """Steps between two record samples: record_dt / dt (a whole number, checked)."""
        return max(1, round(self.record_dt / self.dt))


def chain_eigenvalue_max(n: int) -> float:
    """Largest eigenvalue of the Laplacian of a free chain of n points: 4 sin^2(pi (n-1) / 2n)."""
    return 4.0 * math.sin(math.pi * (n - 1) / (2 * n)) ** 2


def max_stable_dt(worm: WormParams, controller: ControllerParams, gain: float,
                  scheme: str = "explicit") -> float:
    """s, the largest step of ``scheme`` that is stable at controller gain ``gain``.

    Linearised, ``u = k (e + kappa e')`` makes every link a spring ``c + k`` and a damper
    ``d + k kappa``. A mode of the chain then has ``w^2 = lam_i (c + k) / m`` and damping rate
    ``b = lam_i (d + k kappa) / m``, with ``lam_i`` an eigenvalue of the chain's Laplacian,
    at most :func:`chain_eigenvalue_max` (masses held by their spikes only lower it: Cauchy
    interlacing).

    Explicit: both backends take the forces, and the controller's ``u``, from the state at the
    start of a step and update v, then x (semi-implicit Euler). One step maps (x, v) by
    ``[[1 - h^2 w^2, h (1 - h b)], [-h w^2, 1 - h b]]``, whose eigenvalues lie inside the unit
    circle if and only if ``h b + h^2 w^2 / 2 < 2``, i.e. ``h < 4 / (b + sqrt(b^2 + 4 w^2))``
    for the top mode. In Example 1 the damper ``k kappa`` is 700-800 N s/m on 1 kg masses: at
    k = 766 N/m this gives 6.6e-4 s (measured: dt = 6.5e-4 s runs, 7e-4 s diverges).

    Implicit: the damping is taken at ``v + theta (v+ - v)``, so
    ``(1 + theta h b) v+ = (1 - (1 - theta) h b) v - h w^2 x``. With
    ``s = 1 / (1 + theta h b)`` the map has determinant ``s (1 - (1 - theta) h b)`` and trace
    ``1 - s h^2 w^2 + s (1 - (1 - theta) h b)``; by Jury's test it is stable if and only if
    ``h^2 w^2 < 4 + 2 (2 theta - 1) h b``, i.e. ``h < ((2 theta - 1) b + sqrt((2 theta - 1)^2
    b^2 + 4 w^2)) / w^2``: for the trapezoidal rule ``h < 2 / w``, the springs' own limit
    (0.036 s in Example 1: the accuracy, not the stability, sets its step). Saturated
    actuators only make either step more stable.
    """
    top = chain_eigenvalue_max(worm.n) / worm.mass
    rate = top * (worm.damping + gain * controller.kappa)
    omega2 = top * (worm.stiffness + gain)
    if scheme == "implicit":
        lead = (2.0 * IMPLICIT_THETA - 1.0) * rate
        return (lead + math.sqrt(lead * lead + 4.0 * omega2)) / omega2
    return 4.0 / (rate + math.sqrt(rate * rate + 4.0 * omega2))


def max_stable_gain(worm: WormParams, controller: ControllerParams, dt: float,
                    scheme: str = "explicit") -> float:
    """N/m, the largest gain k at which the step ``dt`` is stable (inverse of max_stable_dt).

    Both conditions are linear in k. The implicit one is ``h^2 lam (c + k) / m < 4 +
    2 (2 theta - 1) h lam (d + k kappa) / m``; where it holds for every k the result is inf.
    """
    top = chain_eigenvalue_max(worm.n) / worm.mass
    if scheme == "implicit":
        weight = 2.0 * (2.0 * IMPLICIT_THETA - 1.0) * dt * top
        slope = dt * dt * top - weight * controller.kappa  # per N/m of gain
        budget = 4.0 + weight * worm.damping - dt * dt * top * worm.stiffness
        return math.inf if slope <= 0.0 else budget / slope
    # h b + h^2 w^2 / 2 < 2 is linear in k
    budget = 2.0 / (dt * top) - worm.damping - dt * worm.stiffness / 2.0
    return budget / (controller.kappa + dt / 2.0)


#: Fraction of ``N m g sin(alpha) / lambda`` taken as the gain a run reaches (see expected_gain).
GAIN_ESTIMATE_FACTOR = 0.6


def expected_gain(scenario: Scenario) -> float:
    """N/m, a conservative estimate of the largest gain the adaptive controller reaches.

    The gain rises until ``||e||`` stays near lambda, while the links carry forces of the
    order of the worm's weight along the slope, ``N m g sin(alpha)``; so k is of the order of
    ``N m g |sin(alpha)| / lambda`` on the steepest slope of the run. Measured peak gains are
    0.6-0.85 of it for N = 4-10 on 30-60 deg slopes, so this returns 0.6 of it (at least k0):
    a step rejected by it is unstable in those cases. On shallow slopes the gain can exceed
    the estimate; the run then checks its actual gain (``mjworm.sim.run.run_loop``).
    """
    worm, controller, ramp = scenario.worm, scenario.controller, scenario.ramp
    slopes = [ramp.slope_deg] + [c.slope_deg for c in ramp.changes]
    sine = max(abs(math.sin(math.radians(s))) for s in slopes)
    if controller.lam <= 0:
        return controller.k0
    weight = worm.n * worm.mass * ramp.gravity * sine
    return max(controller.k0, GAIN_ESTIMATE_FACTOR * weight / controller.lam)


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A whole run: every parameter group, a name and a duration."""

    name: str = "scenario"
    description: str = ""
    duration: float = 40.0  # s
    worm: WormParams = field(default_factory=WormParams)
    controller: ControllerParams = field(default_factory=ControllerParams)
    gait: GaitParams = field(default_factory=GaitParams)
    ramp: RampParams = field(default_factory=RampParams)
    transition: TransitionParams = field(default_factory=TransitionParams)
    spikes: SpikeParams = field(default_factory=SpikeParams)
    ground: GroundParams = field(default_factory=GroundParams)
    integration: IntegrationParams = field(default_factory=IntegrationParams)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ParameterError("name", self.name, "must be a string")
        if not isinstance(self.description, str):
            raise ParameterError("description", self.description, "must be a string")
        _check_positive("", "duration", self.duration)
        for section, kind in _SECTION_TYPES.items():
            value = getattr(self, section)
            if not isinstance(value, kind):
                raise ParameterError(section, value,
                                     f"must be a mjworm.core.params.{kind.__name__} (a table "
                                     "of a scenario file is read by load_scenario)")
        BODY_CHECKS[self.worm.body](self)


def refuse_other_bodies_keys(scenario: Scenario) -> None:
    """A key that only another body reads (:data:`BODY_KEYS`), set away from its default on
    ``scenario``, is refused, naming it."""
    own = BODY_KEYS.get(scenario.worm.body, ())
    for body, keys in BODY_KEYS.items():
        for key in keys:
            if key in own:
                continue
            section, name = key.split(".")
            params = getattr(scenario, section)
            default = next(f.default for f in dataclasses.fields(params) if f.name == name)
            value = getattr(params, name)
            if value != default:
                raise ParameterError(key, list(value) if isinstance(value, tuple) else value,
                                     f'is used only with worm.body = "{body}"')


#: What each body asks of a scenario's other sections (``Body.check`` of
#: :mod:`mjworm.core.bodies`, which fill these as they register; importing mjworm.core does).
BODY_CHECKS: dict[str, Callable[[Scenario], None]] = {}
#: The keys that each body alone reads (refused on the other bodies).
BODY_KEYS: dict[str, tuple[str, ...]] = {}
#: The fewest points each body needs (a chain has at least 2).
BODY_MIN_POINTS: dict[str, int] = {}

#: The parameter groups of a :class:`Scenario`, each with its class.
_SECTION_TYPES = {"worm": WormParams, "controller": ControllerParams, "gait": GaitParams,
                  "ramp": RampParams, "transition": TransitionParams, "spikes": SpikeParams,
                  "ground": GroundParams, "integration": IntegrationParams}


def checked_scenario(value: object, name: str = "scenario") -> Scenario:
    """``value`` if it is a :class:`Scenario`; else a TypeError naming ``name`` and saying
    how to get one (the entry points that take a scenario call this first)."""
    if not isinstance(value, Scenario):
        raise TypeError(f"{name} = {short_repr(value)}: must be a mjworm.Scenario, e.g. "
                        "mjworm.load_scenario('example1') (a name or path is loaded by "
                        "load_scenario, not here)")
    return value
