"""Headless video of runs: a trajectory of either backend replayed through the MuJoCo model.

A recorded trajectory (``RunResult.trajectory`` or a run folder's ``trajectory.npz``) is
replayed, not re-simulated: every frame sets the slide joints' ``qpos`` to the recorded
``x_i(t)`` (the model's joint ``ref`` makes ``qpos`` the paper's ``x_i``), turns the ramp to
the recorded ``slope_deg(t)`` with the MuJoCo backend's own
:meth:`~mjworm.engines.mujoco.physics.MujocoPhysics.set_slope` (about the worm's centre, at the
sample
where the slope changed), runs ``mj_forward`` and renders with :class:`mujoco.Renderer`.
ODE and MuJoCo runs therefore look the same.

What the picture shows:

- each segment's fill is what the point **does** (the measured state): green when
  **resting** (spike force > 0 or v ~ 0, with a spike drawn into the ramp), orange when
  **moving forward**, purple when **sliding back** (on a friction ground,
  ``[ground] model = "coulomb"``: a velocity below ``-1 mm/s``);
- a white **ring** round a segment marks what the **gait asks**: the point is scheduled to
  rest in the running interval (:func:`scheduled_rest`, from the reference link lengths the
  controller tracks), so a ring round an orange or purple fill is a point that should rest
  and does not;
- links coloured by strain ``l/l0``: blue compressed, grey at rest length, red stretched (full
  colour at ``l/l0 = 1 -+ epsilon``), and thicker when compressed;
- the ramp at the current slope: the default camera ``"side"`` is level with the world and
  follows the worm's centre, so a slope change turns the ramp in the picture. The model's
  cameras ``track`` and ``chase`` (which turn with the ramp) and ``overview`` work as well;
- a text overlay with time, slope, gait a, frequency f and gain k, and a colour legend.

Cost: on software GL (Mesa llvmpipe) shadows and multisampling are off by default, since
llvmpipe is 10-40x slower with shadows; the sky is then painted in with numpy where nothing was
drawn (cheaper than MuJoCo's skybox there), and x264 runs its ``veryfast`` preset. Long runs
play faster than real time (``speed``, chosen so that the video lasts at most a minute unless
given). Frames stream into ffmpeg (from imageio-ffmpeg), so memory does not grow with the
length of the run.

``mjworm render RUN_DIR VIDEO.mp4`` renders a saved run folder; ``--still T PNG`` saves the
frame at time T.

A planar run (``worm.body = "planar"``) is rendered by
:class:`mjworm.viz.planar_video.PlanarTrajectoryRenderer` from above (camera ``top``):
:func:`trajectory_renderer` chooses by the scenario's body, and every function here takes
either.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import imageio_ffmpeg
import mediapy
import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

from mjworm.core.params import Scenario
from mjworm.engines.mujoco import model as mjcf
from mjworm.engines.mujoco.physics import MujocoPhysics
from mjworm.engines.mujoco.planar import planar_scene_spec
from mjworm.errors import ParameterError

#: The built-in camera: level with the world, following the worm's centre from the side.
SIDE_CAMERA = "side"
#: Longest video (s) when the playback speed is chosen automatically.
AUTO_SPEED_MAX_VIDEO = 60.0

RESTING_RGBA = (0.20, 0.72, 0.33, 1.0)  # segment held by its spike
MOVING_RGBA = (0.98, 0.60, 0.12, 1.0)  # segment sliding uphill
SLIDING_BACK_RGBA = (0.62, 0.25, 0.85, 1.0)  # segment sliding back (friction ground)
COMPRESSED_RGBA = (0.15, 0.35, 0.95, 1.0)  # link at l/l0 = 1 - epsilon or shorter
NEUTRAL_RGBA = (0.55, 0.55, 0.55, 1.0)  # link at rest length (lit, 0.8 looked white)
STRETCHED_RGBA = (0.92, 0.12, 0.12, 1.0)  # link at l/l0 = 1 + epsilon or longer
SKY_TOP_RGB = (0.36, 0.46, 0.58)  # background at the top of the frame
SKY_BOTTOM_RGB = (0.13, 0.16, 0.21)  # background at the bottom of the frame
SPIKE_RGBA = (0.05, 0.25, 0.08, 1.0)  # spike of a resting segment
SCHEDULED_REST_RGBA = (0.97, 0.97, 0.97, 1.0)  # ring round a segment the gait has resting

RESTING_SPIKE_FORCE = 1e-9  # N, a spike force above this means "resting"
RESTING_VELOCITY = 1e-3  # m/s, a speed below this (1 mm/s) means "resting"
ZOOM_TIME = 0.3  # s of video, time constant of the side camera's zoom after a slope change
LINK_WIDTH = 0.5  # in units of the segment radius, link width at rest length
RING_RADIUS = 1.7  # in units of the segment radius: the scheduled-rest ring's outer radius
LABEL_OFFSET = 3.0  # in units of the segment radius: a point's number from its centre
#: The marks row's words where there is no uphill arrow (flat ground).
FLAT_TEXT = "flat: no uphill"
HEAD_LABEL_OFFSET = 4.0  # in units of the segment radius: the word "head" ahead of the head


@dataclass(frozen=True, kw_only=True)
class VideoOptions:
    """How to render: size, timing, camera and quality."""

    fps: int = 30  # 1/s, video frames per second
    width: int = 640  # px, even (H.264)
    height: int = 360  # px, even (H.264)
    camera: str | None = None  # "side" (default; a planar body: "top"), or a model camera
    speed: float | None = None  # simulated seconds per video second; None: automatic
    start: float = 0.0  # s, first simulated time shown
    end: float | None = None  # s, last simulated time shown; None: end of the run
    shadows: bool | None = None  # None: only on hardware GL
    antialias: bool | None = None  # multisampling; None: only on hardware GL
    overlay: bool = True  # text and legend on the frame

    def __post_init__(self) -> None:
        if not isinstance(self.fps, int) or isinstance(self.fps, bool) or self.fps <= 0:
            raise ParameterError("video.fps", self.fps, "must be an integer > 0")
        for name in ("width", "height"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 16:
                raise ParameterError(f"video.{name}", value, "must be an integer >= 16 px")
            if value % 2:
                raise ParameterError(f"video.{name}", value, "must be even (H.264 needs it)")
        if self.speed is not None and not (isinstance(self.speed, int | float)
                                           and math.isfinite(self.speed) and self.speed > 0):
            raise ParameterError("video.speed", self.speed, "must be a number > 0")
        if not (isinstance(self.start, int | float) and math.isfinite(self.start)
                and self.start >= 0):
            raise ParameterError("video.start", self.start, "must be a number >= 0 s")
        if self.end is not None and not (isinstance(self.end, int | float)
                                         and self.end > self.start):
            raise ParameterError("video.end", self.end, f"must be > start = {self.start} s")


@dataclass(frozen=True, kw_only=True)
class VideoStats:
    """What :func:`write_video` did, and how fast."""

    path: Path
    frames: int
    fps: int
    speed: float  # simulated seconds per video second
    width: int  # px
    height: int  # px
    wall_time_s: float  # s, rendering and encoding

    @property
    def frames_per_second(self) -> float:
        """Frames rendered and encoded per second of wall time."""
        return self.frames / self.wall_time_s if self.wall_time_s > 0 else math.inf

    def __str__(self) -> str:
        return (f"{self.frames} frames, {self.width}x{self.height} at {self.fps} fps, "
                f"{self.speed:g}x speed; rendered at {self.frames_per_second:.0f} frames/s "
                f"in {self.wall_time_s:.1f} s")


def use_bundled_ffmpeg() -> str:
    """Point mediapy at imageio-ffmpeg's ffmpeg binary (no system ffmpeg needed); its path."""
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    mediapy.set_ffmpeg(exe)
    return exe


use_bundled_ffmpeg()  # on import: mediapy.read_video works in the importing program as well


def auto_speed(duration: float, max_video: float = AUTO_SPEED_MAX_VIDEO) -> float:
    """Playback speed for a run of ``duration`` s: 1, or the next of 2, 2.5, 4, 5, 8, 10, ...
    times a power of ten that keeps the video within ``max_video`` s."""
    need = duration / max_video
    if need <= 1.0:
        return 1.0
    decade = 10.0 ** math.floor(math.log10(need))
    for step in (1.0, 2.0, 2.5, 4.0, 5.0, 8.0, 10.0):
        if step * decade >= need * (1 - 1e-12):
            return step * decade
    return 10.0 * decade


#: The file names a video can have: H.264 in one of these containers, or an animated GIF.
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov", ".avi", ".gif")
#: The most frames a video may have (over 4.6 hours at 30 fps): more is a mistake.
MAX_FRAMES = 500_000


def frame_count(t_first: float, t_last: float, fps: int, speed: float) -> int:
    """Frames from ``t_first`` every ``speed/fps`` s up to ``t_last``; a ParameterError
    (naming the count) beyond :data:`MAX_FRAMES`."""
    count = int(math.floor((t_last - t_first) * fps / speed + 1e-9)) + 1
    if count > MAX_FRAMES:
        raise ParameterError("video.speed", speed,
                             f"makes {count:.3g} frames of {t_last - t_first:g} s simulated "
                             f"at {fps} fps, more than {MAX_FRAMES}: raise --speed or lower "
                             "--fps")
    return count


def frame_times(t_first: float, t_last: float, fps: int, speed: float) -> np.ndarray:
    """Simulated time of every frame: from ``t_first`` every ``speed/fps`` s up to ``t_last``."""
    count = frame_count(t_first, t_last, fps, speed)
    return t_first + np.arange(count) * (speed / fps)


def strain_rgba(stretch: np.ndarray, epsilon: float) -> np.ndarray:
    """Link colours (..., 4) for ``stretch = l/l0``: compressed blue, grey, stretched red."""
    s = np.clip((np.asarray(stretch, dtype=float) - 1.0) / epsilon, -1.0, 1.0)[..., None]
    neutral = np.asarray(NEUTRAL_RGBA)
    toward = np.where(s < 0, np.asarray(COMPRESSED_RGBA), np.asarray(STRETCHED_RGBA))
    return neutral + np.abs(s) * (toward - neutral)


def resting(spike_force: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Which segments rest on their spike: a spike force, or (almost) no velocity."""
    held = (np.asarray(spike_force) > RESTING_SPIKE_FORCE) | (np.asarray(v) < RESTING_VELOCITY)
    return held & ~sliding_back(v)


def sliding_back(v: np.ndarray) -> np.ndarray:
    """Which segments slide backward (down the ramp) faster than ``RESTING_VELOCITY``."""
    return np.asarray(v) < -RESTING_VELOCITY


#: A segment's measured state, as its fill shows it.
MOVING, RESTING, SLIDING_BACK = 0, 1, 2
STATE_RGBA = {MOVING: MOVING_RGBA, RESTING: RESTING_RGBA, SLIDING_BACK: SLIDING_BACK_RGBA}


def measured_state(spike_force: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Each segment's measured state (N,) ints: :data:`RESTING`, :data:`MOVING` forward or
    :data:`SLIDING_BACK`."""
    return np.where(resting(spike_force, v), RESTING,
                    np.where(sliding_back(v), SLIDING_BACK, MOVING))


def measured_rgba(spike_force: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Segment fills (N, 4) of the measured state: resting, moving forward or sliding back."""
    colours = np.array([STATE_RGBA[state] for state in (MOVING, RESTING, SLIDING_BACK)])
    return colours[measured_state(spike_force, v)]


#: m, a change of the reference displacement below this says nothing about who moves.
SCHEDULE_RESOLUTION = 1e-9


def scheduled_rest(link_length_ref: np.ndarray, rest_length: float) -> np.ndarray | None:
    """Which points the gait has resting at each sample (T, N), from the reference link
    lengths (T, N-1) that the controller tracked; None for fewer than two samples.

    The rest-move wave (eq. 7) moves every moving point by the same advance while the resting
    ones keep their reference place, so over one sample step the reference displacement of
    point i relative to point 0, ``-sum_{k<i} (l_ref_k - l0)``, changes by 0 or by the
    advance (its sign fixed by point 0's role): the points at the lower value rest. A step
    without motion of the reference (phase 0 or 1 of an interval) keeps the previous mask.
    """
    ref = np.asarray(link_length_ref, dtype=float)
    if ref.ndim != 2 or len(ref) < 2:
        return None
    relative = np.concatenate([np.zeros((len(ref), 1)),
                               -np.cumsum(ref - rest_length, axis=1)], axis=1)
    change = np.diff(relative, axis=0)
    change = np.concatenate([change, change[-1:]])  # the last sample: the step before it
    low, high = change.min(axis=1, keepdims=True), change.max(axis=1, keepdims=True)
    rest = change <= (low + high) / 2
    known = (high - low)[:, 0] > SCHEDULE_RESOLUTION
    if not known.any():
        return None
    last = np.maximum.accumulate(np.where(known, np.arange(len(ref)), -1))
    first = int(np.argmax(known))
    return rest[np.where(last >= 0, last, first)]


def check_trajectory(scenario: Scenario, trajectory: Mapping[str, np.ndarray]) -> None:
    """Raise ValueError unless the trajectory has what a video needs, for one worm of N
    (a line worm's, or a planar chain's: its positions and velocities (C, N, 2))."""
    planar = is_planar(scenario)
    needed = ("t", "x", "v", "gain") if planar else (
        "t", "x", "v", "spike_force", "slope_deg", "gait_a", "frequency", "gain")
    missing = [k for k in needed if k not in trajectory]
    if missing:
        raise ValueError(f"trajectory lacks {', '.join(missing)}: cannot render it")
    t = np.asarray(trajectory["t"])
    if t.ndim != 1 or len(t) == 0:
        raise ValueError(f"trajectory t has shape {t.shape}: need at least one sample")
    n = scenario.worm.n
    point = (n, 2) if planar else (n,)
    what = "one planar chain" if planar else "one worm"
    for key in ("x", "v") if planar else ("x", "v", "spike_force"):
        shape = np.shape(trajectory[key])
        if shape != (len(t), *point):
            raise ValueError(f"trajectory {key} has shape {shape}: expected "
                             f"{(len(t), *point)} ({what} of the scenario's N)")


def is_software_gl(renderer: mujoco.Renderer) -> bool:
    """True when the renderer's OpenGL is a software one (llvmpipe, softpipe, SwiftShader)."""
    try:  # imported here: PyOpenGL fixes its platform at import, after MuJoCo's GL set it
        from OpenGL import GL

        renderer._gl_context.make_current()
        name = GL.glGetString(GL.GL_RENDERER)
        name = name.decode() if isinstance(name, bytes) else str(name)
    except Exception:  # noqa: BLE001 -- unknown context: assume the slow case
        return True
    return any(s in name.lower() for s in ("llvmpipe", "softpipe", "swiftshader", "software"))


def is_planar(scenario: Scenario) -> bool:
    """Whether the scenario's body is the planar chain (``worm.body = "planar"``)."""
    return scenario.worm.body == "planar"


def scene_model(scenario: Scenario) -> mujoco.MjModel:
    """The MuJoCo model a video of the scenario shows: the line worm's scene, or the planar
    chain on the ramp's plane (:func:`mjworm.engines.mujoco.planar.planar_scene_spec`)."""
    if is_planar(scenario):
        return planar_scene_spec(scenario).compile()
    return mjcf.build_model(scenario)


def camera_names(scenario: Scenario) -> list[str]:
    """The cameras a video can use: ``"side"`` and those of the scenario's model (a planar
    scenario: its model's, ``top`` first, the default)."""
    m = scene_model(scenario)
    names = [m.camera(i).name for i in range(m.ncam)]
    return names if is_planar(scenario) else [SIDE_CAMERA, *names]


def check_options(scenario: Scenario, options: VideoOptions,
                  duration: float | None = None) -> None:
    """Raise ParameterError for a camera the scenario's model lacks, or a video of more than
    :data:`MAX_FRAMES` frames over ``duration`` s (default: the scenario's); before a long run."""
    if options.camera is not None:
        names = camera_names(scenario)
        if options.camera not in names:
            raise ParameterError("camera", options.camera, f"must be one of {', '.join(names)}")
    first = options.start
    last = scenario.duration if duration is None else duration
    last = last if options.end is None else min(last, options.end)
    if last >= first:
        speed = options.speed if options.speed is not None else auto_speed(last - first)
        frame_count(first, last, options.fps, speed)


def sky_gradient(height: int, width: int) -> np.ndarray:
    """An RGB image (height, width, 3) of the sky: lighter at the top."""
    top, bottom = np.array(SKY_TOP_RGB), np.array(SKY_BOTTOM_RGB)
    column = top + np.linspace(0.0, 1.0, height)[:, None] * (bottom - top)
    rows = np.round(255 * column).astype(np.uint8)[:, None, :]
    return np.ascontiguousarray(np.broadcast_to(rows, (height, width, 3)))


#: px, the size of the renderer that tells whether OpenGL works at all.
PROBE_SIZE = 64


def _gl_works(model: mujoco.MjModel) -> bool:
    """Whether a small renderer can be made (then a failure was the size, not GL)."""
    small = copy.copy(model)
    small.vis.global_.offwidth = small.vis.global_.offheight = PROBE_SIZE
    try:
        mujoco.Renderer(small, PROBE_SIZE, PROBE_SIZE).close()
    except Exception:  # noqa: BLE001 -- any failure means: no working GL context
        return False
    return True


def check_renderer(scenario: Scenario, options: VideoOptions) -> None:
    """Make and close a renderer of the video's size (before a long run): a ParameterError
    for a framebuffer too large, a RuntimeError when OpenGL is not available."""
    m = scene_model(scenario)
    m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), options.width)
    m.vis.global_.offheight = max(int(m.vis.global_.offheight), options.height)
    make_renderer(m, options.height, options.width).close()


def make_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    """A :class:`mujoco.Renderer`, or a RuntimeError that says how to get OpenGL headless."""
    try:
        return mujoco.Renderer(model, height, width)
    except Exception as exc:  # noqa: BLE001 -- MuJoCo raises FatalError or GL errors
        if _gl_works(model):
            size = (f"{max(width, int(model.vis.global_.offwidth))}x"
                    f"{max(height, int(model.vis.global_.offheight))}")
            raise ParameterError("video.width", size,
                                 "is too large a framebuffer for this OpenGL context "
                                 f"({' '.join(str(exc).split())}); use a smaller "
                                 "--width/--height") from None
        from mujoco.rendering.classic import gl_context  # loads a GL backend: only here

        now = os.environ.get("MUJOCO_GL", "")
        seen = getattr(gl_context, "_MUJOCO_GL", now)
        why = (f"mujoco was imported before MUJOCO_GL was set to {now!r} (it saw {seen!r}), "
               "so import mjworm before mujoco, or set MUJOCO_GL=egl before Python starts"
               if seen != now.lower().strip() else
               f"MUJOCO_GL={now!r}; without a display use MUJOCO_GL=egl (or osmesa)")
        raise RuntimeError(f"cannot create an OpenGL context for rendering: {why} "
                           f"({exc})") from exc


class TrajectoryPose:
    """Poses the MuJoCo model of one worm at any time of its recorded trajectory (no GL).

    :meth:`pose` sets ``physics.model`` / ``physics.data`` to the state at a time, the ramp
    turned as it was then; :class:`TrajectoryRenderer` renders that, the live viewer
    (:mod:`mjworm.viz.viewer`) streams it.
    """

    def __init__(self, scenario: Scenario, trajectory: Mapping[str, np.ndarray]) -> None:
        check_trajectory(scenario, trajectory)
        self.scenario = scenario
        self.trajectory = {k: np.asarray(v) for k, v in trajectory.items()}
        tr = self.trajectory
        self.t = tr["t"]
        self.physics = MujocoPhysics(scenario, x0=tr["x"][:1])
        self.model, self.data = self.physics.model, self.physics.data
        m = self.model
        n = scenario.worm.n
        self._segment_bodies = np.array([m.body(f"segment_{i}").id for i in range(n)])
        self._ramp = m.body("ramp").id
        self._initial_ramp = (m.body_pos[self._ramp].copy(), m.body_quat[self._ramp].copy(),
                              self.physics.slope_rad.copy())
        changes = np.flatnonzero(np.diff(tr["slope_deg"]) != 0) + 1
        self._slope_changes = [int(i) for i in changes]
        self._applied_changes = 0
        #: Which points the gait has resting at each sample (T, N), or None: the trajectory's
        #: own ``scheduled_rest``, else :func:`scheduled_rest` of its reference link lengths
        #: (rest-move wave only).
        self.scheduled: np.ndarray | None = None
        if "scheduled_rest" in tr:
            self.scheduled = np.asarray(tr["scheduled_rest"], dtype=bool)
        elif "link_length_ref" in tr and scenario.gait.reference == "wave":
            self.scheduled = scheduled_rest(tr["link_length_ref"], scenario.worm.rest_length)

    def state(self, t: float) -> dict[str, np.ndarray | float | int]:
        """The recorded state at time t: x interpolated, the rest from the latest sample."""
        tr, times = self.trajectory, self.t
        i = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
        x = tr["x"][i]
        if i + 1 < len(times) and t > times[i]:
            w = (t - times[i]) / (times[i + 1] - times[i])
            x = (1 - w) * x + w * tr["x"][i + 1]
        return {"index": i, "t": float(t), "x": x, "v": tr["v"][i],
                "spike_force": tr["spike_force"][i], "slope_deg": float(tr["slope_deg"][i]),
                "gait_a": int(tr["gait_a"][i]), "frequency": float(tr["frequency"][i]),
                "gain": float(tr["gain"][i]),
                "scheduled_rest": None if self.scheduled is None else self.scheduled[i],
                "forces_from_agent": bool(np.any(tr["forces_from_agent"]))
                if "forces_from_agent" in tr else False}

    def pose(self, t: float) -> dict:
        """Set the model to the state at time t (``mj_forward`` included); returns the state."""
        state = self.state(t)
        self._turn_ramp(state["index"])
        self.physics.x[0] = state["x"]
        mujoco.mj_forward(self.model, self.data)
        return state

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


class FrameRenderer:
    """The OpenGL side of a trajectory's frames: the renderer of the model's size and quality
    (shadows and multisampling on hardware GL only, the sky painted in with numpy without
    multisampling), the overlay, and :meth:`close` (also as a context manager)."""

    options: VideoOptions
    renderer: mujoco.Renderer
    _overlay: _Overlay | None

    def _open_gl(self, m: mujoco.MjModel, options: VideoOptions) -> None:
        """Make :attr:`renderer` for model ``m`` (its quality settings adjusted)."""
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), options.width)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), options.height)
        probe = make_renderer(m, 16, 16)
        self.software_gl = is_software_gl(probe)
        probe.close()
        hardware = not self.software_gl
        self.shadows = hardware if options.shadows is None else options.shadows
        self.antialias = hardware if options.antialias is None else options.antialias
        m.vis.quality.offsamples = 4 if self.antialias else 0
        if self.shadows:
            m.vis.quality.shadowsize = 4096
            m.light_castshadow[:] = 1
        self.renderer = make_renderer(m, options.height, options.width)
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(self.shadows)
        # Without multisampling nothing blends with the black clear colour, so the sky can be
        # painted in afterwards where nothing was drawn: on llvmpipe that is cheaper.
        self._sky = None if self.antialias else sky_gradient(options.height, options.width)
        if self._sky is not None:
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0

    def _finish(self, image: np.ndarray, state: Mapping,
                marks: FrameMarks | None = None) -> np.ndarray:
        """The rendered image with the sky painted in and the overlay (and ``marks``) drawn."""
        if self._sky is not None:
            nothing = (image[..., 0] | image[..., 1] | image[..., 2]) == 0
            image += self._sky * nothing[..., None]
        if self._overlay is not None:
            image = self._overlay.draw(image, state, marks)
        return image

    def close(self) -> None:
        """Free the OpenGL context."""
        self.renderer.close()

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class TrajectoryRenderer(TrajectoryPose, FrameRenderer):
    """Replays one worm's trajectory through the MuJoCo model and renders frames.

    Use as a context manager, or call :meth:`close`. :meth:`frame` gives the RGB image
    (height, width, 3) at a simulated time.
    """

    def __init__(self, scenario: Scenario, trajectory: Mapping[str, np.ndarray],
                 options: VideoOptions | None = None, *, label: str = "") -> None:
        super().__init__(scenario, trajectory)
        self.options = options = options or VideoOptions()
        self.label = label or scenario.name
        m = self.model
        n = scenario.worm.n
        self._segment_geoms = np.array([m.geom(f"body_{i}").id for i in range(n)])
        self._links = np.array([m.tendon(f"link_{j}").id for j in range(1, n)])
        self.radius = float(m.geom_size[self._segment_geoms[0], 0])
        m.geom_matid[self._segment_geoms] = -1
        m.tendon_matid[self._links] = -1
        self._open_gl(m, options)
        self.camera = self._camera(options.camera)
        self._last_t: float | None = None
        self._overlay = (_Overlay(options.width, options.height, self.label,
                                  legend=(*_Overlay.LEGEND[:4],
                                          *strain_legend(scenario.gait.epsilon),
                                          (None, numbering_text(n))),
                                  marks=True)
                         if options.overlay else None)

    def _camera(self, name: str | None) -> mujoco.MjvCamera | str:
        if name is None or name == SIDE_CAMERA:
            return self._side_camera()
        check_options(self.scenario, self.options)
        return name

    def _side_camera(self) -> mujoco.MjvCamera:
        """A free camera level with the world, looking at the worm from its left side."""
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.azimuth = 90.0
        camera.elevation = -10.0
        camera.distance = self.side_distance(float(self.trajectory["slope_deg"][0]))
        return camera

    def side_distance(self, slope_deg: float) -> float:
        """m, distance of the side camera at which the worm fills about 70 % of the frame."""
        worm = self.scenario.worm
        length = (worm.n - 1) * worm.rest_length + 4 * self.radius
        tan_v = math.tan(math.radians(float(self.model.vis.global_.fovy)) / 2)
        tan_h = tan_v * self.options.width / self.options.height
        slope = math.radians(slope_deg)
        return max(4.0 * worm.rest_length, 0.7 * length * abs(math.cos(slope)) / tan_h,
                   0.7 * length * abs(math.sin(slope)) / tan_v)

    def _follow(self, t: float, state: Mapping) -> None:
        """Aim the side camera at the worm's centre; zoom to a new slope over ~1 s of video."""
        camera, d = self.camera, self.data
        camera.lookat[:] = d.xpos[self._segment_bodies].mean(axis=0)
        target = self.side_distance(state["slope_deg"])
        last, self._last_t = self._last_t, t
        if last is None or t <= last:
            camera.distance = target
            return
        video_dt = (t - last) / (self.options.speed or 1.0)
        camera.distance += (target - camera.distance) * (1 - math.exp(-video_dt / ZOOM_TIME))

    def __enter__(self) -> TrajectoryRenderer:
        return self

    def frame(self, t: float) -> np.ndarray:
        """The RGB frame (height, width, 3) at simulated time t."""
        state = self.pose(t)
        m, d = self.model, self.data
        rest = resting(state["spike_force"], state["v"])
        m.geom_rgba[self._segment_geoms] = measured_rgba(state["spike_force"], state["v"])
        x = state["x"]
        l0 = self.scenario.worm.rest_length
        stretch = (x[:-1] - x[1:]) / l0
        m.tendon_rgba[self._links] = strain_rgba(stretch, self.scenario.gait.epsilon)
        m.tendon_width[self._links] = LINK_WIDTH * self.radius / np.sqrt(np.maximum(stretch,
                                                                                     0.2))
        if isinstance(self.camera, mujoco.MjvCamera):
            self._follow(t, state)
        self.renderer.update_scene(d, camera=self.camera)
        self._add_spikes(rest)
        if state["scheduled_rest"] is not None:
            self._add_rings(state["scheduled_rest"])
        image = self.renderer.render()
        return self._finish(image, state, self._marks() if self._overlay is not None else None)

    def _marks(self) -> FrameMarks:
        """The point numbers above the segments (along the ramp's normal), the uphill arrow
        (where the world's z rises along the ramp) and the scale at the worm's centre."""
        d, r = self.data, self.radius
        ramp = d.xmat[self._ramp].reshape(3, 3)
        along, normal = ramp[:, 0], ramp[:, 2]
        centres = d.xpos[self._segment_bodies]
        uphill = None if abs(along[2]) < 1e-9 else along * math.copysign(1.0, along[2])
        worm = self.scenario.worm
        return frame_marks(self.renderer.scene, self.options.width, self.options.height,
                           anchors=centres + LABEL_OFFSET * r * normal,
                           head_anchor=head_anchor(centres, LABEL_OFFSET * r * normal, r),
                           centre=centres.mean(axis=0), reach=0.5 * (worm.n - 1) * worm.rest_length,
                           uphill=uphill, uphill_text="uphill" if uphill is not None
                           else FLAT_TEXT)

    def _add_spikes(self, rest: np.ndarray) -> None:
        """A spike from each resting segment backwards into the ramp."""
        scene, d = self.renderer.scene, self.data
        ramp = d.xmat[self._ramp].reshape(3, 3)
        r = self.radius
        tip = ramp @ np.array([-3.2 * r, 0.0, -1.05 * r])
        rgba = np.asarray(SPIKE_RGBA, dtype=np.float32)
        for i in np.flatnonzero(rest):
            if scene.ngeom >= scene.maxgeom:
                return
            centre = d.xpos[self._segment_bodies[i]]
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                                np.eye(3).ravel(), rgba)
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.3 * r, centre,
                                 centre + tip)
            geom.objtype = mujoco.mjtObj.mjOBJ_UNKNOWN  # mjv_initGeom leaves these unset
            geom.objid = -1
            geom.category = mujoco.mjtCatBit.mjCAT_DECOR
            geom.segid = scene.ngeom
            scene.ngeom += 1


    def _add_rings(self, scheduled: np.ndarray) -> None:
        """A ring round each segment the gait has resting (:func:`add_rings`)."""
        add_rings(self.renderer.scene, self.data.xpos[self._segment_bodies], self.radius,
                  scheduled)


def add_rings(scene: mujoco.MjvScene, centres: np.ndarray, radius: float,
              scheduled: np.ndarray, behind: float = 1.02,
              away: np.ndarray | None = None) -> None:
    """A ring (a thin disc ``behind`` radii behind the point, seen from the camera, or in the
    direction ``away``) round each point (``centres`` (N, 3), m) the gait has resting
    (``scheduled`` (N,) bool)."""
    eye = np.mean([scene.camera[k].pos for k in range(len(scene.camera))], axis=0)
    r = radius
    rgba = np.asarray(SCHEDULED_REST_RGBA, dtype=np.float32)
    for i in np.flatnonzero(scheduled):
        if scene.ngeom >= scene.maxgeom:
            return
        centre = centres[i]
        if away is None:
            direction = centre - eye
            direction /= max(float(np.linalg.norm(direction)), 1e-12)
        else:
            direction = away
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CYLINDER, np.zeros(3), np.zeros(3),
                            np.eye(3).ravel(), rgba)
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CYLINDER, RING_RADIUS * r,
                             centre + behind * r * direction,
                             centre + (behind + 0.06) * r * direction)
        geom.objtype = mujoco.mjtObj.mjOBJ_UNKNOWN
        geom.objid = -1
        geom.category = mujoco.mjtCatBit.mjCAT_DECOR
        geom.segid = scene.ngeom
        scene.ngeom += 1


class _Overlay:
    """Text (top left) and colour legend (bottom right) drawn on frames with Pillow.

    The label, the legend and the panel sizes are drawn or measured once; each frame only
    draws the lines of numbers and, given :class:`FrameMarks`, the uphill arrow and the scale
    bar (on the label's row) and the point numbers on the body, and blends small patches.
    """

    LEGEND = ((RESTING_RGBA, "fill: resting"), (MOVING_RGBA, "fill: moving forward"),
              (SLIDING_BACK_RGBA, "fill: sliding back"),
              (SCHEDULED_REST_RGBA, "ring: gait says rest"),
              (COMPRESSED_RGBA, "link compressed"), (STRETCHED_RGBA, "link stretched"))
    RING = SCHEDULED_REST_RGBA
    WIDEST_STATE = {"t": 9999.99, "slope_deg": -88.0, "gait_a": 88, "frequency": 8.888,
                    "gain": 88888.0}
    WIDEST_MARKS = FLAT_TEXT  # the widest usual word of the marks row

    def __init__(self, width: int, height: int, label: str, *,
                 legend: tuple[tuple[tuple[float, ...] | None, str], ...] | None = None,
                 text: Callable[[Mapping], str] | None = None,
                 widest: tuple[Mapping, ...] | None = None, marks: bool = False) -> None:
        """``text(state)`` gives the lines of numbers (default :func:`overlay_text`);
        ``widest`` the states whose text is the widest (default: the line worm's); ``legend``
        the colours and their names (a colour None: a line of text); ``marks``: room for
        :meth:`draw`'s marks."""
        if legend is not None:
            self.LEGEND = legend
        self.text = text = overlay_text if text is None else text
        if widest is None:
            widest = (self.WIDEST_STATE, {**self.WIDEST_STATE, "forces_from_agent": True})
        self.size = max(10, round(height / 24))
        self.pad = max(4, self.size // 2)
        self.line = self.size + 4
        self.font = _font(self.size)
        self.label_font = _font(max(9, round(0.85 * self.size)))
        self._labels: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # the labels' patches
        self._marks_patches: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self.width, self.height = width, height
        self._measure = ImageDraw.Draw(Image.new("RGBA", (1, 1)))
        lines = [text(state).split("\n") for state in widest]
        widest_lines = [label, *(line for group in lines for line in group)]
        rows = 1 + max(len(group) for group in lines)  # the label and the numbers
        self.marks = marks
        #: px, where the marks start: on the label's row, after the label
        self.marks_left = self.pad + self._text_width([label]) + 3 * self.pad
        self.arrow = self.line  # px, the uphill arrow's length
        marks_width = (self.marks_left + self.arrow + 3 * self.pad
                       + self._text_width([self.WIDEST_MARKS]) + SCALE_BAR_PX
                       + self._text_width(["500 mm"]) - self.pad) if marks else 0
        self.panel, draw = self._panel(max(self._text_width(widest_lines), marks_width),
                                       rows, 140)
        draw.text((self.pad, self.pad), label, font=self.font, fill=(255, 255, 255, 255))
        self.legend = _premultiplied(np.asarray(self._legend()))

    def _text_width(self, lines) -> float:
        return max(self._measure.textlength(line, font=self.font) for line in lines)

    def _panel(self, width: float, lines: int, alpha: int):
        w = min(self.width, int(math.ceil(width)) + 2 * self.pad)
        h = min(self.height, lines * self.line + 2 * self.pad)
        panel = Image.new("RGBA", (w, h), (0, 0, 0, alpha))
        return panel, ImageDraw.Draw(panel)

    def _legend(self):
        s, pad = self.size, self.pad
        text_w = self._text_width([text for _, text in self.LEGEND])
        panel, draw = self._panel(text_w + s + pad, len(self.LEGEND), 120)
        for k, (rgba, text) in enumerate(self.LEGEND):
            y = pad + k * self.line
            if rgba is None:  # a line of text, no colour
                draw.text((pad, y), text, font=self.font, fill=(255, 255, 255, 255))
                continue
            colour = tuple(round(255 * c) for c in rgba[:3]) + (255,)
            if rgba is self.RING:
                draw.ellipse([pad, y + 1, pad + s - 3, y + s - 2], outline=colour,
                             width=max(2, s // 6))
            else:
                draw.rectangle([pad, y + 2, pad + s - 4, y + s - 2], fill=colour)
            draw.text((2 * pad + s, y), text, font=self.font, fill=(255, 255, 255, 255))
        return panel

    def draw(self, image: np.ndarray, state: Mapping,
             marks: FrameMarks | None = None) -> np.ndarray:
        """The frame with the overlay (the input array is modified)."""
        panel = self.panel.copy()
        draw = ImageDraw.Draw(panel)
        for k, line in enumerate(self.text(state).split("\n"), start=1):
            draw.text((self.pad, self.pad + k * self.line), line, font=self.font,
                      fill=(255, 255, 255, 255))
        if marks is not None and self.marks:
            image = self._draw_labels(image, marks)
        _blend(image, _premultiplied(np.asarray(panel)), 0, 0)
        if marks is not None and self.marks:
            _blend_clipped(image, self._marks_patch(marks), 0, int(self.marks_left))
        h, w = self.legend[0].shape[:2]
        _blend(image, self.legend, self.height - h, self.width - w)
        return image

    def _marks_patch(self, marks: FrameMarks) -> tuple[np.ndarray, np.ndarray]:
        """The premultiplied patch of :meth:`_draw_marks`, drawn once for each arrow (to a
        hundredth), word and bar (to a pixel) and then only blended."""
        metres, _ = scale_bar(marks.px_per_m)
        arrow = None if marks.uphill is None else tuple(round(c, 2) for c in marks.uphill)
        key = (arrow, marks.uphill_text, metres,
               round(metres * marks.px_per_m) if math.isfinite(metres) else 0)
        patch = self._marks_patches.get(key)
        if patch is None:
            if len(self._marks_patches) > 256:  # a long zoom: keep the cache small
                self._marks_patches.clear()
            width = self.panel.width - int(self.marks_left)
            picture = Image.new("RGBA", (max(1, width), self.line + self.pad), (0, 0, 0, 0))
            self._draw_marks(ImageDraw.Draw(picture), marks)
            patch = self._marks_patches[key] = _premultiplied(np.asarray(picture))
        return patch

    def _draw_marks(self, draw: ImageDraw.ImageDraw, marks: FrameMarks) -> None:
        """The uphill arrow and its word, then the scale bar and its length, on a patch of
        the label's row from :attr:`marks_left` on."""
        white = (255, 255, 255, 255)
        pad, middle = self.pad, self.pad + self.line / 2 - 1
        x = 0.0
        if marks.uphill is not None:
            dx, dy = marks.uphill
            cx, cy, half = x + self.arrow / 2, middle, self.arrow / 2 - 1
            tail, tip = (cx - half * dx, cy - half * dy), (cx + half * dx, cy + half * dy)
            draw.line([tail, tip], fill=white, width=2)
            head = 0.4 * self.arrow
            for turn in (0.5, -0.5):  # the arrow head's two strokes, 0.5 rad off the shaft
                c, s_ = math.cos(turn), math.sin(turn)
                bx, by = -(dx * c - dy * s_), -(dx * s_ + dy * c)
                draw.line([tip, (tip[0] + head * bx, tip[1] + head * by)], fill=white, width=2)
            x += self.arrow + pad
        draw.text((x, middle), marks.uphill_text, font=self.font, fill=white, anchor="lm")
        x += self._text_width([marks.uphill_text]) + 2 * pad
        metres, text = scale_bar(marks.px_per_m)
        if not text:
            return
        length = metres * marks.px_per_m
        tick = self.size / 3
        draw.line([(x, middle), (x + length, middle)], fill=white, width=3)
        for end in (x, x + length):
            draw.line([(end, middle - tick), (end, middle + tick)], fill=white, width=2)
        draw.text((x + length + pad, middle), text, font=self.font, fill=white, anchor="lm")

    def _draw_labels(self, image: np.ndarray, marks: FrameMarks) -> np.ndarray:
        """The point numbers (and "head") on the frame, white with a dark outline, each
        centred at its place (a patch drawn once per text, then only blended)."""
        for text, u, v in marks.labels:
            patch = self._labels.get(text)
            if patch is None:
                patch = self._labels[text] = _premultiplied(np.asarray(self._label(text)))
            h, w = patch[0].shape[:2]
            _blend_clipped(image, patch, int(round(v - h / 2)), int(round(u - w / 2)))
        return image

    def _label(self, text: str) -> Image.Image:
        """The patch of one label: white text with a black outline on transparency."""
        stroke = 2
        box = self._measure.textbbox((0, 0), text, font=self.label_font, stroke_width=stroke)
        patch = Image.new("RGBA", (box[2] - box[0] + 2, box[3] - box[1] + 2), (0, 0, 0, 0))
        ImageDraw.Draw(patch).text((1 - box[0], 1 - box[1]), text, font=self.label_font,
                                   fill=(255, 255, 255, 255), stroke_width=stroke,
                                   stroke_fill=(0, 0, 0, 255))
        return patch


def _font(size: int):
    """Pillow's default font at ``size`` px (its bitmap font without FreeType)."""
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType
        return ImageFont.load_default()


def _premultiplied(rgba: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An RGBA patch as (colour * alpha, 255 - alpha), uint16, ready for :func:`_blend`."""
    alpha = rgba[..., 3:4].astype(np.uint16)
    return rgba[..., :3].astype(np.uint16) * alpha, 255 - alpha


def _blend(image: np.ndarray, patch: tuple[np.ndarray, np.ndarray], top: int,
           left: int) -> None:
    """Alpha-blend a premultiplied patch onto the RGB image in place, at (top, left)."""
    colour, keep = patch
    h, w = colour.shape[:2]
    region = image[top:top + h, left:left + w]
    region[:] = (region * keep + colour + 127) // 255


#: px, the longest scale bar of the overlay.
SCALE_BAR_PX = 90
#: The most point numbers drawn on a body; a longer one gets every k-th and its tail.
MAX_POINT_LABELS = 12


def strain_legend(scale: float) -> tuple[tuple[tuple[float, ...], str], ...]:
    """The legend's two link colours, with the ``l/l0`` at which each is full (``1 -+
    scale``, :func:`strain_rgba`'s epsilon)."""
    digits = max(1, math.ceil(-math.log10(scale) - 1e-9)) + 1 if scale > 0 else 3
    return ((COMPRESSED_RGBA, f"link compressed (full at l/l0 = {1 - scale:.{digits}g})"),
            (STRETCHED_RGBA, f"link stretched (full at l/l0 = {1 + scale:.{digits}g})"))


def numbering_text(n: int) -> str:
    """The legend's line for the point numbers: those of the plots, x_0 the head."""
    return f"number i: point x_i (0 head, {n - 1} tail)"


def head_anchor(centres: np.ndarray, offset: np.ndarray, radius: float) -> np.ndarray:
    """m, where the word "head" goes: :data:`HEAD_LABEL_OFFSET` radii ahead of the head
    (away from point 1) and ``offset`` aside, as the head's number is."""
    ahead = centres[0] - centres[1]
    ahead /= max(float(np.linalg.norm(ahead)), 1e-12)
    return centres[0] + HEAD_LABEL_OFFSET * radius * ahead + offset


def project_points(scene: mujoco.MjvScene, points: np.ndarray, width: int,
                   height: int) -> np.ndarray:
    """px, where world points (K, 3) (m) appear in a frame of ``width`` x ``height`` rendered
    from the scene as last updated: (K, 2), column from the left and row from the top (NaN
    behind the camera)."""
    cameras = [scene.camera[k] for k in range(len(scene.camera))]
    pos = np.mean([c.pos for c in cameras], axis=0)
    forward = np.mean([c.forward for c in cameras], axis=0)
    up = np.mean([c.up for c in cameras], axis=0)
    c = cameras[0]
    rel = np.asarray(points, dtype=float).reshape(-1, 3) - pos
    x, y, z = rel @ np.cross(forward, up), rel @ up, rel @ forward
    if not c.orthographic:
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(z > 0, c.frustum_near / z, np.nan)
        x, y = x * scale, y * scale
    top, bottom = c.frustum_top, c.frustum_bottom
    half = 0.5 * width / height * (top - bottom)  # as mjr_render matches the aspect ratio
    return np.stack([(x - c.frustum_center + half) / (2 * half) * width,
                     (top - y) / (top - bottom) * height], axis=1)


def labelled_points(n: int) -> list[int]:
    """The points whose numbers a frame shows: all of at most :data:`MAX_POINT_LABELS`,
    else every k-th from the head, and the tail."""
    step = max(1, math.ceil((n - 1) / (MAX_POINT_LABELS - 1)))
    points = list(range(0, n, step))
    return points if points[-1] == n - 1 else [*points, n - 1]


def scale_bar(px_per_m: float, longest: float = SCALE_BAR_PX) -> tuple[float, str]:
    """The longest bar of 1, 2 or 5 times a power of ten metres within ``longest`` px at
    ``px_per_m``: its length (m) and its label (``"2 m"``, ``"50 cm"``, ``"5 mm"``)."""
    if not (math.isfinite(px_per_m) and px_per_m > 0):
        return math.nan, ""
    most = longest / px_per_m
    decade = 10.0 ** math.floor(math.log10(most))
    metres = max(step * decade for step in (1.0, 2.0, 5.0) if step * decade <= most * (1 + 1e-9))
    for unit, size in (("m", 1.0), ("cm", 0.01)):
        if metres >= size * (1 - 1e-9):
            return metres, f"{metres / size:.3g} {unit}"
    return metres, f"{metres / 0.001:.3g} mm"


@dataclass(frozen=True, kw_only=True)
class FrameMarks:
    """What the overlay marks on one frame, in pixels of the frame."""

    labels: tuple[tuple[str, float, float], ...]  # text centred at (column, row), px
    uphill: tuple[float, float] | None  # unit vector on the screen (right, down); None: none
    uphill_text: str  # the arrow's word ("uphill"), or what is shown instead of an arrow
    px_per_m: float  # px per metre at the body's depth (the scale bar)


def frame_marks(scene: mujoco.MjvScene, width: int, height: int, *, anchors: np.ndarray,
                head_anchor: np.ndarray, centre: np.ndarray, reach: float,
                uphill: np.ndarray | None, uphill_text: str) -> FrameMarks:
    """The marks of a frame: the numbers of :func:`labelled_points` at their ``anchors``
    (N, 3) (m, world) and "head" at ``head_anchor``; the direction ``uphill`` (world, or
    None) as seen from ``centre``; the scale at ``centre`` (``reach``, m: a length of the
    body's size to measure with)."""
    n = len(anchors)
    shown = labelled_points(n)
    where = project_points(scene, np.vstack([anchors[shown], head_anchor[None]]), width,
                           height)
    labels = tuple((str(i), float(u), float(v)) for i, (u, v) in zip(shown, where[:-1],
                                                                      strict=True)
                   if np.isfinite(u) and np.isfinite(v))
    if np.all(np.isfinite(where[-1])):
        labels += (("head", float(where[-1, 0]), float(where[-1, 1])),)
    cameras = [scene.camera[k] for k in range(len(scene.camera))]
    right = np.cross(np.mean([c.forward for c in cameras], axis=0),
                     np.mean([c.up for c in cameras], axis=0))
    ends = [centre + reach * right]
    if uphill is not None:
        ends.append(centre + reach * np.asarray(uphill, dtype=float))
    p = project_points(scene, np.vstack([centre[None], *ends]), width, height)
    px_per_m = float(np.linalg.norm(p[1] - p[0]) / reach)
    direction = None
    if uphill is not None:
        d = p[2] - p[0]
        length = float(np.hypot(*d))
        if np.isfinite(length) and length > 0.05 * reach * px_per_m:
            direction = (float(d[0] / length), float(d[1] / length))
        else:  # seen end on: the camera looks along the slope
            uphill_text = f"{uphill_text} along the view"
    return FrameMarks(labels=labels, uphill=direction, uphill_text=uphill_text,
                      px_per_m=px_per_m)


def _blend_clipped(image: np.ndarray, patch: tuple[np.ndarray, np.ndarray], top: int,
                   left: int) -> None:
    """:func:`_blend` of the part of the patch that lies inside the image."""
    colour, keep = patch
    h, w = colour.shape[:2]
    rows = slice(max(0, -top), min(h, image.shape[0] - top))
    cols = slice(max(0, -left), min(w, image.shape[1] - left))
    if rows.start < rows.stop and cols.start < cols.stop:
        _blend(image, (colour[rows, cols], keep[rows, cols]), top + rows.start,
               left + cols.start)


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
