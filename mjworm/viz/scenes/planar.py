"""The planar chain's scene (``worm.body = "planar"``): the chain in the ramp's plane, seen
from above.

Its recording is replayed through the planar MuJoCo model: each frame turns the positions
``x(t)`` (N, 2) into the model's joint coordinates
(:func:`mjworm.engines.mujoco.planar.joint_positions`). The model lives in the ramp's frame,
so the ramp's plane is the ground grid (half a body length a square) and the picture needs no
turning.

What the picture shows:

- the points as spheres, the head darker (a rest-move gait: filled by their measured state,
  that of the speed along the body, and ringed where the gait has them resting); the links
  coloured by strain ``l/l0`` as the line worm's;
- by default the camera ``top``, straight down on the chain's centre of mass (x up the slope
  to the right, y across it up the picture), framed on the body's extent; the model's
  camera ``side`` follows it from the side;
- a text overlay with the time and slope, the gait (its frequency, and the gain k where the
  controller tracks it) and the centre of mass's speed over the last period, forward (along
  the initial heading) and across (to the left); a legend of the colours.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import mujoco
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from mjworm.core.bodies.planar import (
    planar_controlled,
    planar_frequency,
    straight_positions,
)
from mjworm.core.geometry import centre_of_mass, heading_frame
from mjworm.core.loop import scenario_gait
from mjworm.core.params import Scenario
from mjworm.engines.mujoco.planar import joint_positions, planar_scene_spec
from mjworm.viz.draw import (
    FILL_LEGEND,
    LABEL_OFFSET,
    Follower,
    add_connector,
    code_rgba,
    scheduled_rest,
    segment_codes,
)

#: The planar video's default camera: the model's, straight down on the chain.
TOP_CAMERA = "top"
HEAD_RGBA = (0.70, 0.20, 0.30, 1.0)  # the head point (the model's "head" material)
POINT_RGBA = (0.85, 0.45, 0.50, 1.0)  # the other points (the model's "segment" material)
#: The heading controller's course drawn on the ground (the path figure's green).
COURSE_RGBA = (0.17, 0.63, 0.17, 0.9)
#: The gait whose points rest and move in turn (the rest-move wave of the line worm).
REST_MOVE = "wave"
#: The share of the frame's width or height that the body's extent fills (camera ``top``).
FRAME_FILL = 0.8
#: The most samples the top camera's framing is computed on (a longer run: every k-th).
FRAMING_SAMPLES = 2000
#: The files the figures of a planar run are written to, in order.
FIGURES = ("planar_path.png", "planar_curvature.png", "planar_speed.png")
#: A state whose overlay text is as wide as any (to size the text panel once).
WIDEST_STATE = {"t": 9999.99, "slope_deg": -88.0, "gait": "muscle_torque", "gait_a": 88,
                "frequency": 8.888, "gain": 88888.0, "controlled": True,
                "forward_speed": -8.8888, "lateral_speed": -8.8888, "speed_time": 88.8}
#: The numbers a viewer session puts into the display's ``userdata`` (then one state code a
#: point, all 0), in this order.
FIELDS = ("t", "slope_deg", "frequency", "gain", "forward_speed", "lateral_speed",
          "speed_time", "axial_force_max", "bending_torque_max", "paused", "speed",
          "t_end", "finished")


def planar_overlay_text(state: Mapping) -> str:
    """The planar overlay's lines: time and the ramp (the picture is the ramp's plane: the
    arrow below shows uphill); the gait, its frequency and (controlled) the gain k; the
    centre of mass's speed forward and across over the last period."""
    gait = str(state["gait"]).replace("_", " ")
    if state["gait"] == REST_MOVE:
        gait = f"rest-move wave a = {state['gait_a']} resting"
    second = f"{gait}   f = {state['frequency']:.3f} Hz"
    if state["controlled"]:
        second += f"   k = {state['gain']:.0f} N/m"
    slope = state["slope_deg"]
    ground = (f"ramp {slope:.0f}\N{DEGREE SIGN}, seen in its plane" if slope != 0
              else "flat ground (slope 0\N{DEGREE SIGN})")
    return (f"t = {state['t']:7.2f} s   {ground}\n"
            f"{second}\n"
            f"speed {1000 * state['forward_speed']:.1f} mm/s forward, "
            f"{1000 * state['lateral_speed']:.1f} mm/s across "
            + (f"(last {state['speed_time']:.3g} s)" if state["speed_time"] > 0 else "(sampled)"))


def heading_basis(x0: np.ndarray) -> np.ndarray:
    """(2, 2), the initial heading and across it (to the left) as columns
    (:func:`~mjworm.core.geometry.heading_frame` of positions (N, 2)): ``p @ basis`` is p
    forward and across."""
    return np.stack(heading_frame(x0), axis=1)


def body_tangents(x: np.ndarray) -> np.ndarray:
    """Each point's unit tangent toward the head, (N, D) from positions (N, D): from its
    neighbours, one-sided at the ends."""
    tangent = -np.gradient(np.asarray(x, dtype=float), axis=0)
    return tangent / np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)


def along_body_velocity(x: np.ndarray, v: np.ndarray) -> np.ndarray:
    """m/s, each point's velocity (N,) along the body toward the head
    (:func:`body_tangents`), from positions and velocities (N, 2)."""
    return np.sum(np.asarray(v, dtype=float) * body_tangents(x), axis=1)


def planar_scheduled_rest(scenario: Scenario, frequency: float, t: float) -> np.ndarray:
    """Which points the rest-move gait has resting at time t (N,) bool: the gait's rest table
    at interval ``floor(t N f) mod N`` (a planar gait keeps its a and f, from t = 0)."""
    gait = scenario_gait(scenario)
    interval = int(math.floor(t * gait.n * frequency + 1e-9)) % gait.n
    return np.asarray(gait.resting(interval), dtype=bool)


def largest_strain(x: np.ndarray, rest_length: float) -> float:
    """The largest ``|l/l0 - 1|`` of any link at any sample of positions (T, N, 2) (at least
    1e-9)."""
    lengths = np.linalg.norm(np.diff(np.asarray(x, dtype=float), axis=-2), axis=-1)
    return max(float(np.abs(lengths / rest_length - 1.0).max(initial=0.0)), 1e-9)


def framing_extents(t: np.ndarray, x: np.ndarray, period: float,
                    samples: int = FRAMING_SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """m, the half extents (x, y) of the body about its centre of mass that the camera
    ``top`` frames, at times (K,) and (K, 2): at each time the largest within half a period
    either side, smoothed over as much, so that the zoom is slow and a function of t alone."""
    step = max(1, math.ceil(len(t) / samples))
    t, x = np.asarray(t)[::step], np.asarray(x, dtype=float)[::step]
    half = np.abs(x - centre_of_mass(x)[:, None, :]).max(axis=1)  # (K, 2)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    w = max(1, min(len(t), int(round(0.5 * period / dt)) if dt > 0 else 1))
    padded = np.pad(half, ((w, w), (0, 0)), mode="edge")
    widest = sliding_window_view(padded, 2 * w + 1, axis=0).max(axis=-1)  # (K, 2)
    kernel = np.exp(-0.5 * (np.arange(-w, w + 1) / (0.5 * w)) ** 2)
    kernel /= kernel.sum()
    padded = np.pad(widest, ((w, w), (0, 0)), mode="edge")
    smooth = np.stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(2)],
                      axis=1)
    return t, smooth


class PlanarReplay:
    """The planar model posed from a chain's recording, with the centre of mass's speeds."""

    def __init__(self, scenario: Scenario, trajectory: Mapping[str, np.ndarray]) -> None:
        self.scenario, self.trajectory, tr = scenario, trajectory, trajectory
        self.t = tr["t"]
        self.model = planar_scene_spec(scenario).compile()
        self.data = mujoco.MjData(self.model)
        self.frequency = planar_frequency(scenario)
        self.period = 1.0 / self.frequency
        self.controlled = planar_controlled(scenario)
        self._frame = heading_basis(tr["x"][0])
        #: m, the centre of mass at each sample along the initial heading and across (C, 2)
        self.com = centre_of_mass(tr["x"]) @ self._frame
        #: the gait's resting points at each sample, from the recorded reference lengths (a
        #: transition's gaits and frequencies too); None for a recording without them
        self.resting = scheduled_rest(tr["link_length_ref"], scenario.worm.rest_length) \
            if "link_length_ref" in tr else None

    def speeds(self, t: float) -> tuple[float, float, float]:
        """m/s, the centre of mass's mean speed forward and across over the last period before
        t (from the first sample, while t is within the first period), and that span (s);
        at the first sample the sampled speed."""
        start = max(float(self.t[0]), t - self.period)
        span = t - start
        if span <= 0:
            i = int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 1))
            velocity = centre_of_mass(self.trajectory["v"][i]) @ self._frame
            return float(velocity[0]), float(velocity[1]), 0.0
        now = [np.interp(t, self.t, self.com[:, k]) for k in range(2)]
        then = [np.interp(start, self.t, self.com[:, k]) for k in range(2)]
        return (float((now[0] - then[0]) / span), float((now[1] - then[1]) / span), span)

    def state(self, i: int, t: float) -> dict:
        """The planar chain's part of the recorded state at sample i and time t."""
        tr, scenario = self.trajectory, self.scenario
        forward, lateral, span = self.speeds(t)
        recorded = {key: tr[key][i] for key in ("slope_deg", "gait_a", "frequency") if key in tr}
        state = {"slope_deg": float(recorded.get("slope_deg", scenario.ramp.slope_deg)),
                 "gait": scenario.gait.reference,
                 "gait_a": int(recorded.get("gait_a", scenario.gait.a)),
                 "frequency": float(recorded.get("frequency", self.frequency)),
                 "gain": float(tr["gain"][i]), "controlled": self.controlled,
                 "forward_speed": forward, "lateral_speed": lateral, "speed_time": span}
        for key in ("axial_force", "bending_torque", "error_norm"):
            if key in tr:
                state[key] = tr[key][i]
        if self.resting is not None:
            state["scheduled_rest"] = self.resting[i]
        return state

    def pose(self, state: Mapping) -> None:
        """Set the joints to those of the positions ``state["x"]``."""
        self.data.qpos[:] = joint_positions(state["x"], self.scenario.worm.rest_length)


class TopFollower(Follower):
    """The camera ``top``: straight down at the centre of mass, from the height at which the
    body's framed extents (:func:`framing_extents`) fill :data:`FRAME_FILL` of the frame."""

    def __init__(self, model: mujoco.MjModel, options, trajectory: Mapping[str, np.ndarray],
                 radius: float, period: float) -> None:
        super().__init__(model, options, radius, -90.0)  # straight down: x right, y up
        self._framing = framing_extents(trajectory["t"], trajectory["x"], period)

    def aim(self, t: float, state: Mapping, centres: np.ndarray) -> None:
        """Aim at the centre of mass at time t, from the framing's height."""
        times, extents = self._framing
        half = np.array([np.interp(t, times, extents[:, k]) for k in range(2)]) + self.radius
        self.camera.lookat[:] = (*centre_of_mass(state["x"]), 0.0)
        self.camera.distance = max(half[0] / (FRAME_FILL * self.tan_h),
                                   half[1] / (FRAME_FILL * self.tan_v),
                                   4.0 * self.radius / self.tan_v)


class PlanarScene:
    """What the video and the viewer draw of a planar chain
    (:class:`mjworm.viz.scenes.Scene`)."""

    figures = FIGURES
    follow_camera = TOP_CAMERA
    point_body = "point_{}"
    trajectory_keys = ("t", "x", "v", "gain")
    point_keys = ("x", "v")
    what = "one planar chain"
    widest = (WIDEST_STATE,)
    fields = FIELDS
    live_slope = False  # a planar body stays on its slope
    rings = {"behind": 0.9, "away": np.array([0.0, 0.0, -1.0])}  # flat above the ground
    panel_legend = ("points: the head darker; seen from above, x up the slope",)
    overlay_text = staticmethod(planar_overlay_text)

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.point_shape = (scenario.worm.n, 2)
        #: Whether the points are filled by their measured state (a rest-move gait).
        self.rest_move = scenario.gait.reference == REST_MOVE
        self.frequency = planar_frequency(scenario)
        self._colours = np.array([HEAD_RGBA] + [POINT_RGBA] * (scenario.worm.n - 1))
        #: The legend's fills: a rest-move gait's (measured state, scheduled rest's ring),
        #: else the head's and the points' colours.
        self.legend_fills = FILL_LEGEND if self.rest_move else ((HEAD_RGBA, "head"),
                                                                (POINT_RGBA, "point"))
        #: The heading controller's course, drawn by :meth:`decorate`: its start (the first
        #: centre of mass) and unit direction (2,) each; None without steering.
        self.course: tuple[np.ndarray, np.ndarray] | None = None
        if scenario.steering.enabled:
            course = scenario.steering.target_rad(scenario.worm)
            self.course = (centre_of_mass(straight_positions(scenario)[0]),
                           np.array([math.cos(course), math.sin(course)]))
            self.legend_fills = (*self.legend_fills,
                                 (COURSE_RGBA, f"line: course {math.degrees(course):g} deg"))

    def video_model(self) -> mujoco.MjModel:
        """The model a video shows: the chain on the ramp's plane."""
        return planar_scene_spec(self.scenario).compile()

    def replay(self, trajectory: Mapping[str, np.ndarray]) -> PlanarReplay:
        """The model posed from ``trajectory``."""
        return PlanarReplay(self.scenario, trajectory)

    def strain_scale(self, trajectory: Mapping[str, np.ndarray]) -> float:
        """l/l0 - 1 at which a link's colour is full: the gait's epsilon for a rest-move gait,
        else the largest strain of the run (the muscle torques barely stretch the links)."""
        if self.rest_move:
            return float(self.scenario.gait.epsilon)
        return largest_strain(trajectory["x"], self.scenario.worm.rest_length)

    def stretch(self, x: np.ndarray) -> np.ndarray:
        """Each link's ``l/l0`` (N-1,) from positions (N, 2)."""
        return np.linalg.norm(x[:-1] - x[1:], axis=1) / self.scenario.worm.rest_length

    def centres(self, state: Mapping, data: mujoco.MjData, bodies: np.ndarray) -> np.ndarray:
        """m, the points in the world (N, 3): on the ground's plane."""
        x = state["x"]
        return np.column_stack([x, np.zeros(len(x))])

    def decorate(self, scene: mujoco.MjvScene, model: mujoco.MjModel, data: mujoco.MjData,
                 state: Mapping, centres: np.ndarray, radius: float) -> None:
        """Besides the rings (no spikes): the heading controller's course, a thin line on the
        ground from the start's centre of mass to a body length past the body's now."""
        if self.course is None:
            return
        start, along = self.course
        length = (self.scenario.worm.n - 1) * self.scenario.worm.rest_length
        reach = max(0.0, float((centre_of_mass(centres[:, :2]) - start) @ along)) + length
        ground = float(np.min(centres[:, 2])) - radius
        end = start + reach * along
        add_connector(scene, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.12 * radius,
                      np.array([start[0], start[1], ground]),
                      np.array([end[0], end[1], ground]), np.asarray(COURSE_RGBA, np.float32))

    def mark_offsets(self, centres: np.ndarray, model: mujoco.MjModel, data: mujoco.MjData,
                     radius: float) -> np.ndarray:
        """m, where each point's number goes from its centre (N, 3): to the body's left."""
        tangent = body_tangents(centres)
        left = np.column_stack([-tangent[:, 1], tangent[:, 0], np.zeros(len(centres))])
        return LABEL_OFFSET * radius * left

    def uphill(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray | None:
        """Up the ramp: its x (the fall line); None on flat ground."""
        slope = self.scenario.ramp.slope_deg
        return None if slope == 0 else np.array([math.copysign(1.0, slope), 0.0, 0.0])

    def follower(self, model: mujoco.MjModel, options, trajectory: Mapping[str, np.ndarray],
                 radius: float) -> TopFollower:
        """The camera ``top``, framed on the body's extent over the run."""
        return TopFollower(model, options, trajectory, radius, 1.0 / self.frequency)

    # --- the live viewer ----------------------------------------------------------------------

    def display_spec(self) -> mujoco.MjSpec:
        """The planar model of one chain for display."""
        return planar_scene_spec(self.scenario)

    def display_qpos(self, model: mujoco.MjModel, data: mujoco.MjData,
                     x: np.ndarray) -> np.ndarray:
        """The display's joint coordinates: those of the engine's (or the replay's) data."""
        return data.qpos

    def live_readout(self, loop, physics) -> PlanarReadout:
        """The panel's numbers of a live loop."""
        return PlanarReadout(self.scenario, loop, physics)

    def replay_values(self, state: Mapping, trajectory: Mapping[str, np.ndarray]) -> dict:
        """The panel's numbers of a recorded state."""
        values = {name: float(state[name]) for name in
                  ("slope_deg", "frequency", "gain", "forward_speed", "lateral_speed",
                   "speed_time")}
        for name, key in (("axial_force_max", "axial_force"),
                          ("bending_torque_max", "bending_torque")):
            values[name] = float(np.max(np.abs(state[key]), initial=0.0)) if key in state \
                else 0.0
        return values

    def codes(self, state: Mapping) -> np.ndarray:
        """The points' state codes (:func:`~mjworm.viz.draw.segment_codes`): a rest-move
        gait's measured state (that of the speed along the body: no spikes) and its rest at
        the state's time (:func:`planar_scheduled_rest`); else none (0)."""
        if "scheduled_rest" in state:  # recorded: the gait and frequency of the moment
            return self._codes(state["x"], state["v"], lambda: state["scheduled_rest"])
        return self._codes(state["x"], state["v"], lambda: planar_scheduled_rest(
            self.scenario, self.frequency, state["t"]))

    def live_codes(self, loop, physics) -> np.ndarray:
        """The points' state codes of a live loop (:meth:`codes`, the loop's rest now)."""
        return self._codes(physics.x[0], physics.v[0], lambda: loop.schedule.moving[0] == 0)

    def _codes(self, x: np.ndarray, v: np.ndarray, scheduled) -> np.ndarray:
        if not self.rest_move:
            return np.zeros(self.scenario.worm.n)
        return segment_codes(np.zeros(len(x)), along_body_velocity(x, v), scheduled())

    def panel_text(self, values: Mapping[str, float]) -> str:
        """The viewer panel's numbers: the video's overlay lines
        (:func:`planar_overlay_text`) and the actuators' loads."""
        gait = self.scenario.gait
        state = dict(values, gait=gait.reference, gait_a=gait.a,
                     controlled=planar_controlled(self.scenario))
        return (f"{planar_overlay_text(state)}\n|u| max = {values['axial_force_max']:.3g} N   "
                f"|tau| max = {values['bending_torque_max']:.3g} N m")

    def viewer_view(self) -> tuple[str, float, float]:
        """The viewer's camera: the body it tracks (point 0: its subtree's centre of mass is
        the chain's), the elevation (deg: straight down, x to the right, y up the picture) and
        the distance."""
        worm = self.scenario.worm
        return "point_0", -90.0, 1.6 * worm.n * worm.rest_length

    def fills(self, codes: np.ndarray) -> np.ndarray:
        """The points' fills (N, 4) of their state codes: a rest-move gait's measured state,
        else the head darker than the other points."""
        return code_rgba(codes) if self.rest_move else self._colours

    def ring_axes(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple:
        """The plane of the viewer's rings: the ground's."""
        return np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])


class PlanarReadout:
    """A live planar chain's panel numbers: the loop's frequency and gain, the centre of
    mass's speeds over about a period of display frames, the actuators' loads now."""

    def __init__(self, scenario: Scenario, loop, physics) -> None:
        self.scenario, self.loop = scenario, loop
        self.period = 1.0 / planar_frequency(scenario)
        x0 = loop.initial_positions()[0]
        self._frame = heading_basis(x0)
        self._history = [(0.0, centre_of_mass(x0) @ self._frame)]

    def update(self, t: float, maxima, physics) -> None:
        """After the steps of one display frame: the centre of mass at t."""
        history = self._history
        history.append((t, centre_of_mass(physics.x[0]) @ self._frame))
        while len(history) > 2 and history[1][0] <= t - self.period:
            history.pop(0)  # keep one entry at or before a period ago

    def speeds(self) -> tuple[float, float, float]:
        """m/s, the centre of mass's mean speed forward and across since the display frame
        about one period ago (or since t = 0), and that span (s)."""
        (then, start), (now, end) = self._history[0], self._history[-1]
        if now <= then:
            return 0.0, 0.0, 0.0
        velocity = (end - start) / (now - then)
        return float(velocity[0]), float(velocity[1]), now - then

    def values(self) -> dict[str, float]:
        """The body's part of the panel's numbers."""
        loop = self.loop
        forward, lateral, span = self.speeds()
        return {"slope_deg": float(self.scenario.ramp.slope_deg),
                "frequency": float(loop.frequency[0]), "gain": float(loop.tracker.gain[0]),
                "forward_speed": forward, "lateral_speed": lateral, "speed_time": span,
                "axial_force_max": float(np.max(np.abs(loop.signals.axial_force[0]),
                                                initial=0.0)),
                "bending_torque_max": float(np.max(np.abs(loop.signals.bending_torque[0]),
                                                   initial=0.0))}
