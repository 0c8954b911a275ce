"""The MuJoCo backend: B worm chains in one model, stepped under the shared closed loop.

:class:`MujocoPhysics` offers the :class:`mjworm.sim.run.Physics` interface. ``x`` and ``v``
are (B, N) views of ``qpos`` and ``qvel`` (the slide joints' ``ref`` makes ``qpos`` the
paper's ``x_i``), so they change in place with every step: copy them to keep a state.

Spikes, by ``[spikes] mode``:

- ``"exact"``: between ``mj_step1`` and the stages of ``mj_step2`` the smooth forces
  ``qfrc_smooth`` (springs, dampers, motors, gravity) are computed,
  :func:`mjworm.engines.ode.spike_step_into` solves each mass's complementarity over the step,
  and its force goes in through ``qfrc_applied`` (:func:`exact_spike_step`). The joints are
  unlimited and MuJoCo's constraint stage is off. This is the ODE backend's scheme, to
  rounding.
- ``"ratchet"``: every slide joint's lower limit is ratcheted to the running maximum of its
  position after each step, and MuJoCo's constraint solver holds it (solref ``0.002 1``,
  solimp ``0.9999 0.9999 0.001``, :mod:`mjworm.engines.mujoco.model`). The spike force is the
  limit's
  ``qfrc_constraint``.

Ground: with ``[ground] model = "coulomb"`` the exact mode applies the Coulomb law of
:mod:`mjworm.core.ground` the same way (``qfrc_applied``, normal force ``m g cos(alpha)``);
with ``solver = "contact"`` MuJoCo's contact solver makes the friction instead
(:class:`ContactState`: plain ``mj_step``; ``x`` and ``v`` are then strided views of the
along-ramp joints in ``qpos`` / ``qvel``, and the ground force is their ``qfrc_constraint``).

Slopes: each worm has its own ramp body, so worms of a batch may be on different slopes. A
slope change turns that worm's ramp about the worm's centre (``model.body_quat`` and
``body_pos`` of the ramp), so gravity stays physical and the worm does not jump in the world.

MuJoCo's warnings (bad qpos/qvel/qacc/ctrl ...) are checked after every step and raised as
:class:`mjworm.sim.run.SimulationDiverged`; the model also disables MuJoCo's automatic reset.

Limits of agreement with the ODE backend:

- A spatial tendon's length is a distance, so the model equals eq. 4 only while every link
  keeps ``l_j > 0`` (true of every gait; masses that overtake each other are not modelled).
- The ratchet acts one step late: at the limit (distance 0) it is inactive, so a mass that
  rests while its load jumps abruptly backs off for one step, and the correction overshoots
  the spike force (about 20 % for the sinusoidal reference's jump at t = 0). Under the
  gaits' smooth loads it agrees with the exact scheme to about 1e-6 m.
"""

from __future__ import annotations

import glob
import math
import os
from typing import NamedTuple

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import types
from numba.extending import overload

from mjworm.core.ground import GroundLaw, ground_law, ground_step_into
from mjworm.core.implicit import (
    ImplicitWork,
    damping_correction_into,
    implicit_velocity_step_into,
    implicit_work,
)
from mjworm.core.kernel import KERNEL_OPTIONS, copy_into, kernel
from mjworm.core.loop import physics_step, physics_step_once
from mjworm.core.params import Scenario
from mjworm.engines.mujoco import model as mjcf
from mjworm.errors import ParameterError, SimulationDiverged


def _native_library() -> str | None:
    """The path of MuJoCo's C library that the Python bindings load (None if not found), made
    available to the compiled code's linker.

    The compiled steps call its functions (:data:`mj_step` ...) by symbol on the bindings'
    ``MjModel`` / ``MjData`` (``_address``): numba resolves them when it compiles or loads a
    cached kernel, so a call costs nothing at the kernel's entry (a ctypes function in the
    state would be converted on every call of the compiled loop).
    """
    folder = os.path.dirname(mujoco.__file__)
    candidates = sorted(glob.glob(os.path.join(folder, "libmujoco.so*")) +
                        glob.glob(os.path.join(folder, "libmujoco*.dylib")))
    if not candidates or not hasattr(mujoco.MjData, "_address"):
        return None
    try:
        llvm.load_library_permanently(candidates[0])
    except RuntimeError:
        return None
    return candidates[0]


NATIVE_LIBRARY = _native_library()


def require_native_library() -> None:
    """A RuntimeError, saying where it looked, if MuJoCo's C library was not found."""
    if NATIVE_LIBRARY is None:
        raise RuntimeError("MuJoCo's native library (libmujoco) was not found next to the "
                           f"mujoco package in {os.path.dirname(mujoco.__file__)}; "
                           "use the ODE backend")
_MODEL_DATA = types.void(types.intp, types.intp)  # void f(const mjModel*, mjData*)
mj_step = types.ExternalFunction("mj_step", _MODEL_DATA)
mj_step1 = types.ExternalFunction("mj_step1", _MODEL_DATA)
# what mj_step2 calls for the Euler integrator
mj_fwdActuation = types.ExternalFunction("mj_fwdActuation", _MODEL_DATA)
mj_fwdAcceleration = types.ExternalFunction("mj_fwdAcceleration", _MODEL_DATA)
mj_fwdConstraint = types.ExternalFunction("mj_fwdConstraint", _MODEL_DATA)
mj_sensorAcc = types.ExternalFunction("mj_sensorAcc", _MODEL_DATA)
mj_checkAcc = types.ExternalFunction("mj_checkAcc", _MODEL_DATA)
mj_Euler = types.ExternalFunction("mj_Euler", _MODEL_DATA)


class ExactState(NamedTuple):
    """MuJoCo with exact spikes, as :func:`mjworm.core.loop.closed_loop_run` steps it."""

    model: int  # address of the mjModel
    data: int  # address of the mjData
    ctrl: np.ndarray  # (B, N-1) view of data.ctrl
    applied: np.ndarray  # (B, N) view of data.qfrc_applied
    smooth: np.ndarray  # (B, N) view of data.qfrc_smooth
    v: np.ndarray  # m/s, (B, N) view of data.qvel
    mass: float  # kg
    dt: float  # s
    warnings: np.ndarray  # data.warning.number
    free_velocity: np.ndarray  # m/s, (B, N) work buffer: the velocity the ground allows
    ground: GroundLaw  # spikes or Coulomb friction
    implicit: bool  # the implicit scheme (link damping at the end of the step)
    damping: float  # N s/m, the links' passive damping d
    saturation: float  # N, the actuators' limit (inf: none), which the implicit step keeps
    work: ImplicitWork  # its buffers
    force: np.ndarray  # N, (B, N) work buffer: a copy of qfrc_smooth
    correction: np.ndarray  # N, (B, N) work buffer: end-of-step minus start-of-step damping


class RatchetState(NamedTuple):
    """MuJoCo with ratchet spikes, as :func:`mjworm.core.loop.closed_loop_run` steps it."""

    model: int  # address of the mjModel
    data: int
    ctrl: np.ndarray  # (B, N-1) view of data.ctrl
    constraint: np.ndarray  # (B, N) view of data.qfrc_constraint
    x: np.ndarray  # m, (B, N) view of data.qpos
    lower_limit: np.ndarray  # m, (B, N) view of model.jnt_range[:, 0]
    warnings: np.ndarray


class ContactState(NamedTuple):
    """MuJoCo's own contact friction, as :func:`mjworm.core.loop.closed_loop_run` steps it."""

    model: int  # address of the mjModel
    data: int
    ctrl: np.ndarray  # (B, N-1) view of data.ctrl
    constraint: np.ndarray  # (B, N) strided view of data.qfrc_constraint of the slide joints
    warnings: np.ndarray


@kernel(inline="always")
def exact_spike_step(state: ExactState, actuator_force: np.ndarray,
                     link_damping: np.ndarray, cos_slope: np.ndarray,
                     spike_force: np.ndarray) -> bool:
    """One MuJoCo step with the exact ground law, as :meth:`MujocoPhysics.step`.

    After ``mj_step1``, ``mj_fwdActuation`` and ``mj_fwdAcceleration`` MuJoCo's smooth forces
    at the start of the step (springs, dampers, motors, gravity) are in ``qfrc_smooth``; the
    ground's force goes in through ``qfrc_applied``. Under the implicit scheme the velocities
    the scheme reaches are solved first (:func:`mjworm.core.implicit.implicit_velocity_step_into`,
    the ODE engine's kernel), and ``qfrc_applied`` also carries the change of the link damping
    to its end-of-step value, so that MuJoCo's Euler step lands on them. Then the rest of
    ``mj_step2`` for the model's Euler integrator: the actuation again only where the implicit
    step changed ``ctrl`` (a saturated actuator; else it is what it was), the accelerations with
    ``qfrc_applied``, the constraint stage, the acceleration sensors, MuJoCo's checks and
    ``mj_Euler``. False on a warning.
    """
    copy_into(actuator_force, state.ctrl)
    mj_step1(state.model, state.data)
    saturated = False
    applied = state.applied
    for b in range(applied.shape[0]):
        for i in range(applied.shape[1]):
            applied[b, i] = 0.0
    mj_fwdActuation(state.model, state.data)
    mj_fwdAcceleration(state.model, state.data)
    if state.implicit:
        copy_into(state.v, state.free_velocity)
        copy_into(state.smooth, state.force)
        saturated = implicit_velocity_step_into(
            state.free_velocity, state.force, state.mass, state.dt, state.damping, link_damping,
            state.saturation, cos_slope, state.ground, actuator_force, spike_force, state.work)
        if saturated:  # the start-of-step forces as the step used them
            copy_into(state.work.start_force, state.ctrl)
        damping_correction_into(state.work, state.free_velocity, state.correction)
        for b in range(applied.shape[0]):
            for i in range(applied.shape[1]):
                applied[b, i] = spike_force[b, i] + state.correction[b, i]
    else:
        ground_step_into(state.v, state.smooth, state.mass, state.dt, cos_slope, state.ground,
                         state.free_velocity, spike_force)
        copy_into(spike_force, applied)
    if saturated:
        mj_fwdActuation(state.model, state.data)
    mj_fwdAcceleration(state.model, state.data)
    mj_fwdConstraint(state.model, state.data)
    mj_sensorAcc(state.model, state.data)
    mj_checkAcc(state.model, state.data)
    mj_Euler(state.model, state.data)
    return not state.warnings.any()


@kernel(inline="always")
def contact_step(state: ContactState | RatchetState, actuator_force: np.ndarray,
                 spike_force: np.ndarray) -> bool:
    """One plain ``mj_step`` whose ground force is MuJoCo's constraint force (its contact
    friction, or the ratchet's limits); False on a warning."""
    copy_into(actuator_force, state.ctrl)
    mj_step(state.model, state.data)
    copy_into(state.constraint, spike_force)
    return not state.warnings.any()


@kernel(inline="always")
def ratchet_spike_step(state: RatchetState, actuator_force: np.ndarray,
                       spike_force: np.ndarray) -> bool:
    """One MuJoCo step with ratchet spikes, as :meth:`MujocoPhysics.step` (:func:`contact_step`,
    then each lower limit ratcheted up to its position); False on a warning."""
    ok = contact_step(state, actuator_force, spike_force)
    x, lower_limit = state.x, state.lower_limit
    for b in range(x.shape[0]):
        for i in range(x.shape[1]):
            lower_limit[b, i] = max(lower_limit[b, i], x[b, i])
    return ok


@overload(physics_step, inline="always", jit_options=KERNEL_OPTIONS)
def _mujoco_physics_step(state, actuator_force, link_damping, sin_slope, cos_slope,
                         spike_force):
    if isinstance(state, types.BaseNamedTuple):
        if state.instance_class is ExactState:
            return lambda state, actuator_force, link_damping, sin_slope, cos_slope, \
                spike_force: exact_spike_step(state, actuator_force, link_damping, cos_slope,
                                              spike_force)
        if state.instance_class is RatchetState:
            return lambda state, actuator_force, link_damping, sin_slope, cos_slope, \
                spike_force: ratchet_spike_step(state, actuator_force, spike_force)
        if state.instance_class is ContactState:
            return lambda state, actuator_force, link_damping, sin_slope, cos_slope, \
                spike_force: contact_step(state, actuator_force, spike_force)
    return None


class MujocoPhysics:
    """B independent worm chains in one MuJoCo model; positions and velocities (B, N).

    It is an engine of :class:`mjworm.core.loop.Physics`: :attr:`state` holds MuJoCo's C
    stepping functions and views of the model's arrays, which the compiled loop steps;
    :meth:`step` takes one step of the same kernel from Python.
    """

    def __init__(self, scenario: Scenario, *, x0: np.ndarray,
                 layout: mjcf.SceneLayout | None = None) -> None:
        require_native_library()
        worm = scenario.worm
        x0 = np.array(x0, dtype=float)
        if x0.ndim != 2 or x0.shape[1] != worm.n:
            raise ValueError(f"x0 must have shape (batch, {worm.n}), got {x0.shape}")
        self.scenario = scenario
        self.batch, self.n = x0.shape
        self.dt = scenario.integration.dt
        self.mass = worm.mass
        self.mode = scenario.spikes.mode
        self.contact = mjcf.uses_contact(scenario)
        if scenario.ground.model == "coulomb" and self.mode == "ratchet":
            raise ParameterError("spikes.mode", self.mode,
                                 'the ratchet realises the ideal spikes only; with ground.model '
                                 '= "coulomb" use spikes.mode = "exact"')
        self.model = mjcf.build_model(scenario, self.batch, layout)
        self.data = mujoco.MjData(self.model)
        m, d = self.model, self.data
        self._check_layout()
        shape = (self.batch, self.n)
        joints = 2 if self.contact else 1
        self.x = d.qpos.reshape(self.batch, self.n, joints)[:, :, 0]
        self.v = d.qvel.reshape(self.batch, self.n, joints)[:, :, 0]
        self.x[:] = x0
        ctrl = d.ctrl.reshape(self.batch, self.n - 1)
        lower_limit = m.jnt_range[:, 0].reshape(self.batch, self.n, joints)[:, :, 0]
        if self.mode == "ratchet":
            lower_limit[:] = x0
        self._warnings = d.warning.number
        self.spike_force = np.zeros(shape)
        self.ground_force = self.spike_force  # the loop's name for the ground's force
        self._no_slope = np.zeros(self.batch)
        if self.contact:
            self.state = ContactState(
                model=m._address, data=d._address, ctrl=ctrl,
                constraint=d.qfrc_constraint.reshape(self.batch, self.n, 2)[:, :, 0],
                warnings=self._warnings)
        elif self.mode == "exact":
            self.state = ExactState(
                model=m._address, data=d._address, ctrl=ctrl,
                applied=d.qfrc_applied.reshape(shape), smooth=d.qfrc_smooth.reshape(shape),
                v=self.v, mass=float(self.mass), dt=float(self.dt), warnings=self._warnings,
                free_velocity=np.zeros(shape),
                ground=ground_law(scenario.ground, scenario.ramp.gravity),
                implicit=scenario.integration.scheme == "implicit",
                damping=float(worm.damping),
                saturation=float(scenario.transition.actuator_saturation),
                work=implicit_work(self.batch, self.n), force=np.zeros(shape),
                correction=np.zeros(shape))
        else:
            self.state = RatchetState(
                model=m._address, data=d._address, ctrl=ctrl,
                constraint=d.qfrc_constraint.reshape(shape), x=self.x,
                lower_limit=lower_limit, warnings=self._warnings)
        prefixes = [mjcf.prefix(self.batch, b) for b in range(self.batch)]
        self._ramp_ids = np.array([m.body(f"{p}ramp").id for p in prefixes])
        self._surface_height = float(m.body_pos[m.body(f"{prefixes[0]}segment_0").id][2])
        self.slope_rad = np.full(self.batch, math.radians(scenario.ramp.slope_deg))
        self._initial_ramps = (m.body_pos[self._ramp_ids].copy(),
                               m.body_quat[self._ramp_ids].copy(), self.slope_rad.copy())
        mujoco.mj_forward(m, d)
        self._raise_on_warning(0.0)

    def _check_layout(self) -> None:
        m = self.model
        joints = 2 if self.contact else 1
        if (m.nq != joints * self.batch * self.n or m.nv != m.nq
                or m.nu != self.batch * (self.n - 1)):
            raise RuntimeError(f"unexpected model layout: {joints} slide joint(s) per segment "
                               "expected")
        if not np.all(m.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE):
            raise RuntimeError("unexpected model layout: every joint must be a slide")

    @property
    def time(self) -> float:
        """s, MuJoCo's simulation time."""
        return float(self.data.time)

    def step(self, actuator_force: np.ndarray, slope_rad: np.ndarray) -> np.ndarray:
        """Advance one step under forces u (B, N-1) on slopes (B,); returns the ground force.

        The returned array is :attr:`spike_force`, overwritten by the next step.
        """
        self.set_slope(slope_rad)
        force = np.array(actuator_force, dtype=float)
        ok = physics_step_once(self.state, force, np.zeros_like(force), self._no_slope,
                               np.cos(self.slope_rad), self.spike_force)
        if not ok:
            self._raise_on_warning(self.time)
        return self.spike_force

    def raise_fault(self, t: float) -> None:
        """Raise MuJoCo's warnings of the last step as :class:`SimulationDiverged`."""
        self._raise_on_warning(t)
        raise SimulationDiverged(t, "MuJoCo step failed")

    def set_slope(self, slope_rad: np.ndarray) -> None:
        """Turn each worm's ramp to its slope (rad, (B,)) about the worm's mean position."""
        if type(slope_rad) is np.ndarray and slope_rad.shape == self.slope_rad.shape \
                and (slope_rad == self.slope_rad).all():
            return  # every ramp is there already: the usual case, at the start of each stretch
        m = self.model
        slope = np.broadcast_to(np.asarray(slope_rad, dtype=float), (self.batch,))
        for b in np.flatnonzero(slope != self.slope_rad):
            ramp = self._ramp_ids[b]
            centre = np.array([float(np.mean(self.x[b])), 0.0, self._surface_height])
            rotation = np.empty(9)
            mujoco.mju_quat2Mat(rotation, m.body_quat[ramp])
            pivot = m.body_pos[ramp] + rotation.reshape(3, 3) @ centre
            quat = mjcf.ramp_quat(float(slope[b]))
            mujoco.mju_quat2Mat(rotation, quat)
            m.body_quat[ramp] = quat
            m.body_pos[ramp] = pivot - rotation.reshape(3, 3) @ centre
            self.slope_rad[b] = slope[b]

    def reset_worm(self, worm: int, x0: np.ndarray) -> None:
        """Put worm ``worm`` back at rest at positions x0 (N,), its ramp as built; the others
        untouched."""
        shape = (self.batch, self.n)
        # every joint of the worm (two per mass with ground.solver = "contact": the slide
        # along the ramp and the one off it) back as built, then its positions x0
        self.data.qpos.reshape(self.batch, -1)[worm] = self.model.qpos0.reshape(
            self.batch, -1)[worm]
        self.x[worm] = x0
        self.data.qvel.reshape(self.batch, -1)[worm] = 0.0
        self.spike_force[worm] = 0.0
        self.data.ctrl.reshape(self.batch, self.n - 1)[worm] = 0.0
        for name in ("qacc", "qacc_warmstart", "qfrc_applied"):
            getattr(self.data, name).reshape(self.batch, -1)[worm] = 0.0
        if self.mode == "ratchet":
            self.model.jnt_range[:, 0].reshape(shape)[worm] = x0
        pos, quat, slope = self._initial_ramps
        ramp = self._ramp_ids[worm]
        self.model.body_pos[ramp], self.model.body_quat[ramp] = pos[worm], quat[worm]
        self.slope_rad[worm] = slope[worm]

    def _raise_on_warning(self, t: float) -> None:
        if not self._warnings.any():
            return
        info = self.data.warning.lastinfo
        found = [f"{mujoco.mjtWarning(i).name.removeprefix('mjWARN_')} x{self._warnings[i]}"
                 f" (info {info[i]})" for i in np.flatnonzero(self._warnings)]
        raise SimulationDiverged(t, "MuJoCo warning", ", ".join(found))
