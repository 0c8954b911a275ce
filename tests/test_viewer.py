"""``mjworm view``: the live session on the one step pipeline, the replay, the streamed pose,
the command line, and the page in a real browser (headless Chromium).

The browser tests need a Chromium (``make test`` finds one or installs Debian's chromium,
through ``make browser``); without it they FAIL and say so, they are not skipped.
"""

from __future__ import annotations

import math
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest
from PIL import Image

from mjworm.cli import main as cli_main
from mjworm.sim import scenario
from mjworm.sim.run import simulate
from mjworm.viz import draw, viewer
from mjworm.viz.draw import MOVING_RGBA, RESTING_RGBA
from mjworm.viz.scenes import line as line_scene
from mjworm.viz.scenes import planar as planar_scene
from mjworm.viz.scenes.planar import HEAD_RGBA, POINT_RGBA, planar_overlay_text

sys.path.insert(0, str(Path(__file__).parent))
from chromium import INSTALL_HINT, Chromium, find_chromium  # noqa: E402

URL_LINE = re.compile(r"open (http://\S+/) ")


def _short(overrides=()) -> scenario.Scenario:
    return scenario.load("example1", ["duration=1.5", *overrides])


def _ramp_pitch_deg(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """The ramp's uphill axis against the horizontal, from the posed world frame."""
    axis = data.xmat[model.body("ramp").id].reshape(3, 3)[:, 0]
    return math.degrees(math.atan2(axis[2], axis[0]))


def test_live_session_gives_the_run_of_simulate() -> None:
    """Advanced frame by frame by a (fake) wall clock, the live worm is the run's worm."""
    sc = _short()
    session = viewer.LiveSession(sc, speed=2.5)
    while not session.finished:
        session.tick(1.0 / 60.0)
    run = simulate(sc, "mujoco")
    assert session.t == pytest.approx(sc.duration)
    assert np.array_equal(session.physics.x[0], run.trajectory["x"][-1])
    assert session.loop.gain[0] == run.trajectory["gain"][-1]


def test_pause_resume_restart_and_speed() -> None:
    session = viewer.LiveSession(_short(), speed=1.0)
    session.tick(0.05)
    t = session.t
    assert t == pytest.approx(0.05, abs=session.dt)
    session.command("pause")
    session.tick(0.05)
    assert session.t == t
    session.command("resume")
    session.command("speed", 2.0)
    session.tick(0.05)
    assert session.t == pytest.approx(t + 0.1, abs=session.dt)
    session.command("restart")
    assert session.t == 0.0
    assert np.array_equal(session.physics.x, session.loop.initial_positions())
    session.waiting = True  # as served: the clock waits for a page
    session.tick(0.05)
    assert session.t == 0.0
    session.command("start")
    session.tick(0.05)
    assert session.t > 0.0


def test_a_closed_page_keeps_the_run_and_a_new_page_starts_it_again(monkeypatch) -> None:
    """As served: the run waits for a page, stops waiting for more than the page timeout
    without a sign of the page (not using the run up), and a new page starts it at t = 0."""
    clock = [1000.0]
    monkeypatch.setattr(viewer.time, "monotonic", lambda: clock[0])
    session = viewer.LiveSession(_short(), speed=1.0)
    session.waiting, session.page_timeout = True, viewer.PAGE_GAP
    session.tick(0.05)
    assert session.t == 0.0
    session.command("start")
    for _ in range(4):
        clock[0] += 0.05
        session.command("alive")
        session.tick(0.05)
    t = session.t
    assert t == pytest.approx(0.2, abs=session.dt)
    clock[0] += viewer.PAGE_GAP + 0.1  # the page was closed
    for _ in range(20):
        session.tick(0.05)
    assert session.t == t and session.waiting and "closed" in session.status
    session.command("start")  # a new page
    assert session.t == 0.0 and not session.waiting
    session.tick(0.05)
    assert session.t > 0.0


def test_segment_codes_are_the_video_fill_and_the_gait_ring() -> None:
    v = np.array([0.0, 0.2, -0.2, 0.0])
    spike = np.array([5.0, 0.0, 0.0, 0.0])
    codes = draw.segment_codes(spike, v, np.array([True, False, True, False]))
    assert codes.tolist() == [draw.RESTING + draw.SCHEDULED_REST, draw.MOVING,
                              draw.SLIDING_BACK + draw.SCHEDULED_REST, draw.RESTING]
    session = viewer.LiveSession(_short(), speed=1.0)
    display = viewer.Display(session.scenario)
    session.tick(0.5)
    session.show(display)
    _, shown = viewer.panel_values(display.data.userdata, session.scenario.worm.n,
                                   session.fields)
    scheduled = (shown & draw.SCHEDULED_REST) > 0
    assert scheduled.sum() == session.loop.gait_a[0]  # the gait's a resting points
    np.testing.assert_array_equal(scheduled, session.loop.schedule.moving[0] == 0)


def test_live_slope_turns_the_streamed_ramp() -> None:
    """The slider's slope reaches the loop, the engine's ramp and the streamed model."""
    session = viewer.LiveSession(_short(), speed=1.0)
    display = viewer.Display(session.scenario)
    session.tick(0.05)
    session.command("slope", 50.0)
    assert session.loop.slope_deg[0] == 50.0
    assert session.loop.slope_changes[0][-1]["slope_deg"] == 50.0
    session.tick(0.05)
    session.show(display)
    assert _ramp_pitch_deg(display.model, display.data) == pytest.approx(50.0, abs=1e-9)
    physics = session.physics
    mujoco.mj_forward(physics.model, physics.data)
    for i in range(session.scenario.worm.n):  # the segments where the engine has them
        body = f"segment_{i}"
        assert np.allclose(display.data.xpos[display.model.body(body).id],
                           physics.data.xpos[physics.model.body(body).id], atol=1e-12)
    values, rest = viewer.panel_values(display.data.userdata, session.scenario.worm.n,
                                      session.fields)
    assert values["slope_deg"] == 50.0 and values["t"] == session.t
    assert rest.shape == (session.scenario.worm.n,)
    session.command("slope", 200.0)  # clipped to the slider's range
    assert session.loop.slope_deg[0] == session.slope_range()[1]


def test_replay_poses_the_recording() -> None:
    """The replay shows the recorded x and the recorded slope at any time of the run."""
    sc = _short(["ramp.changes=[{at_mean_distance=0.05,slope_deg=55}]"])
    run = simulate(sc, "mujoco")
    tr = run.trajectory
    assert tr["slope_deg"][0] == 30.0 and tr["slope_deg"][-1] == 55.0
    session = viewer.ReplaySession(run, speed=1.0)
    display = viewer.Display(sc)
    for i in (0, len(tr["t"]) // 3, len(tr["t"]) - 1):
        session.command("seek", float(tr["t"][i]))
        session.show(display)
        assert np.allclose(display.data.qpos[7:], tr["x"][i], atol=1e-12)
        assert _ramp_pitch_deg(display.model, display.data) == pytest.approx(
            float(tr["slope_deg"][i]), abs=1e-9)
        values, _ = viewer.panel_values(display.data.userdata, sc.worm.n, session.fields)
        assert values["gain"] == pytest.approx(float(tr["gain"][i]))
        assert values["actuator_force_max"] == pytest.approx(
            float(np.max(np.abs(tr["actuator_force"][i]))))
    session.command("restart")
    assert session.t == tr["t"][0]
    session.command("speed", 4.0)
    session.tick(0.1)
    assert session.t == pytest.approx(tr["t"][0] + 0.4)


def _planar_points(display) -> np.ndarray:
    n = display.scenario.worm.n
    return np.array([display.data.xpos[display.model.body(f"point_{i}").id][:2]
                     for i in range(n)])


def test_a_planar_live_session_gives_the_run_of_simulate() -> None:
    """A planar scenario opens the planar loop on the planar MuJoCo engine; advanced frame by
    frame it is the run's chain, bitwise, and the display shows it where the engine has it."""
    sc = scenario.load("snake_serpenoid", ["duration=1.0"])
    session = viewer.live_session(sc, speed=2.5)
    assert isinstance(session, viewer.LiveSession)
    display = session.new_display()
    assert isinstance(display, viewer.Display)
    while not session.finished:
        session.tick(1.0 / 60.0)
    run = simulate(sc, "mujoco")
    assert session.t == pytest.approx(sc.duration)
    assert np.array_equal(session.physics.x[0], run.trajectory["x"][-1])
    assert session.loop.tracker.gain[0] == run.trajectory["gain"][-1]
    session.show(display)
    np.testing.assert_allclose(_planar_points(display), session.physics.x[0], atol=1e-12)
    values, _ = viewer.panel_values(display.data.userdata, sc.worm.n, planar_scene.FIELDS)
    assert values["t"] == session.t and values["gain"] == session.loop.tracker.gain[0]
    text = session.text(values)
    assert "serpenoid" in text and "mm/s forward" in text and "gait a" not in text
    session.command("restart")
    assert session.t == 0.0 and np.array_equal(session.physics.x[0], run.trajectory["x"][0])


def test_a_planar_replay_poses_the_recording() -> None:
    sc = scenario.load("elastica_snake", ["duration=1.0"])
    run = simulate(sc, "ode")
    session = viewer.replay_session(run, speed=1.0)
    assert isinstance(session, viewer.ReplaySession)
    display = session.new_display()
    tr = run.trajectory
    for i in (0, len(tr["t"]) // 2, len(tr["t"]) - 1):
        session.command("seek", float(tr["t"][i]))
        session.show(display)
        np.testing.assert_allclose(_planar_points(display), tr["x"][i], atol=1e-12)
        values, _ = viewer.panel_values(display.data.userdata, sc.worm.n,
                                        planar_scene.FIELDS)
        assert values["bending_torque_max"] == pytest.approx(
            float(np.max(np.abs(tr["bending_torque"][i]))))


def test_a_rest_move_planar_panel_shows_the_video_overlay_with_the_gait_a() -> None:
    """planar_worm's rest-move gait: the panel's lines are the video's overlay of the same
    instant, its gait a included (the panel text raised KeyError 'gait_a' before), live and
    replayed."""
    sc = scenario.load("planar_worm", ["duration=0.5"])
    replay = viewer.replay_session(simulate(sc, "ode"), speed=1.0)
    replay.command("seek", 0.3)
    display = replay.new_display()
    replay.show(display)
    values, _ = viewer.panel_values(display.data.userdata, sc.worm.n, replay.fields)
    overlay = planar_overlay_text(replay.pose.state(0.3)).split("\n")
    assert replay.text(values).split("\n")[:3] == overlay
    assert f"rest-move wave a = {sc.gait.a} resting" in overlay[1]
    live = viewer.live_session(sc, speed=1.0)
    live.tick(0.05)
    assert f"rest-move wave a = {sc.gait.a} resting" in live.text(live.values())


def test_a_rest_move_planar_display_carries_the_fills_and_rings_of_the_video() -> None:
    """planar_worm: every display frame marks the gait's a points it has resting (the
    video's rings) and fills the points by their measured state as the video's frame does;
    on main the planar display carried no codes (all 0: no ring, one colour)."""
    sc = scenario.load("planar_worm", ["duration=1.0"])
    replay = viewer.replay_session(simulate(sc, "ode"), speed=1.0)
    live = viewer.live_session(sc, speed=1.0)
    display = replay.new_display()
    for t in (0.2, 0.5, 0.9):
        replay.command("seek", t)
        live.advance_to(t)
        for session in (replay, live):
            session.show(display)
            _, codes = viewer.panel_values(display.data.userdata, sc.worm.n, session.fields)
            assert np.count_nonzero(codes & draw.SCHEDULED_REST) == sc.gait.a, (t, codes)
        state = replay.pose.state(t)
        video_fills = draw.measured_rgba(np.zeros(sc.worm.n), planar_scene.along_body_velocity(
            state["x"], state["v"]))
        replay.show(display)
        _, codes = viewer.panel_values(display.data.userdata, sc.worm.n, replay.fields)
        np.testing.assert_array_equal(replay.scene.fills(codes), video_fills)


def test_panel_text_is_the_video_overlay_and_the_loads() -> None:
    values = {name: 0.0 for name in line_scene.FIELDS}
    values.update(t=12.5, slope_deg=60.0, gait_a=3.0, frequency=0.25, gain=812.0,
                  spike_force_max=81.5, actuator_force_max=70.25)
    lines = line_scene.panel_text(values).split("\n")
    assert "12.50 s" in lines[0] and "60" in lines[0]
    assert "a = 3" in lines[1] and "0.250 Hz" in lines[1] and "812 N/m" in lines[1]
    assert "81.5 N" in lines[2] and "70.2 N" in lines[2]


def test_native_without_a_display_is_one_line(monkeypatch, capsys) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli_main(["view", "example1", "--native"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--native" in err and "display" in err


@pytest.mark.parametrize("argv, key", [(["--speed", "0"], "--speed"),
                                       (["--port", "70000"], "--port"),
                                       (["--set", "ramp.slope_deg=95"], "ramp.slope_deg")])
def test_bad_options_are_one_line(argv, key, capsys) -> None:
    assert cli_main(["view", "example1", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err


def test_a_port_in_use_is_one_line(capsys) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert cli_main(["view", "example1", "--port", str(port)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert [line for line in err if line.startswith("mjworm:")] == [err[-1]]
    assert f"--port {port}" in err[-1] and "in use" in err[-1]


# --- the server, in a subprocess, and the page in a browser ---------------------------------

def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Served:
    """``mjworm view ARGS`` in a subprocess, until its URL line is printed."""

    def __init__(self, *args: str) -> None:
        self.port = _free_port()
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.process = subprocess.Popen(
            [sys.executable, "-m", "mjworm", "view", *args, "--port", str(self.port)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        self.url = ""
        lines = []
        for line in self.process.stdout:
            lines.append(line)
            found = URL_LINE.search(line)
            if found:
                self.url = found.group(1)
                break
        if not self.url:
            self.process.wait()
            raise AssertionError(f"no URL printed (exit {self.process.returncode}): "
                                 f"{''.join(lines)}{self.process.stderr.read()}")

    def interrupt(self) -> tuple[int, str]:
        """Ctrl-C; the exit code and stderr."""
        self.process.send_signal(signal.SIGINT)
        _, err = self.process.communicate(timeout=60)
        return self.process.returncode, err

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.communicate()


def _chromium() -> str:
    binary = find_chromium()
    if binary is None:
        pytest.fail(f"no Chromium found (tried $MJWORM_CHROMIUM and chromium on PATH): "
                    f"{INSTALL_HINT}", pytrace=False)
    return binary


def _near(image: np.ndarray, rgba: tuple[float, ...], tolerance: float) -> np.ndarray:
    """Pixels whose colour, scaled to the same brightness, is that of ``rgba`` (shading)."""
    pixels = image.astype(float)
    target = np.asarray(rgba[:3]) * 255.0
    scale = np.clip((pixels @ target) / (target @ target), 0.0, None)[..., None]
    lit = scale[..., 0] > 0.45
    return lit & (np.linalg.norm(pixels - scale * target, axis=-1) < tolerance)


STATUS_BAR = 48  # px at the bottom of the page: Studio's status bar (its green dot)


def worm_mask(image: np.ndarray) -> np.ndarray:
    """Where the segments are drawn: the video's resting and moving colours."""
    mask = _near(image, MOVING_RGBA, 28.0) | _near(image, RESTING_RGBA, 28.0)
    mask[-STATUS_BAR:] = False
    return mask


def segment_blobs(mask: np.ndarray, smallest: int = 40) -> np.ndarray:
    """Centres (row, column) of the 8-connected patches of ``smallest`` px or more."""
    todo = {(int(r), int(c)) for r, c in zip(*np.nonzero(mask), strict=True)}
    centres = []
    while todo:
        stack, patch = [todo.pop()], []
        while stack:
            r, c = stack.pop()
            patch.append((r, c))
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    if (r + dr, c + dc) in todo:
                        todo.remove((r + dr, c + dc))
                        stack.append((r + dr, c + dc))
        if len(patch) >= smallest:
            centres.append(np.mean(patch, axis=0))
    return np.array(centres).reshape(-1, 2)


def _two_screenshots(name: str, tmp_path) -> tuple[np.ndarray, np.ndarray, int, str]:
    """``mjworm view NAME`` in headless Chromium: screenshots 6 s after the page opened and
    3 s later (saved in tmp_path), then the server's exit code and stderr after Ctrl-C."""
    binary = _chromium()
    served = _Served(name)
    try:
        with Chromium(binary, width=1200, height=800) as browser:
            browser.open(served.url)
            time.sleep(6.0)  # the page loads the WASM client, the model, then draws
            first = browser.screenshot()
            time.sleep(3.0)
            second = browser.screenshot()
        code, err = served.interrupt()
    finally:
        served.close()
    for label, image in (("first", first), ("second", second)):
        Image.fromarray(image).save(tmp_path / f"{label}.png")
    return first, second, code, err


@pytest.mark.slow
def test_the_browser_draws_the_worm_and_it_moves(tmp_path) -> None:
    """Two screenshots 3 s apart: every segment drawn in the middle, and they have moved."""
    first, second, code, err = _two_screenshots("example1", tmp_path)
    n = scenario.load("example1").worm.n
    h, w = first.shape[:2]
    a, b = worm_mask(first), worm_mask(second)
    for mask in (a, b):
        centres = segment_blobs(mask)
        assert len(centres) == n, f"{len(centres)} segments drawn, not {n} ({tmp_path})"
        # The camera follows the worm: it lies across the middle of the picture.
        rows, cols = centres[:, 0], centres[:, 1]
        assert cols.min() < 0.45 * w < 0.55 * w < cols.max(), (cols.min(), cols.max())
        assert rows.min() < 0.6 * h and rows.max() > 0.4 * h, (rows.min(), rows.max())
    changed = np.logical_xor(a, b).sum() / np.logical_or(a, b).sum()
    print(f"worm pixels {a.sum()}, {b.sum()}; changed {changed:.3f}; {tmp_path}")
    assert changed > 0.05, f"the worm did not move between the screenshots ({tmp_path})"
    assert code == 130, err
    assert "Traceback" not in err, err


@pytest.mark.slow
def test_the_browser_draws_the_planar_chain_from_above(tmp_path) -> None:
    """The snake live: its points in the middle of the picture (the camera looks down on its
    centre of mass), and they have moved between two screenshots 3 s apart."""
    first, second, code, err = _two_screenshots("elastica_snake", tmp_path)
    h, w = first.shape[:2]
    masks = []
    for image in (first, second):
        mask = _near(image, POINT_RGBA, 28.0) | _near(image, HEAD_RGBA, 28.0)
        mask[-STATUS_BAR:] = False
        mask[:300, :360] = False  # the panel (top left)
        rows, cols = np.nonzero(mask)
        assert mask.sum() > 500, f"{mask.sum()} chain pixels ({tmp_path})"
        assert 0.35 * w < cols.mean() < 0.65 * w and 0.3 * h < rows.mean() < 0.7 * h, \
            (rows.mean(), cols.mean(), tmp_path)
        masks.append(mask)
    a, b = masks
    changed = np.logical_xor(a, b).sum() / np.logical_or(a, b).sum()
    assert changed > 0.05, f"the chain did not move between the screenshots ({tmp_path})"
    assert code == 130, err
    assert "Traceback" not in err, err


def _non_loopback_address() -> str:
    """An IPv4 address of this machine that is not loopback (the route's source address)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.255", 9))  # no packet is sent: UDP only picks a route
            address = s.getsockname()[0]
        except OSError:
            address = ""
    if not address or address.startswith("127."):
        try:
            words = subprocess.run(["hostname", "-I"], capture_output=True, text=True,
                                   check=False).stdout.split()
        except OSError:
            words = []
        address = next((x for x in words if "." in x and not x.startswith("127.")), "")
    if not address:
        pytest.fail("this machine has no non-loopback IPv4 address to test against",
                    pytrace=False)
    return address


def _answers(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=3):
            return True
    except OSError:
        return False


@pytest.mark.slow
def test_the_server_listens_on_loopback_only_by_default() -> None:
    address = _non_loopback_address()
    served = _Served("example1")
    try:
        assert _answers("127.0.0.1", served.port)
        assert not _answers(address, served.port), f"answers on {address}:{served.port}"
        code, err = served.interrupt()
        assert code == 130, err
    finally:
        served.close()


# What MuJoCo Studio's viewer thread does when it closes, made slower than the 5 s its own
# close waits for it (as on a loaded machine or with a slow browser); it leaves a file when
# it has closed the viewer (the web server, the UI) completely.
SLOW_STUDIO = """
import sys, time
from pathlib import Path
from mujoco.studio import web_viewer

delay, marker, wait = float(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
close = web_viewer.WebViewer.close

def slow_close(self):
    time.sleep(delay)
    close(self)
    marker.write_text("closed")

web_viewer.WebViewer.close = slow_close
from mjworm import cli
from mjworm.viz import viewer

if wait != "default":
    viewer.TEARDOWN_WAIT = float(wait)
sys.exit(cli.main(sys.argv[4:]))
"""


def _slow_studio(tmp_path: Path, wait: str, interrupts: int) -> tuple[int, str, bool]:
    """``mjworm view elastica_snake`` whose Studio takes 7 s to close, interrupted
    ``interrupts`` times (0.5 s apart); its exit code, stderr and whether Studio closed."""
    script = tmp_path / "slow_studio.py"
    script.write_text(SLOW_STUDIO)
    marker = tmp_path / "closed"
    process = subprocess.Popen(
        [sys.executable, str(script), "7", str(marker), wait, "view", "elastica_snake",
         "--port", str(_free_port())], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        for line in process.stdout:
            if URL_LINE.search(line):
                break
        for _ in range(interrupts):  # the first Ctrl-C, then more while Studio closes
            process.send_signal(signal.SIGINT)
            time.sleep(0.5)
        _, err = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    return process.returncode, err, marker.exists()


@pytest.mark.slow
@pytest.mark.parametrize("interrupts", [1, 6])
def test_ctrl_c_waits_for_studios_threads_to_end(tmp_path, interrupts) -> None:
    """Issue 33: ``mjworm view`` could end in a segmentation fault after "mjworm:
    interrupted": it returned once Studio's close had waited 5 s for its viewer thread, and
    the interpreter was torn down under that thread, still in Studio's C++ code. Now it
    waits until Studio's threads have ended, also when Ctrl-C comes again meanwhile (a
    KeyboardInterrupt inside Thread.join marked the running thread as ended)."""
    code, err, closed = _slow_studio(tmp_path, "default", interrupts)
    assert code == 130, err
    assert closed, f"the process ended before Studio had closed: {err}"
    assert "Traceback" not in err and "Segmentation" not in err, err


@pytest.mark.slow
def test_threads_that_outlive_the_wait_end_the_process_without_teardown(tmp_path) -> None:
    """Past viewer.TEARDOWN_WAIT (1 s here) the process ends by os._exit, saying so, not by
    tearing the interpreter down under Studio's threads."""
    code, err, closed = _slow_studio(tmp_path, "1", 1)
    assert code == 130, err
    assert not closed and "did not end within 1 s" in err and "interrupted" in err, err
    assert "Traceback" not in err and "Segmentation" not in err, err
