"""What the suite's domains share, each supplying only its body's parts.

:mod:`mjworm.suite.worm` is the line body's domain, :mod:`mjworm.suite.snake` the planar
body's. Both load a task's scenario from ``tasks/`` (:func:`task_raw`), build their
dm-control :class:`DomainPhysics` (a scenario of another body than the domain's is refused
naming ``worm.body``; one chain on the engine of :data:`mjworm.sim.run.ENGINES`,
stepped by the one :class:`~mjworm.core.loop.ClosedLoop` in compiled stretches, the MjData
showing its state), derive their tasks from :class:`DomainTask` (the action's specs, check and
mapping, the observation spec) and wrap them in one :class:`Environment`
(:func:`make_environment`).
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable, Sequence
from typing import Any

import mujoco as mj
import numpy as np
from dm_control import mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from mjworm.core.loop import Body, all_finite, body_named
from mjworm.core.loop import Physics as Engine
from mjworm.core.params import Scenario
from mjworm.errors import ParameterError, SimulationDiverged, short_repr
from mjworm.sim import BACKENDS
from mjworm.sim import scenario as scenarios
from mjworm.sim.run import make_physics
from mjworm.suite import kernels
from mjworm.suite.checks import NotCopyable, check_frame_size


def task_raw(name: str, overrides: Sequence[str], preset: Sequence[str] = ()
             ) -> dict[str, Any]:
    """The scenario ``name`` from ``tasks/`` as its table, with the domain's ``preset`` then
    the task's ``overrides`` (``--set``-style ``"KEY=VALUE"`` strings) applied and checked."""
    raw = scenarios.apply_overrides(scenarios.load_raw(scenarios.checked_name(name)),
                                    [*preset, *checked_overrides(overrides)])
    scenarios.check_written(raw)
    return raw


def checked_overrides(overrides: Sequence[str]) -> tuple[str, ...]:
    """``overrides`` checked: a list of ``"KEY=VALUE"`` strings (not one string)."""
    return tuple(scenarios.checked_overrides(overrides))


def checked_n(n: Any, minimum: int) -> int:
    """The task keyword ``n``: an integer >= ``minimum`` points, else a ParameterError."""
    if not isinstance(n, int) or isinstance(n, bool) or n < minimum:
        raise ParameterError("n", n, f"must be an integer >= {minimum} (the number of mass "
                             "points)")
    return n


def checked_number(name: str, value: Any, low: float, high: float = math.inf, unit: str = "",
                   *, above: bool = False, below: bool = False) -> float:
    """``value`` as a float if it is a real number (not a bool) from ``low`` (excluded if
    ``above``) to ``high`` (excluded if ``below``, or infinite); else a ParameterError."""
    below = below or high == math.inf
    if not (isinstance(value, int | float) and not isinstance(value, bool)
            and (low < value if above else low <= value)
            and (value < high if below else value <= high)):
        interval = f"finite number {'>' if above else '>='} {low:g}" if high == math.inf \
            else f"number in {'(' if above else '['}{low:g}, {high:g}{')' if below else ']'}"
        raise ParameterError(name, value, f"must be a {interval} {unit}".rstrip())
    return float(value)


def checked_bool(name: str, value: Any) -> bool:
    """``value`` if it is True or False; else a ParameterError naming ``name``."""
    if not isinstance(value, bool):
        raise ParameterError(name, value, "must be True or False")
    return value


def checked_action(action: Any, spec: specs.Array, name: str = "action") -> np.ndarray:
    """The action as a float array of the spec's shape; a bad one (complex, not numbers,
    misshapen, not finite) raises a ValueError naming it. Every task and Gymnasium
    environment of the suite checks its actions here."""
    if type(action) is np.ndarray and action.dtype == np.float64 \
            and action.shape == spec.shape:  # the usual case, checked at once
        value = action
    else:
        try:
            if np.iscomplexobj(action) or np.asarray(action).dtype.kind not in "biuf":
                raise TypeError
            value = np.asarray(action, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} = {short_repr(action)}: must be an array of real "
                             "numbers") from None
        if value.shape != spec.shape:
            raise ValueError(f"{name} = {short_repr(action)}: must have shape {spec.shape} "
                             f"({spec.name})")
    if not all_finite(value):
        raise ValueError(f"{name} = {short_repr(action)}: must be finite")
    return value


class Environment(NotCopyable, control.Environment):
    """dm_control's Environment whose ``observation_spec`` also describes flat observations;
    copies and pickles are refused (:class:`~mjworm.suite.checks.NotCopyable`: dm_control's
    copy of its Physics lost the scenario, and a shallow copy shared the physics)."""

    rebuild = ("build another with mjworm.suite.load and the same arguments (a seed as "
               "task_kwargs['random'] gives the same episodes)")

    def observation_spec(self):
        """The task's spec, or the single flat array's spec with ``flat_observation=True``."""
        spec = super().observation_spec()
        if not self._flat_observation:
            return spec
        size = sum(int(np.prod(s.shape)) for s in spec.values())
        key = control.FLAT_OBSERVATION_KEY
        return collections.OrderedDict([(key, specs.Array((size,), np.float64, name=key))])


def make_environment(task: DomainTask, physics: DomainPhysics, time_limit: float | None,
                     control_timestep: float, environment_kwargs: dict | None) -> Environment:
    """The environment of ``task`` on ``physics``: ``time_limit`` s (None: the scenario's
    duration), the agent's step ``control_timestep`` s unless ``environment_kwargs`` give
    ``n_sub_steps`` or another (:func:`check_environment_inputs`)."""
    kwargs = dict(environment_kwargs or {})
    if "n_sub_steps" not in kwargs:
        kwargs.setdefault("control_timestep", control_timestep)
    if time_limit is None:
        time_limit = task.scenario.duration
    check_environment_inputs(time_limit, kwargs)
    env = Environment(physics, task, time_limit=time_limit, **kwargs)
    task.control_substeps = round(env.control_timestep() / physics.timestep())
    return env


def check_environment_inputs(time_limit: Any, kwargs: dict[str, Any]) -> None:
    """``time_limit`` > 0 (inf: none), ``n_sub_steps`` an integer >= 1, ``control_timestep``
    a finite number > 0 (every domain's tasks); a ParameterError naming the bad one."""
    def number(value: Any) -> bool:
        return isinstance(value, int | float | np.integer | np.floating) \
            and not isinstance(value, bool)

    if not (number(time_limit) and time_limit > 0):  # also refuses NaN
        raise ParameterError("time_limit", time_limit, "must be a number > 0 s (inf: none)")
    steps = kwargs.get("n_sub_steps")
    if steps is not None and not (isinstance(steps, int | np.integer)
                                  and not isinstance(steps, bool) and steps >= 1):
        raise ParameterError("environment_kwargs.n_sub_steps", steps,
                             "must be an integer >= 1")
    timestep = kwargs.get("control_timestep")
    if timestep is not None and not (number(timestep) and 0 < timestep < math.inf):
        raise ParameterError("environment_kwargs.control_timestep", timestep,
                             "must be a finite number > 0 s")


class DomainPhysics(NotCopyable, mujoco.Physics):
    """A domain's dm-control Physics: one chain of the scenario's body on the engine of
    ``backend`` (:func:`mjworm.sim.run.make_physics`), stepped by the one closed loop.

    Build it with the domain's ``from_scenario``. :meth:`step` runs :meth:`_advance` (one
    compiled stretch of :meth:`mjworm.core.loop.ClosedLoop.advance`) and turns a divergence
    or a state that is not finite into dm_control's ``PhysicsError``; the MjData of this
    Physics shows the state (:meth:`_show`), for rendering and named access. Time counts
    physics steps of ``integration.dt`` exactly. Copies and pickles are refused, as
    :meth:`copy` is (:class:`~mjworm.suite.checks.NotCopyable`), and :meth:`render` checks its
    frame size (dm_control's drew a width of 0 as an empty image).
    """

    #: The domain's name, in messages.
    domain_name = ""
    #: The body of the domain's chain (:data:`mjworm.core.loop.BODIES`).
    body: Body
    rebuild = "build another with Physics.from_scenario and replay the actions"
    scenario: Scenario
    backend: str
    engine: Engine

    @classmethod
    def _built(cls, scenario: Scenario, backend: str, x0: np.ndarray,
               display: Callable[[Engine], mj.MjData]) -> DomainPhysics:
        """The physics of ``scenario`` on ``backend``'s engine built at ``x0`` (B = 1),
        showing it in the MjData that ``display`` gives for the engine, in its initial state
        (:meth:`_restart`)."""
        if backend not in BACKENDS:
            raise ParameterError("backend", backend, f"must be one of {', '.join(BACKENDS)}")
        engine = make_physics(cls.checked(scenario), backend, x0)
        physics = cls(wrapper.MjData(display(engine)))
        physics.scenario, physics.backend, physics.engine = scenario, backend, engine
        physics._restart()
        return physics

    @classmethod
    def checked(cls, scenario: Scenario) -> Scenario:
        """``scenario`` if its body (``worm.body``, :func:`mjworm.core.loop.body_named`) is
        the domain's :attr:`body`; else a ParameterError naming ``worm.body``."""
        if body_named(scenario.worm.body) is not cls.body:
            raise ParameterError("worm.body", scenario.worm.body,
                                 f"the {cls.domain_name} tasks need a scenario of worm.body = "
                                 f"{cls.body.name!r}")
        return scenario

    def reset(self, keyframe_id=None) -> None:
        """Back to the initial state (:meth:`_restart`); the model is kept, its data cleared."""
        if keyframe_id is not None:
            raise ValueError(f"keyframe_id = {keyframe_id!r}: the {self.domain_name} model has no "
                             "keyframes")
        mj.mj_resetData(self.model.ptr, self.data.ptr)
        self._restart()

    def _restart(self) -> None:
        """The domain's initial state, after the data were cleared."""
        raise NotImplementedError

    def copy(self, share_model=False):
        """Not supported: the loop and the engine's state live outside this MjData."""
        raise NotImplementedError(f"{self.domain_name} Physics cannot be copied; {self.rebuild}")

    def render(self, height: int = 240, width: int = 320, *args: Any, **kwargs: Any
               ) -> np.ndarray:
        """dm_control's ``Physics.render``, its ``height`` and ``width`` checked first."""
        check_frame_size(width, height)
        return super().render(height, width, *args, **kwargs)

    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics steps of dt as one compiled stretch of the closed loop."""
        try:
            self._advance(nstep)
        except SimulationDiverged as exc:  # the engine warned, or the in-loop checks failed
            raise control.PhysicsError(f"the {self.backend} engine: {exc}") from exc
        finally:
            self.data.time = self.time()
        if not (all_finite(self.engine.x) and all_finite(self.engine.v)):
            raise control.PhysicsError(f"the {self.domain_name}'s state is not finite at "
                                       f"t = {self.time():.6g} s")
        runaway = self.body.runaway(self.scenario, self.engine)  # finite, and torn all the same
        if runaway:
            raise control.PhysicsError(f"the {self.domain_name} diverged at "
                                       f"t = {self.time():.6g} s: {runaway}")
        self._show()

    def _advance(self, nstep: int) -> None:
        """``nstep`` steps of the closed loop on the engine."""
        raise NotImplementedError

    def _show(self) -> None:
        """The engine's state into this Physics' MjData, after a step."""

    def steps(self) -> int:
        """Physics steps taken since the start."""
        raise NotImplementedError

    def timestep(self) -> float:
        """s, the engine's step dt."""
        return self.scenario.integration.dt

    def time(self) -> float:
        """s, elapsed time: physics steps times dt (exact, as in the runner)."""
        return self.steps() * self.scenario.integration.dt

    def positions(self) -> np.ndarray:
        """m, the points' positions, head first."""
        return self.engine.x[0].copy()

    def velocities(self) -> np.ndarray:
        """m/s, the points' velocities."""
        return self.engine.v[0].copy()

    def head_position(self) -> Any:
        """m, the head's position."""
        return self.engine.x[0, 0].copy()

    def head_velocity(self) -> Any:
        """m/s, the head's velocity."""
        return self.engine.v[0, 0].copy()


class DomainTask(base.Task):
    """A domain's task: its scenario and N, the action's specs (:meth:`action_spec`, built
    once from the domain's :meth:`_make_action_spec`), its check and linear map onto the
    physical bounds (:meth:`to_physical`), and the observation spec from the domain's
    :meth:`_shapes` and a task's :meth:`_extra_shapes`.

    Actions lie in [-1, 1], mapped linearly onto :meth:`physical_action_spec`; with
    ``physical_actions=True`` the action is in physical units.
    """

    def __init__(self, scenario: Scenario, random=None, *, physical_actions: bool = False
                 ) -> None:
        super().__init__(random=random)
        self.scenario = scenario
        self.n = scenario.worm.n
        self.physical_actions = checked_bool("physical_actions", physical_actions)
        #: Physics steps per control step (set by :func:`make_environment`).
        self.control_substeps = 1
        self._action_spec: specs.BoundedArray | None = None
        self._physical_spec: specs.BoundedArray | None = None
        self._action_map: tuple[np.ndarray, ...] | None = None  # bounds, centre, half-range
        #: The action (A,) in physical units that the last :meth:`before_step` applied.
        self.physical_action: np.ndarray | None = None

    def action_spec(self, physics: Any = None) -> specs.BoundedArray:
        """The action's spec (built once): [-1, 1], or physical with ``physical_actions``."""
        if self._action_spec is None:
            physical = self.physical_action_spec()
            self._action_spec = physical if self.physical_actions else specs.BoundedArray(
                physical.shape, np.float64, -np.ones(physical.shape), np.ones(physical.shape),
                name=f"{physical.name}_normalized")
        return self._action_spec

    def physical_action_spec(self) -> specs.BoundedArray:
        """The action in physical units and its bounds (built once)."""
        if self._physical_spec is None:
            self._physical_spec = self._make_action_spec()
        return self._physical_spec

    def _make_action_spec(self) -> specs.BoundedArray:
        raise NotImplementedError

    def to_physical(self, action: np.ndarray) -> np.ndarray:
        """The actions (..., A), clipped to the action spec, in physical units.

        Normalised actions map linearly from [-1, 1] onto :meth:`physical_action_spec`.
        """
        action = np.asarray(action, dtype=float)
        actions = action.reshape(-1, action.shape[-1])
        physical = np.empty(actions.shape)
        self._physical_into(actions, physical)
        return physical.reshape(action.shape)

    def _physical_into(self, actions: np.ndarray, out: np.ndarray) -> None:
        """:meth:`to_physical` of float actions (B, A), into ``out`` (B, A)."""
        if self._action_map is None:
            spec, physical = self.action_spec(), self.physical_action_spec()
            low, high = physical.minimum, physical.maximum
            self._action_map = (spec.minimum, spec.maximum, (high + low) / 2, (high - low) / 2)
        low, high, centre, half = self._action_map
        kernels.physical_into(actions, low, high, centre, half, not self.physical_actions, out)

    def before_step(self, action, physics: DomainPhysics) -> None:
        """Apply the action (checked, clipped to the spec) over the control step."""
        self.physical_action = self._hold(checked_action(action, self.action_spec()), physics)

    def _hold(self, action: np.ndarray, physics: DomainPhysics) -> np.ndarray:
        """Hold the checked action (A,) over the control step; the physical action (A,)."""
        raise NotImplementedError

    def observation_spec(self, physics: Any = None) -> collections.OrderedDict:
        """Shapes of ``get_observation`` (all float64)."""
        shapes = {**self._shapes(), **self._extra_shapes()}
        return collections.OrderedDict((k, specs.Array(s, np.float64, name=k))
                                       for k, s in shapes.items())

    def _shapes(self) -> dict[str, tuple[int, ...]]:
        """The domain's observations and their shapes."""
        raise NotImplementedError

    def _extra_shapes(self) -> dict[str, tuple[int, ...]]:
        """A task's own observations after the domain's."""
        return {}
