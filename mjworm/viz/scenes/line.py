"""The line worm's scene (``worm.body = "line"``): the chain along the ramp, seen from the side.

Its recording is replayed through the worm's MuJoCo model
(:class:`~mjworm.engines.mujoco.physics.MujocoPhysics`): the slide joints' ``qpos`` are the
recorded ``x_i(t)`` and the ramp is turned to the recorded ``slope_deg(t)`` with the engine's
own :meth:`~mjworm.engines.mujoco.physics.MujocoPhysics.set_slope`, at the sample where the
slope changed. Each segment's fill is its measured state (a spike drawn into the ramp under
a resting one), a ring marks where the gait asks for rest; the default camera ``side`` is
level with the world and follows the worm, zooming to a new slope.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import mujoco
import numpy as np

from mjworm.core.params import Scenario
from mjworm.engines.mujoco import model as mjcf
from mjworm.engines.mujoco.physics import MujocoPhysics
from mjworm.viz.draw import (
    FILL_LEGEND,
    LABEL_OFFSET,
    Follower,
    add_connector,
    code_rgba,
    resting,
    scheduled_rest,
    segment_codes,
)

#: The built-in camera: level with the world, following the worm's centre from the side.
SIDE_CAMERA = "side"
ZOOM_TIME = 0.3  # s of video, time constant of the side camera's zoom after a slope change
SPIKE_RGBA = (0.05, 0.25, 0.08, 1.0)  # spike of a resting segment
#: The files the figures of a line worm's run are written to, in order.
FIGURES = ("gait_frequency.png", "gain_error.png", "positions.png", "velocities.png",
           "spike_forces.png", "actuator_forces.png")
#: A state whose overlay text is as wide as any (to size the text panel once).
WIDEST_STATE = {"t": 9999.99, "slope_deg": -88.0, "gait_a": 88, "frequency": 8.888,
                "gain": 88888.0}
#: The numbers a viewer session puts into the display's ``userdata`` (then the segments'
#: state codes, one per segment: :func:`~mjworm.viz.draw.segment_codes`), in this order.
FIELDS = ("t", "slope_deg", "gait_a", "frequency", "gain", "spike_force_max",
          "actuator_force_max", "paused", "speed", "t_end", "finished")


def overlay_text(state: Mapping) -> str:
    """The overlay's lines: time, slope, gait a (its points resting per interval), frequency
    f and gain k, each number with its unit; where an agent
    applies the actuator forces (``state["forces_from_agent"]``) no gait runs, and the
    second line says so."""
    first = f"t = {state['t']:7.2f} s   slope {state['slope_deg']:.0f}\N{DEGREE SIGN}"
    if state.get("forces_from_agent"):
        return f"{first}\nactuator forces from the agent (no gait)"
    return (f"{first}\ngait a = {state['gait_a']} resting   f = {state['frequency']:.3f} Hz   "
            f"k = {state['gain']:.0f} N/m")


def loads_text(values: Mapping[str, float]) -> str:
    """The loads line: the largest spike force and actuator force |u| right now."""
    return (f"F_Z max = {values['spike_force_max']:.1f} N   "
            f"|u| max = {values['actuator_force_max']:.1f} N")


def panel_text(values: Mapping[str, float]) -> str:
    """The viewer panel's numbers: the video's overlay lines (:func:`overlay_text`) and the
    loads."""
    state = dict(values, gait_a=int(round(values["gait_a"])))
    return f"{overlay_text(state)}\n{loads_text(values)}"


class LineReplay:
    """The worm's MuJoCo model posed from its recording, the ramp turned as it was then."""

    def __init__(self, scenario: Scenario, trajectory: Mapping[str, np.ndarray]) -> None:
        self.scenario, self.trajectory = scenario, tr = scenario, trajectory
        self.physics = MujocoPhysics(scenario, x0=tr["x"][:1])
        self.model, self.data = self.physics.model, self.physics.data
        m = self.model
        self._ramp = m.body("ramp").id
        self._initial_ramp = (m.body_pos[self._ramp].copy(), m.body_quat[self._ramp].copy(),
                              self.physics.slope_rad.copy())
        changes = np.flatnonzero(np.diff(tr["slope_deg"]) != 0) + 1
        self._slope_changes = [int(i) for i in changes]
        self._applied_changes = 0
        #: Which points the gait has resting at each sample (T, N), or None: the trajectory's
        #: own ``scheduled_rest``, else :func:`~mjworm.viz.draw.scheduled_rest` of its
        #: reference link lengths (rest-move wave only).
        self.scheduled: np.ndarray | None = None
        if "scheduled_rest" in tr:
            self.scheduled = np.asarray(tr["scheduled_rest"], dtype=bool)
        elif "link_length_ref" in tr and scenario.gait.reference == "wave":
            self.scheduled = scheduled_rest(tr["link_length_ref"], scenario.worm.rest_length)

    def state(self, i: int, t: float) -> dict:
        """The line worm's part of the recorded state at sample i."""
        tr = self.trajectory
        return {"spike_force": tr["spike_force"][i], "slope_deg": float(tr["slope_deg"][i]),
                "gait_a": int(tr["gait_a"][i]), "frequency": float(tr["frequency"][i]),
                "gain": float(tr["gain"][i]),
                "scheduled_rest": None if self.scheduled is None else self.scheduled[i],
                "forces_from_agent": bool(np.any(tr["forces_from_agent"]))
                if "forces_from_agent" in tr else False}

    def pose(self, state: Mapping) -> None:
        """Set the joints to ``state["x"]``, the ramp to the slope of its sample."""
        self._turn_ramp(state["index"])
        self.physics.x[0] = state["x"]

    def _turn_ramp(self, index: int) -> None:
        """Apply the recorded slope changes up to sample ``index``, each where it happened."""
        tr, changes, m, physics = self.trajectory, self._slope_changes, self.model, self.physics
        if self._applied_changes and changes[self._applied_changes - 1] > index:
            m.body_pos[self._ramp], m.body_quat[self._ramp], physics.slope_rad[:] = \
                self._initial_ramp
            self._applied_changes = 0
        while self._applied_changes < len(changes) and changes[self._applied_changes] <= index:
            c = changes[self._applied_changes]
            physics.x[0] = tr["x"][c]
            physics.set_slope(np.array([math.radians(float(tr["slope_deg"][c]))]))
            self._applied_changes += 1


class SideFollower(Follower):
    """The camera ``side``: a free camera level with the world, looking at the worm from its
    left side, at the distance at which the worm fills about 70 % of the frame; after a slope
    change it zooms to the new distance over about :data:`ZOOM_TIME` s of video."""

    def __init__(self, scenario: Scenario, model: mujoco.MjModel, options, radius: float,
                 slope_deg: float) -> None:
        super().__init__(model, options, radius, -10.0)
        self.scenario = scenario
        self.camera.distance = self.side_distance(slope_deg)
        self._last_t: float | None = None

    def side_distance(self, slope_deg: float) -> float:
        """m, distance of the side camera at which the worm fills about 70 % of the frame."""
        worm = self.scenario.worm
        length = (worm.n - 1) * worm.rest_length + 4 * self.radius
        slope = math.radians(slope_deg)
        return max(4.0 * worm.rest_length, 0.7 * length * abs(math.cos(slope)) / self.tan_h,
                   0.7 * length * abs(math.sin(slope)) / self.tan_v)

    def aim(self, t: float, state: Mapping, centres: np.ndarray) -> None:
        """Aim at the worm's centre; zoom to a new slope over ~1 s of video."""
        camera = self.camera
        camera.lookat[:] = centres.mean(axis=0)
        target = self.side_distance(state["slope_deg"])
        last, self._last_t = self._last_t, t
        if last is None or t <= last:
            camera.distance = target
            return
        video_dt = (t - last) / (self.options.speed or 1.0)
        camera.distance += (target - camera.distance) * (1 - math.exp(-video_dt / ZOOM_TIME))


def add_spikes(scene: mujoco.MjvScene, centres: np.ndarray, ramp: np.ndarray, radius: float,
               rest: np.ndarray) -> None:
    """A spike from each resting segment (``rest`` (N,) bool) backwards into the ramp (its
    frame ``ramp``, 3 x 3)."""
    r = radius
    tip = ramp @ np.array([-3.2 * r, 0.0, -1.05 * r])
    rgba = np.asarray(SPIKE_RGBA, dtype=np.float32)
    for i in np.flatnonzero(rest):
        if not add_connector(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.3 * r, centres[i],
                             centres[i] + tip, rgba):
            return


def ramp_frame(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The ramp's frame (3, 3): its columns the ramp's x (the fall line), y and normal."""
    return data.xmat[model.body("ramp").id].reshape(3, 3)


class LineScene:
    """What the video and the viewer draw of a line worm (:class:`mjworm.viz.scenes.Scene`)."""

    figures = FIGURES
    follow_camera = SIDE_CAMERA
    point_body = "segment_{}"
    trajectory_keys = ("t", "x", "v", "spike_force", "slope_deg", "gait_a", "frequency", "gain")
    point_keys = ("x", "v", "spike_force")
    what = "one worm"
    widest = (WIDEST_STATE, {**WIDEST_STATE, "forces_from_agent": True})
    fields = FIELDS
    live_slope = True
    legend_fills = FILL_LEGEND  # the measured state, the scheduled rest's ring
    rings: dict = {}  # the rings face the camera (draw.add_rings)
    panel_legend = ("fill: green resting, orange moving forward, purple sliding back",
                    "white ring: the gait has the point resting")
    overlay_text = staticmethod(overlay_text)
    panel_text = staticmethod(panel_text)

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.point_shape = (scenario.worm.n,)

    def video_model(self) -> mujoco.MjModel:
        """The model a video shows: the worm's scene."""
        return mjcf.build_model(self.scenario)

    def replay(self, trajectory: Mapping[str, np.ndarray]) -> LineReplay:
        """The model posed from ``trajectory``."""
        return LineReplay(self.scenario, trajectory)

    def strain_scale(self, trajectory: Mapping[str, np.ndarray]) -> float:
        """l/l0 - 1 at which a link's colour is full: the gait's epsilon."""
        return self.scenario.gait.epsilon

    def stretch(self, x: np.ndarray) -> np.ndarray:
        """Each link's ``l/l0`` (N-1,) from positions (N,)."""
        return (x[:-1] - x[1:]) / self.scenario.worm.rest_length

    def centres(self, state: Mapping, data: mujoco.MjData, bodies: np.ndarray) -> np.ndarray:
        """m, the segments' centres in the world (N, 3)."""
        return data.xpos[bodies]

    def decorate(self, scene: mujoco.MjvScene, model: mujoco.MjModel, data: mujoco.MjData,
                 state: Mapping, centres: np.ndarray, radius: float) -> None:
        """A spike under each resting segment (drawn before the rings)."""
        add_spikes(scene, centres, ramp_frame(model, data), radius,
                   resting(state["spike_force"], state["v"]))

    def mark_offsets(self, centres: np.ndarray, model: mujoco.MjModel, data: mujoco.MjData,
                     radius: float) -> np.ndarray:
        """m, where each point's number goes from its centre (N, 3): along the ramp's normal."""
        normal = ramp_frame(model, data)[:, 2]
        return np.broadcast_to(LABEL_OFFSET * radius * normal, centres.shape)

    def uphill(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray | None:
        """The world's direction up the ramp (where z rises along it); None on flat ground."""
        along = ramp_frame(model, data)[:, 0]
        return None if abs(along[2]) < 1e-9 else along * math.copysign(1.0, along[2])

    def follower(self, model: mujoco.MjModel, options, trajectory: Mapping[str, np.ndarray],
                 radius: float) -> SideFollower:
        """The camera ``side``, at the first sample's slope."""
        return SideFollower(self.scenario, model, options, radius,
                            float(trajectory["slope_deg"][0]))

    # --- the live viewer ----------------------------------------------------------------------

    def display_spec(self) -> mujoco.MjSpec:
        """The worm's model for display, with a free joint on the ramp (the ramp's pose is
        part of the streamed state, so a slope change turns the ramp in the viewer too)."""
        spec = mjcf.build_spec(self.scenario)
        ramp = spec.body("ramp")
        ramp.add_freejoint(name="ramp_pose")
        ramp.explicitinertial = True  # a free body needs mass; this one is never stepped
        ramp.mass = 1e-9
        ramp.inertia = [1e-9, 1e-9, 1e-9]
        ramp.ipos = [0.0, 0.0, 0.0]
        return spec

    def display_qpos(self, model: mujoco.MjModel, data: mujoco.MjData,
                     x: np.ndarray) -> np.ndarray:
        """The display's joint coordinates: the ramp's pose in ``model``, the segments at x."""
        ramp = model.body("ramp").id
        return np.concatenate([model.body_pos[ramp], model.body_quat[ramp], x])

    def live_readout(self, loop, physics) -> LineReadout:
        """The panel's numbers of a live loop."""
        return LineReadout(loop)

    def replay_values(self, state: Mapping, trajectory: Mapping[str, np.ndarray]) -> dict:
        """The panel's numbers of a recorded state."""
        u = trajectory.get("actuator_force")
        return {"slope_deg": state["slope_deg"], "gait_a": state["gait_a"],
                "frequency": state["frequency"], "gain": state["gain"],
                "spike_force_max": float(np.max(state["spike_force"])),
                "actuator_force_max": float(np.max(np.abs(u[state["index"]])))
                if u is not None else 0.0}

    def codes(self, state: Mapping) -> np.ndarray:
        """The segments' state codes of a recorded state
        (:func:`~mjworm.viz.draw.segment_codes`): their fills and rings."""
        return segment_codes(state["spike_force"], state["v"], state["scheduled_rest"])

    def live_codes(self, loop, physics) -> np.ndarray:
        """The segments' state codes of a live loop."""
        scheduled = (loop.schedule.moving[0] == 0) \
            if self.scenario.gait.reference == "wave" else None
        return segment_codes(physics.spike_force[0], physics.v[0], scheduled)

    def viewer_view(self) -> tuple[str, float, float]:
        """The viewer's camera: the body it tracks (the ramp: its subtree's centre of mass is
        the worm's), the elevation (deg: from the left side, as the video's) and distance."""
        worm = self.scenario.worm
        return "ramp", -10.0, max(4.0 * worm.rest_length, 1.7 * (worm.n - 1) * worm.rest_length)

    def fills(self, codes: np.ndarray) -> np.ndarray:
        """The segments' fills (N, 4) of their state codes: the measured state."""
        return code_rgba(codes)

    def ring_axes(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple:
        """The plane of the viewer's rings: the side view's (the ramp's x and normal)."""
        ramp = ramp_frame(model, data)
        return ramp[:, 0], ramp[:, 2]


class LineReadout:
    """A live line worm's panel numbers: the loop's gait and the largest loads of the last
    display frame's steps."""

    def __init__(self, loop) -> None:
        self.loop = loop
        self._loads = (0.0, 0.0)

    def update(self, t: float, maxima, physics) -> None:
        """After the steps of one display frame (their maxima)."""
        self._loads = (float(np.max(maxima.spike_force, initial=0.0)),
                       float(np.max(maxima.actuator_force, initial=0.0)))

    def values(self) -> dict[str, float]:
        """The body's part of the panel's numbers."""
        loop = self.loop
        return {"slope_deg": float(loop.slope_deg[0]), "gait_a": float(loop.gait_a[0]),
                "frequency": float(loop.frequency[0]), "gain": float(loop.gain[0]),
                "spike_force_max": self._loads[0], "actuator_force_max": self._loads[1]}
