"""Headless video of runs: a trajectory of either backend replayed through the MuJoCo model.

A recorded trajectory (``RunResult.trajectory`` or a run folder's ``trajectory.npz``) is
replayed, not re-simulated: :class:`TrajectoryPose` poses the model of the scenario's body at
any time (its scene, :mod:`mjworm.viz.scenes`, says how a sample sets the joints: the line
worm's slide joints are the recorded ``x_i(t)`` on the ramp turned to the recorded
``slope_deg(t)``, the planar chain's joints those of its positions), runs ``mj_forward``, and
:class:`TrajectoryRenderer` renders that with :class:`mujoco.Renderer`. ODE and MuJoCo runs
therefore look the same. The live viewer (:mod:`mjworm.viz.viewer`) replays with the same pose.

Every frame shows the body's points filled by their measured state and ringed where the gait
has them resting, its links coloured by strain (:mod:`mjworm.viz.draw`), from the camera that
follows the body (the line worm's ``side``, level with the world, so a slope change turns the
ramp in the picture; the planar chain's ``top``, straight down) or one of the model's
(:func:`camera_names`), under a text overlay and a colour legend.

Cost: on software GL (Mesa llvmpipe) shadows and multisampling are off by default, since
llvmpipe is 10-40x slower with shadows; the sky is then painted in with numpy where nothing was
drawn (cheaper than MuJoCo's skybox there), and x264 runs its ``veryfast`` preset. Long runs
play faster than real time (``speed``, chosen so that the video lasts at most a minute unless
given). Frames stream into ffmpeg (from imageio-ffmpeg), so memory does not grow with the
length of the run.

``mjworm render RUN_DIR VIDEO.mp4`` renders a saved run folder; ``--still T PNG`` saves the
frame at time T (:mod:`mjworm.viz.render`).
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import imageio_ffmpeg
import mediapy
import mujoco
import numpy as np

from mjworm.core.params import Scenario
from mjworm.errors import ParameterError
from mjworm.viz import scenes
from mjworm.viz.draw import (
    FLAT_TEXT,
    LINK_WIDTH,
    SCHEDULED_REST,
    FrameMarks,
    Overlay,
    add_rings,
    frame_marks,
    head_anchor,
    numbering_text,
    strain_legend,
    strain_rgba,
)

#: Longest video (s) when the playback speed is chosen automatically.
AUTO_SPEED_MAX_VIDEO = 60.0
SKY_TOP_RGB = (0.36, 0.46, 0.58)  # background at the top of the frame
SKY_BOTTOM_RGB = (0.13, 0.16, 0.21)  # background at the bottom of the frame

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


def check_trajectory(scenario: Scenario, trajectory: Mapping[str, np.ndarray]) -> None:
    """Raise ValueError unless the trajectory has what a video of the scenario's body needs
    (:attr:`~mjworm.viz.scenes.Scene.trajectory_keys`), each point's fields for one body of
    the scenario's N."""
    scene = scenes.of(scenario)
    missing = [k for k in scene.trajectory_keys if k not in trajectory]
    if missing:
        raise ValueError(f"trajectory lacks {', '.join(missing)}: cannot render it")
    t = np.asarray(trajectory["t"])
    if t.ndim != 1 or len(t) == 0:
        raise ValueError(f"trajectory t has shape {t.shape}: need at least one sample")
    for key in scene.point_keys:
        shape = np.shape(trajectory[key])
        if shape != (len(t), *scene.point_shape):
            raise ValueError(f"trajectory {key} has shape {shape}: expected "
                             f"{(len(t), *scene.point_shape)} ({scene.what} of the "
                             "scenario's N)")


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


def model_cameras(model: mujoco.MjModel, follow: str) -> list[str]:
    """The cameras of a video of ``model``: the following camera ``follow`` (first, unless
    the model has a camera of that name) and the model's."""
    names = [model.camera(i).name for i in range(model.ncam)]
    return names if follow in names else [follow, *names]


def camera_names(scenario: Scenario) -> list[str]:
    """The cameras a video of the scenario can use (:func:`model_cameras`): the line worm's
    ``"side"`` and its model's, the planar chain's model's (``top`` first, the default)."""
    scene = scenes.of(scenario)
    return model_cameras(scene.video_model(), scene.follow_camera)


def check_camera(camera: str, names: list[str]) -> None:
    """Raise ParameterError unless ``camera`` is one of ``names``."""
    if camera not in names:
        raise ParameterError("camera", camera, f"must be one of {', '.join(names)}")


def check_options(scenario: Scenario, options: VideoOptions,
                  duration: float | None = None) -> None:
    """Raise ParameterError for a camera the scenario's model lacks, or a video of more than
    :data:`MAX_FRAMES` frames over ``duration`` s (default: the scenario's); before a long run."""
    if options.camera is not None:
        check_camera(options.camera, camera_names(scenario))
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
    m = scenes.of(scenario).video_model()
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
    """Poses the MuJoCo model of one body at any time of its recorded trajectory (no GL).

    :meth:`pose` sets :attr:`model` / :attr:`data` to the state at a time: the positions
    interpolated linearly between samples, the rest from the sample at or before it; the
    body's :attr:`replay` (from its scene, :mod:`mjworm.viz.scenes`) sets the joints (and
    turns the ramp as it was then). :class:`TrajectoryRenderer` renders that, the live
    viewer (:mod:`mjworm.viz.viewer`) streams it.
    """

    def __init__(self, scenario: Scenario, trajectory: Mapping[str, np.ndarray]) -> None:
        check_trajectory(scenario, trajectory)
        self.scenario = scenario
        self.scene = scenes.of(scenario)
        self.trajectory = {k: np.asarray(v) for k, v in trajectory.items()}
        self.t = self.trajectory["t"]
        #: The body's side of the posing: its model and data, its part of a state.
        self.replay = self.scene.replay(self.trajectory)
        self.model, self.data = self.replay.model, self.replay.data

    def state(self, t: float) -> dict:
        """The recorded state at time t: x interpolated, the rest from the latest sample."""
        tr, times = self.trajectory, self.t
        i = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
        x = tr["x"][i]
        if i + 1 < len(times) and t > times[i]:
            w = (t - times[i]) / (times[i + 1] - times[i])
            x = (1 - w) * x + w * tr["x"][i + 1]
        return {"index": i, "t": float(t), "x": x, "v": tr["v"][i],
                **self.replay.state(i, float(t))}

    def pose(self, t: float) -> dict:
        """Set the model to the state at time t (``mj_forward`` included); returns the state."""
        state = self.state(t)
        self.replay.pose(state)
        mujoco.mj_forward(self.model, self.data)
        return state


class TrajectoryRenderer(TrajectoryPose):
    """Replays one body's trajectory through its MuJoCo model and renders frames: the
    renderer of the model's size and quality (shadows and multisampling on hardware GL only,
    the sky painted in with numpy without multisampling), the camera, the overlay.

    Use as a context manager, or call :meth:`close`. :meth:`frame` gives the RGB image
    (height, width, 3) at a simulated time.
    """

    def __init__(self, scenario: Scenario, trajectory: Mapping[str, np.ndarray],
                 options: VideoOptions | None = None, *, label: str = "") -> None:
        super().__init__(scenario, trajectory)
        self.options = options = options or VideoOptions()
        self.label = label or scenario.name
        scene, m, n = self.scene, self.model, scenario.worm.n
        camera = scene.follow_camera if options.camera is None else options.camera
        check_camera(camera, model_cameras(m, scene.follow_camera))
        self._bodies = np.array([m.body(scene.point_body.format(i)).id for i in range(n)])
        self._point_geoms = np.array([m.geom(f"body_{i}").id for i in range(n)])
        self._links = np.array([m.tendon(f"link_{j}").id for j in range(1, n)])
        self.radius = float(m.geom_size[self._point_geoms[0], 0])
        m.geom_matid[self._point_geoms] = -1
        m.tendon_matid[self._links] = -1
        #: l/l0 - 1 at which a link's colour is full (the scene's).
        self.strain_scale = scene.strain_scale(self.trajectory)
        self._open_gl(m, options)
        #: The camera that follows the body (None: the model's camera :attr:`camera`).
        self.follower = (scene.follower(m, options, self.trajectory, self.radius)
                         if camera == scene.follow_camera else None)
        self.camera: mujoco.MjvCamera | str = camera if self.follower is None \
            else self.follower.camera
        self._overlay = (Overlay(options.width, options.height, self.label,
                                 legend=(*scene.legend_fills, *strain_legend(self.strain_scale),
                                         (None, numbering_text(n))),
                                 text=scene.overlay_text, widest=scene.widest)
                         if options.overlay else None)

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

    def frame(self, t: float) -> np.ndarray:
        """The RGB frame (height, width, 3) at simulated time t."""
        state = self.pose(t)
        scene, m, r = self.scene, self.model, self.radius
        stretch = scene.stretch(state["x"])
        m.tendon_rgba[self._links] = strain_rgba(stretch, self.strain_scale)
        m.tendon_width[self._links] = LINK_WIDTH * r / np.sqrt(np.maximum(stretch, 0.2))
        codes = scene.codes(state)
        m.geom_rgba[self._point_geoms] = scene.fills(codes)
        centres = scene.centres(state, self.data, self._bodies)
        if self.follower is not None:
            self.follower.aim(t, state, centres)
        self.renderer.update_scene(self.data, camera=self.camera)
        scene.decorate(self.renderer.scene, m, self.data, state, centres, r)
        ringed = codes.astype(int) & SCHEDULED_REST
        if ringed.any():
            add_rings(self.renderer.scene, centres, r, ringed, **scene.rings)
        image = self.renderer.render()
        return self._finish(image, state, self._marks(centres) if self._overlay is not None
                            else None)

    def _marks(self, centres: np.ndarray) -> FrameMarks:
        """The point numbers beside the points (where the scene puts them), the uphill arrow
        and the scale at the body's centre."""
        offsets = self.scene.mark_offsets(centres, self.model, self.data, self.radius)
        uphill = self.scene.uphill(self.model, self.data)
        worm = self.scenario.worm
        return frame_marks(self.renderer.scene, self.options.width, self.options.height,
                           anchors=centres + offsets,
                           head_anchor=head_anchor(centres, offsets[0], self.radius),
                           centre=centres.mean(axis=0), reach=0.5 * (worm.n - 1) * worm.rest_length,
                           uphill=uphill, uphill_text="uphill" if uphill is not None
                           else FLAT_TEXT)

    def close(self) -> None:
        """Free the OpenGL context."""
        self.renderer.close()

    def __enter__(self) -> TrajectoryRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
