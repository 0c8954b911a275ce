"""Planar runs made visible: the video from above (frames of the asked size, the chain in the
middle of them, moving), the planar figures, ``mjworm plot`` and ``render`` on a planar run
folder, and the checks of a planar run folder's trajectory. (The live viewer's planar session
is tested in tests/test_viewer.py.)"""

from __future__ import annotations

import mediapy
import numpy as np
import pytest
from matplotlib.image import imread

from mjworm import cli
from mjworm.sim import results
from mjworm.sim.results import read_run
from mjworm.sim.scenario import load
from mjworm.viz import plots
from mjworm.viz import video as render
from mjworm.viz.planar_video import (
    POINT_RGBA,
    PlanarTrajectoryPose,
    PlanarTrajectoryRenderer,
    planar_overlay_text,
)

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
    render.use_bundled_ffmpeg()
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
    render.use_bundled_ffmpeg()
    assert mediapy.read_video(clip).shape == (16, 96, 160, 3)  # 0.5 s at 30 fps


def test_a_planar_video_has_the_planar_cameras(planar_run, tmp_path, capsys) -> None:
    scenario = read_run(planar_run / "run")[2]
    assert render.camera_names(scenario) == ["top", "side"]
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
    assert render.camera_names(line)[0] == render.SIDE_CAMERA
    assert plots.figure_names(load("elastica_snake")) == plots.PLANAR_FIGURES


def test_the_pose_is_the_recorded_chain(planar_run) -> None:
    summary, trajectory, scenario = read_run(planar_run / "run")
    pose = PlanarTrajectoryPose(scenario, trajectory)
    n = scenario.worm.n
    for i in (0, len(trajectory["t"]) // 2, len(trajectory["t"]) - 1):
        pose.pose(float(trajectory["t"][i]))
        shown = np.array([pose.data.xpos[pose.model.body(f"point_{k}").id][:2]
                          for k in range(n)])
        np.testing.assert_allclose(shown, trajectory["x"][i], atol=1e-12)
    # the overlay's speed over the last period is the centre of mass's displacement over it
    t = float(trajectory["t"][-1])
    forward, lateral, span = pose.speeds(t)
    assert span == pytest.approx(min(pose.period, t))
    com = trajectory["x"].mean(axis=1)
    start = int(np.searchsorted(trajectory["t"], t - span - 1e-9))
    assert forward == pytest.approx((com[-1, 0] - com[start, 0]) / span, rel=1e-6)
    assert lateral == pytest.approx((com[-1, 1] - com[start, 1]) / span, abs=1e-9)


def test_the_planar_overlay_has_no_gait_shifts() -> None:
    state = {"t": 3.25, "slope_deg": 0.0, "gait": "muscle_torque", "frequency": 0.5,
             "gain": 10.0, "controlled": False, "forward_speed": 0.0295,
             "lateral_speed": -0.0029, "speed_time": 2.0}
    text = planar_overlay_text(state)
    assert "3.25 s" in text and "29.5 mm/s forward" in text and "-2.9 across" in text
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
        PlanarTrajectoryRenderer(scenario, damaged)
