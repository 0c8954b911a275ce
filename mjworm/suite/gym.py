"""Gymnasium environments of the suite: one worm, and many worms in one compiled batch.

``import mjworm`` registers two ids per task of :data:`mjworm.suite.ALL_TASKS` (see
:func:`gym_id`): ``mjworm/WormExample1-v0`` ... ``mjworm/WormExample5-v0`` and
``mjworm/WormGait-v0`` observe absolute positions and the time; the ``-v1`` ids the
egocentric observations (``egocentric=True``: positions relative to the centre of mass, no
time, each point's backward slip, the interval's phase in the gait task). Keyword arguments
of ``gymnasium.make`` go to the task::

    import gymnasium as gym
    import mjworm  # registers the ids

    env = gym.make("mjworm/WormGait-v0", n=7, overrides=["ramp.slope_deg=40"])
    envs = gym.make_vec("mjworm/WormGait-v0", num_envs=64, vectorization_mode="vector_entry_point",
                        backend="ode")

- :class:`WormEnv` is a native ``gymnasium.Env`` over the dm-control environment of the task
  (:func:`mjworm.suite.load`): the same physics, observations and reward. The observation is
  the dm-control observation flattened in spec order (:attr:`WormEnv.observation_slices` names
  the parts), the action the task's normalised action in [-1, 1] (``physical_actions=True``:
  physical units); ``info["physical_action"]`` is the action applied, in N (force tasks) or
  ``(a, Hz)`` (gait task). ``backend="ode"`` runs it on the ODE engine (one worm of the
  vector environment).
- :class:`WormVectorEnv` is a ``gymnasium.vector.VectorEnv`` of ``num_envs`` worms stepped as
  one batch by one :class:`~mjworm.core.loop.ClosedLoop` on either engine (``backend="ode"``
  or ``"mujoco"``), with the task's own observation, action and reward code
  (:class:`mjworm.suite.worms.Worms`). It resets a finished worm in the same step
  (``AutoresetMode.SAME_STEP``: the last observation is in ``info["final_obs"]``). Worm b of
  ``reset(seed=s)`` runs the episode of a single environment reset with
  ``seed=(s + b) mod 2**32``.

- :class:`SnakeEnv` is a snake task, and :class:`SnakeVectorEnv` (the snake ids' vector
  entry point) Gymnasium's SyncVectorEnv of ``num_envs`` of them.

Episodes end by truncation at the task's time limit; a worm whose state turns non-finite (or
a MuJoCo step that fails) ends its episode as terminated, with ``info["diverged"]``.
``gymnasium.make`` returns the environment itself, without Gymnasium's order enforcer and
checker wrappers (:data:`mjworm._gymnasium.UNWRAPPED`): every environment refuses a step
before its first reset, and copies and pickles (:class:`mjworm.suite.checks.NotCopyable`).
"""

from __future__ import annotations

import dataclasses
import functools
import os
from collections.abc import Sequence
from typing import Any

import gymnasium
import mujoco as mj
import numpy as np
from dm_control.rl import control
from dm_env import specs
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, SyncVectorEnv, VectorEnv
from gymnasium.vector.utils import batch_space

from mjworm._gymnasium import gym_id, register_envs
from mjworm.core.params import Scenario
from mjworm.errors import ParameterError, SimulationDiverged
from mjworm.sim import BACKENDS
from mjworm.sim.run import make_physics
from mjworm.suite import build_environment, kernels
from mjworm.suite.checks import NotCopyable, check_frame_size
from mjworm.suite.domain import DomainTask, checked_action
from mjworm.suite.worm import Crawl
from mjworm.suite.worms import Worms
from mjworm.viz import video

__all__ = ["SnakeEnv", "WormEnv", "WormVectorEnv", "gym_id", "register_envs"]

RENDER_FPS = 30  # frames per second that render_mode "rgb_array" advertises


def _spaces(task: DomainTask) -> tuple[spaces.Box, spaces.Box, dict[str, slice]]:
    """The action and observation spaces of a task, and where each observation lies."""
    spec = task.action_spec()
    dtype = np.float64 if task.physical_actions else np.float32
    action_space = spaces.Box(spec.minimum.astype(dtype), spec.maximum.astype(dtype),
                              shape=spec.shape, dtype=dtype)
    slices, offset = {}, 0
    for name, value in task.observation_spec().items():
        size = int(np.prod(value.shape))
        slices[name] = slice(offset, offset + size)
        offset += size
    observation_space = spaces.Box(-np.inf, np.inf, shape=(offset,), dtype=np.float64)
    return action_space, observation_space, slices


def _physical_space(task: DomainTask) -> spaces.Box:
    """The task's action in physical units, as a space."""
    spec = task.physical_action_spec()
    return spaces.Box(spec.minimum, spec.maximum, dtype=np.float64)


class _Frames:
    """Renders worm states with the video renderer (:class:`mjworm.viz.video.TrajectoryRenderer`).

    Each frame is a one-sample trajectory; the renderer is rebuilt when the slope changes, so
    the ramp is drawn at the slope the worm is on.
    """

    def __init__(self, scenario: Scenario, width: int, height: int, label: str) -> None:
        self.scenario = scenario
        self.label = label
        self.options = video.VideoOptions(width=width, height=height, fps=RENDER_FPS,
                                          speed=1.0)
        self.renderer: video.TrajectoryRenderer | None = None
        self.slope_deg: float | None = None

    def frame(self, sample: dict[str, np.ndarray]) -> np.ndarray:
        """The RGB frame (height, width, 3) of a sample (t, x, v, spike_force, ... (1, ...))."""
        slope = float(sample["slope_deg"][0])
        if self.renderer is None or slope != self.slope_deg:
            self.close()
            ramp = dataclasses.replace(self.scenario.ramp, slope_deg=slope, changes=())
            scenario = dataclasses.replace(self.scenario, ramp=ramp)
            self.renderer = video.TrajectoryRenderer(scenario, sample, self.options,
                                                     label=self.label)
            self.slope_deg = slope
        self.renderer.trajectory = sample
        self.renderer.t = sample["t"]
        self.renderer.scheduled = sample.get("scheduled_rest")
        return self.renderer.frame(float(sample["t"][0]))

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None


#: The keys of the info dict of both environments that :func:`_info_arrays` fills, in order.
INFO_KEYS = ("time", "distance", "peak_spike_force", "peak_actuator_force", "backward_slip",
             "max_backward_slip")


def _info_arrays(worms: Worms) -> np.ndarray:
    """Each worm's :data:`INFO_KEYS`, (6, B) (:func:`kernels.info_into`): time since its
    reset (s), mean advance since its start (m), peak spike and actuator forces of the last
    control step (N), the largest backward slip of a point over that step (m) and the largest
    drop of a point below its own highest position since the reset (m; ``max_backward_slip``
    of ``summary.json``). Both slips are 0 on ideal spikes."""
    out = np.empty((len(INFO_KEYS), worms.batch))
    kernels.info_into(worms.steps, worms.dt, worms.engine.x, worms.loop.mean_start,
                      worms.peaks, worms.x_before, worms.loop.slip.backward_slip, out)
    return out


def _check_render(env: Any, render_mode: str | None, width: int, height: int) -> None:
    """``env.render_mode``: None or one of its metadata's, the frame size checked first."""
    check_frame_size(width, height)
    if render_mode is not None and render_mode not in env.metadata["render_modes"]:
        raise ParameterError("render_mode", render_mode, "must be None or 'rgb_array'")
    env.render_mode = render_mode


def _warn_no_render_mode(env: Any) -> None:
    """Gymnasium's warning for ``render()`` without a render mode (as its own envs give)."""
    gymnasium.logger.warn(
        "You are calling render method without specifying any render mode. You can specify "
        f"the render_mode at initialization, e.g. gymnasium.make({env.spec.id!r}, "
        'render_mode="rgb_array")' if getattr(env, "spec", None) is not None else
        "You are calling render method without specifying any render mode. You can specify "
        'the render_mode at initialization, e.g. render_mode="rgb_array"')


def _sample(worms: Worms, worm: int) -> dict[str, np.ndarray]:
    """Worm ``worm``'s state as a one-sample trajectory for :class:`_Frames`: with the
    built-in controller the points its gait has resting (``scheduled_rest``), else
    ``forces_from_agent`` (the agent's forces, no gait)."""
    engine, loop = worms.engine, worms.loop
    sample = {"t": np.array([worms.time()[worm]]), "x": engine.x[worm][None].copy(),
              "v": engine.v[worm][None].copy(),
              "spike_force": engine.spike_force[worm][None].copy(),
              "slope_deg": np.array([float(loop.slope_deg[worm])]),
              "gait_a": np.array([int(loop.gait_a[worm])]),
              "frequency": np.array([float(loop.frequency[worm])]),
              "gain": np.array([float(loop.gain[worm])])}
    if worms.builtin_controller:
        sample["scheduled_rest"] = (loop.schedule.moving[worm] == 0)[None]
    else:
        sample["forces_from_agent"] = np.array([True])
    return sample


def _frame_label(task: str, scenario: Scenario, backend: str) -> str:
    """The frames' label: the task, the scenario it is based on, and the engine."""
    return f"worm/{task} task ({scenario.name}) [{backend}]"


#: Bytes a worm of N = 10 of :class:`WormVectorEnv` holds after its first reset (about
#: 30 KiB measured), with a margin; scaled by N / 10 for other sizes.
VECTOR_ENV_BYTES_PER_WORM = 64 * 2**10


def available_memory() -> int | None:
    """Bytes the machine can still give this process (MemAvailable), or None if unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


#: Bytes one :class:`SnakeEnv` of N = 21 holds after its first reset (4.7 MiB measured: its
#: MuJoCo model and data, the planar engine), with a margin; scaled by N / 21.
SNAKE_ENV_BYTES = 8 * 2**20


def check_num_envs(num_envs: object, n: int | None = None, *,
                   bytes_each: float | None = None, what: str = "worms") -> int:
    """``num_envs`` an integer >= 1 and, given the chains' ``n`` points, one that the
    machine's memory can hold at ``bytes_each`` per environment (default: a worm of
    :class:`WormVectorEnv`, :data:`VECTOR_ENV_BYTES_PER_WORM` scaled by N / 10); a
    ParameterError naming it if not. The message names ``what`` of N points."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) \
            or num_envs < 1:
        raise ParameterError("num_envs", num_envs, "must be an integer >= 1")
    if n is None:
        return int(num_envs)
    if bytes_each is None:
        bytes_each = VECTOR_ENV_BYTES_PER_WORM * max(1.0, n / 10)
    needed = int(num_envs) * bytes_each
    available = available_memory()
    if available is not None and needed > available:
        raise ParameterError("num_envs", num_envs,
                             f"needs about {needed / 2**30:.1f} GiB for {what} of N = {n}, "
                             f"more than the {available / 2**30:.1f} GiB this machine has "
                             f"free; at most about {int(available / bytes_each)} here")
    return int(num_envs)


def check_seed(seed: object, num_envs: int) -> list[int] | None:
    """Each worm's seed for ``reset(seed=...)``: None; one integer s in [0, 2**32), which
    gives worm b the seed ``(s + b) mod 2**32``; or ``num_envs`` such integers. A
    ParameterError naming ``seed`` if not."""
    def valid(value: object) -> bool:
        return isinstance(value, int | np.integer) and not isinstance(value, bool) \
            and 0 <= value < 2**32

    if seed is None:
        return None
    if valid(seed):
        return [(int(seed) + b) % 2**32 for b in range(num_envs)]
    if isinstance(seed, str | bytes) or not isinstance(seed, Sequence | np.ndarray) \
            or len(seed) != num_envs or not all(valid(s) for s in seed):
        raise ParameterError("seed", seed, f"must be None, an integer in [0, 2**32), or "
                             f"{num_envs} such integers (one per worm)")
    return [int(s) for s in seed]


class _TaskEnv(NotCopyable, gymnasium.Env):
    """A suite task's dm-control environment (:attr:`dm_env`, or a one-worm vector
    environment, :attr:`vector`) as a ``gymnasium.Env``: what :class:`WormEnv` and
    :class:`SnakeEnv` share. The observation is the dm-control
    observation flattened in spec order (:attr:`observation_slices` names the parts), the
    action the task's (normalised unless ``physical_actions``); a step after the episode
    ended raises ``ResetNeeded``, a step whose physics fails ends the episode as terminated
    with ``info["diverged"]``; ``info["physical_action"]`` is the action applied. A domain
    supplies :meth:`_info` and the rendering."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": RENDER_FPS}

    def _serve(self, task: DomainTask) -> None:
        """Serve ``task``: its scenario and spaces, no episode yet."""
        self.task = task
        self.scenario = task.scenario
        self.physical_action_space = _physical_space(task)
        self.action_space, self.observation_space, self.observation_slices = _spaces(task)
        #: dm-control's TimeStep of the last reset or step (for policies that read it)
        self.time_step = None
        self._last_physical = np.zeros(self.action_space.shape)
        self._ended = True  # before the first reset, or the episode ended: reset first

    def _flat(self, observation: dict) -> np.ndarray:
        """The observation flattened in spec order (a new array)."""
        return np.concatenate([np.ravel(value) for value in observation.values()])

    def reset(self, *, seed: int | None = None, options: dict | None = None
              ) -> tuple[np.ndarray, dict]:
        """A new episode; ``seed`` fixes its random start (the task's random state)."""
        if seed is not None:
            check_seed(seed, 1)
        super().reset(seed=seed)
        self._ended = False
        self._last_physical = np.zeros(self.action_space.shape)
        if self.vector is not None:
            observation, info = self.vector.reset(seed=seed)
            return observation[0], _first(info)
        if seed is not None:
            self.task._random = np.random.RandomState(seed)  # dm_control's Task keeps it here
        self.time_step = self.dm_env.reset()
        return self._flat(self.time_step.observation), self._info()

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict]:
        """One control step: observation, reward in [0, 1], terminated, truncated, info.

        The action is checked as the suite checks it (an array of real, finite numbers of
        the action's shape; a complex one is refused). After an episode ended (terminated or
        truncated) a step raises ``gymnasium.error.ResetNeeded``: call :meth:`reset`.
        """
        if self._ended:
            raise gymnasium.error.ResetNeeded(
                "step before the first reset or after the episode ended (terminated or "
                "truncated): call reset() first")
        action = checked_action(action, self.task.action_spec())
        if self.vector is not None:
            return self._vector_step(action)
        self.task.physical_action = None
        try:
            step = self.time_step = self.dm_env.step(action)
        except control.PhysicsError as exc:
            step, diverged = None, str(exc)
        physical = self.task.physical_action  # None if dm_control reset instead of a step
        self._last_physical = self.task.to_physical(action) if physical is None else physical
        if step is None:
            self._ended = True
            observation = self._flat(self.task.get_observation(self.dm_env.physics))
            return observation, 0.0, True, False, self._info(diverged=diverged)
        self._ended = bool(step.last())
        terminated = bool(step.last() and step.discount == 0.0)
        return (self._flat(step.observation), float(step.reward), terminated,
                self._ended and not terminated, self._info())

    #: The one-worm vector environment that steps instead of dm-control (None: dm-control).
    vector: WormVectorEnv | None = None

    def _vector_step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """:meth:`step` on the one-worm vector environment: its row, and at the end of the
        episode the last observation (the vector environment has already started over)."""
        observation, reward, terminated, truncated, info = self.vector.step(action[None])
        if terminated[0] or truncated[0]:
            self._ended = True
            observation = info["final_obs"]
            info = info["final_info"]
        return (observation[0].copy(), float(reward[0]), bool(terminated[0]),
                bool(truncated[0]), _first(info))

    def _info(self, **extra: Any) -> dict:
        raise NotImplementedError


class WormEnv(_TaskEnv):
    """One worm of a suite task as a ``gymnasium.Env``.

    ``task`` is a suite task name; other keyword arguments go to the task (``n``,
    ``overrides``, ``ground``, ``time_limit``, ``physical_actions``, ``exact_start``,
    ``egocentric``, ...), and ``environment_kwargs`` to dm_control's Environment
    (``control_timestep``, ``n_sub_steps``). ``render_mode="rgb_array"`` renders with mjworm's
    video renderer (``width`` x ``height``), headless through EGL.

    ``backend="mujoco"`` (the default) steps the dm-control environment (:attr:`dm_env`,
    :attr:`time_step`); ``backend="ode"`` one worm of :class:`WormVectorEnv` on the ODE
    engine, the same episodes (bitwise those of the vector environment, to rounding those
    of MuJoCo) at a fraction of the cost, without ``dm_env`` and ``time_step`` (None).
    """

    def __init__(self, task: str = "gait", *, backend: str = "mujoco",
                 render_mode: str | None = None, width: int = 640, height: int = 360,
                 environment_kwargs: dict | None = None, **task_kwargs: Any) -> None:
        _check_render(self, render_mode, width, height)
        if backend not in BACKENDS:
            raise ParameterError("backend", backend, f"must be one of {', '.join(BACKENDS)}")
        self.task_name = task
        self.backend = backend
        self._frames = None
        if backend == "ode":
            #: The one-worm vector environment behind ``backend="ode"`` (None on MuJoCo).
            self.vector = WormVectorEnv(1, task, backend="ode", render_mode=render_mode,
                                        width=width, height=height,
                                        environment_kwargs=environment_kwargs, **task_kwargs)
            self.dm_env = None
            self._serve(self.vector.task)
            return
        self.dm_env = build_environment("worm", task, task_kwargs, environment_kwargs)
        self._serve(self.dm_env.task)
        self.time_step = self.dm_env.reset()
        if render_mode:
            self._frames = _Frames(self.scenario, width, height,
                                   _frame_label(task, self.scenario, backend))

    def _flat(self, observation: dict) -> np.ndarray:
        """The task's flat observation behind ``observation`` (a copy)."""
        return self.task.flat_observation.copy()

    def _info(self, **extra: Any) -> dict:
        values = _info_arrays(self.dm_env.physics.worms)[:, 0].tolist()
        return {"physical_action": self._last_physical.copy(),
                **dict(zip(INFO_KEYS, values, strict=True)), **extra}

    def render(self) -> np.ndarray | None:
        """The current frame (height, width, 3) with ``render_mode="rgb_array"``; without a
        render mode None, with Gymnasium's warning."""
        if self.render_mode is None:
            _warn_no_render_mode(self)
            return None
        if self.vector is not None:
            return self.vector.render()[0]
        return self._frames.frame(_sample(self.dm_env.physics.worms, 0))

    def close(self) -> None:
        """Free the renderer's OpenGL context."""
        if self.vector is not None:
            self.vector.close()
        if self._frames is not None:
            self._frames.close()


def _first(info: dict) -> dict:
    """The vector environment's info of its one worm: each array's first element."""
    out = {}
    for key, value in info.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        value = value[0]
        out[key] = value.copy() if isinstance(value, np.ndarray) else \
            (value.item() if isinstance(value, np.generic) else value)
    return out


class WormVectorEnv(NotCopyable, VectorEnv):
    """``num_envs`` worms of a suite task, stepped as one compiled batch on ``backend``.

    Observations, actions, rewards and episode lengths are those of :class:`WormEnv` for the
    same task keyword arguments; ``backend`` is ``"ode"`` (the fastest) or ``"mujoco"`` (one
    model with a chain per worm).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": RENDER_FPS,
                "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int = 8, task: str = "gait", *, backend: str = "ode",
                 render_mode: str | None = None, width: int = 320, height: int = 180,
                 environment_kwargs: dict | None = None, **task_kwargs: Any) -> None:
        check_num_envs(num_envs)  # its type, before anything is built
        _check_render(self, render_mode, width, height)
        template = build_environment("worm", task, task_kwargs, environment_kwargs)
        self.task_name = task
        self.task: Crawl = template.task
        self.scenario = self.task.scenario
        num_envs = check_num_envs(num_envs, self.scenario.worm.n)  # the memory it needs
        self.backend = backend
        self.num_envs = num_envs
        self.substeps = self.task.control_substeps
        # dm_control's episode length in control steps (an episode ends when it is reached)
        self.step_limit = template._step_limit  # noqa: SLF001 -- set by its constructor
        template.reset()
        self.single_action_space, self.single_observation_space, self.observation_slices = \
            _spaces(self.task)
        # the task now serves the batch (its loop and gearboxes), not the template
        loop = self.task.make_loop(num_envs)
        engine = make_physics(self.scenario, backend, loop.initial_positions())
        self.worms = Worms(engine, loop, builtin_controller=self.task.builtin_controller)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.physical_action_space = _physical_space(self.task)
        self.elapsed = np.zeros(num_envs, dtype=np.int64)  # control steps of each episode
        self._randoms = [np.random.RandomState() for _ in range(num_envs)]
        self._last_physical = np.zeros((num_envs,) + self.physical_action_space.shape)
        self._frames = _Frames(self.scenario, width, height,
                               _frame_label(task, self.scenario, backend)) \
            if render_mode else None

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict | None = None
              ) -> tuple[np.ndarray, dict]:
        """New episodes for every worm (or those of ``options["reset_mask"]``).

        ``seed=s`` (an integer in [0, 2**32)) seeds worm b with ``(s + b) mod 2**32``; a
        sequence gives each worm its seed (:func:`check_seed`).
        """
        seeds = check_seed(seed, self.num_envs)
        super().reset(seed=int(seed) if seeds is not None and not isinstance(
            seed, Sequence | np.ndarray) else None)
        if seeds is not None:
            for random, worm_seed in zip(self._randoms, seeds, strict=True):
                random.seed(worm_seed)  # as RandomState(worm_seed), 60 times faster
        mask = np.ones(self.num_envs, dtype=bool)
        if options is not None and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
            if mask.shape != (self.num_envs,):
                raise ParameterError("reset_mask", options["reset_mask"],
                                     f"must be {self.num_envs} booleans")
        self._start(mask)
        return self.task.observe_flat(self.worms), self._info()

    def _start(self, mask: np.ndarray) -> None:
        """Reset the worms of ``mask``; when all of them, the batch's clock starts at 0 too."""
        if mask.all():
            self.worms.clock = 0
        indices = np.flatnonzero(mask)
        self.task.start_worms(self.worms, indices.tolist(),
                              [self._randoms[worm] for worm in indices])
        self.elapsed[indices] = 0
        self._last_physical[indices] = 0.0

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """One control step of every worm; a finished worm starts over in the same step."""
        actions = self._checked_actions(actions)
        physical = self.task.apply_actions(actions, self.worms)
        diverged = ""
        try:
            self.worms.step(self.substeps)
        except SimulationDiverged as exc:
            diverged = str(exc)
        engine = self.worms.engine
        rewards = self.task.rewards(self.worms)
        terminated = np.empty(self.num_envs, dtype=bool)
        truncated = np.empty(self.num_envs, dtype=bool)
        flags = kernels.step_outcome_into(engine.x, engine.v, bool(diverged), self.elapsed,
                                          float(self.step_limit), rewards, terminated,
                                          truncated)
        observation = self.task.observe_flat(self.worms)
        self._last_physical = physical
        info = self._info()
        if flags & kernels.ANY_TERMINATED:
            info["diverged"] = np.where(terminated, diverged or "non-finite state", "")
        if flags & kernels.ANY_DONE:
            done = terminated | truncated
            info["final_obs"] = np.where(done[:, None], observation, np.nan)
            info["final_info"] = {key: value for key, value in info.items()
                                  if key not in ("final_obs",)}
            info["_final_obs"] = done
            self._start(done)
            observation = np.where(done[:, None], self.task.observe_flat(self.worms),
                                   observation)
        return observation, rewards, terminated, truncated, info

    def _checked_actions(self, actions) -> np.ndarray:
        """The actions as floats (B, A); a complex, misshapen or non-finite one raises."""
        spec = specs.Array(self.action_space.shape, np.float64,
                           name="actions (num_envs, action size)")
        return checked_action(actions, spec, "actions")

    def _info(self) -> dict:
        return {"physical_action": self._last_physical.copy(),
                **dict(zip(INFO_KEYS, _info_arrays(self.worms), strict=True))}

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One frame per worm with ``render_mode="rgb_array"``; without a render mode None,
        with Gymnasium's warning."""
        if self._frames is None:
            _warn_no_render_mode(self)
            return None
        return tuple(self._frames.frame(_sample(self.worms, b)) for b in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        """Free the renderer's OpenGL context."""
        if self._frames is not None:
            self._frames.close()


class SnakeEnv(_TaskEnv):
    """A snake task (``crawl`` or ``reach``, :mod:`mjworm.suite.snake`) as a ``gymnasium.Env``.

    The dm-control environment of the task (:attr:`dm_env`) on ``backend`` (``"mujoco"``,
    the default, or ``"ode"``: the planar engine under the planar loop), as
    :class:`_TaskEnv` steps it; the action is the normalised bending torques in [-1, 1]
    (``physical_actions=True``: N m). Other keyword arguments go to the task (``scenario``,
    ``n``, ``overrides``, ``time_limit``, ``torque_bound``, ...), ``environment_kwargs`` to
    dm_control's Environment. ``render_mode="rgb_array"`` renders the planar MuJoCo scene
    from ``camera`` (``top``, ``side`` or ``overview``), headless. Episodes end by truncation
    at the time limit, or (``reach`` with ``terminate_at_target=True``) as terminated at the
    target.
    """

    def __init__(self, task: str = "crawl", *, backend: str = "mujoco",
                 render_mode: str | None = None, width: int = 640, height: int = 360,
                 camera: str = "top", environment_kwargs: dict | None = None,
                 **task_kwargs: Any) -> None:
        _check_render(self, render_mode, width, height)
        self.task_name = task
        self.backend = backend
        self.width, self.height, self.camera = width, height, camera
        self.dm_env = build_environment("snake", task, {**task_kwargs, "backend": backend},
                                        environment_kwargs)
        self._serve(self.dm_env.task)
        if render_mode is not None and mujoco_camera_id(self.dm_env.physics, camera) < 0:
            raise ParameterError("camera", camera, "must be 'top', 'side' or 'overview'")
        self._renderer: mj.Renderer | None = None

    def _info(self, **extra: Any) -> dict:
        physics = self.dm_env.physics
        displacement = self.task.frame @ physics.displacement()
        info = {"physical_action": self._last_physical.copy(), "time": physics.time(),
                "forward_distance": float(displacement[0]),
                "lateral_distance": float(displacement[1])}
        if self.task_name == "reach":
            info["target_distance"] = self.task.target_distance_of(physics)
        return {**info, **extra}

    def render(self) -> np.ndarray | None:
        """The current frame (height, width, 3) from :attr:`camera` with
        ``render_mode="rgb_array"`` (MuJoCo's renderer on the physics' display model, as
        ``physics.render``); without a render mode None, with Gymnasium's warning."""
        if self.render_mode is None:
            _warn_no_render_mode(self)
            return None
        physics = self.dm_env.physics
        if self._renderer is None:
            self._renderer = mj.Renderer(physics.model.ptr, self.height, self.width)
        self._renderer.update_scene(physics.data.ptr, camera=self.camera)
        return self._renderer.render()

    def close(self) -> None:
        """Free the renderer's OpenGL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class SnakeVectorEnv(NotCopyable, SyncVectorEnv):
    """``num_envs`` :class:`SnakeEnv` stepped in turn: Gymnasium's SyncVectorEnv, the snake
    ids' vector entry point (``gymnasium.make_vec``), with ``num_envs`` checked before more
    than one snake is built (an integer >= 1 that the machine's memory can hold,
    :data:`SNAKE_ENV_BYTES` each) and copies refused. Keyword arguments go to every
    :class:`SnakeEnv`."""

    def __init__(self, num_envs: int = 1, task: str = "crawl", **kwargs: Any) -> None:
        check_num_envs(num_envs)  # its type, before anything is built
        first = SnakeEnv(task, **kwargs)
        n = first.scenario.worm.n
        try:
            check_num_envs(num_envs, n, bytes_each=SNAKE_ENV_BYTES * max(1.0, n / 21),
                           what="snakes")
        except ParameterError:
            first.close()
            raise
        makers = [lambda: first] + [functools.partial(SnakeEnv, task, **kwargs)
                                    for _ in range(int(num_envs) - 1)]
        super().__init__(makers)


def mujoco_camera_id(physics: Any, name: str) -> int:
    """The id of the camera ``name`` in a dm-control physics' model, -1 if it has none."""
    if not isinstance(name, str):
        return -1
    return mj.mj_name2id(physics.model.ptr, mj.mjtObj.mjOBJ_CAMERA, name)
