"""What the pictures of each body show: one scene a body (``worm.body``), kept by
:data:`SCENES` and found by :func:`of`.

The one trajectory pose and renderer (:class:`mjworm.viz.video.TrajectoryPose`,
:class:`~mjworm.viz.video.TrajectoryRenderer`), the one live and replay session and display of
the viewer (:mod:`mjworm.viz.viewer`) and the figures (:mod:`mjworm.viz.plots`) ask the
scenario's scene for what differs by body (:class:`Scene`): the model drawn and how a
recorded sample poses it, the colours and decorations, the overlay and panel text and legend,
the camera that follows the body, the figures. :mod:`.line` is the line worm's scene,
:mod:`.planar` the planar chain's; this registry is the one place that names the bodies.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import mujoco
import numpy as np

from mjworm.core.params import Scenario
from mjworm.viz.scenes.line import LineScene
from mjworm.viz.scenes.planar import PlanarScene


class Scene(Protocol):
    """A body's scene, made for one scenario (the methods' full descriptions: the line
    worm's :class:`~mjworm.viz.scenes.line.LineScene`)."""

    scenario: Scenario
    figures: tuple[str, ...]  # the figures' file names (mjworm.viz.plots draws them)
    follow_camera: str  # the video's default camera, which follows the body
    point_body: str  # the name of point i's body in the models, "{}" for i
    trajectory_keys: tuple[str, ...]  # the fields a video needs
    point_keys: tuple[str, ...]  # the fields of one value a point, shape (C, *point_shape)
    point_shape: tuple[int, ...]
    what: str  # what one trajectory holds ("one worm"), for errors
    widest: tuple[Mapping, ...]  # the states whose overlay text is the widest
    fields: tuple[str, ...]  # the viewer's numbers, as the display's userdata holds them
    live_slope: bool  # whether the live viewer can change the slope
    panel_legend: tuple[str, ...]  # the viewer panel's lines about the colours

    def video_model(self) -> mujoco.MjModel: ...
    def replay(self, trajectory: Mapping[str, np.ndarray]): ...
    def strain_scale(self, trajectory: Mapping[str, np.ndarray]) -> float: ...
    def stretch(self, x: np.ndarray) -> np.ndarray: ...
    def fills(self, state: Mapping) -> np.ndarray: ...
    def centres(self, state: Mapping, data: mujoco.MjData, bodies: np.ndarray
                ) -> np.ndarray: ...
    def decorate(self, scene: mujoco.MjvScene, model: mujoco.MjModel, data: mujoco.MjData,
                 state: Mapping, centres: np.ndarray, radius: float) -> None: ...
    def mark_offsets(self, centres: np.ndarray, model: mujoco.MjModel, data: mujoco.MjData,
                     radius: float) -> np.ndarray: ...
    def uphill(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray | None: ...
    def legend(self, strain_scale: float) -> tuple: ...
    def overlay_text(self, state: Mapping) -> str: ...
    def follower(self, model: mujoco.MjModel, options, trajectory: Mapping[str, np.ndarray],
                 radius: float): ...
    def display_spec(self) -> mujoco.MjSpec: ...
    def display_qpos(self, model: mujoco.MjModel, data: mujoco.MjData,
                     x: np.ndarray) -> np.ndarray: ...
    def live_readout(self, loop, physics): ...
    def replay_values(self, state: Mapping, trajectory: Mapping[str, np.ndarray]
                      ) -> dict: ...
    def codes(self, state: Mapping) -> np.ndarray: ...
    def live_codes(self, loop, physics) -> np.ndarray: ...
    def panel_text(self, values: Mapping[str, float]) -> str: ...
    def viewer_camera(self, model: mujoco.MjModel, camera: mujoco.MjvCamera) -> None: ...
    def sphere_rgba(self, codes: np.ndarray) -> np.ndarray: ...
    def ring_axes(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple: ...


#: The scene of each body, by ``worm.body``.
SCENES: dict[str, type[Scene]] = {"line": LineScene, "planar": PlanarScene}


def of(scenario: Scenario) -> Scene:
    """The scene of the scenario's body."""
    scene = SCENES.get(scenario.worm.body)
    if scene is None:
        raise ValueError(f"worm.body = {scenario.worm.body!r} has no scene to draw it "
                         f"(known: {', '.join(SCENES)})")
    return scene(scenario)
