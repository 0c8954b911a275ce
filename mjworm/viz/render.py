"""Videos and stills of a run, for every body: the frames of the one renderer
(:class:`~mjworm.viz.video.TrajectoryRenderer`, which asks the body's scene what to draw), a
video file, a PNG still, and a run folder read back for them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import replace
from pathlib import Path

import mediapy
import numpy as np
from PIL import Image

from mjworm.core.params import Scenario
from mjworm.errors import ParameterError
from mjworm.sim.progress import frames_bar
from mjworm.sim.results import RunResult, read_run
from mjworm.viz.video import (
    TrajectoryRenderer,
    VideoOptions,
    VideoStats,
    auto_speed,
    frame_count,
    frame_times,
    use_bundled_ffmpeg,
)


def _time_window(trajectory: Mapping[str, np.ndarray], options: VideoOptions
                 ) -> tuple[float, float, float]:
    t = np.asarray(trajectory["t"])
    first = max(float(t[0]), options.start)
    last = float(t[-1]) if options.end is None else min(float(t[-1]), options.end)
    if last < first:
        raise ParameterError("video.start", options.start,
                             f"the run ends at t = {float(t[-1]):g} s")
    speed = options.speed if options.speed is not None else auto_speed(last - first)
    return first, last, speed


def iter_frames(scenario: Scenario, trajectory: Mapping[str, np.ndarray],
                options: VideoOptions | None = None, *, label: str = "",
                progress: Callable[[float], None] | None = None
                ) -> Iterator[tuple[float, np.ndarray]]:
    """Yield ``(t, frame)`` for every frame of the video; ``progress(t)`` after each one."""
    options = options or VideoOptions()
    first, last, speed = _time_window(trajectory, options)
    options = replace(options, speed=speed)
    with TrajectoryRenderer(scenario, trajectory, options, label=label) as renderer:
        for t in frame_times(first, last, options.fps, speed):
            yield float(t), renderer.frame(float(t))
            if progress is not None:
                progress(float(t))


def render_trajectory(scenario: Scenario, trajectory: Mapping[str, np.ndarray],
                      options: VideoOptions | None = None, *, label: str = "") -> np.ndarray:
    """All frames (F, height, width, 3) in memory: for short clips and notebooks
    (``mediapy.show_video(frames, fps=options.fps)``)."""
    return np.stack([frame for _, frame in iter_frames(scenario, trajectory, options,
                                                       label=label)])


def write_video(scenario: Scenario, trajectory: Mapping[str, np.ndarray],
                path: str | Path, options: VideoOptions | None = None, *, label: str = "",
                progress: bool = True) -> VideoStats:
    """Render the trajectory into a video file (H.264 .mp4, or what ffmpeg makes of the name)."""
    options = options or VideoOptions()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    first, last, speed = _time_window(trajectory, options)
    options = replace(options, speed=speed)
    use_bundled_ffmpeg()
    # GIF if asked for by name; else H.264 with a fast preset (on a small machine the encoder
    # competes with software GL for the cores; veryfast also made smaller files here).
    codec, ffmpeg_args = ("gif", []) if path.suffix.lower() == ".gif" else \
        ("h264", ["-preset", "veryfast"])
    frames = 0
    start = time.perf_counter()
    bar = None
    if progress:  # frames done, rate and time left on stderr
        bar = frames_bar(frame_count(first, last, options.fps, speed), "video")
    try:
        with mediapy.VideoWriter(path, shape=(options.height, options.width), fps=options.fps,
                                 codec=codec, ffmpeg_args=ffmpeg_args) as writer:
            for _, image in iter_frames(scenario, trajectory, options, label=label):
                writer.add_image(image)
                frames += 1
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return VideoStats(path=path, frames=frames, fps=options.fps, speed=speed,
                      width=options.width, height=options.height,
                      wall_time_s=time.perf_counter() - start)


def render_run(result, path: str | Path, *, fps: int = 30, width: int = 640, height: int = 360,
               camera: str | None = None, speed: float | None = None,
               progress: bool = True) -> str:
    """Render a :class:`~mjworm.sim.run.RunResult` to ``path``; returns a one-line stats text."""
    options = VideoOptions(fps=fps, width=width, height=height, camera=camera, speed=speed)
    label = f"{result.scenario.name} [{result.backend}]"
    return str(write_video(result.scenario, result.trajectory, path, options, label=label,
                           progress=progress))


def save_frame(scenario: Scenario, trajectory: Mapping[str, np.ndarray], t: float,
               path: str | Path, options: VideoOptions | None = None, *,
               label: str = "") -> Path:
    """Save the frame at simulated time t as a PNG; returns its path."""
    with TrajectoryRenderer(scenario, trajectory, options, label=label) as renderer:
        image = renderer.frame(float(t))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(path)
    return path


def load_run(folder: str | Path):
    """A :class:`~mjworm.sim.run.RunResult` from a run folder (summary.json, trajectory.npz)."""
    summary, trajectory, scenario = read_run(folder)  # each file checked (UsageError if bad)
    return RunResult(scenario=scenario, backend=summary["backend"],
                     summary=summary, trajectory=trajectory, error=summary.get("error"),
                     interrupted=bool(summary.get("interrupted", False)))
