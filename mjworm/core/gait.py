"""Gaits with a rest-move wave (section 3, eq. 7), and the kinematic formulas of eq. 12-15.

A gait is ``(N, a, A0, dir)``. Time is cut into intervals of length ``T/N`` (``T = 1/f``). In
interval ``p`` of a period the resting set is ``A0 - p`` for ``dir = "r"`` and ``A0 + p`` for
``dir = "l"`` (mod N); ``"r"`` is the wave running towards the head (point 0). Every moving point
advances ``epsilon*l0`` per interval with velocity ``epsilon*l0*2*N*f*sin^2(pi*f*N*tau)``. The
reference link lengths are ``l_ref,j = l0 + D_{j-1} - D_j`` with ``D_i`` this kinematic
displacement, so every link is ``l0`` at every period boundary and gait or frequency changes
there are seamless. This module imports no MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mjworm.core.kernel import kernel
from mjworm.core.params import GRAVITY
from mjworm.errors import ParameterError

TWO_PI = 2.0 * math.pi


@kernel(inline="always")
def stroke_motion(t: float, interval_start: float, frequency: float, n: int,
                  stroke: float) -> tuple[float, float]:
    """Advance and velocity of a moving point at time t in its interval (eq. 7).

    ``stroke (phi - sin(2 pi phi) / (2 pi))`` and ``stroke N f (1 - cos(2 pi phi))``, with the
    phase ``phi = (t - interval_start) N f`` clipped to [0, 1].
    """
    phase = (t - interval_start) * n * frequency
    phase = min(max(phase, 0.0), 1.0)
    advance = stroke * (phase - math.sin(TWO_PI * phase) / TWO_PI)
    speed = stroke * n * frequency * (1.0 - math.cos(TWO_PI * phase))
    return advance, speed


@kernel
def wave_kinematics_into(t: float, interval_start: np.ndarray, frequency: np.ndarray,
                         displacement: np.ndarray, moving: np.ndarray, stroke: float,
                         position: np.ndarray, velocity: np.ndarray) -> None:
    """Kinematic displacement and velocity of every point (B, N) at time t, in place."""
    n = displacement.shape[1]
    for b in range(displacement.shape[0]):
        advance, speed = stroke_motion(t, interval_start[b], frequency[b], n, stroke)
        for i in range(n):
            position[b, i] = displacement[b, i] + moving[b, i] * advance
            velocity[b, i] = moving[b, i] * speed


@kernel(inline="always")
def wave_reference_into(t: float, interval_start: np.ndarray, frequency: np.ndarray,
                        displacement: np.ndarray, moving: np.ndarray, stroke: float,
                        rest_length: float, l_ref: np.ndarray, l_ref_rate: np.ndarray) -> None:
    """Reference lengths ``l0 + D_{j-1} - D_j`` and their rates (B, N-1) at time t, in place."""
    n = displacement.shape[1]
    for b in range(displacement.shape[0]):
        advance, speed = stroke_motion(t, interval_start[b], frequency[b], n, stroke)
        for j in range(n - 1):
            ahead = displacement[b, j] + moving[b, j] * advance
            behind = displacement[b, j + 1] + moving[b, j + 1] * advance
            l_ref[b, j] = rest_length + ahead - behind
            l_ref_rate[b, j] = (moving[b, j] - moving[b, j + 1]) * speed


@dataclass(frozen=True, kw_only=True)
class Gait:
    """One gait: N mass points, ``a`` of them resting per interval, start set A0, direction."""

    n: int  # number of mass points
    a: int  # number of resting points per interval, 1..N-1
    start: tuple[int, ...]  # A0, a consecutive indices mod N, in wave order
    direction: str  # "r" (towards the head) or "l" (towards the tail)

    def __post_init__(self) -> None:
        if not isinstance(self.n, int) or isinstance(self.n, bool) or self.n < 2:
            raise ParameterError("worm.n", self.n, "must be an integer >= 2")
        if not isinstance(self.a, int) or isinstance(self.a, bool) or not 1 <= self.a < self.n:
            raise ParameterError("gait.a", self.a, f"must lie in [1, N-1] = [1, {self.n - 1}]")
        if self.direction not in ("l", "r"):
            raise ParameterError("gait.direction", self.direction, 'must be "l" or "r"')
        try:
            start = tuple(self.start)
        except TypeError:
            raise ParameterError("gait.start", self.start, "must be a list of integers") from None
        if not all(isinstance(i, int) and not isinstance(i, bool) for i in start):
            raise ParameterError("gait.start", list(start), "must be a list of integers")
        if len(start) != self.a or len(set(start)) != self.a:
            raise ParameterError(
                "gait.start", list(start), f"must hold a = {self.a} distinct mass points"
            )
        if not all(isinstance(i, int) and 0 <= i < self.n for i in start):
            raise ParameterError(
                "gait.start", list(start), f"indices must lie in [0, N-1] = [0, {self.n - 1}]"
            )
        first = _run_start(set(start), self.n)
        if first is None:
            raise ParameterError(
                "gait.start", list(start), f"must be consecutive mass points modulo N = {self.n}"
            )
        object.__setattr__(self, "start", tuple((first + i) % self.n for i in range(self.a)))

    @property
    def label(self) -> str:
        """The paper's notation, e.g. ``A0={1,2}, dir=r``."""
        return "A0={" + ",".join(map(str, self.start)) + "}, dir=" + self.direction

    def resting(self, interval: int) -> np.ndarray:
        """Boolean mask (N,) of the points resting in interval ``interval`` of a period."""
        shift = -interval if self.direction == "r" else interval
        mask = np.zeros(self.n, dtype=bool)
        mask[[(i + shift) % self.n for i in self.start]] = True
        return mask

    def rest_table(self) -> np.ndarray:
        """Boolean array (N intervals, N points): which points rest in which interval."""
        return np.stack([self.resting(p) for p in range(self.n)])

    def mirror(self) -> Gait:
        """The head-tail mirror image: point i becomes N-1-i and the wave turns round."""
        start = sorted(self.n - 1 - i for i in self.start)
        return Gait(n=self.n, a=self.a, start=tuple(start),
                    direction="l" if self.direction == "r" else "r")


def _run_start(indices: set[int], n: int) -> int | None:
    """First index of the cyclic run that ``indices`` forms, or None if it is not one run."""
    if len(indices) == n:
        return 0
    for first in indices:
        if (first - 1) % n not in indices:
            if all((first + i) % n in indices for i in range(len(indices))):
                return first
            return None
    return None


def all_gaits(n: int, a: int) -> list[Gait]:
    """Every allowed gait with ``a`` resting points: 2N of them (N starts, two directions)."""
    return [
        Gait(n=n, a=a, start=tuple((s + i) % n for i in range(a)), direction=direction)
        for direction in ("r", "l")
        for s in range(n)
    ]


#: The paper's most advantageous gaits, Tables 1-3: {N: {a: (A0, dir)}}.
PAPER_GAITS: dict[int, dict[int, tuple[tuple[int, ...], str]]] = {
    4: {1: ((1,), "l"), 2: ((1, 2), "r"), 3: ((3, 0, 1), "r")},
    7: {
        1: ((0,), "r"), 2: ((0, 1), "r"), 3: ((2, 3, 4), "r"), 4: ((4, 5, 6, 0), "l"),
        5: ((3, 4, 5, 6, 0), "l"), 6: ((1, 2, 3, 4, 5, 6), "l"),
    },
    10: {
        1: ((1,), "r"), 2: ((2, 3), "r"), 3: ((0, 1, 2), "r"), 4: ((6, 7, 8, 9), "l"),
        5: ((2, 3, 4, 5, 6), "l"), 6: ((5, 6, 7, 8, 9, 0), "l"),
        7: ((2, 3, 4, 5, 6, 7, 8), "l"), 8: ((1, 2, 3, 4, 5, 6, 7, 8), "l"),
        9: ((1, 2, 3, 4, 5, 6, 7, 8, 9), "l"),
    },
}


def paper_gait(n: int, a: int) -> Gait | None:
    """The paper's best gait for (N, a) from Tables 1-3, or None where the paper has none."""
    entry = PAPER_GAITS.get(n, {}).get(a)
    if entry is None:
        return None
    return Gait(n=n, a=a, start=entry[0], direction=entry[1])


def default_gait(n: int, a: int) -> Gait:
    """The paper's gait where Tables 1-3 give one, else ``A0 = {0..a-1}``, ``dir = "r"``.

    Run ``mjworm rank --n N`` to find the most advantageous gaits for another N.
    """
    return paper_gait(n, a) or Gait(n=n, a=a, start=tuple(range(a)), direction="r")


@kernel(inline="always")
def f_max_or_inf(n: int, a: int, epsilon: float, rest_length: float, slope_rad: float,
                 gravity: float) -> float:
    """Hz, f_max of eq. 12, or inf where the slope is not uphill (compiled and from Python)."""
    sin_slope = math.sin(slope_rad)
    if sin_slope <= 0:
        return math.inf
    return math.sqrt(gravity * sin_slope / (2 * math.pi * epsilon * rest_length * n * (n - a)))


def f_max(n: int, a: int, epsilon: float, rest_length: float, slope_rad: float,
          gravity: float = GRAVITY) -> float:
    """Hz, the largest frequency without rigid-body motion, eq. 12 (needs an uphill slope)."""
    if math.sin(slope_rad) <= 0:
        raise ParameterError(
            "ramp.slope_deg", round(math.degrees(slope_rad), 9),
            "f_max (eq. 12) needs an uphill slope > 0; give gait.frequency in Hz",
        )
    return f_max_or_inf(int(n), int(a), float(epsilon), float(rest_length), float(slope_rad),
                        float(gravity))


def faster_gait(allowed: Sequence[int], a: int) -> int | None:
    """The next faster of the ``allowed`` gaits (the largest allowed a' < a), or None."""
    return max((b for b in allowed if b < a), default=None)


def slower_gait(allowed: Sequence[int], a: int) -> int | None:
    """The next slower of the ``allowed`` gaits (the smallest allowed a' > a), or None."""
    return min((b for b in allowed if b > a), default=None)


def mean_velocity(n: int, a: int, epsilon: float, rest_length: float, frequency: float) -> float:
    """m/s, the mean reference velocity of eq. 13: ``(N - a) epsilon l0 f``."""
    return (n - a) * epsilon * rest_length * frequency


def f_min(n: int, a: int, a_slower: int, f_max_slower: float) -> float:
    """Hz, the downshift frequency of eq. 14: below it gait ``a_slower`` is as fast."""
    return (n - a_slower) / (n - a) * f_max_slower


def f_new(n: int, a_old: int, a_new: int, f_old: float) -> float:
    """Hz, the frequency after a shift that keeps the mean velocity, eq. 15."""
    return (n - a_old) / (n - a_new) * f_old


#: s, an interval counts as ended this long before its computed end (rounding of the sums).
INTERVAL_TOLERANCE = 1e-12


@kernel(inline="always")
def interval_ended(t: float, interval_start: float, frequency: float, n: int) -> bool:
    """Whether the interval that started at ``interval_start`` (of ``1/(n f)``) is over at t."""
    return t >= interval_start + 1.0 / (n * frequency) - INTERVAL_TOLERANCE


@kernel
def intervals_ended_into(t: float, interval_start: np.ndarray, frequency: np.ndarray, n: int,
                         ended: np.ndarray) -> None:
    """:func:`interval_ended` for every worm (B,), in place."""
    for b in range(interval_start.shape[0]):
        ended[b] = interval_ended(t, interval_start[b], frequency[b], n)


@kernel
def close_interval_into(worm: int, interval_start: np.ndarray, frequency: np.ndarray,
                        displacement: np.ndarray, moving: np.ndarray, interval: np.ndarray,
                        periods: np.ndarray, moving_tables: np.ndarray, stroke: float) -> bool:
    """End worm ``worm``'s interval and start the next at the boundary time, in place.

    The moving points advance one stroke, the next interval's moving set is taken from
    ``moving_tables`` (B, N intervals, N points; 1.0 where a point moves). True at a period
    end (then the caller may change the gait and must call it again for the moving set).
    """
    n = displacement.shape[1]
    interval_start[worm] += 1.0 / (n * frequency[worm])
    for i in range(n):
        displacement[worm, i] += stroke * moving[worm, i]
    interval[worm] += 1
    period_end = interval[worm] == n
    if period_end:
        interval[worm] = 0
        periods[worm] += 1
    for i in range(n):
        moving[worm, i] = moving_tables[worm, interval[worm], i]
    return period_end


class LinkReference:
    """What the reference of a batch of worms offers: the link lengths and rates at time t."""

    n: int
    frequency: np.ndarray  # Hz, (B,)

    @property
    def batch(self) -> int:
        """Number of worms."""
        return self.frequency.shape[0]

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Reference link lengths l_ref and their rates l_ref', (B, N-1) each."""
        shape = (self.batch, self.n - 1)
        length, rate = np.empty(shape), np.empty(shape)
        self.reference_into(t, length, rate)
        return length, rate

    def reference_into(self, t: float, length: np.ndarray, rate: np.ndarray) -> None:
        """:meth:`reference` written into given arrays (B, N-1)."""
        raise NotImplementedError


class WaveSchedule(LinkReference):
    """Kinematic rest-move references for a batch of worms, each with its own gait and f.

    The schedule holds, per worm, the current interval's start time, the frequency, the
    interval index within the period, and the kinematic displacement at the interval's start.
    The frequency may change at any interval boundary and the gait at any period boundary
    (:meth:`close_interval`); the references stay continuously differentiable across both.
    """

    def __init__(self, gaits: Sequence[Gait], frequencies: Sequence[float], *, epsilon: float,
                 rest_length: float, t0: float = 0.0) -> None:
        if not gaits:
            raise ValueError("WaveSchedule needs at least one gait")
        n = gaits[0].n
        if any(g.n != n for g in gaits):
            raise ValueError("all gaits of a batch must have the same N")
        self.n = n
        self.epsilon = float(epsilon)
        self.rest_length = float(rest_length)
        self.stroke = self.epsilon * self.rest_length
        batch = len(gaits)
        self.gaits: list[Gait] = list(gaits)
        self.current_a = np.array([g.a for g in gaits], dtype=np.int64)  # kept with gaits
        # (B, N intervals, N points): 1.0 where a point moves in that interval
        self.moving_tables = np.stack([~g.rest_table() for g in gaits]).astype(float)
        self.frequency = np.array(frequencies, dtype=float).reshape(batch)
        self.interval = np.zeros(batch, dtype=np.int64)
        self.interval_start = np.full(batch, float(t0))
        self.displacement = np.zeros((batch, n))  # at the start of the current interval
        self.periods = np.zeros(batch, dtype=np.int64)
        self.moving = self.moving_tables[:, 0, :].copy()  # 1.0 where a point moves now

    @property
    def a(self) -> np.ndarray:
        """Number of resting points of each worm's current gait, (B,)."""
        return self.current_a.copy()

    @property
    def resting(self) -> np.ndarray:
        """Points resting in the current interval, (B, N) bool."""
        return self.moving == 0.0

    def interval_end(self) -> np.ndarray:
        """s, the time each worm's current interval ends, (B,)."""
        return self.interval_start + 1.0 / (self.n * self.frequency)

    def ended(self, t: float) -> np.ndarray:
        """Which worms' current interval has ended by time ``t``, (B,) bool."""
        ended = np.empty(self.batch, dtype=np.bool_)
        intervals_ended_into(float(t), self.interval_start, self.frequency, self.n, ended)
        return ended

    def close_interval(self, worm: int, frequency: float | None = None,
                       gait: Gait | None = None) -> bool:
        """End worm ``worm``'s interval, start the next at the boundary time; True at a period end.

        ``frequency`` applies from the next interval on; ``gait`` only at a period end.
        """
        if gait is not None and int(self.interval[worm]) != self.n - 1 \
                and gait != self.gaits[worm]:
            raise ValueError("a gait may only change at a period boundary")
        period_end = close_interval_into(worm, self.interval_start, self.frequency,
                                         self.displacement, self.moving, self.interval,
                                         self.periods, self.moving_tables, self.stroke)
        if period_end and gait is not None:
            if gait.n != self.n:
                raise ValueError(f"gait has N = {gait.n}, the schedule N = {self.n}")
            self.gaits[worm] = gait
            self.current_a[worm] = gait.a
            self.moving_tables[worm] = ~gait.rest_table()
            self.moving[worm] = self.moving_tables[worm, 0]
        if frequency is not None:
            if not frequency > 0:
                raise ValueError(f"frequency must be > 0, got {frequency!r}")
            self.frequency[worm] = frequency
        return bool(period_end)

    def kinematics(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Kinematic displacement D and velocity D' of every point at time t, (B, N) each."""
        position = np.empty_like(self.displacement)
        velocity = np.empty_like(self.displacement)
        wave_kinematics_into(float(t), self.interval_start, self.frequency, self.displacement,
                             self.moving, self.stroke, position, velocity)
        return position, velocity

    def reference_into(self, t: float, length: np.ndarray, rate: np.ndarray) -> None:
        """:meth:`reference` written into given arrays (B, N-1)."""
        wave_reference_into(float(t), self.interval_start, self.frequency, self.displacement,
                            self.moving, self.stroke, self.rest_length, length, rate)


@kernel(inline="always")
def sinusoid_reference_into(t: float, frequency: np.ndarray, phase: np.ndarray,
                            amplitude: float, rest_length: float, l_ref: np.ndarray,
                            l_ref_rate: np.ndarray) -> None:
    """Eq. 6 generalised: ``l0 + A sin(2 pi f t + phase_j)`` and its rate (B, N-1), in place."""
    for b in range(l_ref.shape[0]):
        omega = 2.0 * math.pi * frequency[b]
        for j in range(l_ref.shape[1]):
            angle = omega * t + phase[j]
            l_ref[b, j] = rest_length + amplitude * math.sin(angle)
            l_ref_rate[b, j] = amplitude * omega * math.cos(angle)


class SinusoidReference(LinkReference):
    """The paper's arbitrary sinusoidal references (eq. 6), generalised to N mass points.

    Link j follows ``l0 (1 + epsilon sin(2 pi f t + (j-1) pi/2))``; for N = 3 and epsilon = 1/4
    this is eq. 6. It has no intervals and no gait, so the transition does not apply to it.
    """

    def __init__(self, n: int, frequency: float, *, epsilon: float, rest_length: float,
                 batch: int = 1) -> None:
        self.n = n
        self.epsilon = float(epsilon)
        self.rest_length = float(rest_length)
        self.amplitude = self.epsilon * self.rest_length
        self.frequency = np.full(batch, float(frequency))
        self.phase = np.arange(n - 1) * (np.pi / 2)

    def ended(self, t: float) -> np.ndarray:
        """No intervals: always all False."""
        return np.zeros(self.batch, dtype=bool)

    def reference_into(self, t: float, length: np.ndarray, rate: np.ndarray) -> None:
        """:meth:`reference` written into given arrays (B, N-1)."""
        sinusoid_reference_into(float(t), self.frequency, self.phase, self.amplitude,
                                self.rest_length, length, rate)
