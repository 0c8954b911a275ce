"""What the pictures of each body show: one scene a body (``worm.body``), kept by
:data:`SCENES` and made for a scenario by :func:`of`; this registry is the one place that
names the bodies.

The one trajectory pose and renderer (:class:`mjworm.viz.video.TrajectoryPose`,
:class:`~mjworm.viz.video.TrajectoryRenderer`), the one live and replay session and display
of the viewer (:mod:`mjworm.viz.viewer`) and the figures (:mod:`mjworm.viz.plots`) ask the
scenario's scene for what differs by body; a scene has the attributes and methods of
:class:`~mjworm.viz.scenes.line.LineScene` (the line worm's, seen from the side) and
:class:`~mjworm.viz.scenes.planar.PlanarScene` (the planar chain's, seen from above):

- the video: the model drawn (``video_model``) and how a sample poses it (``replay``: the
  body's model and data, its part of a state, the joints set), the links' ``stretch`` and
  ``strain_scale``, the points' state ``codes`` (:func:`~mjworm.viz.draw.segment_codes`:
  their ``fills`` and their rings, placed by ``rings``), ``centres`` and other decorations
  (``decorate``: the spikes), the marks (``mark_offsets``, ``uphill``), the overlay
  (``overlay_text``, ``widest``, ``legend_fills``), the camera that follows the body
  (``follow_camera``, ``follower``), what a trajectory must hold (``trajectory_keys``,
  ``point_keys``, ``point_shape``, ``what``);
- the viewer: the display's model (``display_spec``, ``display_qpos``), its numbers
  (``fields``, ``live_readout``, ``replay_values``, ``panel_text``, ``panel_legend``), the
  live points' state codes (``live_codes``; the fills and rings as the video's, the rings in
  the plane of ``ring_axes``), the camera (``viewer_view``), whether the slope can change
  (``live_slope``);
- the figures' file names (``figures``).
"""

from __future__ import annotations

from mjworm.core.params import Scenario
from mjworm.viz.scenes.line import LineScene
from mjworm.viz.scenes.planar import PlanarScene

#: A body's scene.
Scene = LineScene | PlanarScene
#: The scene of each body, by ``worm.body``.
SCENES: dict[str, type[Scene]] = {"line": LineScene, "planar": PlanarScene}


def of(scenario: Scenario) -> Scene:
    """The scene of the scenario's body."""
    scene = SCENES.get(scenario.worm.body)
    if scene is None:
        raise ValueError(f"worm.body = {scenario.worm.body!r} has no scene to draw it "
                         f"(known: {', '.join(SCENES)})")
    return scene(scenario)
