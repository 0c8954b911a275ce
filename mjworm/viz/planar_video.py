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

from collections.abc import Mapping

import mujoco
import numpy as np

from mjworm.core.bodies.planar import planar_controlled, planar_frequency
from mjworm.core.geometry import centre_of_mass, heading_frame
from mjworm.core.params import Scenario
from mjworm.engines.mujoco.planar import joint_positions, planar_scene_spec
from mjworm.errors import ParameterError
from mjworm.viz.video import (
    COMPRESSED_RGBA,
    LINK_WIDTH,
    STRETCHED_RGBA,
    FrameRenderer,
    VideoOptions,
    _Overlay,
    camera_names,
    check_trajectory,
    strain_rgba,
)

#: The planar video's default camera: the model's, straight down on the chain.
TOP_CAMERA = "top"
HEAD_RGBA = (0.70, 0.20, 0.30, 1.0)  # the head point (the model's "head" material)
POINT_RGBA = (0.85, 0.45, 0.50, 1.0)  # the other points (the model's "segment" material)
#: The planar overlay's legend.
LEGEND = ((HEAD_RGBA, "head"), (POINT_RGBA, "point"), (COMPRESSED_RGBA, "link compressed"),
          (STRETCHED_RGBA, "link stretched"))
#: A state whose overlay text is as wide as any (to size the text panel once).
WIDEST_STATE = {"t": 9999.99, "slope_deg": -88.0, "gait": "muscle_torque", "frequency": 8.888,
                "gain": 88888.0, "controlled": True, "forward_speed": -8.8888,
                "lateral_speed": -8.8888, "speed_time": 88.8}


def planar_overlay_text(state: Mapping) -> str:
    """The planar overlay's lines: time and slope; the gait, its frequency and (controlled)
    the gain k; the centre of mass's speed forward and across over the last period."""
    gait = str(state["gait"]).replace("_", " ")
    second = f"{gait}   f = {state['frequency']:.3f} Hz"
    if state["controlled"]:
        second += f"   k = {state['gain']:.0f} N/m"
    return (f"t = {state['t']:7.2f} s   slope {state['slope_deg']:.0f}\N{DEGREE SIGN}\n"
            f"{second}\n"
            f"speed {1000 * state['forward_speed']:.1f} mm/s forward, "
            f"{1000 * state['lateral_speed']:.1f} across "
            + (f"(last {state['speed_time']:.3g} s)" if state["speed_time"] > 0 else "(sampled)"))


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
                 "gait": self.scenario.gait.reference, "frequency": self.frequency,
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
        self.camera = camera
        m, n = self.model, scenario.worm.n
        self._point_geoms = np.array([m.geom(f"body_{i}").id for i in range(n)])
        self._links = np.array([m.tendon(f"link_{j}").id for j in range(1, n)])
        self.radius = float(m.geom_size[self._point_geoms[0], 0])
        m.geom_matid[self._point_geoms] = -1
        m.geom_rgba[self._point_geoms] = POINT_RGBA
        m.geom_rgba[self._point_geoms[0]] = HEAD_RGBA
        m.tendon_matid[self._links] = -1
        self._open_gl(m, options)
        self._overlay = (_Overlay(options.width, options.height, self.label, legend=LEGEND,
                                  text=planar_overlay_text, widest=(WIDEST_STATE,))
                         if options.overlay else None)

    def __enter__(self) -> PlanarTrajectoryRenderer:
        return self

    def frame(self, t: float) -> np.ndarray:
        """The RGB frame (height, width, 3) at simulated time t."""
        state = self.pose(t)
        m, x = self.model, state["x"]
        stretch = np.linalg.norm(x[:-1] - x[1:], axis=1) / self.scenario.worm.rest_length
        m.tendon_rgba[self._links] = strain_rgba(stretch, self.scenario.gait.epsilon)
        m.tendon_width[self._links] = LINK_WIDTH * self.radius / np.sqrt(np.maximum(stretch,
                                                                                     0.2))
        self.renderer.update_scene(self.data, camera=self.camera)
        return self._finish(self.renderer.render(), state)
