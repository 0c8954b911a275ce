"""Snake domain: a planar chain (``worm.body = "planar"``) driven by the agent's bending torques.

In the style of dm_control's ``suite/swimmer.py``: a :class:`Physics` subclass names the
quantities, two :class:`~dm_control.suite.base.Task` subclasses define observations and reward,
and factories registered in :data:`SUITE` build the environments. The body is the scenario's
planar chain, by default PyElastica's continuum snake (``tasks/elastica_snake.toml``: N = 21
points, 0.35 m, on its anisotropic Froude-number friction) with ``controller.enabled = false``
and ``gait.reference = "serpenoid"``, so that the planar loop leaves the actuators to the agent,
and with its bending joints damped (:func:`critical_bending_damping`: the rod's chain has no
bending damping, and a random agent's torques would tear it apart).

Tasks (tag ``benchmarking``):

- ``crawl``: move forward, along the initial heading +x, as fast as possible.
- ``reach``: bring the centre of mass onto a target point on the ramp, drawn at every episode
  start ``U(1, 2.5)`` body lengths from the starting centre of mass, within 60 degrees of
  the initial heading (ahead and to both sides).

**Action.** The N-2 bending torques tau_i (N m, at the inner points; a tau_i acts as the
joint's spring ``k_b theta_i`` does (:mod:`mjworm.core.planar_body`), so a positive one bends
the chain to the right, towards ``theta_i = -tau_i / k_b``), normalised to [-1, 1] times
``torque_bound`` (default :data:`TORQUE_BOUND` = 5e-3 N m: PyElastica's muscle-torque spline
peaks at 4.2e-3 N m). With ``axial_force_bound`` (N) the N-1 axial tensions u_j follow the
torques, normalised the same way. ``physical_actions=True``: the action in N m (and N). The
action is held over the control step (:data:`CONTROL_TIMESTEP` = 0.02 s, 50 physics steps of
4e-4 s).

**Physics.** Each physics step is one step of the planar loop
(:meth:`mjworm.core.loop.ClosedLoop.advance`) on the planar engine of ``backend``:
``"mujoco"`` (:class:`~mjworm.engines.mujoco.planar.PlanarMujocoPhysics`, the default) or
``"ode"`` (:class:`~mjworm.engines.ode_planar.PlanarOdePhysics`). The dm_control physics
wraps the planar MuJoCo scene (:func:`~mjworm.engines.mujoco.planar.planar_scene_spec`, with
a target site and an ``overview`` camera added) as a display: after every step its ``qpos``
is set from the engine's positions (:func:`~mjworm.engines.mujoco.planar.joint_positions`),
so ``physics.render(camera_id="top")`` shows the chain on either engine.

**Start.** The chain lies at rest along +x with the head at the origin, each bending angle
drawn from ``U(-start_noise, start_noise)`` (0.02 rad; the link lengths exactly l0).

**Observations** (float64, translation-invariant, in the frame of the initial heading: x
forward, y to the left): ``positions`` (N, 2) relative to the centre of mass, ``velocities``
(N, 2), ``bending_angles`` and ``bending_rates`` (N-2,), ``com_velocity`` (2,); ``reach``
adds ``target`` (2,), the vector from the centre of mass to the target.

**Rewards** per control step, in [0, 1]::

    crawl:  r = clip(v / v_ref, 0, 1) * (1 - w mean(a_k^2))
    reach:  r = tolerance(|target - com|, bounds=(0, radius), margin, sigmoid="linear")

with ``v`` the centre of mass's forward displacement over the step divided by its duration,
``v_ref`` = ``reference_speed`` (0.03 m/s, about PyElastica's snake's 0.028 m/s), ``a`` the
normalised action (clipped to [-1, 1]) and ``w`` = ``control_cost`` (0.1): a full-amplitude
action costs at most a tenth of the reward (dm_control's walker puts its control cost the same
way, as a factor, so the reward stays in [0, 1]). The reach reward is 1 within ``radius``
(0.2 body lengths) of the target and falls linearly to 0 at ``margin`` (3 body lengths) beyond
it; with ``terminate_at_target=True`` the episode ends (discount 0) once the centre of mass is
within ``radius``.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import mujoco as mj
import numpy as np
from dm_control.utils import containers, rewards
from dm_env import specs

from mjworm.core.bodies import PLANAR
from mjworm.core.bodies.planar import straight_positions
from mjworm.core.geometry import centre_of_mass, heading_frame
from mjworm.core.loop import ClosedLoop
from mjworm.core.params import Scenario
from mjworm.core.planar_body import bending_angles_into, rod_chain
from mjworm.engines.mujoco.planar import joint_positions, planar_scene_spec
from mjworm.errors import ParameterError
from mjworm.sim import scenario as scenarios
from mjworm.suite import domain
from mjworm.suite.domain import checked_bool, checked_number

SUITE = containers.TaggedTasks()

DEFAULT_SCENARIO = "elastica_snake"
#: Set before the task's own overrides: the planar loop leaves the actuators to the agent.
SNAKE_OVERRIDES = ("controller.enabled=false", 'gait.reference="serpenoid"')

CONTROL_TIMESTEP = 0.02  # s, the agent's step
CRAWL_TIME_LIMIT = 20.0  # s, 10 periods of PyElastica's 0.5 Hz wave
REACH_TIME_LIMIT = 40.0  # s
TORQUE_BOUND = 5e-3  # N m, the bending torque of a normalised action of 1
REFERENCE_SPEED = 0.03  # m/s, forward speed at which the crawl reward saturates
CONTROL_COST = 0.1  # -, the share of the crawl reward a full-amplitude action costs
START_NOISE = 0.02  # rad, each bending angle of the start within +- this
TARGET_DISTANCE = (1.0, 2.5)  # body lengths, range of the target's distance from the start
TARGET_ANGLE_DEG = 60.0  # deg, the target's bearing from +x within +- this
TARGET_RADIUS = 0.2  # body lengths, the reach reward is 1 within this distance
REACH_MARGIN = 3.0  # body lengths beyond the radius, where the reach reward reaches 0


def snake_scenario(name: str = DEFAULT_SCENARIO, n: int | None = None,
                   overrides: Sequence[str] = (), *,
                   bending_damping: float | str | None = "critical") -> Scenario:
    """The planar scenario ``name`` with :data:`SNAKE_OVERRIDES`, then ``overrides``.

    ``n`` re-divides the same rod into n points (:func:`mjworm.core.planar_body.rod_chain`:
    the same length, mass, axial and bending stiffness), the rod being read back from the
    scenario's chain. ``bending_damping`` (N m s/rad) sets ``worm.bending_damping``:
    ``"critical"`` (the default) :func:`critical_bending_damping`, None the scenario's own;
    an override of ``worm.bending_damping`` takes precedence. A scenario whose controller or
    muscle torques would set the actuators is refused: the agent's actions would not hold.
    """
    overrides = domain.checked_overrides(overrides)
    raw = domain.task_raw(name, overrides, SNAKE_OVERRIDES)
    if n is not None:
        raw = _resized_rod(raw, n)
    try:
        scenario = scenarios.from_dict(raw)
    except ParameterError as exc:
        if n is None or exc.key != "integration.dt":
            raise
        raise ParameterError("n", n, f"{exc.reason}; give a smaller step, e.g. overrides="
                             "['integration.dt=2e-4']") from None
    Physics.checked(scenario)
    if scenario.controller.enabled or scenario.gait.reference == "muscle_torque":
        key = "controller.enabled" if scenario.controller.enabled else "gait.reference"
        value = getattr(scenario.controller if key == "controller.enabled" else scenario.gait,
                        key.split(".")[1])
        raise ParameterError(key, value, "the snake tasks need controller.enabled = false "
                             'and a gait reference other than "muscle_torque": the agent '
                             "sets the actuators")
    overridden = any(scenarios.parse_override(o)[0] == "worm.bending_damping"
                     for o in overrides)
    if bending_damping is not None and not overridden:
        if bending_damping == "critical":
            bending_damping = critical_bending_damping(scenario)
        elif not (isinstance(bending_damping, int | float) and not isinstance(
                bending_damping, bool) and 0 <= bending_damping < math.inf):
            raise ParameterError("bending_damping", bending_damping,
                                 'must be "critical", None or a number >= 0 N m s/rad')
        worm = dataclasses.replace(scenario.worm, bending_damping=float(bending_damping))
        scenario = dataclasses.replace(scenario, worm=worm)
    _check_damped_step(scenario)
    return scenario


def critical_bending_damping(scenario: Scenario) -> float:
    """N m s/rad, the bending damping that damps the chain's fastest bending mode critically:
    ``l0 sqrt(k_b m) / 2`` (2.4e-5 for the elastica snake).

    The chain as PyElastica's rod has none (its rotation damper acts on the elements' tiny
    rotational inertia), and without it a random agent's torques pump the bending modes
    (32 Hz and up, damped only by the friction) until the chain tears itself apart: a step
    change of the torque sets a joint ringing at ``tau / k_b`` rad. The travelling wave's
    forward speed hardly changes with it (about 4 % faster).
    """
    worm = scenario.worm
    return 0.5 * worm.rest_length * math.sqrt(worm.bending_stiffness * worm.mass)


def _check_damped_step(scenario: Scenario) -> None:
    """The explicit step's bound on the joints' damping: ``16 d_b dt / (m l0^2) < 2`` (the
    fastest bending mode's), and ``4 d dt / m < 2`` (the links')."""
    worm, dt = scenario.worm, scenario.integration.dt
    bending = worm.mass * worm.rest_length ** 2 / (8.0 * dt)
    if worm.bending_damping >= bending:
        raise ParameterError("worm.bending_damping", worm.bending_damping,
                             f"too large for the explicit step of dt = {dt:g} s: it needs "
                             f"less than m l0^2 / (8 dt) = {bending:.3g} N m s/rad")
    axial = worm.mass / (2.0 * dt)
    if worm.damping >= axial:
        raise ParameterError("worm.damping", worm.damping,
                             f"too large for the explicit step of dt = {dt:g} s: it needs "
                             f"less than m / (2 dt) = {axial:.3g} N s/m")


def _resized_rod(raw: dict[str, Any], n: int) -> dict[str, Any]:
    """``raw`` with its chain re-divided into ``n`` points (the rod it stands for kept)."""
    domain.checked_n(n, 3)
    worm = scenarios.from_dict(raw).worm
    if not (worm.stiffness > 0 and worm.bending_stiffness > 0):
        raise ParameterError("n", n, "needs a rod: worm.stiffness and worm.bending_stiffness "
                             "> 0 (mjworm.core.planar_body.rod_chain)")
    radius = 2.0 * math.sqrt(worm.bending_stiffness / worm.stiffness)  # k_b / c = r^2 / 4
    area = math.pi * radius * radius
    length = (worm.n - 1) * worm.rest_length
    chain = rod_chain(n, length=length, radius=radius,
                      density=worm.mass * worm.n / (area * length),
                      youngs_modulus=worm.stiffness * worm.rest_length / area,
                      damping=worm.damping)
    chain["bending_damping"] = worm.bending_damping
    return {**raw, "worm": {**raw.get("worm", {}), **chain}}


def display_spec(scenario: Scenario, target_radius: float | None = None) -> mj.MjSpec:
    """The planar scene of the scenario's chain (:func:`planar_scene_spec`) with a fixed
    ``overview`` camera above the region of the reach targets and, for ``target_radius`` (m),
    a disc site ``target`` on the ground (moved by :meth:`Physics.set_target`)."""
    spec = planar_scene_spec(scenario)
    worm = scenario.worm
    length = (worm.n - 1) * worm.rest_length
    spec.modelname = f"mjworm_snake_n{worm.n}"
    spec.worldbody.add_camera(name="overview", pos=[length, 0.0, 5.0 * length],
                              xyaxes=[1, 0, 0, 0, 1, 0])
    if target_radius is not None:
        spec.worldbody.add_site(name="target", type=mj.mjtGeom.mjGEOM_CYLINDER,
                                size=[target_radius, 0.05 * worm.rest_length, 0.0],
                                pos=[0.0, 0.0, -0.2 * worm.rest_length],
                                rgba=[0.3, 0.75, 0.35, 0.8])
    return spec


class Physics(domain.DomainPhysics):
    """The snake's physics: the planar loop on its engine, the MuJoCo scene as its display.

    Build it with :meth:`from_scenario`. :meth:`step` runs the planar loop on the engine
    (:attr:`engine`) with the actuator outputs of :meth:`set_control` held; the MuJoCo data
    of this Physics only shows the state (``qpos``; ``qvel`` stays 0), for rendering and
    named access. Quantities are in the ramp's plane (x up the slope, y across), head first.
    """

    domain_name = "snake"
    body = PLANAR

    @classmethod
    def from_scenario(cls, scenario: Scenario, backend: str = "mujoco",
                      target_radius: float | None = None) -> Physics:
        """The physics of the scenario's chain on ``backend``, straight along +x at rest."""
        model = display_spec(scenario, target_radius).compile()
        return cls._built(scenario, backend, straight_positions(scenario),
                          lambda engine: mj.MjData(model))

    def start_at(self, x0: np.ndarray) -> None:
        """Put the chain at rest at positions x0 (N, 2) in m, with no actuation; time 0."""
        self.engine.place(np.asarray(x0, dtype=float)[None])
        self.loop = ClosedLoop(self.scenario)
        self._maxima = self.loop.new_maxima()
        self._steps = 0
        self._last_steps = 0
        self._com_start = self.centre_of_mass()
        self._com_before = self._com_start.copy()
        self._show()

    def _show(self) -> None:
        """The engine's positions into the display's ``qpos``, and its kinematics."""
        self.data.qpos[:] = joint_positions(self.engine.x[0], self.scenario.worm.rest_length)
        self.data.qvel[:] = 0.0
        self.data.time = self.time()
        mj.mj_fwdPosition(self.model.ptr, self.data.ptr)

    def _restart(self) -> None:
        """The straight chain at rest along +x (:meth:`start_at`)."""
        self.start_at(straight_positions(self.scenario)[0])

    def set_control(self, control) -> None:
        """Hold the actuator outputs (2N-3,) for the next steps: the N-1 axial tensions u_j
        (N) then the N-2 bending torques tau_i (N m). The display's ``ctrl`` shows them with
        the motors' sign (``-u``, ``-tau``, as the MuJoCo engine applies them)."""
        control = np.asarray(control, dtype=float)
        links = self.scenario.worm.n - 1
        self.loop.signals.axial_force[0] = control[:links]
        self.loop.signals.bending_torque[0] = control[links:]
        self.data.ctrl[:] = -control

    def set_target(self, target: np.ndarray) -> None:
        """Move the display's ``target`` site to the point (2,) in m (if it has one)."""
        site = mj.mj_name2id(self.model.ptr, mj.mjtObj.mjOBJ_SITE, "target")
        if site >= 0:
            self.model.site_pos[site, :2] = target

    def _advance(self, nstep: int) -> None:
        """``nstep`` steps of the planar loop, the actuator outputs held."""
        start = self._steps
        self._com_before = self.centre_of_mass()
        stop, _ = self.loop.advance(self.engine, start, start + nstep, self._maxima)
        self._steps, self._last_steps = stop, stop - start

    def steps(self) -> int:
        """Physics steps taken since the start."""
        return self._steps

    def last_step_duration(self) -> float:
        """s, the time the last :meth:`step` call advanced."""
        return self._last_steps * self.scenario.integration.dt

    def centre_of_mass(self) -> np.ndarray:
        """m, the centre of mass (2,) (equal point masses)."""
        return centre_of_mass(self.engine.x[0])

    def com_velocity(self) -> np.ndarray:
        """m/s, the centre of mass's velocity (2,)."""
        return centre_of_mass(self.engine.v[0])

    def displacement(self) -> np.ndarray:
        """m, the centre of mass's displacement since the start (2,)."""
        return self.centre_of_mass() - self._com_start

    def step_displacement(self) -> np.ndarray:
        """m, the centre of mass's displacement over the last :meth:`step` call (2,)."""
        return self.centre_of_mass() - self._com_before

    def link_lengths(self) -> np.ndarray:
        """m, the link lengths |l_j| (N-1,)."""
        x = self.engine.x[0]
        return np.linalg.norm(x[:-1] - x[1:], axis=1)

    def bending_angles_and_rates(self) -> tuple[np.ndarray, np.ndarray]:
        """rad and rad/s, the bending angles theta_i and their rates at the inner points,
        (N-2,) each (positive: the chain turns left going from tail to head)."""
        n = self.scenario.worm.n
        angle, rate = np.empty(n - 2), np.empty(n - 2)
        bending_angles_into(self.engine.x[0], self.engine.v[0], angle, rate,
                            np.empty((n - 1, 4)))
        return angle, rate

    def bending_angles(self) -> np.ndarray:
        """rad, the bending angles theta_i (N-2,)."""
        return self.bending_angles_and_rates()[0]

    def bending_torques(self) -> np.ndarray:
        """N m, the bending torques tau_i held (N-2,)."""
        return self.loop.signals.bending_torque[0].copy()

    def axial_forces(self) -> np.ndarray:
        """N, the axial tensions u_j held (N-1,)."""
        return self.loop.signals.axial_force[0].copy()

    def ground_forces(self) -> np.ndarray:
        """N, the ground's force on each point in the last physics step (N, 2)."""
        return self.engine.ground_force[0].copy()


class Snake(domain.DomainTask):
    """The snake tasks' common part: start, action and observations (module docstring)."""

    def __init__(self, scenario: Scenario, random=None, *, torque_bound: float = TORQUE_BOUND,
                 axial_force_bound: float | None = None, physical_actions: bool = False,
                 start_noise: float = START_NOISE) -> None:
        super().__init__(scenario, random, physical_actions=physical_actions)
        self.body_length = (self.n - 1) * scenario.worm.rest_length
        self.torque_bound = checked_number("torque_bound", torque_bound, 0, unit="N m",
                                           above=True)
        self.axial_force_bound = None if axial_force_bound is None else \
            checked_number("axial_force_bound", axial_force_bound, 0, unit="N", above=True)
        self.start_noise = checked_number("start_noise", start_noise, 0, 0.5, "rad")
        #: The frame of the initial heading: rows forward (+x) and left (+y) (2, 2).
        self.frame = np.array(heading_frame(straight_positions(scenario)[0]))
        joints = self.n - 2
        bounds = np.full(joints, self.torque_bound)
        if self.axial_force_bound is not None:
            bounds = np.concatenate([bounds, np.full(self.n - 1, self.axial_force_bound)])
        #: The physical value of a normalised action of 1, per component.
        self.action_scale = bounds
        #: The last action applied, normalised to [-1, 1] (A,) (for the control cost).
        self.normalised_action = np.zeros(bounds.shape)

    def initial_positions(self, random: np.random.RandomState) -> np.ndarray:
        """m, the start (N, 2): the head at the origin, the first link along +x, every link
        l0, the bending angles from ``U(-start_noise, start_noise)``."""
        bends = random.uniform(-self.start_noise, self.start_noise, self.n - 2)
        angles = np.concatenate([[0.0], -np.cumsum(bends)])  # phi_j of links 1..N-1
        steps = self.scenario.worm.rest_length * np.stack([np.cos(angles), np.sin(angles)], 1)
        return np.concatenate([np.zeros((1, 2)), -np.cumsum(steps, axis=0)])

    def initialize_episode(self, physics: Physics) -> None:
        """The chain at :meth:`initial_positions`, at rest."""
        physics.start_at(self.initial_positions(self.random))
        self.normalised_action = np.zeros(self.action_scale.shape)
        super().initialize_episode(physics)

    def _make_action_spec(self) -> specs.BoundedArray:
        """Bending torques tau_i in N m (then axial tensions u_j in N), within the bounds."""
        bounds = self.action_scale
        name = "bending_torques" if self.axial_force_bound is None else \
            "bending_torques_and_axial_forces"
        return specs.BoundedArray(bounds.shape, np.float64, -bounds, bounds, name=name)

    def _hold(self, action: np.ndarray, physics: Physics) -> np.ndarray:
        """The torques (and tensions) of the action, held over the control step."""
        physical = self.to_physical(action)
        self.normalised_action = physical / self.action_scale
        joints = self.n - 2
        forces = physical[joints:] if self.axial_force_bound is not None else \
            np.zeros(self.n - 1)
        physics.set_control(np.concatenate([forces, physical[:joints]]))
        return physical

    def _shapes(self) -> dict[str, tuple[int, ...]]:
        n = self.n
        return {"positions": (n, 2), "velocities": (n, 2), "bending_angles": (n - 2,),
                "bending_rates": (n - 2,), "com_velocity": (2,)}

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        """The chain's shape and motion in the frame of the initial heading: positions
        relative to the centre of mass, velocities, bending angles and rates, and the centre
        of mass's velocity (m, m/s, rad, rad/s)."""
        x, v = physics.positions(), physics.velocities()
        angles, rates = physics.bending_angles_and_rates()
        observation = collections.OrderedDict(
            positions=(x - centre_of_mass(x)) @ self.frame.T, velocities=v @ self.frame.T,
            bending_angles=angles, bending_rates=rates,
            com_velocity=self.frame @ centre_of_mass(v))
        observation.update(self._extra_observations(physics))
        return observation

    def _extra_observations(self, physics: Physics) -> dict[str, np.ndarray]:
        return {}


class Crawl(Snake):
    """Crawl forward along the initial heading: reward as in the module docstring."""

    def __init__(self, scenario: Scenario, random=None, *,
                 reference_speed: float = REFERENCE_SPEED, control_cost: float = CONTROL_COST,
                 **kwargs: Any) -> None:
        super().__init__(scenario, random, **kwargs)
        self.reference_speed = checked_number("reference_speed", reference_speed, 0,
                                              unit="m/s", above=True)
        self.control_cost = checked_number("control_cost", control_cost, 0, 1)

    def forward_speed(self, physics: Physics) -> float:
        """m/s, the centre of mass's mean forward speed over the last control step."""
        duration = physics.last_step_duration()
        if duration == 0:
            return 0.0
        return float(self.frame[0] @ physics.step_displacement()) / duration

    def get_reward(self, physics: Physics) -> float:
        """``clip(v / v_ref, 0, 1) * (1 - w mean(a^2))``, in [0, 1]."""
        move = rewards.tolerance(self.forward_speed(physics),
                                 bounds=(self.reference_speed, math.inf),
                                 margin=self.reference_speed, sigmoid="linear",
                                 value_at_margin=0.0)
        effort = float(np.mean(self.normalised_action ** 2))
        return float(move * (1.0 - self.control_cost * effort))


class Reach(Snake):
    """Bring the centre of mass to a target on the ramp: reward as in the module docstring."""

    def __init__(self, scenario: Scenario, random=None, *,
                 target_radius: float = TARGET_RADIUS, margin: float = REACH_MARGIN,
                 target_distance: tuple[float, float] = TARGET_DISTANCE,
                 target_angle_deg: float = TARGET_ANGLE_DEG,
                 terminate_at_target: bool = False, **kwargs: Any) -> None:
        super().__init__(scenario, random, **kwargs)
        length = self.body_length
        #: m, the reward is 1 within this distance of the target.
        self.target_radius = checked_number("target_radius", target_radius, 0, unit="body "
                                            "lengths", above=True) * length
        #: m, beyond the radius, where the reward has fallen to 0.
        self.margin = checked_number("margin", margin, 0, unit="body lengths",
                                     above=True) * length
        if not (isinstance(target_distance, Sequence) and len(target_distance) == 2
                and all(isinstance(d, int | float) for d in target_distance)
                and 0 <= target_distance[0] <= target_distance[1] < math.inf):
            raise ParameterError("target_distance", target_distance,
                                 "must be (min, max) body lengths with 0 <= min <= max")
        #: m, the range of the target's distance from the starting centre of mass.
        self.target_distance = (float(target_distance[0]) * length,
                                float(target_distance[1]) * length)
        self.target_angle = math.radians(checked_number("target_angle_deg", target_angle_deg,
                                                        0, 180, "degrees"))
        self.terminate_at_target = checked_bool("terminate_at_target", terminate_at_target)
        #: m, the episode's target on the ramp (2,).
        self.target = np.zeros(2)

    def initialize_episode(self, physics: Physics) -> None:
        """The start of :class:`Snake`, then a target drawn from the task's random state."""
        super().initialize_episode(physics)
        distance = self.random.uniform(*self.target_distance)
        bearing = self.random.uniform(-self.target_angle, self.target_angle)
        self.target = physics.centre_of_mass() + distance * (
            math.cos(bearing) * self.frame[0] + math.sin(bearing) * self.frame[1])
        physics.set_target(self.target)

    def target_distance_of(self, physics: Physics) -> float:
        """m, the distance from the centre of mass to the target."""
        return float(np.linalg.norm(self.target - physics.centre_of_mass()))

    def _extra_shapes(self) -> dict[str, tuple[int, ...]]:
        return {"target": (2,)}

    def _extra_observations(self, physics: Physics) -> dict[str, np.ndarray]:
        """``target``: m, the vector from the centre of mass to the target (2,)."""
        return {"target": self.frame @ (self.target - physics.centre_of_mass())}

    def get_reward(self, physics: Physics) -> float:
        """1 within the radius, falling linearly to 0 at the margin beyond it."""
        return rewards.tolerance(self.target_distance_of(physics),
                                 bounds=(0.0, self.target_radius), margin=self.margin,
                                 sigmoid="linear", value_at_margin=0.0)

    def get_termination(self, physics: Physics) -> float | None:
        """0 (the episode ends) within the radius with ``terminate_at_target``, else None."""
        if self.terminate_at_target and self.target_distance_of(physics) <= self.target_radius:
            return 0.0
        return None


def _make_task(task_class: type[Snake], scenario: str, n: int | None, time_limit: float,
               random: Any, overrides: Sequence[str], backend: str,
               environment_kwargs: dict | None, **task_kwargs: Any) -> domain.Environment:
    damping = task_kwargs.pop("bending_damping", "critical")
    sc = snake_scenario(scenario, n, overrides, bending_damping=damping)
    task = task_class(sc, random=random, **task_kwargs)
    radius = task.target_radius if isinstance(task, Reach) else None
    physics = Physics.from_scenario(sc, backend, target_radius=radius)
    return domain.make_environment(task, physics, time_limit, CONTROL_TIMESTEP, environment_kwargs)


@SUITE.add("benchmarking")
def crawl(scenario=DEFAULT_SCENARIO, n=None, time_limit=CRAWL_TIME_LIMIT, random=None,
          overrides=(), backend="mujoco", environment_kwargs=None, **task_kwargs):
    """Crawl forward along +x; the agent gives the bending torques."""
    return _make_task(Crawl, scenario, n, time_limit, random, overrides, backend,
                      environment_kwargs, **task_kwargs)


@SUITE.add("benchmarking")
def reach(scenario=DEFAULT_SCENARIO, n=None, time_limit=REACH_TIME_LIMIT, random=None,
          overrides=(), backend="mujoco", environment_kwargs=None, **task_kwargs):
    """Bring the centre of mass to a random target on the ramp."""
    return _make_task(Reach, scenario, n, time_limit, random, overrides, backend,
                      environment_kwargs, **task_kwargs)
