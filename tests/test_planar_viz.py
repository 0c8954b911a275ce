"""Planar runs made visible: the video from above (frames of the asked size, the chain in the
middle of them, moving), the planar figures, ``mjworm plot`` and ``render`` on a planar run
folder, and the checks of a planar run folder's trajectory. (The live viewer's planar session
is tested in tests/test_viewer.py.)"""

from __future__ import annotations

import mediapy
import mujoco
import numpy as np
import pytest
from matplotlib.image import imread

from mjworm import cli
from mjworm.sim import results
from mjworm.sim.results import read_run
from mjworm.sim.scenario import load
from mjworm.viz import draw, plots, render, video
from mjworm.viz.scenes import line as line_scene
from mjworm.viz.scenes.planar import POINT_RGBA, planar_overlay_text

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DURATION = 2.0  # s
WIDTH, HEIGHT, FPS = 320, 192, 15


@pytest.fixture(scope="module")
def planar_run(tmp_path_factory):
    """``mjworm run elastica_snake`` for 2 s on the ODE engine with --plots and --video."""
    out = tmp_path_factory.mktemp("snake")
    code = cli.main(["run", "elastica_snake", "--backend", "ode", "--set",
                     f"duration={DURATION}", "--out", str(out / "run"), "--plots", "--video",
                     str(out / "snake.mp4"), "--width", str(WIDTH), "--height", str(HEIGHT),
                     "--fps", str(FPS), "--quiet"])
    assert code == 0
    return out


def near(frames: np.ndarray, rgba, tol: float = 50.0) -> np.ndarray:
    """Pixels whose colour is within tol of rgba (lighting and compression shift colours)."""
    target = np.round(255 * np.asarray(rgba[:3])).astype(np.int16)
    return np.abs(frames.astype(np.int16) - target).max(axis=-1) < tol


def test_the_video_shows_the_chain_from_above(planar_run) -> None:
    video.use_bundled_ffmpeg()
    frames = mediapy.read_video(planar_run / "snake.mp4")
    assert frames.shape == (round(DURATION * FPS) + 1, HEIGHT, WIDTH, 3)
    # the top camera follows the centre of mass: the points are in the middle of every frame
    middle = frames[:, int(0.3 * HEIGHT):int(0.7 * HEIGHT), int(0.2 * WIDTH):int(0.8 * WIDTH)]
    points = near(middle, POINT_RGBA).sum(axis=(1, 2))
    assert points.min() > 30, points.min()  # 57 here
    # ... and nowhere near the edges (below the text box, left of the legend)
    edge = frames[:, int(0.85 * HEIGHT):, :int(0.5 * WIDTH)]
    assert near(edge, POINT_RGBA).sum(axis=(1, 2)).max() < 5
    # the ramp's grid is drawn (not a blank or black background) and the chain bends
    assert frames.reshape(len(frames), -1).std(axis=1).min() > 5.0
    assert np.abs(middle[-1].astype(np.int16) - middle[0]).mean() > 1.0


def test_run_writes_the_planar_figures(planar_run) -> None:
    for name in plots.PLANAR_FIGURES:
        path = planar_run / "run" / name
        assert path.read_bytes()[:8] == PNG_SIGNATURE
        image = imread(path)
        assert image.shape[0] > 300 and image.shape[1] > 600
        assert np.std(image[..., :3]) > 0.05, f"{name} looks blank"
    assert not any((planar_run / "run" / name).exists() for name in plots.FIGURES)


def test_plot_and_render_a_planar_run_folder(planar_run, tmp_path, capsys) -> None:
    run = planar_run / "run"
    assert cli.main(["plot", str(run), "--out", str(tmp_path / "figures")]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(tmp_path / "figures" / name) for name in plots.PLANAR_FIGURES]
    still, clip = tmp_path / "still.png", tmp_path / "clip.mp4"
    assert cli.main(["render", str(run), str(clip), "--start", "1.0", "--end", "1.5",
                     "--width", "160", "--height", "96"]) == 0
    assert cli.main(["render", str(run), "--still", "1.0", str(still)]) == 0
    image = imread(still)
    assert image.shape[:2] == (360, 640)  # the default size
    assert near((255 * image[..., :3]).astype(np.uint8), POINT_RGBA).sum() > 40
    video.use_bundled_ffmpeg()
    assert mediapy.read_video(clip).shape == (16, 96, 160, 3)  # 0.5 s at 30 fps


def test_a_planar_video_has_the_planar_cameras(planar_run, tmp_path, capsys) -> None:
    scenario = read_run(planar_run / "run")[2]
    assert video.camera_names(scenario) == ["top", "side"]
    code = cli.main(["render", str(planar_run / "run"), "--still", "1.0",
                     str(tmp_path / "x.png"), "--camera", "track"])
    assert code == 2
    err = capsys.readouterr().err
    assert "track" in err and "top, side" in err
    assert cli.main(["render", str(planar_run / "run"), "--still", "1.0",
                     str(tmp_path / "side.png"), "--camera", "side"]) == 0


def test_the_line_worm_keeps_its_figures_and_camera() -> None:
    line = load("example1")
    assert plots.figure_names(line) == plots.FIGURES
    assert video.camera_names(line)[0] == line_scene.SIDE_CAMERA
    assert plots.figure_names(load("elastica_snake")) == plots.PLANAR_FIGURES


def test_the_pose_is_the_recorded_chain(planar_run) -> None:
    summary, trajectory, scenario = read_run(planar_run / "run")
    pose = video.TrajectoryPose(scenario, trajectory)
    n = scenario.worm.n
    for i in (0, len(trajectory["t"]) // 2, len(trajectory["t"]) - 1):
        pose.pose(float(trajectory["t"][i]))
        shown = np.array([pose.data.xpos[pose.model.body(f"point_{k}").id][:2]
                          for k in range(n)])
        np.testing.assert_allclose(shown, trajectory["x"][i], atol=1e-12)
    # the overlay's speed over the last period is the centre of mass's displacement over it
    t = float(trajectory["t"][-1])
    forward, lateral, span = pose.replay.speeds(t)
    assert span == pytest.approx(min(pose.replay.period, t))
    com = trajectory["x"].mean(axis=1)
    start = int(np.searchsorted(trajectory["t"], t - span - 1e-9))
    assert forward == pytest.approx((com[-1, 0] - com[start, 0]) / span, rel=1e-6)
    assert lateral == pytest.approx((com[-1, 1] - com[start, 1]) / span, abs=1e-9)


def test_the_planar_overlay_has_no_gait_shifts() -> None:
    state = {"t": 3.25, "slope_deg": 0.0, "gait": "muscle_torque", "frequency": 0.5,
             "gain": 10.0, "controlled": False, "forward_speed": 0.0295,
             "lateral_speed": -0.0029, "speed_time": 2.0}
    text = planar_overlay_text(state)
    assert "3.25 s" in text and "29.5 mm/s forward" in text and "-2.9 mm/s across" in text
    assert "flat ground" in text and "slope 0\N{DEGREE SIGN}" in text
    assert "gait a" not in text and "k =" not in text and "muscle torque" in text
    assert "k = 812 N/m" in planar_overlay_text(dict(state, controlled=True, gain=812.0))


def test_a_damaged_planar_trajectory_is_refused(planar_run, tmp_path) -> None:
    summary, trajectory, scenario = read_run(planar_run / "run")
    damaged = dict(trajectory, x=trajectory["x"][:, :-1])
    result = results.RunResult(scenario=scenario, backend="ode", summary=summary,
                               trajectory=damaged)
    results.write_outputs(result, tmp_path / "run")
    with pytest.raises(cli.UsageError, match="x has shape"):
        read_run(tmp_path / "run")
    with pytest.raises(ValueError, match="expected"):
        video.TrajectoryRenderer(scenario, damaged)


# --- what orients a reader: framing, fills of the rest-move gait, strain colours, marks ---

@pytest.fixture(scope="module")
def worm_run():
    """``planar_worm`` (the rest-move wave on a 30 degree ramp) for 3 s on the ODE engine."""
    from mjworm.sim import run as runner

    return runner.simulate(load("planar_worm", ["duration=3"]), "ode")


def body_columns(image: np.ndarray, colours) -> np.ndarray:
    """The columns of the frame where any of the colours is drawn."""
    drawn = np.zeros(image.shape[:2], dtype=bool)
    for rgba in colours:
        drawn |= near(image, rgba, 40)
    return np.flatnonzero(drawn.any(axis=0))


def test_the_top_camera_frames_the_body(planar_run, worm_run) -> None:
    """The chain fills most of the frame's width (the model's camera ``top`` gave it 200 of
    640 px, 0.31) and stays inside it, for the snake (here still bending up: 0.55) and for
    the worm (0.72)."""
    from mjworm.viz.scenes.planar import HEAD_RGBA

    snake = render.load_run(planar_run / "run")
    options = video.VideoOptions(width=WIDTH, height=HEIGHT, overlay=False)
    for run, colours, t in ((snake, (POINT_RGBA, HEAD_RGBA), DURATION),
                            (worm_run, (draw.RESTING_RGBA, draw.MOVING_RGBA), 3.0)):
        with video.TrajectoryRenderer(run.scenario, run.trajectory, options) as r:
            columns = body_columns(r.frame(t), colours)
        span = (columns.max() - columns.min()) / WIDTH
        assert 0.5 < span and columns.min() > 0 and columns.max() < WIDTH - 1, span


def test_projected_points_land_on_the_rendered_points(planar_run) -> None:
    from mjworm.viz.scenes.planar import HEAD_RGBA

    snake = render.load_run(planar_run / "run")
    options = video.VideoOptions(width=WIDTH, height=HEIGHT, overlay=False)
    with video.TrajectoryRenderer(snake.scenario, snake.trajectory, options) as r:
        image = r.frame(1.0)
        x = r.state(1.0)["x"]
        where = draw.project_points(r.renderer.scene, np.column_stack([x, np.zeros(len(x))]),
                                      WIDTH, HEIGHT)
    def chroma(rgb):  # the colour without its brightness (the light brightens the spheres)
        rgb = np.asarray(rgb, dtype=float)[..., :3]
        return rgb / rgb.max(axis=-1, keepdims=True)

    pixels = chroma([image[int(v), int(u)] for u, v in where])
    head, point = chroma(HEAD_RGBA), chroma(POINT_RGBA)
    closer_to_head = np.linalg.norm(pixels - head, axis=1) < np.linalg.norm(pixels - point,
                                                                            axis=1)
    assert closer_to_head.tolist() == [True] + [False] * (len(x) - 1)


def test_the_scale_is_the_top_cameras(worm_run) -> None:
    """At height d straight above the plane, a frame H px high shows 2 d tan(fovy/2) m."""
    import math

    with video.TrajectoryRenderer(worm_run.scenario, worm_run.trajectory) as r:
        r.frame(1.0)
        x = r.state(1.0)["x"]
        marks = r._marks(np.column_stack([x, np.zeros(len(x))]))
        tan = math.tan(math.radians(float(r.model.vis.global_.fovy)) / 2)
        assert marks.px_per_m == pytest.approx(r.options.height / (2 * r.camera.distance * tan),
                                               rel=1e-6)
        assert marks.uphill == pytest.approx((1.0, 0.0), abs=1e-9)  # x up the slope, right
        assert marks.uphill_text == "uphill"
        labels = {text: np.array([u, v]) for text, u, v in marks.labels}
        where = draw.project_points(r.renderer.scene, np.column_stack([x, np.zeros(len(x))]),
                                      r.options.width, r.options.height)
        for i in range(len(x)):
            assert int(np.argmin(np.linalg.norm(where - labels[str(i)], axis=1))) == i


def test_the_snake_on_flat_ground_has_no_uphill(planar_run) -> None:
    snake = render.load_run(planar_run / "run")
    with video.TrajectoryRenderer(snake.scenario, snake.trajectory) as r:
        r.frame(1.0)
        x = r.state(1.0)["x"]
        marks = r._marks(np.column_stack([x, np.zeros(len(x))]))
    assert marks.uphill is None and marks.uphill_text == video.FLAT_TEXT


def test_the_scheduled_rest_is_the_loops_schedule(worm_run) -> None:
    """planar_scheduled_rest at any time is the resting set of the loop's own WaveSchedule
    stepped interval by interval from t = 0."""
    from mjworm.core.bodies.planar import planar_frequency
    from mjworm.core.gait import WaveSchedule
    from mjworm.core.loop import scenario_gait
    from mjworm.viz.scenes.planar import planar_scheduled_rest

    sc = worm_run.scenario
    f = planar_frequency(sc)
    schedule = WaveSchedule([scenario_gait(sc)], [f], epsilon=sc.gait.epsilon,
                            rest_length=sc.worm.rest_length)
    seen = set()
    for t in np.arange(0.0, 3.0, 0.013) + 0.004:
        while schedule.ended(t)[0]:
            schedule.close_interval(0)
        expected = schedule.resting[0]
        np.testing.assert_array_equal(planar_scheduled_rest(sc, f, float(t)), expected)
        seen.add(int(np.flatnonzero(expected)[0]))
    assert len(seen) >= 3


def test_the_rest_move_worm_shows_its_measured_state_and_schedule(worm_run) -> None:
    """The planar worm's points are filled by their measured state (along the body: a point
    that does not move is resting, one moving toward the head moving forward) and the point
    the gait has resting has a ring."""
    from mjworm.viz.scenes.planar import along_body_velocity, planar_scheduled_rest

    tr = worm_run.trajectory
    k = int(np.searchsorted(tr["t"], 2.0))
    t = float(tr["t"][k])
    along = along_body_velocity(tr["x"][k], tr["v"][k])
    states = draw.measured_state(np.zeros(len(along)), along)
    assert {draw.RESTING, draw.MOVING} <= set(states.tolist())
    with video.TrajectoryRenderer(worm_run.scenario, tr) as r:
        image = r.frame(t)
        scene = r.renderer.scene
        geoms = [scene.geoms[g] for g in range(scene.ngeom)]
        fills = {int(g.objid): np.array(g.rgba) for g in geoms
                 if g.objtype == mujoco.mjtObj.mjOBJ_GEOM}
        for i, state in enumerate(states):
            np.testing.assert_allclose(fills[r.model.geom(f"body_{i}").id],
                                       draw.STATE_RGBA[state], atol=1e-6)
        rings = [np.array(g.pos) for g in geoms if g.objtype == mujoco.mjtObj.mjOBJ_UNKNOWN
                 and np.allclose(g.rgba, draw.SCHEDULED_REST_RGBA)]
        scheduled = planar_scheduled_rest(worm_run.scenario, r.scene.frequency, t)
        assert len(rings) == scheduled.sum() == worm_run.scenario.gait.a
        point = np.array([*tr["x"][k][np.flatnonzero(scheduled)[0]], 0.0])
        assert np.linalg.norm(rings[0][:2] - point[:2]) < 1e-5  # float32 in the scene
    assert near(image, draw.SCHEDULED_REST_RGBA, 20).sum() > 20  # the ring is on screen
    assert near(image, draw.RESTING_RGBA, 40).sum() > 20


def test_the_snakes_links_take_the_strain_colours(planar_run) -> None:
    """The muscle torques barely stretch the snake's links (|l/l0 - 1| ~ 1e-4, far below the
    gait's epsilon), so the colours span the run's largest strain: at the sample where it
    occurs that link is fully coloured, and the legend says at which l/l0."""
    from mjworm.viz.scenes.planar import largest_strain

    snake = render.load_run(planar_run / "run")
    tr, sc = snake.trajectory, snake.scenario
    strain = np.linalg.norm(np.diff(tr["x"], axis=1), axis=2) / sc.worm.rest_length - 1.0
    k, j = np.unravel_index(np.argmax(np.abs(strain)), strain.shape)
    assert abs(strain[k, j]) < 1e-2 * sc.gait.epsilon
    assert largest_strain(tr["x"], sc.worm.rest_length) == pytest.approx(abs(strain[k, j]))
    with video.TrajectoryRenderer(sc, tr) as r:
        r.frame(float(tr["t"][k]))
        full = draw.STRETCHED_RGBA if strain[k, j] > 0 else draw.COMPRESSED_RGBA
        np.testing.assert_allclose(r.model.tendon_rgba[r._links[j]], full, atol=1e-6)
        texts = [text for _, text in r._overlay.legend_rows]
    assert any(text.startswith("link stretched (full at l/l0 = 1.0") for text in texts)
    assert "number i: point x_i (0 head, 20 tail)" in texts


def test_a_planar_frame_is_a_function_of_its_time(worm_run) -> None:
    """The framing camera keeps no state: the video's frame at t is the still at t, pixel for
    pixel, whatever came before (deterministic rendering)."""
    options = video.VideoOptions(width=160, height=96, fps=4, speed=1.0, end=2.0)
    frames = list(render.iter_frames(worm_run.scenario, worm_run.trajectory, options))
    with video.TrajectoryRenderer(worm_run.scenario, worm_run.trajectory, options) as r:
        for t, frame in reversed(frames):
            np.testing.assert_array_equal(r.frame(t), frame)


def test_the_video_draws_the_course_the_heading_controller_holds():
    """planar_crossing's frames carry the course as a line on the ground (a capsule in the
    course's direction through the start's centre of mass) and name it in the legend."""
    import math

    from mjworm.core.bodies.planar import straight_positions
    from mjworm.core.geometry import centre_of_mass
    from mjworm.sim.run import simulate
    from mjworm.sim.scenario import load
    from mjworm.viz import scenes
    from mjworm.viz.scenes.planar import COURSE_RGBA

    sc = load("planar_crossing", ["duration=1"])
    scene_of = scenes.of(sc)
    assert any("course 45 deg" in label for _, label in scene_of.legend_fills)
    result = simulate(sc, "ode")
    model = scene_of.video_model()
    scene = mujoco.MjvScene(model, maxgeom=1000)
    centres = np.column_stack([result.trajectory["x"][-1, 0] if result.trajectory["x"].ndim == 4
                               else result.trajectory["x"][-1], np.full(sc.worm.n, 0.1)])
    scene_of.decorate(scene, model, mujoco.MjData(model), {}, centres, 0.1)
    course = [scene.geoms[k] for k in range(scene.ngeom)
              if np.allclose(scene.geoms[k].rgba, COURSE_RGBA)]
    assert len(course) == 1
    axis = np.asarray(course[0].mat).reshape(3, 3)[:, 2]  # a capsule's axis is its z
    assert abs(abs(axis[:2] @ [math.cos(math.pi / 4), math.sin(math.pi / 4)]) - 1) < 1e-6  # float32
    start = centre_of_mass(straight_positions(sc)[0])
    offset = np.asarray(course[0].pos)[:2] - start  # its middle lies on the course
    assert abs(offset @ [-math.sin(math.pi / 4), math.cos(math.pi / 4)]) < 1e-5
