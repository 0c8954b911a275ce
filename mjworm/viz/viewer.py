"""Watching a worm live: the closed loop streamed to MuJoCo Studio's web viewer (or a window).

``mjworm view SCENARIO`` runs the scenario's closed loop on the MuJoCo engine, paced at real
time times a speed, and streams it to the browser page of MuJoCo Studio's web viewer
(``mujoco.studio.launch_web``, MuJoCo 4.1): the simulation runs here, in Python; the page
(WebAssembly, WebGL) draws the scene from the model and the state it receives over one HTTP
port. ``mjworm view RUN_DIR`` replays a finished run from its ``trajectory.npz``.

The pieces, one for every body (what differs by body comes from its scene,
:mod:`mjworm.viz.scenes`):

- :class:`LiveSession` owns a :class:`~mjworm.core.loop.ClosedLoop` and the MuJoCo engine of
  the scenario's body, built as ``mjworm.sim.run`` builds them
  (:func:`~mjworm.sim.run.make_physics`), and advances them with
  :meth:`~mjworm.core.loop.ClosedLoop.advance` in stretches of one display frame (the one
  step pipeline; no stepping of its own). A live slope change (where the scene allows it:
  the line worm) goes through :meth:`~mjworm.core.loop.ClosedLoop.set_slope_deg` and turns
  the ramp. The run's divergence guard (:class:`~mjworm.sim.run.DivergenceGuard`) checks it
  every ``record_dt``. The scene's readout keeps the panel's numbers (the loads; a planar
  chain's speeds over a period).
- :class:`ReplaySession` poses the model from a recorded trajectory with
  :class:`~mjworm.viz.video.TrajectoryPose`, the posing of the video.
- :class:`Display` is what is streamed: the scene's display model (the line worm's with a
  free joint on the ramp, so that a slope change turns the ramp in the browser too; the
  planar chain's model) and ``userdata`` carrying the overlay's numbers (the scene's
  ``fields``) and each point's state code (:func:`~mjworm.viz.draw.segment_codes`).
- :class:`WormPanel` (a Studio viewer plugin) draws the overlay (the scene's panel text: the
  video's overlay lines and the loads) in an ImGui panel with pause, resume, restart, the
  speed, and a slope slider (live, line worm) or a time slider (replay); it colours the
  points as the video does and makes the camera follow the body (the scene's: from the side,
  or from above). Its buttons reach the session as :class:`ViewerCommand` events.

Safety: the viewer has no authentication. It listens on 127.0.0.1 unless another host is
given (:func:`serve_web`), and then prints a warning.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import queue
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from typing import TextIO

import mujoco
import numpy as np
from mujoco.studio import launch_web, messages, plugin, viewer_handle, viewer_protocol
from mujoco.studio.dear_imgui import dear_imgui as imgui
from mujoco.studio.web import web_server

from mjworm.core.loop import ClosedLoop
from mjworm.core.params import Scenario
from mjworm.errors import SimulationDiverged, UsageError
from mjworm.sim.results import RunResult
from mjworm.sim.run import DivergenceGuard, _DeferredSignals, make_physics
from mjworm.viz import scenes
from mjworm.viz.draw import LINK_WIDTH, SCHEDULED_REST, SCHEDULED_REST_RGBA, strain_rgba
from mjworm.viz.hosts import check_host_text
from mjworm.viz.video import TrajectoryPose

DEFAULT_HOST = "127.0.0.1"
#: The first port tried; without ``--port`` the next free one up to 8099 is taken.
DEFAULT_PORT = 8080
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
FRAME_RATE = 60.0  # 1/s, display frames the session advances and streams
MAX_FRAME_TIME = 0.1  # s of wall time one frame may advance at most (no catch-up spiral)
SPEED_RANGE = (0.05, 20.0)  # the speed slider's range
SEGMENT_HALO = 1.08  # radius of the coloured segment spheres, in segment radii
PAGE_GAP = 2.0  # s of wall time without a panel frame after which the page counts as closed
#: s of wall time the viewer waits, when it stops, for the threads MuJoCo Studio started (the
#: viewer's, its web server's) to end: Studio's own close waits only 5 s for each
TEARDOWN_WAIT = 60.0
HEARTBEAT = 0.25  # s of wall time between the panel's "alive" commands
RING_RADIUS = 1.6  # radius of the scheduled-rest ring round a segment, in segment radii
RING_WIDTH = 0.12  # the ring's thickness, in segment radii
RING_PIECES = 16  # capsules that make the ring (in the plane of the ramp's side view)


@dataclasses.dataclass(frozen=True)
class ViewerCommand(messages.Event):
    """A button or slider of the panel: ``start`` (a page opened), ``pause``, ``resume``,
    ``restart``, ``slope`` (``value`` deg), ``seek`` (``value`` s) or ``speed`` (``value``)."""

    action: str
    value: float = 0.0


@dataclasses.dataclass(frozen=True)
class StatusEvent(messages.Event):
    """A line for the panel from the session (an error, the end of the run); '' clears it."""

    text: str


def display_model(scenario: Scenario) -> mujoco.MjModel:
    """The model of the scenario's body for display (its scene's), with the ``userdata``
    of the overlay's numbers (the scene's :attr:`~mjworm.viz.scenes.Scene.fields`) and one
    state code a point."""
    scene = scenes.of(scenario)
    spec = scene.display_spec()
    spec.modelname += "_view"
    spec.nuserdata = len(scene.fields) + scenario.worm.n
    return spec.compile()


class Display:
    """The streamed model and data: :meth:`show` copies a pose and the overlay."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.fields = scenes.of(scenario).fields
        self.model = display_model(scenario)
        self.data = mujoco.MjData(self.model)
        self.n = scenario.worm.n
        mujoco.mj_forward(self.model, self.data)

    def show(self, qpos: np.ndarray, values: Mapping[str, float], codes: np.ndarray) -> None:
        """Pose the display at joint coordinates ``qpos`` (the scene's
        :meth:`~mjworm.viz.scenes.Scene.display_qpos`); store the overlay numbers and the
        points' state codes (:func:`~mjworm.viz.draw.segment_codes`)."""
        d, fields = self.data, self.fields
        d.qpos[:] = qpos
        d.qvel[:] = 0.0
        d.time = float(values["t"])
        d.userdata[:len(fields)] = [float(values[name]) for name in fields]
        d.userdata[len(fields):] = np.asarray(codes, dtype=float)
        mujoco.mj_forward(self.model, d)


def panel_values(userdata: np.ndarray, n: int, fields: tuple[str, ...]
                 ) -> tuple[dict[str, float], np.ndarray]:
    """The overlay numbers (``fields``: the scene's) and the points' state codes (N,) back
    from a display's ``userdata``."""
    values = {name: float(userdata[i]) for i, name in enumerate(fields)}
    return values, np.rint(userdata[len(fields):len(fields) + n]).astype(int)


class Session:
    """What the viewers drive: a time that runs at ``speed`` unless paused, and commands."""

    kind = ""
    scenario: Scenario
    t_end: float

    def __init__(self, scenario: Scenario, speed: float) -> None:
        self.scenario = scenario
        #: What differs by body (:mod:`mjworm.viz.scenes`).
        self.scene = scenes.of(scenario)
        self.fields = self.scene.fields  # the numbers of values(), as the display holds them
        self.speed = float(speed)
        self.paused = False
        self.finished = False
        self.waiting = False  # until a browser page opens (``start``)
        self.started = False  # whether a page has started the run before
        self.status = ""  # a line for the panel (an error, the end of the run)
        #: s of wall time without a sign of the page (``alive``) after which the run waits
        #: for a new page, which restarts it; None: no page to wait for (the native window).
        self.page_timeout: float | None = None
        self._page_seen = 0.0

    @property
    def t(self) -> float:
        """s, the simulated time shown."""
        raise NotImplementedError

    def tick(self, wall_dt: float) -> None:
        """Advance by ``wall_dt`` s of wall time times the speed (nothing when paused, or
        while no page shows the run)."""
        if self.page_timeout is not None and not self.waiting and \
                time.monotonic() - self._page_seen > self.page_timeout:
            self.waiting = True  # the page was closed: keep the run for the next page
            self.status = "the page was closed: a new page starts the run again"
        if not (self.paused or self.finished or self.waiting):
            self.advance_to(self.t + min(wall_dt, MAX_FRAME_TIME) * self.speed)

    def advance_to(self, t: float) -> None:
        """Bring the shown time to ``t`` (s)."""
        raise NotImplementedError

    def restart(self) -> None:
        """Back to t = 0, running."""
        raise NotImplementedError

    def command(self, action: str, value: float = 0.0) -> None:
        """Apply a :class:`ViewerCommand`."""
        if action == "start":  # a page opened: the run starts (again, after an earlier page)
            if self.started:
                self.restart()
            self.started = True
            self.waiting = False
            self._page_seen = time.monotonic()
        elif action == "alive":
            self._page_seen = time.monotonic()
        elif action == "pause":
            self.paused = True
        elif action == "resume":
            if self.finished:
                self.restart()
            self.paused = False
        elif action == "restart":
            self.restart()
        elif action == "speed" and math.isfinite(value) and value > 0:
            self.speed = float(value)
        elif action == "slope":
            self.set_slope(value)
        elif action == "seek":
            self.seek(value)

    def set_slope(self, slope_deg: float) -> None:
        """Put the worm on another slope (live only)."""

    def seek(self, t: float) -> None:
        """Jump to time ``t`` (replay only)."""

    def values(self) -> dict[str, float]:
        """The overlay numbers (the scene's :attr:`~mjworm.viz.scenes.Scene.fields`)."""
        return {"t": self.t, **self.body_values(), "paused": float(self.paused),
                "speed": self.speed, "t_end": self.t_end, "finished": float(self.finished)}

    def body_values(self) -> dict[str, float]:
        """The body's part of :meth:`values`."""
        raise NotImplementedError

    def show(self, display: Display) -> None:
        """Pose ``display`` at the current state."""
        raise NotImplementedError

    def slope_range(self) -> tuple[float, float]:
        """deg, the range of the slope slider."""
        return 1.0, 85.0

    def new_display(self) -> Display:
        """The display this session poses."""
        return Display(self.scenario)

    def text(self, values: Mapping[str, float]) -> str:
        """The panel's numbers for ``values`` (the scene's)."""
        return self.scene.panel_text(values)


class LiveSession(Session):
    """The scenario's closed loop on the MuJoCo engine of its body, advanced by the display's
    clock in stretches of one display frame (the steps of ``mjworm.sim.run.simulate``)."""

    kind = "live"

    def __init__(self, scenario: Scenario, speed: float = 1.0) -> None:
        super().__init__(scenario, speed)
        self.dt = scenario.integration.dt
        self.steps = int(math.ceil(scenario.duration / self.dt - 1e-9))
        self.t_end = self.steps * self.dt
        self.check_every = scenario.integration.record_every
        self.restart()

    @property
    def t(self) -> float:
        return self.step * self.dt

    def restart(self) -> None:
        """A fresh loop, engine and guard at t = 0, as ``mjworm.sim.run.simulate`` builds
        them (the MuJoCo engine of the scenario's body), and the scene's readout of them."""
        self.loop = ClosedLoop(self.scenario)
        self.physics = make_physics(self.scenario, "mujoco", self.loop.initial_positions())
        self.guard = DivergenceGuard(self.scenario)
        self.maxima = self.loop.new_maxima()
        self.readout = self.scene.live_readout(self.loop, self.physics)
        self.step = 0
        self.paused = self.finished = False
        self.status = ""

    def advance_to(self, t: float) -> None:
        """Run the closed loop up to time ``t`` (at most to the scenario's duration), the
        guard checking every ``record_dt``; a divergence stops it (the status says so). The
        maxima cover the steps of this call."""
        stop = min(self.steps, int(math.floor(t / self.dt + 1e-9)))
        loop, physics = self.loop, self.physics
        self.maxima = loop.new_maxima()
        try:
            with np.errstate(all="ignore"):  # a divergence is reported by the guard
                while self.step < stop:
                    self.step, _ = loop.advance(physics, self.step, stop, self.maxima,
                                                record_every=self.check_every)
                    if self.step % self.check_every == 0 or self.step == stop:
                        self.guard.check(self.t, physics, loop)
        except SimulationDiverged as exc:
            self.paused = self.finished = True
            self.status = f"diverged: {exc}"
            return
        self.readout.update(self.t, self.maxima, physics)
        if self.step >= self.steps:
            self.finished = True
            self.status = (f"the run has ended at t = {self.t:g} s (its duration): "
                           "press Restart (or Resume) to run it again")

    def set_slope(self, slope_deg: float) -> None:
        """Put the worm on ``slope_deg`` now: the loop's slope and the engine's ramp (where
        the body's scene lets the slope change)."""
        if not self.scene.live_slope:
            return
        lo, hi = self.slope_range()
        slope = min(max(float(slope_deg), lo), hi)
        if self.loop.set_slope_deg(0, slope, self.t, self.physics.x):
            self.physics.set_slope(self.loop.slope_rad)

    def slope_range(self) -> tuple[float, float]:
        # f_max (eq. 12) needs an uphill slope: with the gait transition stay above 0.
        return (1.0, 85.0) if self.loop.transitions is not None else (-45.0, 85.0)

    def body_values(self) -> dict[str, float]:
        return self.readout.values()

    def show(self, display: Display) -> None:
        physics = self.physics
        display.show(self.scene.display_qpos(physics.model, physics.data, physics.x[0]),
                     self.values(), self.scene.live_codes(self.loop, physics))


class ReplaySession(Session):
    """A finished run replayed from its trajectory, posed as the video poses it
    (:class:`~mjworm.viz.video.TrajectoryPose`)."""

    kind = "replay"

    def __init__(self, result: RunResult, speed: float = 1.0) -> None:
        super().__init__(result.scenario, speed)
        self.result = result
        self.pose = TrajectoryPose(result.scenario, result.trajectory)
        self.t_start = float(self.pose.t[0])
        self.t_end = float(self.pose.t[-1])
        self._t = self.t_start

    @property
    def t(self) -> float:
        return self._t

    def advance_to(self, t: float) -> None:
        self._t = min(max(t, self.t_start), self.t_end)
        self.finished = self._t >= self.t_end
        self.status = (f"the recording has ended at t = {self.t_end:g} s: press Restart, or "
                       "drag the time") if self.finished else ""

    def restart(self) -> None:
        self.paused = False
        self.advance_to(self.t_start)

    def seek(self, t: float) -> None:
        if math.isfinite(t):
            self.advance_to(t)

    def body_values(self) -> dict[str, float]:
        return self.scene.replay_values(self.pose.state(self._t), self.pose.trajectory)

    def show(self, display: Display) -> None:
        pose, state = self.pose, self.pose.pose(self._t)
        display.show(self.scene.display_qpos(pose.model, pose.data, state["x"]),
                     self.values(), self.scene.codes(state))


def live_session(scenario: Scenario, speed: float = 1.0) -> LiveSession:
    """The live session of the scenario (:class:`LiveSession`)."""
    return LiveSession(scenario, speed=speed)


def replay_session(result: RunResult, speed: float = 1.0) -> ReplaySession:
    """The replay of a run folder (:class:`ReplaySession`)."""
    return ReplaySession(result, speed=speed)


def follow(camera: mujoco.MjvCamera, model: mujoco.MjModel, scene: scenes.Scene) -> None:
    """Make ``camera`` track the body as its scene views it (from the side, or from above)."""
    body, elevation, distance = scene.viewer_view()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = model.body(body).id
    camera.azimuth = 90.0
    camera.elevation = elevation
    camera.distance = distance


class WormPanel(plugin.ViewerPlugin):
    """The viewer side: the overlay panel and its controls, segment colours, the camera."""

    def __init__(self, session: Session, label: str) -> None:
        self.scenario = session.scenario
        self.kind = session.kind
        self.scene = session.scene
        self.fields = session.fields
        self.text = session.text
        self.label = label
        self.n = session.scenario.worm.n
        self.slope_lo, self.slope_hi = session.slope_range()
        self.t_start = getattr(session, "t_start", 0.0)
        self.status = ""
        self.ready = threading.Event()  # set once the viewer listens
        self.address: tuple[str, int] | None = None
        self._slope: float | None = None  # the slider's value while it is dragged
        self._time: float | None = None
        self._radius = 0.0
        self._segments: np.ndarray | None = None
        self._last_gui: float | None = None  # wall time of the panel's last frame
        self._last_alive = 0.0

    @messages.handler
    def on_viewer_init(self, event: viewer_protocol.ViewerInitEvent) -> None:
        viewer = event.viewer
        self.address = (str(getattr(viewer, "host", "")), int(getattr(viewer, "port", 0)))
        self.ready.set()

    @messages.handler
    def on_model(self, event: messages.PostModelEvent) -> None:
        m = event.model
        if m.nuserdata < len(self.fields) + self.n:  # not the worm (the viewer's empty model)
            self._segments = None
            return
        self._segments = np.array([m.body(self.scene.point_body.format(i)).id
                                   for i in range(self.n)])
        self._radius = float(m.geom_size[m.geom("body_0").id, 0])
        self._epsilon = self.scenario.gait.epsilon
        follow(self.viewer.camera, m, self.scene)

    @messages.handler
    def on_status(self, event: StatusEvent) -> None:
        self.status = event.text

    def _send(self, action: str, value: float = 0.0) -> None:
        self.viewer.send_to_sim(ViewerCommand(action=action, value=float(value)))

    @messages.handler
    def on_gui(self, event: messages.BuildGuiEvent) -> None:
        if self._segments is None:
            return
        values, _ = panel_values(self.viewer.data.userdata, self.n, self.fields)
        now = time.monotonic()
        if self._last_gui is None or now - self._last_gui > PAGE_GAP:
            self._send("start")  # a page draws the panel: the run starts (again) now
            self._last_alive = now
        elif now - self._last_alive >= HEARTBEAT:
            self._send("alive")
            self._last_alive = now
        self._last_gui = now
        imgui.SetNextWindowPos(imgui.Vec2(10.0, 10.0), imgui.Cond.FirstUseEver)
        imgui.Begin("mjworm", None, imgui.WindowFlags.AlwaysAutoResize)
        imgui.Text(self.label)
        imgui.Separator()
        for line in self.text(values).split("\n"):
            imgui.Text(line)
        if self.status:
            imgui.TextColored(imgui.Vec4(1.0, 0.75, 0.3, 1.0), self.status)
        imgui.Separator()
        paused = values["paused"] > 0.5 or values["finished"] > 0.5
        if imgui.Button("Resume" if paused else "Pause"):
            self._send("resume" if paused else "pause")
        imgui.SameLine()
        if imgui.Button("Restart"):
            self._send("restart")
        if self.kind == "live" and self.scene.live_slope:
            shown = values["slope_deg"] if self._slope is None else self._slope
            _, value = imgui.SliderFloat("slope [deg]", shown, self.slope_lo, self.slope_hi,
                                         "%.1f")
            self._slope = value if imgui.IsItemActive() else None
            if imgui.IsItemDeactivatedAfterEdit():
                self._send("slope", value)
        elif self.kind != "live":
            shown = values["t"] if self._time is None else self._time
            changed, value = imgui.SliderFloat("time [s]", shown, self.t_start,
                                               values["t_end"], "%.2f")
            self._time = value if imgui.IsItemActive() else None
            if changed:
                self._send("seek", value)
        changed, speed = imgui.SliderFloat("speed", values["speed"], *SPEED_RANGE, "%.2fx",
                                           imgui.SliderFlags.Logarithmic)
        if changed:
            self._send("speed", speed)
        for line in self.scene.panel_legend:
            imgui.TextDisabled(line)
        imgui.TextDisabled("links: blue compressed, grey at l0, red stretched")
        imgui.End()

    @messages.handler
    def on_state(self, snapshot: messages.StateSnapshot) -> None:
        # After the viewer's own handler (a higher priority) has set and forwarded the state.
        if self._segments is not None:
            self._colour_segments(panel_values(self.viewer.data.userdata, self.n,
                                               self.fields)[1])

    def _colour_segments(self, codes: np.ndarray) -> None:
        """Coloured spheres over the points (the scene's colours: the measured state, or
        the head darker), a ring round those the gait has resting (in the scene's plane) and
        the links in their strain colours (thinner where stretched), as the video draws them."""
        viewer, geoms = self.viewer, []
        r = self._radius
        size = np.full(3, SEGMENT_HALO * r)
        centres = viewer.data.xpos[self._segments]
        for centre, rgba in zip(centres, self.scene.fills(codes), strict=True):
            geom = mujoco.MjvGeom()
            mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_SPHERE, size, centre,
                                np.eye(3).ravel(), np.asarray(rgba, dtype=np.float32))
            geoms.append(geom)
        stretch = np.linalg.norm(centres[:-1] - centres[1:], axis=1) / \
            self.scenario.worm.rest_length
        colours = strain_rgba(stretch, self._epsilon).astype(np.float32)
        for j, length in enumerate(stretch):
            geoms.append(_capsule(LINK_WIDTH * r * 1.1 / math.sqrt(max(float(length), 0.2)),
                                  centres[j], centres[j + 1], colours[j]))
        ringed = np.flatnonzero(codes & SCHEDULED_REST)
        if len(ringed):
            first, second = self.scene.ring_axes(viewer.model, viewer.data)
            angles = np.linspace(0.0, 2.0 * math.pi, RING_PIECES + 1)
            circle = RING_RADIUS * r * (np.cos(angles)[:, None] * first
                                        + np.sin(angles)[:, None] * second)
        rgba = np.asarray(SCHEDULED_REST_RGBA, dtype=np.float32)
        for i in ringed:
            points = centres[i] + circle
            geoms += [_capsule(RING_WIDTH * r, points[k], points[k + 1], rgba)
                      for k in range(RING_PIECES)]
        viewer.extra_geoms[:] = geoms


def _capsule(width: float, start: np.ndarray, end: np.ndarray,
             rgba: np.ndarray) -> mujoco.MjvGeom:
    """A capsule of radius ``width`` from ``start`` to ``end`` (m) for the viewer's scene."""
    geom = mujoco.MjvGeom()
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                        np.eye(3).ravel(), rgba)
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, width, start, end)
    return geom


class _Commands(plugin.SimPlugin):
    """The sim side: the panel's commands, applied to the session between frames."""

    def __init__(self, session: Session) -> None:
        self.session = session

    @messages.handler
    def on_command(self, event: ViewerCommand) -> bool:
        self.session.command(event.action, event.value)
        return True


def is_loopback(host: str) -> bool:
    """True for 127.0.0.1, ::1 and localhost (and the rest of 127.0.0.0/8)."""
    return host in LOOPBACK_HOSTS or host.startswith("127.")


def url_of(host: str, port: int) -> str:
    """The address to open in a browser."""
    if host in ("0.0.0.0", "::", ""):
        host = "127.0.0.1"
    return f"http://[{host}]:{port}/" if ":" in host else f"http://{host}:{port}/"


#: Threads a viewer started that were still running when it gave up waiting for them.
_lingering: list[threading.Thread] = []


def lingering_threads() -> list[threading.Thread]:
    """The threads a stopped viewer (:func:`serve_web`, :func:`show_native`) started that
    are still running after :data:`TEARDOWN_WAIT`: the interpreter must not be torn down
    under them (``mjworm view`` then ends with ``os._exit``)."""
    _lingering[:] = [thread for thread in _lingering if thread.is_alive()]
    return list(_lingering)


@contextlib.contextmanager
def _closed(handle: viewer_handle.ViewerHandle) -> Iterator[None]:
    """``with handle:``, with Ctrl-C and SIGTERM held back while the handle closes (Studio
    tells its viewer thread to stop and waits for it): a KeyboardInterrupt inside CPython
    3.11's ``Thread.join`` marks the running thread as ended, so the wait of
    :func:`_threads_end` would pass it by. A signal held is delivered after the close,
    unless an exception (the first Ctrl-C) is on its way already."""
    try:
        yield
    finally:
        with _DeferredSignals() as held:
            handle.__exit__(*sys.exc_info())
        if sys.exc_info()[1] is None:
            held.deliver()


@contextlib.contextmanager
def _threads_end() -> Iterator[None]:
    """Every thread started inside the block has ended when it exits, however it exits:
    MuJoCo Studio's viewer and web-server threads are daemons that its close waits for only
    5 s each, so under load (or a slow browser) a Ctrl-C let the process tear the
    interpreter down while they were still in Studio's C++ code, which could crash it
    (a segmentation fault in libpython after "mjworm: interrupted"). A Ctrl-C or SIGTERM
    during the wait is held back (see :func:`_closed`) and delivered once the threads have
    ended; threads still running after :data:`TEARDOWN_WAIT` s are kept in
    :func:`lingering_threads`."""
    before = set(threading.enumerate())
    try:
        yield
    finally:
        with _DeferredSignals() as held:
            deadline = time.monotonic() + TEARDOWN_WAIT
            started = [t for t in threading.enumerate() if t not in before]
            for thread in started:
                thread.join(max(0.0, deadline - time.monotonic()))
            _lingering.extend(t for t in started if t.is_alive())
        if sys.exc_info()[1] is None:
            held.deliver()


def serve_web(session: Session, *, host: str = DEFAULT_HOST, port: int | None = None,
              label: str = "", out: TextIO = sys.stdout,
              on_ready: Callable[[str], None] | None = None,
              run_for: float | None = None) -> None:
    """Serve ``session`` to the web viewer until Ctrl-C (KeyboardInterrupt) or ``run_for`` s.

    Listens on ``host`` (127.0.0.1 by default: this machine only; an empty or blank host is
    a ParameterError, every network needs 0.0.0.0 or ``::``). ``port`` None takes the
    first free one of 8080-8099; a given port that is in use is a :class:`UsageError`. Prints
    the URL to ``out`` (and calls ``on_ready(url)``) once the page is served. Returns (or
    raises) only once MuJoCo Studio's threads have ended (:func:`_threads_end`).
    """
    check_host_text(host)
    with _threads_end():
        _serve_web(session, host=host, port=port, label=label, out=out, on_ready=on_ready,
                   run_for=run_for)


def _serve_web(session: Session, *, host: str, port: int | None, label: str, out: TextIO,
               on_ready: Callable[[str], None] | None, run_for: float | None) -> None:
    """:func:`serve_web` without its checks and its wait for Studio's threads."""
    label = label or session.scenario.name
    panel = WormPanel(session, label)
    if not is_loopback(host):
        print(f"mjworm view: warning: listening on {host}: the viewer has no authentication, "
              "anyone who can reach this port can watch and control it", file=sys.stderr)
    config = viewer_protocol.ViewerConfig(title=f"mjworm: {label}", gfx="web",
                                          http_port=int(port or 0), private=is_loopback(host))
    display = session.new_display()
    session.waiting = True
    session.page_timeout = PAGE_GAP
    with _bind_errors(port):
        with _bound_to(None if host in ("127.0.0.1", "0.0.0.0", "::") else host):
            with _quiet_banner() as banner:  # mjworm prints its own one line with the URL
                handle = launch_web.launch(config, plugins=[panel, _Commands(session)])
                try:  # the viewer starts (and would print its banner) in its own thread
                    while not panel.ready.wait(0.05):
                        if not handle.is_running():
                            break
                    if handle.is_running():
                        banner.wait()
                except BaseException:
                    with _DeferredSignals():  # see _closed
                        handle.close()
                    raise
        with _closed(handle):
            if not handle.is_running() or panel.address is None:
                return
            shown = "127.0.0.1" if is_loopback(host) else host
            url = url_of(shown, panel.address[1])
            print(f"mjworm view: open {url} ({label}; the run starts when the page opens, "
                  "a new page starts it again; Ctrl-C to stop)", file=out, flush=True)
            if on_ready is not None:
                on_ready(url)
            _run_frames(session, display, handle.sync, handle.send_to_viewer,
                        handle.is_running, run_for)


def _run_frames(session: Session, display: Display, sync: Callable, send: Callable,
                running: Callable[[], bool], run_for: float | None) -> None:
    """The frame loop: advance the session by the wall clock, pose, stream, wait."""
    period = 1.0 / FRAME_RATE
    start = last = time.perf_counter()
    status = None
    while running():
        now = time.perf_counter()
        if run_for is not None and now - start >= run_for:
            return
        session.tick(now - last)
        last = now
        session.show(display)
        sync(display.model, display.data)
        if session.status != status:
            status = session.status
            send(StatusEvent(text=status))
            if status.startswith("diverged"):
                print(f"mjworm view: {status}", file=sys.stderr, flush=True)
        time.sleep(max(0.0, period - (time.perf_counter() - now)))


class _quiet_banner:
    """While open, MuJoCo Studio's web viewer prints no banner of its own (a box with
    ``localhost`` in terminal escape codes); :func:`serve_web` prints the URL instead.
    :meth:`wait` waits until the viewer thread has passed the banner."""

    def __init__(self) -> None:
        self.passed = threading.Event()

    def __enter__(self) -> _quiet_banner:
        from mujoco.studio import web_viewer  # noqa: PLC0415 -- the module that prints it

        self._module = web_viewer
        self._original = getattr(web_viewer, "_print_url_banner", None)
        if self._original is None:
            self.passed.set()
        else:
            web_viewer._print_url_banner = lambda *args, **kwargs: self.passed.set()
        return self

    def wait(self, timeout: float = 10.0) -> None:
        """Until the banner would have been printed (at most ``timeout`` s)."""
        self.passed.wait(timeout)

    def __exit__(self, *exc) -> None:
        if self._original is not None:
            self._module._print_url_banner = self._original


class _bound_to:
    """While open, the web viewer binds ``host`` (Studio binds only loopback or all)."""

    def __init__(self, host: str | None) -> None:
        self.host = host
        self._original = web_server.bind_public_socket

    def __enter__(self) -> None:
        if self.host is None:
            return
        original, host = self._original, self.host

        def bind(_host: str, port: int = 0):
            return original(host, port)

        web_server.bind_public_socket = bind

    def __exit__(self, *exc) -> None:
        web_server.bind_public_socket = self._original


class _bind_errors:
    """Turns the viewer's failure to listen (a port in use) into a one-line UsageError."""

    def __init__(self, port: int | None) -> None:
        self.port = port

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind, exc, tb) -> bool:
        if isinstance(exc, RuntimeError) and "in use" in str(exc):
            where = f"--port {self.port}" if self.port else "--port"
            raise UsageError(f"{where}: {str(exc).split('?')[0]}? use another --port, or "
                             "leave it out to take the next free one") from None
        if isinstance(exc, OSError) and exc.errno is not None:
            raise UsageError(f"--host/--port: cannot listen ({exc.strerror or exc})") from None
        return False


def has_display() -> bool:
    """True where a window can open (an X11 or Wayland display on Linux)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


#: Keys of the native window: space pauses/resumes, Backspace restarts, Page Up/Down change
#: the slope by 5 deg (live) or jump 5 s (replay).
_KEY_SPACE, _KEY_BACKSPACE, _KEY_PAGE_UP, _KEY_PAGE_DOWN = 32, 259, 266, 267


def show_native(session: Session, *, label: str = "") -> None:
    """The session in MuJoCo's native viewer window (``mujoco.viewer.launch_passive``)."""
    if not has_display():
        raise UsageError("--native: no display here (DISPLAY and WAYLAND_DISPLAY are unset); "
                         "leave out --native to use the web viewer")
    import mujoco.viewer  # noqa: PLC0415 -- needs a display (GLFW); optional

    label = label or session.scenario.name
    display = session.new_display()
    keys: queue.Queue[tuple[str, float]] = queue.Queue()

    def on_key(key: int) -> None:
        values = session.values()
        step = 5.0
        if key == _KEY_SPACE:
            keys.put(("resume" if values["paused"] or values["finished"] else "pause", 0.0))
        elif key == _KEY_BACKSPACE:
            keys.put(("restart", 0.0))
        elif key in (_KEY_PAGE_UP, _KEY_PAGE_DOWN):
            sign = 1.0 if key == _KEY_PAGE_UP else -1.0
            if session.kind == "live":
                keys.put(("slope", values["slope_deg"] + sign * step))
            else:
                keys.put(("seek", values["t"] + sign * step))

    session.show(display)
    with _threads_end(), mujoco.viewer.launch_passive(
            display.model, display.data, key_callback=on_key, show_left_ui=False) as window:
        follow(window.cam, display.model, session.scene)
        period = 1.0 / FRAME_RATE
        last = time.perf_counter()
        while window.is_running():
            now = time.perf_counter()
            while not keys.empty():
                session.command(*keys.get())
            session.tick(now - last)
            last = now
            with window.lock():
                session.show(display)
                text = session.text(session.values())
                if session.status:
                    text += f"\n{session.status}"
                window.set_texts((mujoco.mjtFontScale.mjFONTSCALE_150,
                                  mujoco.mjtGridPos.mjGRID_TOPLEFT, label, text))
            window.sync()
            time.sleep(max(0.0, period - (time.perf_counter() - now)))
