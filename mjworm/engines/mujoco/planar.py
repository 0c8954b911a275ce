"""The planar body in MuJoCo: the MJCF of planar chains, built with MjSpec, and their engine.

**The model.** Each chain is a tree whose joint coordinates are the chain's link lengths and
bending angles. The head ``point_0`` has two slide joints in the ramp's plane (``root_x`` up
the slope, ``root_y`` across it) and a hinge about the plane's normal (``heading``). Each next
``point_i`` sits ``l0`` behind the previous one in that one's frame, with an axial slide joint
``axial_i`` along the link (``q = |l_i| - l0``: the link's spring-damper ``c``, ``d``) and, for
the inner points, a bending hinge ``bend_i`` (``q = theta_i``, the bending angle of
:mod:`mjworm.core.planar_body`, with the rotational spring-damper ``k_b``, ``d_b``). The tail
has no hinge: it would turn nothing. Each point is a mass ``m`` with a negligible rotational
inertia (:data:`INERTIA_SHARE` of ``m l0^2``, at least :data:`MIN_INERTIA`), so the
joint-space dynamics are the point-mass chain's of
:func:`mjworm.core.planar_body.chain_forces_into`. Motors ``axial_motor_i`` and
``bend_motor_i`` (gear 1, unlimited) drive the joints: ``ctrl = -u`` (a tension shortens the
link) and ``ctrl = -tau``. The model lives in the ramp's frame: the chain moves in the plane
z = 0, and gravity is ``(-g sin(alpha), 0, -g cos(alpha))`` (its normal part has no joint to
act on; the ground's normal force is ``m g cos(alpha)``). A grid plane shows the ground, the
camera ``top`` looks straight down on the chain's centre of mass and ``side`` follows it from
the side. In a batch each chain's names carry the prefix ``w{b}/``.

**The ground.** MuJoCo computes the springs, dampers, motors and gravity; the planar ground
law goes in through ``qfrc_applied`` as the line worm's exact mode does. The chain's point
velocities are ``v = J qvel``, with ``J`` the Jacobian of the points' positions in the joint
coordinates (a recursion along the chain, :func:`point_motion_into`); with point masses and a
square, invertible ``J``, an impulse ``P`` on point k changes only that point's velocity, by
``P / m`` (``J M^-1 J^T = I / m``). So each point's free velocity is ``v + dt J qacc_smooth``,
the law of :func:`mjworm.core.planar_body.ground_velocity_into` gives its ground force ``R``,
and ``qfrc_applied = J^T R`` (:func:`generalized_force_into`). Then MuJoCo's Euler step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np
from numba import types
from numba.extending import overload

from mjworm.core.bodies.planar import planar_physics_step
from mjworm.core.kernel import KERNEL_OPTIONS, copy_into, kernel
from mjworm.core.params import Scenario
from mjworm.core.planar_body import ground_velocity_into, link_frames_into
from mjworm.core.planar_ground import PlanarGround, planar_ground
from mjworm.engines.mujoco import model as mjcf
from mjworm.engines.mujoco.physics import (
    mj_checkAcc,
    mj_Euler,
    mj_fwdAcceleration,
    mj_fwdActuation,
    mj_fwdConstraint,
    mj_sensorAcc,
    mj_step1,
    require_native_library,
)
from mjworm.errors import SimulationDiverged

#: Each point's rotational inertia as a share of m l0^2: negligible, and positive for MuJoCo
#: (at least :data:`MIN_INERTIA`, above MuJoCo's mjMINVAL = 1e-15).
INERTIA_SHARE = 1e-9
MIN_INERTIA = 1e-12  # kg m^2
#: m, spacing of the chains of a batch across the ramp, in body lengths.
CHAIN_SPACING = 1.5
def planar_dofs(n: int) -> int:
    """The degrees of freedom of a planar chain of ``n`` points, ``2 n``: the root's three,
    ``n - 1`` axial slides and ``n - 2`` bending hinges."""
    return 3 + (n - 1) + (n - 2)


def planar_chain_spec(n: int, *, mass: float, rest_length: float, stiffness: float,
                      damping: float, bending_stiffness: float, bending_damping: float,
                      gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> mujoco.MjSpec:
    """The MjSpec of one bare planar chain of ``n`` points (see the module docstring)."""
    if n < 2:
        raise ValueError(f"n = {n}: a chain needs at least 2 points")
    spec = mujoco.MjSpec()
    spec.option.gravity = list(gravity)
    spec.option.timestep = 1e-4
    _add_planar_chain(spec, n, "", mass=mass, rest_length=rest_length, stiffness=stiffness,
                      damping=damping, bending_stiffness=bending_stiffness,
                      bending_damping=bending_damping, y=0.0, visual=False)
    return spec


def _add_planar_chain(spec: mujoco.MjSpec, n: int, name: str, *, mass: float,
                      rest_length: float, stiffness: float, damping: float,
                      bending_stiffness: float, bending_damping: float, y: float,
                      visual: bool) -> None:
    """One chain's bodies, joints and (``visual``) geoms, sites, links and motors."""
    radius = 0.25 * rest_length
    parent = spec.worldbody
    for i in range(n):
        pos = [0.0, y, 0.0] if i == 0 else [-rest_length, 0.0, 0.0]
        body = parent.add_body(name=f"{name}point_{i}", pos=pos)
        body.mass = mass
        body.ipos = [0.0, 0.0, 0.0]  # the mass at the point itself
        body.inertia = [max(INERTIA_SHARE * mass * rest_length ** 2, MIN_INERTIA)] * 3
        body.explicitinertial = True
        if i == 0:
            for axis_name, axis in (("x", [1, 0, 0]), ("y", [0, 1, 0])):
                body.add_joint(name=f"{name}root_{axis_name}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                               axis=axis)
            body.add_joint(name=f"{name}heading", type=mujoco.mjtJoint.mjJNT_HINGE,
                           axis=[0, 0, 1])
            if visual:  # over the straight chain's centre of mass, which they then keep
                centre = -0.5 * (n - 1) * rest_length
                body.add_camera(name=f"{name}top", mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
                                pos=[centre, 0.0, 1.6 * n * rest_length],
                                xyaxes=[1, 0, 0, 0, 1, 0])
                body.add_camera(name=f"{name}side", mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
                                pos=[centre, -1.2 * n * rest_length, 0.6 * n * rest_length],
                                xyaxes=[1, 0, 0, 0, 0.45, 0.9])
        else:
            # -x in the parent's frame points back along the link: q > 0 lengthens it
            axial = body.add_joint(name=f"{name}axial_{i}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                                   axis=[-1, 0, 0])
            axial.stiffness = [stiffness, 0.0, 0.0]  # MuJoCo 4: linear term first
            axial.damping = [damping, 0.0, 0.0]
            if i < n - 1:
                # theta_i = phi_i - phi_{i+1}: turning the rest of the chain by -theta
                bend = body.add_joint(name=f"{name}bend_{i}", type=mujoco.mjtJoint.mjJNT_HINGE,
                                      axis=[0, 0, -1])
                bend.stiffness = [bending_stiffness, 0.0, 0.0]
                bend.damping = [bending_damping, 0.0, 0.0]
        geom = body.add_geom(name=f"{name}body_{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                             size=[radius, 0, 0], contype=0, conaffinity=0, mass=0.0)
        if visual:
            geom.material = "head" if i == 0 else "segment"
            body.add_site(name=f"{name}anchor_{i}", size=[0.2 * radius, 0, 0])
        parent = body
    if not visual:
        return
    for j in range(1, n):
        link = spec.add_tendon(name=f"{name}link_{j}", width=0.5 * radius, material="link")
        link.wrap_site(f"{name}anchor_{j - 1}")
        link.wrap_site(f"{name}anchor_{j}")
    for kind, count in (("axial", n - 1), ("bend", n - 2)):
        for i in range(1, count + 1):
            motor = spec.add_actuator(name=f"{name}{kind}_motor_{i}", target=f"{name}{kind}_{i}",
                                      trntype=mujoco.mjtTrn.mjTRN_JOINT)
            motor.set_to_motor()
            motor.gear = [1.0, 0, 0, 0, 0, 0]
            motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
            motor.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE


def planar_scene_spec(scenario: Scenario, batch: int = 1) -> mujoco.MjSpec:
    """The MjSpec of ``batch`` planar chains of the scenario on the ramp's plane."""
    worm = scenario.worm
    spec = mjcf.new_spec(scenario, batch, f"mjworm_planar_n{worm.n}")
    opt = spec.option
    slope = math.radians(scenario.ramp.slope_deg)
    g = scenario.ramp.gravity
    opt.gravity = [-g * math.sin(slope), 0.0, -g * math.cos(slope)]
    opt.disableflags = (mujoco.mjtDisableBit.mjDSBL_CONTACT
                        | mujoco.mjtDisableBit.mjDSBL_EULERDAMP
                        | mujoco.mjtDisableBit.mjDSBL_AUTORESET
                        | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    length = (worm.n - 1) * worm.rest_length
    mjcf.set_visual(spec, zfar=200.0 * length, znear=0.001)
    mjcf.assets(spec)
    spec.material("ramp").texrepeat = [2.0 / length, 2.0 / length]  # half a body a square
    world = spec.worldbody
    width = (batch - 1) * CHAIN_SPACING * length
    world.add_geom(name="ramp_surface", type=mujoco.mjtGeom.mjGEOM_PLANE,
                   size=[60.0 * length, width / 2 + 60.0 * length, 0.5 * length],
                   pos=[0.0, width / 2, -0.25 * worm.rest_length], material="ramp",
                   contype=0, conaffinity=0)
    world.add_light(name="sun", type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                    pos=[0.0, 0.0, 50.0 * length], dir=[0.3, 0.3, -1.0], castshadow=False,
                    diffuse=[0.6, 0.6, 0.6], specular=[0.1, 0.1, 0.1])
    for b in range(batch):
        _add_planar_chain(spec, worm.n, mjcf.prefix(batch, b), mass=worm.mass,
                          rest_length=worm.rest_length, stiffness=worm.stiffness,
                          damping=worm.damping, bending_stiffness=worm.bending_stiffness,
                          bending_damping=worm.bending_damping,
                          y=b * CHAIN_SPACING * length, visual=True)
    return spec


def point_positions(model: mujoco.MjModel, data: mujoco.MjData, n: int,
                    name: str = "") -> np.ndarray:
    """m, one chain's points' positions in the ramp's plane, (n, 2), head first, as MuJoCo's
    kinematics last computed them."""
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{name}point_{i}")
           for i in range(n)]
    return np.array([data.xpos[i][:2] for i in ids])


@kernel(inline="always")
def chain_positions_into(rest_length: float, qpos: np.ndarray, x: np.ndarray) -> None:
    """m, the points' positions (N, 2) of one chain from its joint coordinates (2N,):
    forward kinematics along the chain."""
    x[0, 0], x[0, 1] = qpos[0], qpos[1]
    angle = qpos[2]
    for k in range(1, x.shape[0]):
        reach = rest_length + qpos[3 + 2 * (k - 1)]
        x[k, 0] = x[k - 1, 0] - reach * math.cos(angle)
        x[k, 1] = x[k - 1, 1] - reach * math.sin(angle)
        if k < x.shape[0] - 1:
            angle -= qpos[4 + 2 * (k - 1)]


@kernel(inline="always")
def point_motion_into(x: np.ndarray, links: np.ndarray, qdot: np.ndarray,
                      out: np.ndarray) -> None:
    """``J qdot`` (N, 2): the points' velocities (or accelerations' joint part) for joint
    velocities ``qdot`` (2N,) at positions x, with the link frames ``links``
    (:func:`mjworm.core.planar_body.link_frames_into` of x).

    Point k moves with the root's slides, every hinge above it (``w perp(x_k - x_p)``, summed
    link by link: ``W perp(x_k - x_{k-1})`` with ``W`` the hinges' rates down to point k-1) and
    every axial slide above it along its link (``-e_k``, from point k-1 to k).
    """
    out[0, 0], out[0, 1] = qdot[0], qdot[1]
    turning = qdot[2]  # the heading hinge, about +z
    for k in range(1, x.shape[0]):
        dx, dy = x[k, 0] - x[k - 1, 0], x[k, 1] - x[k - 1, 1]
        slide = qdot[3 + 2 * (k - 1)]
        out[k, 0] = out[k - 1, 0] - turning * dy - slide * links[k - 1, 0]
        out[k, 1] = out[k - 1, 1] + turning * dx - slide * links[k - 1, 1]
        if k < x.shape[0] - 1:
            turning -= qdot[4 + 2 * (k - 1)]  # bend_k turns about -z


@kernel(inline="always")
def generalized_force_into(x: np.ndarray, links: np.ndarray, force: np.ndarray,
                           out: np.ndarray) -> None:
    """``J^T F`` (2N,): the joint forces of point forces ``force`` (N, 2), the transpose of
    :func:`point_motion_into` (suffix sums of the forces and of their moments)."""
    n = x.shape[0]
    total_x, total_y, moment = 0.0, 0.0, 0.0  # sums over the points k..N-1
    for k in range(n - 1, 0, -1):
        total_x += force[k, 0]
        total_y += force[k, 1]
        moment += x[k, 0] * force[k, 1] - x[k, 1] * force[k, 0]
        out[3 + 2 * (k - 1)] = -(links[k - 1, 0] * total_x + links[k - 1, 1] * total_y)
        if k < n - 1:  # bend_k (about -z at x_k) turns the points beyond k
            beyond_x, beyond_y = total_x - force[k, 0], total_y - force[k, 1]
            beyond_moment = moment - (x[k, 0] * force[k, 1] - x[k, 1] * force[k, 0])
            out[4 + 2 * (k - 1)] = -(beyond_moment - (x[k, 0] * beyond_y - x[k, 1] * beyond_x))
    total_x += force[0, 0]
    total_y += force[0, 1]
    moment += x[0, 0] * force[0, 1] - x[0, 1] * force[0, 0]
    out[0], out[1] = total_x, total_y
    out[2] = moment - (x[0, 0] * total_y - x[0, 1] * total_x)


def joint_positions(x: np.ndarray, rest_length: float) -> np.ndarray:
    """The joint coordinates (..., 2N) of chains at positions x (..., N, 2): the inverse of
    :func:`chain_positions_into` (bending angles wrapped to [-pi, pi)), e.g. to show recorded
    positions in the model."""
    x = np.asarray(x, dtype=float)
    links = x[..., :-1, :] - x[..., 1:, :]  # link k = x_{k-1} - x_k (k = 1..N-1)
    angles = np.arctan2(links[..., 1], links[..., 0])
    qpos = np.zeros((*x.shape[:-2], 2 * x.shape[-2]))
    qpos[..., 0:2] = x[..., 0, :]
    qpos[..., 2] = angles[..., 0]
    qpos[..., 3::2] = np.linalg.norm(links, axis=-1) - rest_length
    bends = angles[..., :-1] - angles[..., 1:]
    qpos[..., 4::2] = (bends + np.pi) % (2 * np.pi) - np.pi
    return qpos


class PlanarMujocoState(NamedTuple):
    """MuJoCo's planar chains as :func:`mjworm.core.loop.closed_loop_run` steps them."""

    model: int  # address of the mjModel
    data: int  # address of the mjData
    ctrl: np.ndarray  # (B, 2N-3) view of data.ctrl: the axial motors, then the bending ones
    qpos: np.ndarray  # (B, 2N) view of data.qpos
    qvel: np.ndarray  # (B, 2N) view of data.qvel
    qacc_smooth: np.ndarray  # (B, 2N) view of data.qacc_smooth
    applied: np.ndarray  # (B, 2N) view of data.qfrc_applied
    x: np.ndarray  # m, (B, N, 2): the points' positions, kept after every step
    v: np.ndarray  # m/s, (B, N, 2): the points' velocities, kept after every step
    free: np.ndarray  # m/s, work buffer (N, 2)
    links: np.ndarray  # each chain's link directions and lengths at x, (B, N-1, 4)
    mass: float  # kg
    rest_length: float  # m
    dt: float  # s
    ground: PlanarGround
    warnings: np.ndarray  # data.warning.number


@kernel(inline="always")
def planar_mujoco_step(state: PlanarMujocoState, axial_force: np.ndarray,
                       bending_torque: np.ndarray, cos_slope: float,
                       ground_force: np.ndarray) -> bool:
    """One MuJoCo step of every chain with the exact planar ground; False on a warning."""
    x, v, links, free = state.x, state.v, state.links, state.free
    links_count = axial_force.shape[1]
    for b in range(x.shape[0]):
        for j in range(links_count):
            state.ctrl[b, j] = -axial_force[b, j]
        for i in range(bending_torque.shape[1]):
            state.ctrl[b, links_count + i] = -bending_torque[b, i]
        for q in range(state.applied.shape[1]):
            state.applied[b, q] = 0.0
    mj_step1(state.model, state.data)
    mj_fwdActuation(state.model, state.data)
    mj_fwdAcceleration(state.model, state.data)
    normal = state.mass * state.ground.gravity * cos_slope
    for b in range(x.shape[0]):  # links[b] holds the frames of x[b], from the last step
        point_motion_into(x[b], links[b], state.qacc_smooth[b], free)
        for k in range(x.shape[1]):
            free[k, 0] = v[b, k, 0] + state.dt * free[k, 0]
            free[k, 1] = v[b, k, 1] + state.dt * free[k, 1]
        ground_velocity_into(links[b], free, state.mass, state.dt, normal, state.ground, free,
                             ground_force[b])
        generalized_force_into(x[b], links[b], ground_force[b], state.applied[b])
    mj_fwdAcceleration(state.model, state.data)
    mj_fwdConstraint(state.model, state.data)
    mj_sensorAcc(state.model, state.data)
    mj_checkAcc(state.model, state.data)
    mj_Euler(state.model, state.data)
    for b in range(x.shape[0]):
        chain_positions_into(state.rest_length, state.qpos[b], x[b])
        # the directions and lengths, for this and the next step (their rates are not read)
        link_frames_into(x[b], v[b], links[b])
        point_motion_into(x[b], links[b], state.qvel[b], v[b])
    return not state.warnings.any()


@overload(planar_physics_step, inline="always", jit_options=KERNEL_OPTIONS)
def _planar_mujoco_physics_step(state, axial_force, bending_torque, sin_slope, cos_slope,
                                ground_force):
    # one slope for all chains of a model (set_slope): the first chain's
    if isinstance(state, types.BaseNamedTuple) and state.instance_class is PlanarMujocoState:
        return lambda state, axial_force, bending_torque, sin_slope, cos_slope, ground_force: \
            planar_mujoco_step(state, axial_force, bending_torque, cos_slope[0], ground_force)
    return None


class PlanarMujocoPhysics:
    """B planar chains in one MuJoCo model; positions and velocities (B, N, 2)."""

    def __init__(self, scenario: Scenario, *, x0: np.ndarray) -> None:
        require_native_library()
        worm = scenario.worm
        x0 = np.array(x0, dtype=float)
        if x0.ndim != 3 or x0.shape[1:] != (worm.n, 2):
            raise ValueError(f"x0 must have shape (batch, {worm.n}, 2), got {x0.shape}")
        self.scenario = scenario
        self.batch, self.n = x0.shape[:2]
        self.model = planar_scene_spec(scenario, self.batch).compile()
        self.data = mujoco.MjData(self.model)
        m, d = self.model, self.data
        dofs = planar_dofs(self.n)
        if m.nq != self.batch * dofs or m.nv != m.nq or m.nu != self.batch * (2 * self.n - 3):
            raise RuntimeError("unexpected planar model layout")
        qpos = d.qpos.reshape(self.batch, dofs)
        self.x = np.zeros((self.batch, self.n, 2))
        self.v = np.zeros((self.batch, self.n, 2))
        self.ground_force = np.zeros((self.batch, self.n, 2))
        self._warnings = d.warning.number
        self._slope_rad = math.radians(scenario.ramp.slope_deg)  # the plane's tilt (gravity)
        self.state = PlanarMujocoState(
            model=m._address, data=d._address, ctrl=d.ctrl.reshape(self.batch, -1),
            qpos=qpos, qvel=d.qvel.reshape(self.batch, dofs),
            qacc_smooth=d.qacc_smooth.reshape(self.batch, dofs),
            applied=d.qfrc_applied.reshape(self.batch, dofs), x=self.x, v=self.v,
            free=np.zeros((self.n, 2)), links=np.zeros((self.batch, self.n - 1, 4)),
            mass=float(worm.mass), rest_length=float(worm.rest_length),
            dt=float(scenario.integration.dt),
            ground=planar_ground(scenario.ground, scenario.ramp.gravity),
            warnings=self._warnings)
        self.place(x0)

    def place(self, x0: np.ndarray) -> None:
        """Put every chain at rest at positions x0 (B, N, 2): MuJoCo's state reset and posed
        there, and the points' positions, velocities and link frames with it (each step
        leaves the next one's frames; a caller must not write x or qpos itself)."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self.state.qpos[:] = joint_positions(x0, self.scenario.worm.rest_length)
        mujoco.mj_forward(m, d)
        lane = CHAIN_SPACING * (self.n - 1) * self.scenario.worm.rest_length
        for b in range(self.batch):  # chain b is drawn in its lane, b lanes across
            self.x[b] = point_positions(m, d, self.n, mjcf.prefix(self.batch, b))
            self.x[b, :, 1] -= b * lane
        if not np.allclose(self.x, x0, rtol=0,
                           atol=1e-12 * max(1.0, self.scenario.worm.rest_length)):
            raise RuntimeError("the planar model does not start at the given positions")
        copy_into(np.asarray(x0, dtype=float), self.x)
        self.v[:] = 0.0
        self.ground_force[:] = 0.0
        for b in range(self.batch):  # the first step's link frames
            link_frames_into(self.x[b], self.v[b], self.state.links[b])

    def set_slope(self, slope_rad: np.ndarray) -> None:
        """Tilt the plane to the chains' slope (rad, (B,), one for all chains of the model):
        gravity ``(-g sin(alpha), 0, -g cos(alpha))``; a no-op where it is there already."""
        slope = float(slope_rad[0])
        if np.any(slope_rad != slope):
            raise ValueError("the chains of one planar MuJoCo model share one slope")
        if slope != self._slope_rad:
            g = self.scenario.ramp.gravity
            self.model.opt.gravity[:] = (-g * math.sin(slope), 0.0, -g * math.cos(slope))
            self._slope_rad = slope

    def raise_fault(self, t: float) -> None:
        """Raise MuJoCo's warnings of the last step as :class:`SimulationDiverged`."""
        info = self.data.warning.lastinfo
        found = [f"{mujoco.mjtWarning(i).name.removeprefix('mjWARN_')} x{self._warnings[i]}"
                 f" (info {info[i]})" for i in np.flatnonzero(self._warnings)]
        raise SimulationDiverged(t, "MuJoCo warning", ", ".join(found) or "step failed")
