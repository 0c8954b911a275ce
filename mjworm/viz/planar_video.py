"""Video of planar runs (``worm.body = "planar"``): the recorded chain replayed through the
planar MuJoCo model and rendered from above.

As for the line worm (:mod:`mjworm.viz.video`) the trajectory is replayed, not re-simulated:
each frame turns the recorded positions ``x(t)`` (N, 2; linear between samples) into the
model's joint coordinates (:func:`mjworm.engines.mujoco.planar.joint_positions`), runs
``mj_forward`` and renders with :class:`mujoco.Renderer`, so ODE and MuJoCo runs look the
same. The model lives in the ramp's frame, so the ramp's plane is the ground grid (half a body
length a square) and the picture needs no turning.

What the picture shows:

- the points as spheres, the head darker; the links between them coloured by strain
  ``l/l0`` as the line video's (blue compressed, grey at rest length, red stretched, full at
  ``1 -+ epsilon``);
- by default the model's camera ``top``, straight down on the chain's centre of mass (x up
  the slope to the right, y across it up the picture); ``side`` follows it from the side;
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

from mjworm.core.bodies.planar import planar_controlled, planar_frequency
from mjworm.core.geometry import centre_of_mass, heading_frame
from mjworm.core.loop import scenario_gait
from mjworm.core.params import Scenario
from mjworm.engines.mujoco.planar import joint_positions, planar_scene_spec
from mjworm.errors import ParameterError
from mjworm.viz.video import (
    FLAT_TEXT,
    LABEL_OFFSET,
    LINK_WIDTH,
    MOVING_RGBA,
    RESTING_RGBA,
    SCHEDULED_REST_RGBA,
    SLIDING_BACK_RGBA,
    FrameMarks,
    FrameRenderer,
    VideoOptions,
    _Overlay,
    add_rings,
    camera_names,
    check_trajectory,
    frame_marks,
    head_anchor,
    measured_rgba,
    numbering_text,
    strain_legend,
    strain_rgba,
)

#: The planar video's default camera: the model's, straight down on the chain.
TOP_CAMERA = "top"
HEAD_RGBA = (0.70, 0.20, 0.30, 1.0)  # the head point (the model's "head" material)
POINT_RGBA = (0.85, 0.45, 0.50, 1.0)  # the other points (the model's "segment" material)
#: The gait whose points rest and move in turn (the rest-move wave of the line worm).
REST_MOVE = "wave"
#: The share of the frame's width or height that the body's extent fills (camera ``top``).
FRAME_FILL = 0.8
#: The most samples the top camera's framing is computed on (a longer run: every k-th).
FRAMING_SAMPLES = 2000
#: A state whose overlay text is as wide as any (to size the text panel once).
WIDEST_STATE = {"t": 9999.99, "slope_deg": -88.0, "gait": "muscle_torque", "gait_a": 88,
                "frequency": 8.888, "gain": 88888.0, "controlled": True,
                "forward_speed": -8.8888, "lateral_speed": -8.8888, "speed_time": 88.8}


def planar_legend(scenario: Scenario, strain_scale: float) -> tuple:
    """The planar overlay's legend: the fills of a rest-move gait (measured state, and the
    ring of the scheduled rest) or the head and point colours; the links' strain colours
    (full at ``1 -+ strain_scale``); the point numbers."""
    if scenario.gait.reference == REST_MOVE:
        points = ((RESTING_RGBA, "fill: resting"), (MOVING_RGBA, "fill: moving forward"),
                  (SLIDING_BACK_RGBA, "fill: sliding back"),
                  (SCHEDULED_REST_RGBA, "ring: gait says rest"))
    else:
        points = ((HEAD_RGBA, "head"), (POINT_RGBA, "point"))
    return (*points, *strain_legend(strain_scale), (None, numbering_text(scenario.worm.n)))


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


class PlanarTrajectoryPose:
    """Poses the planar MuJoCo model of one chain at any time of its recorded trajectory (no
    GL): :meth:`pose` sets :attr:`data` to the state at a time."""

    def __init__(self, scenario: Scenario, trajectory: Mapping[str, np.ndarray]) -> None:
        check_trajectory(scenario, trajectory)
        self.scenario = scenario
        self.trajectory = {k: np.asarray(v) for k, v in trajectory.items()}
        tr = self.trajectory
        self.t = tr["t"]
        self.model = planar_scene_spec(scenario).compile()
        self.data = mujoco.MjData(self.model)
        n = scenario.worm.n
        self._points = np.array([self.model.body(f"point_{i}").id for i in range(n)])
        self.frequency = planar_frequency(scenario)
        self.period = 1.0 / self.frequency
        self.controlled = planar_controlled(scenario)
        forward, left = heading_frame(tr["x"][0])
        self._frame = np.stack([forward, left], axis=1)
        #: m, the centre of mass at each sample along the initial heading and across (C, 2)
        self.com = centre_of_mass(tr["x"]) @ self._frame

    def positions(self, t: float) -> tuple[int, np.ndarray]:
        """The sample at or before t and the positions (N, 2) at t (linear between samples)."""
        tr, times = self.trajectory, self.t
        i = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
        x = tr["x"][i]
        if i + 1 < len(times) and t > times[i]:
            w = (t - times[i]) / (times[i + 1] - times[i])
            x = (1 - w) * x + w * tr["x"][i + 1]
        return i, x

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

    def state(self, t: float) -> dict:
        """The recorded state at time t: x interpolated, the rest from the latest sample."""
        i, x = self.positions(t)
        tr = self.trajectory
        forward, lateral, span = self.speeds(t)
        state = {"index": i, "t": float(t), "x": x, "v": tr["v"][i],
                 "slope_deg": float(self.scenario.ramp.slope_deg),
                 "gait": self.scenario.gait.reference, "gait_a": self.scenario.gait.a,
                 "frequency": self.frequency,
                 "gain": float(tr["gain"][i]), "controlled": self.controlled,
                 "forward_speed": forward, "lateral_speed": lateral, "speed_time": span}
        for key in ("axial_force", "bending_torque", "error_norm"):
            if key in tr:
                state[key] = tr[key][i]
        return state

    def pose(self, t: float) -> dict:
        """Set the model to the state at time t (``mj_forward`` included); returns the state."""
        state = self.state(t)
        self.data.qpos[:] = joint_positions(state["x"], self.scenario.worm.rest_length)
        mujoco.mj_forward(self.model, self.data)
        return state


class PlanarTrajectoryRenderer(PlanarTrajectoryPose, FrameRenderer):
    """Replays one planar chain's trajectory through the planar model and renders frames
    (by default from the camera ``top``). Use as a context manager, or call :meth:`close`."""

    def __init__(self, scenario: Scenario, trajectory: Mapping[str, np.ndarray],
                 options: VideoOptions | None = None, *, label: str = "") -> None:
        super().__init__(scenario, trajectory)
        self.options = options = options or VideoOptions()
        self.label = label or scenario.name
        camera = TOP_CAMERA if options.camera is None else options.camera
        names = camera_names(scenario)
        if camera not in names:
            raise ParameterError("camera", camera, f"must be one of {', '.join(names)}")
        m, n = self.model, scenario.worm.n
        self._point_geoms = np.array([m.geom(f"body_{i}").id for i in range(n)])
        self._links = np.array([m.tendon(f"link_{j}").id for j in range(1, n)])
        self.radius = float(m.geom_size[self._point_geoms[0], 0])
        m.geom_matid[self._point_geoms] = -1
        m.geom_rgba[self._point_geoms] = POINT_RGBA
        m.geom_rgba[self._point_geoms[0]] = HEAD_RGBA
        m.tendon_matid[self._links] = -1
        #: Whether the points are filled by their measured state (a rest-move gait).
        self.rest_move = scenario.gait.reference == REST_MOVE
        #: l/l0 - 1 at which a link's colour is full: the gait's epsilon for a rest-move gait,
        #: else the largest strain of the run (the muscle torques barely stretch the links).
        self.strain_scale = (float(scenario.gait.epsilon) if self.rest_move
                             else largest_strain(self.trajectory["x"], scenario.worm.rest_length))
        self._open_gl(m, options)
        #: The camera: ``top`` framed on the body's extent (:meth:`_frame_top`), or the
        #: model's camera of that name.
        self.camera: mujoco.MjvCamera | str = camera
        if camera == TOP_CAMERA:
            self.camera = mujoco.MjvCamera()
            self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
            self.camera.azimuth, self.camera.elevation = 90.0, -90.0  # x right, y up
            self._framing = framing_extents(self.t, self.trajectory["x"], self.period)
        self._overlay = (_Overlay(options.width, options.height, self.label,
                                  legend=planar_legend(scenario, self.strain_scale),
                                  text=planar_overlay_text, widest=(WIDEST_STATE,),
                                  marks=True)
                         if options.overlay else None)

    def _frame_top(self, t: float, x: np.ndarray) -> None:
        """Aim the camera ``top`` straight down at the centre of mass, from the height at
        which the framed extents (:func:`framing_extents`) fill :data:`FRAME_FILL` of the
        frame."""
        times, extents = self._framing
        half = np.array([np.interp(t, times, extents[:, k]) for k in range(2)]) + self.radius
        tan_v = math.tan(math.radians(float(self.model.vis.global_.fovy)) / 2)
        tan_h = tan_v * self.options.width / self.options.height
        camera = self.camera
        camera.lookat[:] = (*centre_of_mass(x), 0.0)
        camera.distance = max(half[0] / (FRAME_FILL * tan_h), half[1] / (FRAME_FILL * tan_v),
                              4.0 * self.radius / tan_v)

    def __enter__(self) -> PlanarTrajectoryRenderer:
        return self

    def frame(self, t: float) -> np.ndarray:
        """The RGB frame (height, width, 3) at simulated time t."""
        state = self.pose(t)
        m, x = self.model, state["x"]
        stretch = np.linalg.norm(x[:-1] - x[1:], axis=1) / self.scenario.worm.rest_length
        m.tendon_rgba[self._links] = strain_rgba(stretch, self.strain_scale)
        m.tendon_width[self._links] = LINK_WIDTH * self.radius / np.sqrt(np.maximum(stretch,
                                                                                     0.2))
        if self.rest_move:  # no spikes: the measured state is that of the along-body speed
            m.geom_rgba[self._point_geoms] = measured_rgba(np.zeros(len(x)),
                                                           along_body_velocity(x, state["v"]))
        if isinstance(self.camera, mujoco.MjvCamera):
            self._frame_top(t, x)
        self.renderer.update_scene(self.data, camera=self.camera)
        centres = np.column_stack([x, np.zeros(len(x))])
        if self.rest_move:
            add_rings(self.renderer.scene, centres, self.radius,  # flat above the ground
                      planar_scheduled_rest(self.scenario, self.frequency, t), behind=0.9,
                      away=np.array([0.0, 0.0, -1.0]))
        image = self.renderer.render()
        marks = self._marks(centres) if self._overlay is not None else None
        return self._finish(image, state, marks)

    def _marks(self, centres: np.ndarray) -> FrameMarks:
        """The point numbers beside the points (to the body's left), the uphill arrow (the
        ramp's x, the fall line; none on flat ground) and the scale at the centre of mass."""
        tangent = body_tangents(centres)
        left = np.column_stack([-tangent[:, 1], tangent[:, 0], np.zeros(len(centres))])
        offset = LABEL_OFFSET * self.radius * left
        slope = self.scenario.ramp.slope_deg
        uphill = None if slope == 0 else np.array([math.copysign(1.0, slope), 0.0, 0.0])
        worm = self.scenario.worm
        return frame_marks(self.renderer.scene, self.options.width, self.options.height,
                           anchors=centres + offset,
                           head_anchor=head_anchor(centres, offset[0], self.radius),
                           centre=centres.mean(axis=0),
                           reach=0.5 * (worm.n - 1) * worm.rest_length, uphill=uphill,
                           uphill_text="uphill" if uphill is not None else FLAT_TEXT)


def largest_strain(x: np.ndarray, rest_length: float) -> float:
    """The largest ``|l/l0 - 1|`` of any link at any sample of positions (T, N, 2) (at least
    1e-9)."""
    lengths = np.linalg.norm(np.diff(np.asarray(x, dtype=float), axis=-2), axis=-1)
    return max(float(np.abs(lengths / rest_length - 1.0).max(initial=0.0)), 1e-9)
