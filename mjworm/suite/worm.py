"""Worm domain: the paper's chain of N mass points with ideal spikes, crawling up a ramp.

In the style of dm_control's ``suite/swimmer.py``: the model comes from the MJCF generator
(:func:`mjworm.engines.mujoco.model.build_model`), a :class:`Physics` subclass names the
quantities, two
:class:`~dm_control.suite.base.Task` subclasses define observations and reward, and factories
registered in :data:`SUITE` build the environments.

Tasks:

- ``example1`` ... ``example5`` (tags ``paper``, ``force``): the paper's scenarios from
  ``tasks/``. The action is the N-1 actuator forces u_j (N, positive = tension that shortens
  link j), held over the control step. It is bounded by the actuators' hard limit: the
  scenario's saturation ``transition.actuator_limit * u_max`` where it has one (Example 4),
  else ``force_bound * u_max`` (``force_bound = 2`` by default). ``u_max`` itself is the rated
  limit that the reward penalises exceeding.
- ``gait`` (tag ``gait``): the action ``(a, f)`` picks the gait and the frequency; the
  built-in adaptive controller (:class:`mjworm.core.loop.ClosedLoop`) tracks the gait. At every
  interval boundary (the paper's "single period" T/N) the latest action's frequency applies,
  clipped to ``[transition.frequency_floor, f_max(a)]`` on the current slope, and at every
  period boundary its gait (the allowed a nearest to ``round(action[0])``, from the paper's
  gait tables). The paper's transition algorithm is the baseline policy
  (:class:`mjworm.suite.policies.TransitionPolicy`). Based on Example 3 by default.

Actions are normalised to [-1, 1] and map linearly onto the physical bounds above
(``physical_actions=True``: the action in physical units; ``Crawl.physical_action_spec``). An
episode starts at a random state drawn from the task's random state: each point moved by up
to ``start_noise * l0`` and, where the ramp's slope changes, the first slope tilted by up to
``slope_noise_deg``; ``exact_start=True`` keeps the paper's start. ``slope`` is observed only
where the ramp's slope changes. dm_control's own ``suite_test.py`` passes on these tasks
(``tests/test_dm_control_suite.py``).

Every physics step (``integration.dt``) applies the exact spikes of the MuJoCo backend
(:class:`mjworm.engines.mujoco.physics.MujocoPhysics`), and the ramp tilts when the worm's mean
position passes the scenario's slope-change distances (:meth:`ClosedLoop.observe`).

Reward per control step, in [0, 1]::

    r = progress * g(F_Z,peak / F_Z,max) * g(|u|_peak / u_max)
    progress = min(1, (mean-position advance over the step) / (v_ref * control timestep))
    g(rho) = 1 for rho <= 1, 1 - (rho - 1) / margin down to 0 (margin = 0.5)

with ``v_ref`` the kinematic mean speed (eq. 13) of the fastest gait a = 1 at f_max(1) (eq. 12)
on the starting slope, ``F_Z,peak`` the largest spike force on any point and ``|u|_peak`` the
largest actuator force on any link during the step. The spikes forbid backward motion, so the
advance is never negative; on a friction ground (the ``ground`` task keyword) a backward
advance gives progress 0.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco as mj
import numpy as np
from dm_control.utils import containers
from dm_env import specs

from mjworm.core import gait as gaits
from mjworm.core.bodies import LINE
from mjworm.core.gait import Gait
from mjworm.core.loop import ClosedLoop, requested_frequency, scenario_gait
from mjworm.core.params import GroundParams, Scenario, WormParams
from mjworm.core.transition import Decision, GaitTransition, IntervalLoads
from mjworm.errors import ParameterError
from mjworm.sim import scenario as scenarios
from mjworm.suite import domain, kernels
from mjworm.suite.domain import checked_bool, checked_number
from mjworm.suite.worms import Worms

SUITE = containers.TaggedTasks()

CONTROL_TIMESTEP = 0.01  # s, default agent step of the force-level tasks
GAIT_CONTROL_TIMESTEP = 0.02  # s, default agent step of the gait task
FORCE_BOUND = 2.0  # hard actuator bound in units of u_max where the scenario has no saturation
PENALTY_MARGIN = 0.5  # relative excess over a limit at which the reward reaches 0
START_NOISE = 0.01  # of l0: a random start moves each point by up to this (uniform)
SLOPE_NOISE_DEG = 1.0  # deg: a random start tilts a changing ramp's first slope by up to this


def task_scenario(name: str, n: int | None = None, overrides: Sequence[str] = (), *,
                  slope_deg: float | None = None, ground: Any = None) -> Scenario:
    """The scenario ``name`` from ``tasks/`` with ``--set``-style overrides and N mass points.

    ``slope_deg`` (the task keyword) sets the starting slope, as ``ramp.slope_deg=...``;
    ``ground`` (the task keyword) the ground under the masses, as the ``[ground]`` table of
    a scenario file (:func:`task_ground`), after the overrides.

    With an ``n`` other than the file's, the starting gait becomes the paper's (or the
    default) gait of ``a' = min(a, n-1)`` resting points, the allowed gaits drop those with
    ``a >= n``, and a gait table is dropped.
    """
    overrides = domain.checked_overrides(overrides)
    raw = domain.task_raw(name, overrides)
    for override in overrides:  # a keyword and an override of one key must agree
        key, value = scenarios.parse_override(override)
        given = {"worm.n": n, "ramp.slope_deg": slope_deg}.get(key)
        if given is not None and value != given:
            keyword = "n" if key == "worm.n" else "slope_deg"
            raise ParameterError(keyword, given, f"contradicts overrides {override!r}; give "
                                 f"one of the two")
    if n is not None:
        raw = _resized(raw, n)
    if slope_deg is not None:
        raw = {**raw, "ramp": {**raw.get("ramp", {}), "slope_deg": slope_deg}}
    if ground is not None:
        raw = {**raw, "ground": {**raw.get("ground", {}), **task_ground(ground)}}
    return Physics.checked(scenarios.from_dict(raw))


def task_ground(ground: Any) -> dict[str, Any]:
    """The ``ground`` task keyword as ``[ground]`` entries (:class:`GroundParams`' fields).

    A model name (``"spikes"`` or ``"coulomb"``), a mapping of the fields (``{"model":
    "coulomb", "mu_forward": 0.1, "mu_backward": 3.0}``) or a :class:`GroundParams`.
    """
    if isinstance(ground, GroundParams):
        return dataclasses.asdict(ground)
    if isinstance(ground, str):
        return {"model": ground}
    if isinstance(ground, Mapping) and all(isinstance(k, str) for k in ground):
        return dict(ground)
    raise ParameterError("ground", ground, 'must be "spikes", "coulomb", a mapping of '
                         '[ground] fields (e.g. {"model": "coulomb", "mu_backward": 3.0}) or '
                         "a GroundParams")


def _resized(raw: dict[str, Any], n: int) -> dict[str, Any]:
    domain.checked_n(n, 2)
    worm = dict(raw.get("worm", {}))
    if worm.get("n", WormParams().n) == n:
        return raw
    worm["n"] = n
    raw = {**raw, "worm": worm}
    gait = dict(raw.get("gait", {}))
    if gait.get("reference", "wave") != "wave":
        return raw
    transition = dict(raw.get("transition", {}))
    allowed = [a for a in transition.get("gaits", []) if a < n]
    a = max(min(int(gait.get("a", 1)), n - 1), 1)
    if allowed and a not in allowed:
        a = max([g for g in allowed if g <= a], default=min(allowed))
    start = gaits.default_gait(n, a)
    gait.update(a=a, start=list(start.start), direction=start.direction)
    transition["gaits"] = allowed
    transition.pop("gait_table", None)
    return {**raw, "gait": gait, "transition": transition}


def uphill_reference_speed(scenario: Scenario) -> float:
    """m/s, v_ref of the reward: eq. 13 for a = 1 at f_max(1) of eq. 12 on the starting slope."""
    worm, gait, ramp = scenario.worm, scenario.gait, scenario.ramp
    slope = math.radians(ramp.slope_deg)
    if math.sin(slope) <= 0:
        raise ParameterError("ramp.slope_deg", ramp.slope_deg,
                             "the reward needs an uphill start (or give reference_speed)")
    f_top = gaits.f_max(worm.n, 1, gait.epsilon, worm.rest_length, slope, ramp.gravity)
    return gaits.mean_velocity(worm.n, 1, gait.epsilon, worm.rest_length, f_top)


def actuator_bound(scenario: Scenario, force_bound: float = FORCE_BOUND) -> float:
    """N, the hard bound of the actuator forces: the saturation, else force_bound * u_max."""
    tp = scenario.transition
    if math.isfinite(tp.actuator_saturation):
        return tp.actuator_saturation
    return checked_number("force_bound", force_bound, 0, above=True) * tp.actuator_force_max


#: The force-level tasks step explicitly at 2e-4 s, as the paper's runs did: the agent's force
#: comes with no velocity gain that the implicit scheme could take inside the step, and an
#: agent that acts like the paper's PD law would make a 1e-3 s step unstable. ``overrides``
#: come after these, so a task can still choose another step.
FORCE_TASK_INTEGRATION = ('integration.scheme="explicit"', "integration.dt=2e-4")


def _make_task(task_class: type[Crawl], scenario: str, n: int | None,
               time_limit: float | None, random: Any, overrides: Sequence[str],
               environment_kwargs: dict | None, control_timestep: float,
               **task_kwargs: Any) -> domain.Environment:
    sc = task_scenario(scenario, n, overrides, slope_deg=task_kwargs.pop("slope_deg", None),
                       ground=task_kwargs.pop("ground", None))
    task = task_class(sc, random=random, **task_kwargs)
    return domain.make_environment(task, Physics.from_scenario(sc), time_limit,
                                   control_timestep, environment_kwargs)


def _force_task(name: str, summary: str) -> Any:
    """The factory of the force-level task of the paper's scenario ``name``."""
    def factory(n=None, time_limit=None, random=None, overrides=(), environment_kwargs=None,
                **task_kwargs):
        return _make_task(Crawl, name, n, time_limit, random,
                          (*FORCE_TASK_INTEGRATION, *domain.checked_overrides(overrides)),
                          environment_kwargs, CONTROL_TIMESTEP, **task_kwargs)

    factory.__name__ = factory.__qualname__ = name
    factory.__doc__ = f"{summary}; the agent gives the actuator forces."
    return factory


example1 = SUITE.add("paper", "force", "benchmarking")(
    _force_task("example1", "Example 1: constant 30 deg ramp"))
example2 = SUITE.add("paper", "force")(
    _force_task("example2", "Example 2: constant 30 deg ramp, starting in the slowest gait"))
example3 = SUITE.add("paper", "force", "benchmarking")(
    _force_task("example3", "Example 3: 30 deg, 60 deg from 25 m, 30 deg from 50 m of mean "
                "advance"))
example4 = SUITE.add("paper", "force")(
    _force_task("example4", "Example 4: Example 3 with the actuators saturated at 0.99 u_max"))
example5 = SUITE.add("paper", "force")(
    _force_task("example5", "Example 5: Example 3's ramp, gaits a in {2, 5, 8}"))


@SUITE.add("gait", "benchmarking")
def gait(n=None, scenario="example3", time_limit=None, random=None, overrides=(),
         environment_kwargs=None, **task_kwargs):
    """Gait-level task: the agent picks (a, f); the adaptive controller tracks the gait."""
    return _make_task(GaitSelection, scenario, n, time_limit, random, overrides,
                      environment_kwargs, GAIT_CONTROL_TIMESTEP, **task_kwargs)


def _slope_tracker(scenario: Scenario, batch: int = 1) -> ClosedLoop:
    """A closed loop of ``batch`` worms used only for its slope changes (no transition)."""
    tp = dataclasses.replace(scenario.transition, enabled=False)
    scenario = dataclasses.replace(scenario, transition=tp)
    if batch == 1:
        return ClosedLoop(scenario)
    start = scenario_gait(scenario) if scenario.gait.reference == "wave" else None
    return ClosedLoop(scenario, [start] * batch)


class Physics(domain.DomainPhysics):
    """The worm's physics: named quantities, exact spikes and slope changes every physics step.

    Build it with :meth:`from_scenario`: the line worm on the MuJoCo engine, whose MjData this
    Physics is. Each physics step either holds the force set by :meth:`set_control` or, after
    :meth:`attach` with ``builtin_controller=True``, asks the attached :class:`ClosedLoop`
    for the forces; either way the loop's :meth:`observe` sees every step, so the ramp tilts
    as in the scenario. The model is built once: a :meth:`reset` clears the data and puts the
    worm's row and ramp back as built (:meth:`MujocoPhysics.reset_worm`), the state a new
    build starts in. Quantities are along the ramp (uphill positive), head first.
    """

    domain_name = "worm"
    body = LINE

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> Physics:
        """The physics of the scenario's single worm on its ramp, in the initial state."""
        return cls._built(scenario, "mujoco", _slope_tracker(scenario).initial_positions(),
                          lambda engine: engine.data)

    @property
    def closed_loop(self) -> ClosedLoop:
        """The loop the physics steps with (the task's, after :meth:`attach`)."""
        return self.worms.loop

    @property
    def builtin_controller(self) -> bool:
        """Whether the loop's controller sets the forces (the gait task)."""
        return self.worms.builtin_controller

    def attach(self, loop: ClosedLoop, builtin_controller: bool) -> None:
        """Use ``loop`` for slope changes and, if ``builtin_controller``, for the forces."""
        if loop.batch != 1 or loop.n != self.scenario.worm.n:
            raise ValueError(f"the loop must hold one worm of N = {self.scenario.worm.n}")
        self.worms.attach(loop, builtin_controller)

    def start_at(self, x0: np.ndarray, slope_deg: float | None = None) -> None:
        """Put the worm at rest at positions x0 (N,) in m on ``slope_deg`` (the episode's start)."""
        self.worms.reset_worm(0, x0, slope_deg)
        self.data.time = 0.0

    def _restart(self) -> None:
        """The starting slope, the worm at rest at ``-i l0``, no history."""
        loop = _slope_tracker(self.scenario)
        self.engine.reset_worm(0, loop.initial_positions()[0])
        mj.mj_forward(self.model.ptr, self.data.ptr)
        self.worms = Worms(self.engine, loop)

    def set_control(self, control) -> None:
        """Hold actuator forces u (N-1,) in N for the next steps (without the built-in loop)."""
        self.worms.held_force[0] = control

    def _advance(self, nstep: int) -> None:
        """Spikes, slope changes and (with the built-in controller) the controller and the
        interval ends at every step, as in the runner (:meth:`Worms.step`)."""
        self.worms.step(nstep)

    def _show(self) -> None:
        if self.legacy_step:
            mj.mj_step1(self.model.ptr, self.data.ptr)

    def steps(self) -> int:
        """Physics steps taken since the reset."""
        return int(self.worms.steps[0])

    def link_lengths(self) -> np.ndarray:
        """m, link lengths l_j = x_{j-1} - x_j, (N-1,)."""
        x = self.engine.x[0]
        return x[:-1] - x[1:]

    def link_velocities(self) -> np.ndarray:
        """m/s, link length rates l_j', (N-1,)."""
        v = self.engine.v[0]
        return v[:-1] - v[1:]

    def mean_position(self) -> float:
        """m, mean position of the mass points (the centre of mass for equal masses)."""
        return float(self.worms.mean_positions()[0])

    def distance(self) -> float:
        """m, advance of the mean position since the start."""
        return self.mean_position() - float(self.closed_loop.mean_start[0])

    def progress(self) -> float:
        """m, advance of the mean position during the last :meth:`step` call."""
        return self.mean_position() - float(self.worms.mean_before[0])

    def spike_forces(self) -> np.ndarray:
        """N, spike forces F_Z,i >= 0 of the last physics step, (N,)."""
        return self.engine.spike_force[0].copy()

    def peak_spike_forces(self) -> np.ndarray:
        """N, each point's largest spike force during the last :meth:`step` call, (N,)."""
        return self.worms.peaks.spike_force[0].copy()

    def actuator_forces(self) -> np.ndarray:
        """N, actuator forces u_j of the last physics step, (N-1,)."""
        return self.worms.force[0].copy()

    def peak_actuator_forces(self) -> np.ndarray:
        """N, each link's largest |u_j| during the last :meth:`step` call, (N-1,)."""
        return self.worms.peaks.actuator_force[0].copy()

    def slope(self) -> float:
        """rad, the slope the worm is on."""
        return float(self.closed_loop.slope_rad[0])

    def slope_deg(self) -> float:
        """deg, the slope the worm is on."""
        return float(self.closed_loop.slope_deg[0])


def crawl_reward(speed, spike_force, actuator_force, *, reference_speed: float,
                 spike_force_max: float, actuator_force_max: float,
                 margin: float = PENALTY_MARGIN):
    """The reward in [0, 1]: ``progress * g(F_Z / F_Z,max) * g(|u| / u_max)``.

    ``progress = clip(speed / reference_speed, 0, 1)`` and ``g(rho) = clip(1 - (rho - 1) /
    margin, 0, 1)``, so g is 1 up to the limit and 0 at ``(1 + margin)`` times it. Numbers or
    arrays (one reward per worm).
    """
    values = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                   for v in (speed, spike_force, actuator_force)))
    out = np.empty(values[0].shape)
    kernels.reward_values_into(*(np.ravel(v) for v in values), float(reference_speed),
                               float(spike_force_max), float(actuator_force_max),
                               float(margin), out.reshape(-1))
    return out[()]


class Crawl(domain.DomainTask):
    """Crawl uphill: the action is the actuator forces; reward as in the module docstring.

    Actions lie in [-1, 1] (:meth:`action_spec`), mapped linearly onto the physical bounds of
    :meth:`physical_action_spec` (N), as in every domain (:class:`DomainTask`). Each episode
    starts from :meth:`initial_state`: the paper's start with each point moved by up to
    ``start_noise * l0`` (uniform, from the task's random state) and, where the ramp's slope
    changes, the starting slope tilted by up to ``slope_noise_deg``; ``exact_start=True``
    keeps the paper's start exactly.

    The methods on :class:`~mjworm.suite.worms.Worms` (:meth:`start_worm`,
    :meth:`apply_actions`, :meth:`observe`, :meth:`rewards`) work on a batch of worms, one row
    each; the dm-control methods are those for the one worm of the :class:`Physics`.
    """

    def __init__(self, scenario: Scenario, random=None, *, force_bound: float = FORCE_BOUND,
                 reference_speed: float | None = None,
                 penalty_margin: float = PENALTY_MARGIN, physical_actions: bool = False,
                 exact_start: bool = False, start_noise: float = START_NOISE,
                 slope_noise_deg: float = SLOPE_NOISE_DEG, egocentric: bool = False) -> None:
        super().__init__(scenario, random, physical_actions=physical_actions)
        self.force_bound = actuator_bound(scenario, force_bound)
        if reference_speed is None:
            reference_speed = uphill_reference_speed(scenario)
        self.reference_speed = checked_number("reference_speed", reference_speed, 0, unit="m/s",
                                              above=True)
        self.penalty_margin = checked_number("penalty_margin", penalty_margin, 0, above=True)
        self.exact_start = checked_bool("exact_start", exact_start)
        #: The ``-v1`` observations: translation-invariant (no time, positions relative to
        #: the centre of mass) with each point's backward slip (:meth:`observation_spec`).
        self.egocentric = checked_bool("egocentric", egocentric)
        self.start_noise = checked_number("start_noise", start_noise, 0, 0.5,
                                          "(a fraction of l0)", below=True)
        self.slope_noise_deg = checked_number("slope_noise_deg", slope_noise_deg, 0, 10,
                                              "degrees")
        #: Whether ``slope`` is observed: only where the ramp's slope changes.
        self.observes_slope = bool(scenario.ramp.changes)
        self._rest_positions = -np.arange(self.n) * scenario.worm.rest_length  # m, x_i = -i l0
        #: Where each observation lies in a flat row: names, keys into a row (D,), keys into
        #: a batch (B, D), and D (built from :meth:`observation_spec` on first use).
        self._layout: tuple[tuple[str, ...], tuple, tuple, int] | None = None
        #: The flat observation (D,) behind the last :meth:`get_observation`: its arrays are
        #: views of it, in spec order.
        self.flat_observation: np.ndarray | None = None

    #: Whether the physics steps the task's closed loop for the forces (the gait task).
    builtin_controller = False

    # -- one worm or a batch: the task's logic ------------------------------------------------

    def make_loop(self, batch: int = 1) -> ClosedLoop:
        """The closed loop the worms step with (here only for the slope changes)."""
        return _slope_tracker(self.scenario, batch)

    def initial_state(self, random: np.random.RandomState) -> tuple[np.ndarray, float]:
        """m and deg: an episode's start positions x0 (N,) and starting slope, drawn from
        ``random`` (the paper's ``x_i = -i l0`` and slope with ``exact_start``)."""
        l0 = self.scenario.worm.rest_length
        slope = float(self.scenario.ramp.slope_deg)
        if self.exact_start:
            return self._rest_positions.copy(), slope
        x0 = self._rest_positions + random.uniform(-self.start_noise, self.start_noise,
                                                   self.n) * l0
        if self.observes_slope:
            slope += random.uniform(-self.slope_noise_deg, self.slope_noise_deg)
        return x0, slope

    def start_worm(self, worms: Worms, worm: int, random: np.random.RandomState) -> None:
        """Start worm ``worm`` of ``worms`` over from :meth:`initial_state`."""
        self.start_worms(worms, [worm], [random])

    def start_worms(self, worms: Worms, indices: Sequence[int],
                    randoms: Sequence[np.random.RandomState]) -> None:
        """:meth:`start_worm` of each worm of ``indices``, each from its random state."""
        starts = [self.initial_state(random) for random in randoms]
        worms.reset_worms(indices, np.array([x0 for x0, _ in starts]),
                          [slope for _, slope in starts])

    def apply_actions(self, actions: np.ndarray, worms: Worms) -> np.ndarray:
        """Hold each worm's actuator forces (B, N-1), clipped to the bound, over the step;
        returns them (:meth:`to_physical`, a new array)."""
        self._physical_into(np.asarray(actions, dtype=float), worms.held_force)
        return worms.held_force.copy()

    def observation_layout(self) -> tuple[tuple[str, ...], tuple, tuple, int]:
        """The observations' names in spec order, their keys into a flat row (D,) and into a
        batch (B, D) of :meth:`observe_flat`, and D."""
        if self._layout is None:
            names, row_keys, batch_keys, offset = [], [], [], 0
            for name, spec in self.observation_spec(None).items():
                size = int(np.prod(spec.shape))
                key = (offset, Ellipsis) if spec.shape == () else slice(offset, offset + size)
                batch = offset if spec.shape == () else slice(offset, offset + size)
                names.append(name)
                row_keys.append(key)
                batch_keys.append((slice(None), batch))
                offset += size
            self._layout = (tuple(names), tuple(row_keys), tuple(batch_keys), offset)
        return self._layout

    def observe_flat(self, worms: Worms) -> np.ndarray:
        """The observations of every worm flattened in spec order, (B, D) (a new array)."""
        out = np.empty((worms.batch, self.observation_layout()[3]))
        engine = worms.engine
        column = kernels.observe_crawl_into(
            worms.steps, worms.dt, engine.x, engine.v, worms.peaks.spike_force, worms.force,
            worms.loop.slope_rad, self.observes_slope, self.egocentric, worms.x_before, out)
        self._observe_extra_into(worms, out, column)
        return out

    def _observe_extra_into(self, worms: Worms, out: np.ndarray, column: int) -> None:
        """A subclass's own observations, into ``out[:, column:]``."""

    def observe(self, worms: Worms) -> collections.OrderedDict:
        """The observations of every worm, each (B, ...): see :meth:`get_observation`.

        The arrays are views of one new :meth:`observe_flat`.
        """
        names, _, keys, _ = self.observation_layout()
        flat = self.observe_flat(worms)
        return collections.OrderedDict(zip(names, [flat[k] for k in keys], strict=True))

    def rewards(self, worms: Worms) -> np.ndarray:
        """Each worm's reward of the last control step (B,), in [0, 1]: :func:`crawl_reward`
        of the mean position's speed and the peak loads."""
        tp = self.scenario.transition
        out = np.empty(worms.batch)
        kernels.rewards_into(worms.engine.x, worms.mean_before, self.control_substeps * worms.dt,
                             worms.peaks.spike_force, worms.peaks.actuator_force,
                             self.reference_speed, tp.spike_force_max, tp.actuator_force_max,
                             self.penalty_margin, out)
        return out

    # -- dm-control's Task: one worm ----------------------------------------------------------

    def initialize_episode(self, physics: Physics) -> None:
        """A new loop, and the worm at :meth:`initial_state` (random unless ``exact_start``)."""
        physics.attach(self.make_loop(), builtin_controller=self.builtin_controller)
        self.start_worm(physics.worms, 0, self.random)
        super().initialize_episode(physics)

    def _make_action_spec(self) -> specs.BoundedArray:
        """Actuator forces u_j in N, within the hard actuator bound."""
        bound = np.full(self.n - 1, self.force_bound)
        return specs.BoundedArray((self.n - 1,), np.float64, -bound, bound,
                                  name="actuator_forces")

    def _hold(self, action: np.ndarray, physics: Physics) -> np.ndarray:
        """The actuator forces of :meth:`apply_actions`, held over the control step."""
        return self.apply_actions(action[None, :], physics.worms)[0]

    def after_step(self, physics: Physics) -> None:
        """Nothing: the worm model has no reward-coloured materials."""

    def _shapes(self) -> dict[str, tuple[int, ...]]:
        """The shapes of :meth:`get_observation`.

        With ``egocentric`` (the ``-v1`` ids) ``time`` is left out, ``relative_positions``
        (x_i minus the mean position) replace ``positions``, and ``backward_slip`` (N,) follows
        the actuator forces.
        """
        n = self.n
        shapes = {"time": (), "positions": (n,)} if not self.egocentric else \
            {"relative_positions": (n,)}
        shapes.update({"velocities": (n,), "link_lengths": (n - 1,),
                       "link_velocities": (n - 1,), "head_velocity": (), "spike_forces": (n,),
                       "actuator_forces": (n - 1,)})
        if self.egocentric:
            shapes["backward_slip"] = (n,)
        if self.observes_slope:
            shapes["slope"] = ()
        return shapes

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        """Time, state, link lengths and rates, loads of the last control step and slope.

        ``spike_forces`` is each point's peak over the control step (on a friction ground the
        ground force, positive forward); ``actuator_forces`` the forces of its last physics
        step; ``slope`` (rad) only where the ramp's slope changes. ``egocentric``: see
        :meth:`observation_spec`; ``backward_slip`` is each point's backward displacement over
        the control step, ``max(0, x_i(start) - x_i(end))`` in m (0 on ideal spikes).
        """
        names, keys, _, _ = self.observation_layout()
        flat = self.flat_observation = self.observe_flat(physics.worms)[0]
        return collections.OrderedDict(zip(names, [flat[k] for k in keys], strict=True))

    def get_reward(self, physics: Physics) -> float:
        """Uphill progress times the spike and actuator penalties, in [0, 1]."""
        return float(self.rewards(physics.worms)[0])


def nearest_allowed(allowed: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The allowed gait nearest to each requested a (the first of a tie), (B,) ints."""
    a = np.asarray(a, dtype=float)
    out = np.empty(a.shape, dtype=allowed.dtype)
    kernels.nearest_allowed_into(allowed, a, out)
    return out


class Gearbox:
    """Stands in for :class:`GaitTransition` in the gait task's loop: applies the agent's choice.

    :meth:`decide` is called by :class:`ClosedLoop` at every interval boundary. ``box`` is
    the scenario's :class:`GaitTransition`, of which a gearbox only reads the gait table and
    f_max (so the gearboxes of one task share it); by default a new one.
    """

    #: No slip rules: the agent chooses the gears (a GaitTransition's ``slip``, for the loop).
    slip = None

    def __init__(self, scenario: Scenario, box: GaitTransition | None = None,
                 request: np.ndarray | None = None) -> None:
        tp = scenario.transition
        self.params = tp
        if box is None:
            box = GaitTransition(tp, start=scenario_gait(scenario),
                                 epsilon=scenario.gait.epsilon,
                                 rest_length=scenario.worm.rest_length,
                                 gravity=scenario.ramp.gravity)
        self.box = box
        self.allowed = np.array(self.box.allowed)
        self.gait: Gait = self.box.gait
        #: The agent's latest choice (a, f in Hz): ``request`` (2,), or a new array; the gait
        #: task keeps its gearboxes' requests as the rows of one array (B, 2).
        self.requested = np.empty(2) if request is None else request
        self.requested[0], self.requested[1] = self.gait.a, 0.0

    @property
    def requested_a(self) -> int:
        """The requested gait a (an allowed one)."""
        return int(self.requested[0])

    @property
    def requested_frequency(self) -> float:
        """Hz, the requested frequency."""
        return float(self.requested[1])

    def request(self, a: float, frequency: float) -> None:
        """The agent's latest choice: a (rounded to the nearest allowed gait) and f in Hz."""
        self.requested[0] = nearest_allowed(self.allowed, np.array([a]))[0]
        self.requested[1] = frequency

    def restarted(self, frequency: float, request: np.ndarray) -> Gearbox:
        """A new gearbox of the same transition in the starting gait, requesting that gait at
        ``frequency`` Hz in ``request`` (2,) (what ``request(gait.a, frequency)`` of a new
        one gives)."""
        box = Gearbox.__new__(Gearbox)  # a shallow copy (copy.copy, without its protocol)
        box.__dict__.update(self.__dict__)
        box.gait = self.box.gait
        box.requested = request
        request[0], request[1] = box.gait.a, frequency
        return box

    def decide(self, frequency: float, loads: IntervalLoads, slope_rad: float,
               period_end: bool) -> Decision:
        """The requested gait (at a period end) and frequency, clipped to [floor, f_max(a)]."""
        shifted = 0
        new_gait = None
        if period_end and self.requested_a != self.gait.a:
            shifted = 1 if self.requested_a > self.gait.a else -1
            new_gait = self.box.table[self.requested_a]
            self.gait = new_gait
        f = requested_frequency(self.requested_frequency, self.params.frequency_floor,
                                self.box.f_max(self.gait.a, slope_rad))
        return Decision(frequency=f, gait=new_gait, shifted=shifted)


class GaitSelection(Crawl):
    """Pick the gait and frequency; the built-in adaptive controller produces the forces."""

    builtin_controller = True

    def __init__(self, scenario: Scenario, random=None, *, frequency_max: float | None = None,
                 reference_speed: float | None = None,
                 penalty_margin: float = PENALTY_MARGIN, **start_kwargs: Any) -> None:
        if scenario.gait.reference != "wave":
            raise ParameterError("gait.reference", scenario.gait.reference,
                                 'the gait task needs the rest-move wave ("wave")')
        if not scenario.transition.enabled:
            tp = dataclasses.replace(scenario.transition, enabled=True)
            scenario = dataclasses.replace(scenario, transition=tp)
        super().__init__(scenario, random=random, reference_speed=reference_speed,
                         penalty_margin=penalty_margin, **start_kwargs)
        self.gearbox = Gearbox(scenario)
        self.gearboxes = [self.gearbox]
        self.requests = self.gearbox.requested[None]  # (B, 2): rows of the gearboxes' requests
        self.allowed = tuple(int(a) for a in self.gearbox.allowed)
        self.frequency_max = self._frequency_bound(frequency_max)

    def _frequency_bound(self, frequency_max: float | None) -> float:
        if frequency_max is not None:
            return checked_number("frequency_max", frequency_max, 0, unit="Hz", above=True)
        ramp = self.scenario.ramp
        slopes = [ramp.slope_deg] + [c.slope_deg for c in ramp.changes]
        uphill = [math.radians(s) for s in slopes if math.sin(math.radians(s)) > 0]
        if not uphill:
            raise ParameterError("ramp.slope_deg", ramp.slope_deg,
                                 "no uphill slope, so no f_max: give frequency_max in Hz")
        return max(self.gearbox.box.f_max(a, s) for a in self.allowed for s in uphill)

    def make_loop(self, batch: int = 1) -> ClosedLoop:
        """The scenario's closed loop, with an agent's gearbox per worm for the transition."""
        loop = ClosedLoop(self.scenario, [scenario_gait(self.scenario)] * batch)
        self.requests = np.empty((batch, 2))  # each worm's requested (a, f), its gearbox's
        self.gearboxes = [Gearbox(self.scenario, self.gearbox.box, self.requests[worm])
                          for worm in range(batch)]
        loop.transitions = list(self.gearboxes)
        for worm, box in enumerate(self.gearboxes):
            box.request(box.gait.a, float(loop.frequency[worm]))
        self.gearbox = self.gearboxes[0]
        loop.follow_requests(self.requests)  # the interval ends apply them compiled
        return loop

    def start_worms(self, worms: Worms, indices: Sequence[int],
                    randoms: Sequence[np.random.RandomState]) -> None:
        """Start the worms of ``indices`` over, each with a new gearbox in its starting gait."""
        super().start_worms(worms, indices, randoms)
        template = self.gearbox
        for worm in indices:
            box = template.restarted(float(worms.loop.frequency[worm]), self.requests[worm])
            worms.loop.transitions[worm] = box
            self.gearboxes[worm] = box
        self.gearbox = self.gearboxes[0]

    def _make_action_spec(self) -> specs.BoundedArray:
        """``(a, f)``: resting points a (rounded to an allowed gait) and frequency f in Hz."""
        return specs.BoundedArray((2,), np.float64,
                                  np.array([min(self.allowed), 0.0]),
                                  np.array([max(self.allowed), self.frequency_max]),
                                  name="gait_a_and_frequency")

    def apply_actions(self, actions: np.ndarray, worms: Worms) -> np.ndarray:
        """Latch each worm's (a, f) (B, 2), in physical units, for its next interval ends;
        returns the physical actions (:meth:`to_physical`, a new array)."""
        actions = np.asarray(actions, dtype=float)
        physical = np.empty(actions.shape)
        self._physical_into(actions, physical)
        kernels.requests_into(self.gearbox.allowed, physical, self.requests)
        return physical

    def _extra_shapes(self) -> dict[str, tuple[int, ...]]:
        phase = {"interval_phase": ()} if self.egocentric else {}
        return {"gait": (), "frequency": (), "interval": (), **phase, "interval_ends": (),
                "interval_loads": (2,), "gain": (), "error_norm": ()}

    def _observe_extra_into(self, worms: Worms, out: np.ndarray, column: int) -> None:
        """The gait, frequency and interval state, after the force task's observations.

        ``interval`` is the index p of the running interval within the period (0..N-1),
        ``interval_phase`` (``egocentric`` only) the fraction of it elapsed (0..1),
        ``interval_ends`` is 1 when it ends during the next control step (so the action of
        this step applies there), ``interval_loads`` holds F_Z,act and u_act of eq. 10-11
        over the running interval so far (:meth:`ClosedLoop.interval_load_arrays`).
        """
        loop = worms.loop
        last = (worms.clock + self.control_substeps - 1) * worms.dt
        kernels.observe_gait_into(
            loop.gait_a, loop.schedule, worms.clock * worms.dt, last, loop.loads,
            loop.load_measure == "mean", loop.gain, loop.error_norm, self.egocentric, out,
            column)
