"""Headless video: a 2 s clip written and read back, replay geometry, colours, overlay, CLI.

The replay is checked against the trajectory it replays (segment spacing along the ramp is
x_0 - x_i, the ramp's pitch is the recorded slope, a slope change does not move the worm in the
world), the overlay against the paper's f_max = 0.147 Hz of Example 1, and the video by reading
it back with mediapy.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from dataclasses import replace

import mediapy
import mujoco
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mjworm import cli
from mjworm.core.loop import scenario_gait
from mjworm.core.params import GaitParams, IntegrationParams, Scenario, WormParams
from mjworm.errors import ParameterError
from mjworm.sim import results
from mjworm.sim import run as runner
from mjworm.viz import draw, render, video
from mjworm.viz.scenes import line as line_scene

CLIP = 2.0  # s
FPS = 30


@pytest.fixture(scope="module")
def clip_run():
    """Example 1 (built in code) for 2 s on the ODE backend, stepped as the paper did."""
    sc = Scenario(name="example1", duration=CLIP, worm=WormParams(n=10),
                  gait=GaitParams(a=1, start=(1,), direction="r", frequency="max"),
                  integration=IntegrationParams(scheme="explicit", dt=2e-4))
    return runner.simulate(sc, "ode")


@pytest.fixture(scope="module")
def clip_video(clip_run, tmp_path_factory):
    path = tmp_path_factory.mktemp("video") / "clip.mp4"
    text = render.render_run(clip_run, path, fps=FPS, speed=1.0, progress=False)
    video.use_bundled_ffmpeg()
    return text, mediapy.read_video(path)


def near(frames: np.ndarray, rgba, tol: float = 45.0) -> np.ndarray:
    """Pixels (...,) whose colour is within tol of rgba (video compression shifts colours)."""
    target = np.round(255 * np.asarray(rgba[:3])).astype(np.int16)
    return np.abs(frames.astype(np.int16) - target).max(axis=-1) < tol


def test_clip_frame_count_and_size(clip_video) -> None:
    text, frames = clip_video
    expected = round(CLIP * FPS) + 1  # frames at 0, 1/30, ..., 2 s
    assert frames.shape == (expected, 360, 640, 3)
    assert text.startswith(f"{expected} frames")


def test_clip_frames_are_not_blank(clip_video) -> None:
    _, frames = clip_video
    frames = frames[:, ::2, ::2]
    per_frame_std = frames.reshape(len(frames), -1).std(axis=1)
    assert per_frame_std.min() > 10.0
    assert (frames.max(axis=-1) < 10).mean() < 0.01  # the sky is painted: no black background
    scene = frames.copy()
    scene[:, :45, :150] = 0  # the text box (top left, 300 x 90 px at full size)
    scene[:, 125:, 230:] = 0  # the legend (bottom right, from 460 x 250 px)
    orange = near(scene, draw.MOVING_RGBA).sum(axis=(1, 2))
    green = near(scene, draw.RESTING_RGBA).sum(axis=(1, 2))
    segments = orange + green
    assert segments.min() > 0.7 * segments.max()  # all ten segments in view in every frame
    assert green.min() > 5  # with a = 1 a segment rests at any time (all, until t ~ 0.15 s)
    assert orange[round(0.2 * FPS):].min() > 20  # the others move once the worm is going


def test_clip_frames_change_over_time(clip_video) -> None:
    _, frames = clip_video
    scene = frames[:, 80:260, 100:480].astype(np.int16)  # away from the overlay boxes
    lag = FPS // 3
    change = np.abs(scene[lag:] - scene[:-lag]).mean(axis=(1, 2, 3))
    assert change.min() > 0.4  # every frame differs from the one 1/3 s later (min 0.49)
    assert np.abs(scene[-1] - scene[0]).mean() > 2.0


def test_frame_times() -> None:
    t = video.frame_times(1.0, 3.0, 30, 1.0)
    assert len(t) == 61 and t[0] == 1.0 and t[-1] == pytest.approx(3.0)
    np.testing.assert_allclose(np.diff(t), 1 / 30)
    fast = video.frame_times(0.0, 40.0, 25, 4.0)
    assert len(fast) == 251
    np.testing.assert_allclose(np.diff(fast), 4 / 25)


@given(st.floats(min_value=0.01, max_value=1e6))
def test_auto_speed_keeps_videos_within_a_minute(duration: float) -> None:
    speed = video.auto_speed(duration)
    assert speed >= 1.0
    assert duration / speed <= video.AUTO_SPEED_MAX_VIDEO * (1 + 1e-9)
    if duration > video.AUTO_SPEED_MAX_VIDEO:
        assert duration / speed >= video.AUTO_SPEED_MAX_VIDEO / 2  # not needlessly fast


@given(st.floats(min_value=0.0, max_value=3.0), st.floats(min_value=0.0, max_value=3.0))
def test_link_colour_is_monotone_in_strain(a: float, b: float) -> None:
    eps = 0.4
    short, long = sorted((a, b))
    c_short, c_long = video.strain_rgba(short, eps), video.strain_rgba(long, eps)
    assert c_long[0] >= c_short[0] - 1e-12  # redder when longer
    assert c_long[2] <= c_short[2] + 1e-12  # less blue when longer


def test_link_colour_anchors() -> None:
    eps = 0.4
    np.testing.assert_allclose(video.strain_rgba(1.0, eps), draw.NEUTRAL_RGBA)
    np.testing.assert_allclose(video.strain_rgba(1 + eps, eps), draw.STRETCHED_RGBA)
    np.testing.assert_allclose(video.strain_rgba(1 - eps, eps), draw.COMPRESSED_RGBA)
    np.testing.assert_allclose(video.strain_rgba(3.0, eps), draw.STRETCHED_RGBA)


def with_slope_change(result, at: float, slope_deg: float) -> dict:
    """The run's trajectory, with the recorded slope set to slope_deg from time ``at`` on."""
    tr = dict(result.trajectory)
    tr["slope_deg"] = np.where(tr["t"] >= at, slope_deg, tr["slope_deg"])
    return tr


def ramp_pitch_deg(r: video.TrajectoryRenderer) -> float:
    axis = r.data.xmat[r.model.body("ramp").id].reshape(3, 3)[:, 0]
    return math.degrees(math.atan2(axis[2], axis[0]))


def test_replay_matches_the_trajectory(clip_run) -> None:
    tr = with_slope_change(clip_run, 1.0, 60.0)
    n = clip_run.scenario.worm.n
    with video.TrajectoryRenderer(clip_run.scenario, tr, video.VideoOptions()) as r:
        bodies = [r.model.body(f"segment_{i}").id for i in range(n)]
        for t, slope in ((0.5, 30.0), (1.5, 60.0), (0.25, 30.0)):  # last: back in time
            state = r.pose(t)
            assert ramp_pitch_deg(r) == pytest.approx(slope, abs=1e-9)
            axis = r.data.xmat[r.model.body("ramp").id].reshape(3, 3)[:, 0]
            along = (r.data.xpos[bodies] - r.data.xpos[bodies[0]]) @ axis
            np.testing.assert_allclose(along, state["x"] - state["x"][0], atol=1e-9)
        i = int(np.searchsorted(tr["t"], 1.0))
        centre = []
        for k in (i - 1, i):
            r.pose(float(tr["t"][k]))
            centre.append(r.data.xpos[bodies].mean(axis=0))
        step = np.linalg.norm(np.diff(tr["x"][i - 1:i + 1].mean(axis=1)))
        # The ramp turns about the worm's centre: no jump, just the motion of one sample.
        assert np.linalg.norm(centre[1] - centre[0]) <= step + 1e-9


def test_segments_coloured_by_state(clip_run) -> None:
    tr = clip_run.trajectory
    k = int(np.flatnonzero((tr["spike_force"] > 0).sum(axis=1) == 1)[len(tr["t"]) // 4])
    rest = int(np.argmax(tr["spike_force"][k]))
    assert np.all(tr["v"][k][np.arange(10) != rest] > 0)
    with video.TrajectoryRenderer(clip_run.scenario, tr, video.VideoOptions()) as r:
        r.frame(float(tr["t"][k]))
        scene = r.renderer.scene
        geoms = [scene.geoms[g] for g in range(scene.ngeom)]
        colours = {int(g.objid): np.array(g.rgba) for g in geoms
                   if g.objtype == mujoco.mjtObj.mjOBJ_GEOM}
        for i in range(10):
            expected = draw.RESTING_RGBA if i == rest else draw.MOVING_RGBA
            np.testing.assert_allclose(colours[r.model.geom(f"body_{i}").id], expected,
                                       atol=1e-6)
        spikes = [g for g in geoms if g.objtype == mujoco.mjtObj.mjOBJ_UNKNOWN
                  and np.allclose(g.rgba, line_scene.SPIKE_RGBA)]
        assert len(spikes) == 1


@pytest.mark.parametrize("camera", ["track", "chase", "overview"])
def test_model_cameras_render(clip_run, camera: str) -> None:
    options = video.VideoOptions(width=160, height=96, camera=camera, overlay=False)
    frames = render.render_trajectory(clip_run.scenario, clip_run.trajectory,
                                      replace(options, end=0.1))
    assert frames.shape == (4, 96, 160, 3)
    assert frames.std() > 5.0


def test_overlay_text_shows_the_state(clip_run) -> None:
    with video.TrajectoryRenderer(clip_run.scenario, clip_run.trajectory) as r:
        text = line_scene.overlay_text(r.state(1.0))
    assert "t =    1.00 s" in text
    assert "slope 30\N{DEGREE SIGN}" in text
    assert "gait a = 1" in text
    assert "f = 0.147 Hz" in text  # the paper's f_max(a = 1) of Example 1
    k = float(np.interp(1.0, clip_run.trajectory["t"], clip_run.trajectory["gain"]))
    assert f"k = {k:.0f} N/m" in text


def test_shadows_follow_the_gl_and_the_option(clip_run) -> None:
    sc, tr = clip_run.scenario, clip_run.trajectory
    flag = mujoco.mjtRndFlag.mjRND_SHADOW
    with video.TrajectoryRenderer(sc, tr, video.VideoOptions(width=64, height=36)) as r:
        assert r.shadows == (not r.software_gl)
        assert r.renderer.scene.flags[flag] == int(r.shadows)
    options = video.VideoOptions(width=64, height=36, shadows=True)
    with video.TrajectoryRenderer(sc, tr, options) as r:
        assert r.renderer.scene.flags[flag] == 1
        assert r.frame(0.0).std() > 5.0


@pytest.mark.parametrize(("field", "value"), [("fps", 0), ("width", 641), ("height", 8),
                                              ("speed", -1.0), ("start", -1.0)])
def test_bad_options_name_the_value(field: str, value) -> None:
    with pytest.raises(ParameterError, match=rf"video\.{field} = {value}"):
        video.VideoOptions(**{field: value})


def test_bad_camera_and_trajectory(clip_run) -> None:
    sc, tr = clip_run.scenario, clip_run.trajectory
    with pytest.raises(ParameterError, match="camera = 'nope'.*side, overview, track, chase"):
        video.TrajectoryRenderer(sc, tr, video.VideoOptions(camera="nope"))
    other = replace(sc, worm=WormParams(n=4), gait=GaitParams(a=1, start=(1,)))
    with pytest.raises(ValueError, match=r"x has shape \(201, 10\): expected \(201, 4\)"):
        video.TrajectoryRenderer(other, tr)


def test_saved_run_folder_renders(clip_run, tmp_path) -> None:
    results.write_outputs(clip_run, tmp_path)
    loaded = render.load_run(tmp_path)
    assert loaded.scenario == clip_run.scenario and loaded.backend == "ode"
    for key, value in clip_run.trajectory.items():
        np.testing.assert_array_equal(loaded.trajectory[key], value)
    png = render.save_frame(loaded.scenario, loaded.trajectory, 1.0, tmp_path / "still.png",
                            video.VideoOptions(width=320, height=180))
    assert mediapy.read_image(png).shape == (180, 320, 3)
    with pytest.raises(FileNotFoundError, match="summary.json"):
        render.load_run(tmp_path / "missing")


def test_mujoco_run_renders_like_the_ode_run(clip_run) -> None:
    sc = replace(clip_run.scenario, duration=0.5)
    mj = runner.simulate(sc, "mujoco")
    options = video.VideoOptions(width=320, height=180, overlay=False)
    with video.TrajectoryRenderer(sc, mj.trajectory, options) as r:
        frame_mj = r.frame(0.5).astype(float)
    with video.TrajectoryRenderer(sc, clip_run.trajectory, options) as r:
        frame_ode = r.frame(0.5).astype(float)
    assert frame_mj.std() > 10.0
    assert np.abs(frame_mj - frame_ode).mean() < 1.0  # the backends agree, so do the pictures


def test_cli_run_writes_a_video(tmp_path) -> None:
    path = tmp_path / "run.mp4"
    code = cli.main(["run", "example1", "--backend", "ode", "--set", "duration=1.0",
                     "--out", str(tmp_path / "out"), "--video", str(path),
                     "--width", "320", "--height", "180", "--fps", "20", "--quiet"])
    assert code == 0
    video.use_bundled_ffmpeg()
    assert mediapy.read_video(path).shape == (21, 180, 320, 3)


def test_cli_refuses_a_bad_camera_before_running(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    code = cli.main(["run", "example1", "--backend", "ode", "--out", str(out),
                     "--video", str(tmp_path / "run.mp4"), "--camera", "nope", "--quiet"])
    assert code == 2
    assert "camera = 'nope'" in capsys.readouterr().err
    assert not (out / "summary.json").exists()


def test_cli_render_writes_stills_and_a_video(clip_run, tmp_path, capsys) -> None:
    """``mjworm render RUN_DIR VIDEO --still T PNG`` (what was ``python -m ...video``)."""
    results.write_outputs(clip_run, tmp_path / "run")
    clip, still = tmp_path / "clip.mp4", tmp_path / "still.png"
    code = cli.main(["render", str(tmp_path / "run"), str(clip), "--still", "1.0", str(still),
                     "--width", "320", "--height", "180", "--fps", "10", "--speed", "1",
                     "--start", "0.5", "--end", "1.5"])
    assert code == 0
    out = capsys.readouterr().out
    assert str(still) in out and f"{clip} (11 frames, 320x180 at 10 fps" in out
    assert mediapy.read_image(still).shape == (180, 320, 3)
    video.use_bundled_ffmpeg()
    assert mediapy.read_video(clip).shape == (11, 180, 320, 3)


def test_cli_render_reports_frames_with_rate_and_time_left(clip_run, tmp_path, capsys,
                                                         monkeypatch) -> None:
    """``mjworm render`` counts its frames on stderr (here not a terminal: a line at every
    interval, here each frame, and one at the end) with the rate and the time left; --quiet
    prints nothing."""
    from mjworm.sim import progress

    monkeypatch.setattr(progress, "LOG_INTERVAL", 0.0)
    results.write_outputs(clip_run, tmp_path / "run")
    argv = ["render", str(tmp_path / "run"), str(tmp_path / "clip.mp4"), "--width", "64",
            "--height", "36", "--fps", "10", "--speed", "1", "--end", "0.5"]
    assert cli.main(argv) == 0
    lines = capsys.readouterr().err.splitlines()
    assert [line.split()[1] for line in lines] == [f"{k}/6" for k in (1, 2, 3, 4, 5, 6, 6)]
    assert all(line.startswith("video: ") and "left" in line and "frames/s" in line
               for line in lines)
    assert cli.main([*argv, "--force", "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")


def test_frames_bar_on_a_terminal_is_tqdm() -> None:
    import io

    from mjworm.sim import progress

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    stream = Terminal()
    with progress.frames_bar(40, "video", stream) as bar:
        assert isinstance(bar, progress.tqdm)
        bar.update(40)
        bar.refresh()
    assert "40/40 frames" in stream.getvalue() and "left" in stream.getvalue()
    assert isinstance(progress.frames_bar(4, "video", io.StringIO()), progress.LogProgress)


@pytest.mark.parametrize("argv, needle", [
    (["MISSING", "VIDEO"], "summary.json"),
    (["RUN", "VIDEO", "--width", "15"], "video.width = 15"),
    (["RUN", "VIDEO", "--camera", "nope"], "camera = 'nope'"),
    (["RUN", "--still", "soon", "x.png"], "'soon'"),
    (["RUN"], "nothing to do"),
])
def test_cli_render_bad_input_is_one_line(clip_run, tmp_path, capsys, argv, needle) -> None:
    results.write_outputs(clip_run, tmp_path / "run")
    paths = {"RUN": str(tmp_path / "run"), "MISSING": str(tmp_path / "missing"),
             "VIDEO": str(tmp_path / "v.mp4")}
    code = cli.main(["render", *[paths.get(a, a) for a in argv]])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("mjworm: error: ") and len(err.strip().splitlines()) == 1
    assert needle in err


def test_headless_without_mujoco_gl(tmp_path) -> None:
    """A fresh process with no display and no MUJOCO_GL: mjworm picks EGL and renders."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")}
    code = (
        "import os, numpy as np\n"
        "import mjworm\n"
        "from mjworm.viz import video\n"
        "from mjworm.core.params import Scenario, WormParams\n"
        "sc = Scenario(worm=WormParams(n=3))\n"
        "z = np.zeros((1, 3))\n"
        "tr = dict(t=np.zeros(1), x=-np.arange(3.0)[None], v=z, spike_force=z,\n"
        "          slope_deg=np.full(1, 30.0), gait_a=np.ones(1), frequency=np.ones(1),\n"
        "          gain=np.full(1, 10.0))\n"
        "with video.TrajectoryRenderer(sc, tr) as r:\n"
        "    print(os.environ['MUJOCO_GL'], r.frame(0.0).std())\n"
    )
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    gl, std = done.stdout.split()
    assert gl == "egl" and float(std) > 10.0


def test_importing_the_video_module_lets_mediapy_read_videos(tmp_path) -> None:
    """A program that imports mjworm.viz.video reads an mp4 with mediapy, with no ffmpeg on
    PATH (docs/video.md)."""
    script = ("import sys, numpy as np, mediapy\n"
              "import mjworm.viz.video\n"
              "path = sys.argv[1]\n"
              "mediapy.write_video(path, np.zeros((3, 16, 16, 3), np.uint8), fps=10)\n"
              "print(mediapy.read_video(path).shape)\n")
    env = {**os.environ, "PATH": str(tmp_path)}  # no ffmpeg on PATH
    done = subprocess.run([sys.executable, "-c", script, str(tmp_path / "v.mp4")], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "(3, 16, 16, 3)"


def test_scheduled_rest_is_the_gaits_rest_table(clip_run) -> None:
    """The rings' mask, derived from the reference link lengths, runs through the rows of
    the gait's own rest table (Gait.resting) in order, one interval after the other."""
    tr, sc = clip_run.trajectory, clip_run.scenario
    masks = draw.scheduled_rest(tr["link_length_ref"], sc.worm.rest_length)
    assert masks.shape == tr["x"].shape
    assert np.mean(masks.sum(axis=1) == sc.gait.a) > 0.97
    table = scenario_gait(sc).rest_table()
    changes = [masks[0]] + [m for prev, m in zip(masks, masks[1:], strict=False)
                            if not np.array_equal(prev, m)]
    rows = [int(np.flatnonzero((table == m).all(axis=1))[0]) for m in changes
            if m.sum() == sc.gait.a]
    assert len(rows) >= 2  # f = 0.147 Hz, N = 10: one interval lasts 0.68 s
    steps = np.diff(rows) % sc.worm.n
    assert np.all(steps == 1), rows


def test_ring_marks_the_scheduled_rest_and_the_fill_the_measured_state(clip_run) -> None:
    """A synthetic sample: point 2 is scheduled to rest but slides back, point 5 moves,
    the others rest; the fills are the measured states and the rings the schedule's."""
    sc, tr = clip_run.scenario, clip_run.trajectory
    sample = {key: np.asarray(tr[key])[:1].copy() for key in
              ("t", "x", "v", "spike_force", "slope_deg", "gait_a", "frequency", "gain")}
    sample["v"][0] = 0.0
    sample["spike_force"][0] = 1.0
    sample["v"][0, 2], sample["spike_force"][0, 2] = -0.05, 0.0
    sample["v"][0, 5], sample["spike_force"][0, 5] = 0.05, 0.0
    scheduled = np.zeros((1, 10), dtype=bool)
    scheduled[0, [2, 3]] = True
    sample["scheduled_rest"] = scheduled
    with video.TrajectoryRenderer(sc, sample, video.VideoOptions()) as r:
        image = r.frame(0.0)
        scene = r.renderer.scene
        geoms = [scene.geoms[g] for g in range(scene.ngeom)]
        fills = {int(g.objid): np.array(g.rgba) for g in geoms
                 if g.objtype == mujoco.mjtObj.mjOBJ_GEOM}
        for i in range(10):
            expected = draw.SLIDING_BACK_RGBA if i == 2 else \
                draw.MOVING_RGBA if i == 5 else draw.RESTING_RGBA
            np.testing.assert_allclose(fills[r.model.geom(f"body_{i}").id], expected,
                                       atol=1e-6)
        rings = [g for g in geoms if g.objtype == mujoco.mjtObj.mjOBJ_UNKNOWN
                 and np.allclose(g.rgba, draw.SCHEDULED_REST_RGBA)]
        assert len(rings) == 2
        centres = r.data.xpos[[r.model.body(f"segment_{i}").id for i in (2, 3)]]
        for ring in rings:
            assert min(np.linalg.norm(np.array(ring.pos) - c) for c in centres) < 2 * r.radius
    assert near(image, draw.SLIDING_BACK_RGBA, 20).sum() > 20  # purple fill on screen


def test_overlay_of_agent_forces_names_no_gait() -> None:
    text = line_scene.overlay_text({"t": 1.0, "slope_deg": 30.0, "gait_a": 1, "frequency": 0.147,
                                "gain": 10.0, "forces_from_agent": True})
    assert "from the agent" in text and "gait a" not in text and "Hz" not in text


def test_a_friction_ground_run_shows_points_sliding_back_inside_their_rings() -> None:
    """Example 3 on Coulomb friction slides back (docs/friction.md): at a sample where a
    point the gait has resting moves backward, its fill is the sliding-back colour and it
    has a ring."""
    from mjworm.sim.scenario import load

    sc = load("example3_coulomb", ["duration=30"])
    run = runner.simulate(sc, "ode")
    tr = run.trajectory
    scheduled = draw.scheduled_rest(tr["link_length_ref"], sc.worm.rest_length)
    slipping = draw.sliding_back(tr["v"]) & scheduled
    assert slipping.any(axis=1).mean() > 0.1  # the schedule's resting points slide back
    k = int(np.flatnonzero(slipping.any(axis=1))[0])
    point = int(np.flatnonzero(slipping[k])[0])
    with video.TrajectoryRenderer(sc, tr, video.VideoOptions()) as r:
        r.frame(float(tr["t"][k]))
        scene = r.renderer.scene
        geoms = [scene.geoms[g] for g in range(scene.ngeom)]
        fill = next(np.array(g.rgba) for g in geoms if g.objtype == mujoco.mjtObj.mjOBJ_GEOM
                    and g.objid == r.model.geom(f"body_{point}").id)
        np.testing.assert_allclose(fill, draw.SLIDING_BACK_RGBA, atol=1e-6)
        rings = [np.array(g.pos) for g in geoms if g.objtype == mujoco.mjtObj.mjOBJ_UNKNOWN
                 and np.allclose(g.rgba, draw.SCHEDULED_REST_RGBA)]
        assert len(rings) == scheduled[k].sum()
        centre = r.data.xpos[r.model.body(f"segment_{point}").id]
        assert min(np.linalg.norm(ring - centre) for ring in rings) < 2 * r.radius


# --- what orients a reader: point numbers, the head, uphill, the scale, units -------------

STATE_FILLS = (draw.MOVING_RGBA, draw.RESTING_RGBA, draw.SLIDING_BACK_RGBA)


def closest_fill(pixel: np.ndarray) -> int:
    """The measured state (draw.MOVING, RESTING, SLIDING_BACK) whose fill is nearest."""
    return int(np.argmin([np.linalg.norm(pixel.astype(float) - 255 * np.asarray(c[:3]))
                          for c in STATE_FILLS]))


@pytest.mark.parametrize("t", [0.5, 1.5])
def test_projected_points_land_on_their_rendered_segments(clip_run, t: float) -> None:
    """project_points puts each segment's centre on a pixel of that segment's fill as
    OpenGL drew it (the frame without the overlay)."""
    tr = clip_run.trajectory
    options = video.VideoOptions(width=320, height=180, overlay=False)
    with video.TrajectoryRenderer(clip_run.scenario, tr, options) as r:
        image = r.frame(t)
        state = r.state(t)
        centres = r.data.xpos[[r.model.body(f"segment_{i}").id for i in range(10)]]
        where = draw.project_points(r.renderer.scene, centres, 320, 180)
    states = draw.measured_state(state["spike_force"], state["v"])
    assert len(set(states.tolist())) == 2  # resting and moving points: the test can tell
    for (u, v), expected in zip(where, states, strict=True):
        assert closest_fill(image[int(v), int(u)]) == expected


def test_marks_number_the_points_from_the_head_and_point_uphill(clip_run) -> None:
    """The numbers 0..9 sit beside their own segments (each nearest its own), "head" beside
    x_0, the arrow points up the ramp (from the tail to the head, which is uphill on the 30
    and the 60 degree ramp), and the scale is that of the worm on the screen."""
    tr = with_slope_change(clip_run, 1.0, 60.0)
    with video.TrajectoryRenderer(clip_run.scenario, tr, video.VideoOptions()) as r:
        for t in (0.5, 1.5):
            r.frame(t)
            marks = r._marks(r.data.xpos[r._bodies])
            scene = r.renderer.scene
            centres = r.data.xpos[[r.model.body(f"segment_{i}").id for i in range(10)]]
            where = draw.project_points(scene, centres, 640, 360)
            labels = {text: np.array([u, v]) for text, u, v in marks.labels}
            assert set(labels) == {*(str(i) for i in range(10)), "head"}
            for i in range(10):
                distances = np.linalg.norm(where - labels[str(i)], axis=1)
                assert int(np.argmin(distances)) == i
            assert int(np.argmin(np.linalg.norm(where - labels["head"], axis=1))) == 0
            up = (where[0] - where[-1]) / np.linalg.norm(where[0] - where[-1])
            assert np.dot(marks.uphill, up) > 0.99 and marks.uphill_text == "uphill"
            worm = np.linalg.norm(centres[0] - centres[-1])
            assert marks.px_per_m * worm == pytest.approx(np.linalg.norm(where[0] - where[-1]),
                                                          rel=0.05)


def test_flat_ground_has_no_uphill_arrow(clip_run) -> None:
    sc = replace(clip_run.scenario, ramp=replace(clip_run.scenario.ramp, slope_deg=0.0))
    tr = dict(clip_run.trajectory, slope_deg=np.zeros_like(clip_run.trajectory["slope_deg"]))
    with video.TrajectoryRenderer(sc, tr, video.VideoOptions()) as r:
        r.frame(0.5)
        marks = r._marks(r.data.xpos[r._bodies])
    assert marks.uphill is None and marks.uphill_text == video.FLAT_TEXT


@given(st.floats(1e-3, 1e6))
def test_the_scale_bar_is_1_2_or_5_and_fits(px_per_m: float) -> None:
    metres, text = draw.scale_bar(px_per_m)
    assert draw.SCALE_BAR_PX / 2.5 - 1e-6 <= metres * px_per_m <= draw.SCALE_BAR_PX + 1e-6
    mantissa = metres / 10 ** math.floor(math.log10(metres) + 1e-9)
    assert min(abs(mantissa - m) for m in (1, 2, 5)) < 1e-6
    number, unit = text.split()
    assert float(number) * {"m": 1.0, "cm": 0.01, "mm": 0.001}[unit] == pytest.approx(metres)


def test_labelled_points_run_from_head_to_tail() -> None:
    assert draw.labelled_points(10) == list(range(10))
    for n in (13, 21, 50):
        shown = draw.labelled_points(n)
        assert shown[0] == 0 and shown[-1] == n - 1 and len(shown) <= draw.MAX_POINT_LABELS + 1


NUMBER = r"-?\d+(?:\.\d+)?"
#: What may follow a number of the overlay: its unit, or the word that says what it counts.
UNITS = ("s", "\N{DEGREE SIGN}", "Hz", "N/m", "mm/s", "resting")


def numbers_without_units(text: str) -> list[str]:
    """The numbers of ``text`` followed (directly or after a space) by none of UNITS."""
    import re

    def unit(word: str | None) -> bool:
        return word is not None and word.rstrip(",;)") in UNITS

    return [m.group(0) for m in re.finditer(NUMBER + r"(\S*)(?:\s+(\S+))?", text)
            if not (unit(m.group(1)) or unit(m.group(2)))]


def test_every_number_of_the_overlay_has_its_unit(clip_run) -> None:
    from mjworm.viz.scenes.planar import WIDEST_STATE, planar_overlay_text

    with video.TrajectoryRenderer(clip_run.scenario, clip_run.trajectory) as r:
        assert numbers_without_units(line_scene.overlay_text(r.state(1.0))) == []
    for gait in ("wave", "muscle_torque"):
        for slope in (30.0, 0.0):
            text = planar_overlay_text(dict(WIDEST_STATE, gait=gait, slope_deg=slope))
            assert numbers_without_units(text) == [], text
    assert numbers_without_units("speed 29.3 mm/s forward, -2.8 across") == ["-2.8 across"]


def test_the_legend_numbers_the_points_and_gives_the_full_strain_colours(clip_run) -> None:
    with video.TrajectoryRenderer(clip_run.scenario, clip_run.trajectory) as r:
        texts = [text for _, text in r._overlay.legend_rows]
    eps = clip_run.scenario.gait.epsilon
    assert f"link compressed (full at l/l0 = {1 - eps:g})" in texts
    assert f"link stretched (full at l/l0 = {1 + eps:g})" in texts
    assert "number i: point x_i (0 head, 9 tail)" in texts


def test_quiet_runs_and_renders_print_no_bar_on_a_terminal(clip_run, tmp_path,
                                                           monkeypatch) -> None:
    """On a terminal, ``--quiet`` leaves stderr empty: no bar of the run (it showed an empty
    one) and none of the video; without it, both bars are drawn."""
    import io

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    argv = ["run", "example1", "--backend", "ode", "--set", "duration=0.2", "--out",
            str(tmp_path / "out"), "--video", str(tmp_path / "v.mp4"), "--width", "64",
            "--height", "36", "--fps", "5", "--force"]
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert cli.main([*argv, "--quiet"]) == 0
    assert terminal.getvalue() == ""
    assert cli.main(argv) == 0
    assert "example1 [ode]" in terminal.getvalue() and "frames" in terminal.getvalue()
