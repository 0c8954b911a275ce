"""What every body's pictures share: the colours (the measured state of a point, the strain
of a link, the gait's scheduled rest), the decorations added to a MuJoCo scene (rings), the
overlay drawn on a frame with Pillow (text panel, legend, point numbers, uphill arrow, scale
bar) and the projection of world points into a frame.

- each point's fill is what it **does** (the measured state): green when **resting** (on
  the line worm: spike force > 0 or v ~ 0, with a spike drawn into the ramp), orange when
  **moving forward**, purple when **sliding back** (on a friction ground: a velocity below
  ``-1 mm/s``); a planar chain without a rest-move gait: the head darker;
- a white **ring** round a point marks what the **gait asks**: the point is scheduled to rest
  in the running interval, so a ring round an orange or purple fill is a point that should
  rest and does not;
- links coloured by strain ``l/l0``: blue compressed, grey at rest length, red stretched (full
  colour at ``l/l0 = 1 -+ epsilon``), and thicker when compressed;
- the overlay: time, slope, gait, frequency, gain; the point numbers, an uphill arrow and a
  scale bar; a colour legend.

The body's scene (:mod:`mjworm.viz.scenes`) chooses among them; the renderer
(:mod:`mjworm.viz.video`) and the live viewer (:mod:`mjworm.viz.viewer`) draw with them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont

RESTING_RGBA = (0.20, 0.72, 0.33, 1.0)  # segment held by its spike
MOVING_RGBA = (0.98, 0.60, 0.12, 1.0)  # segment sliding uphill
SLIDING_BACK_RGBA = (0.62, 0.25, 0.85, 1.0)  # segment sliding back (friction ground)
COMPRESSED_RGBA = (0.15, 0.35, 0.95, 1.0)  # link at l/l0 = 1 - epsilon or shorter
NEUTRAL_RGBA = (0.55, 0.55, 0.55, 1.0)  # link at rest length (lit, 0.8 looked white)
STRETCHED_RGBA = (0.92, 0.12, 0.12, 1.0)  # link at l/l0 = 1 + epsilon or longer
SPIKE_RGBA = (0.05, 0.25, 0.08, 1.0)  # spike of a resting segment
SCHEDULED_REST_RGBA = (0.97, 0.97, 0.97, 1.0)  # ring round a segment the gait has resting

RESTING_SPIKE_FORCE = 1e-9  # N, a spike force above this means "resting"
RESTING_VELOCITY = 1e-3  # m/s, a speed below this (1 mm/s) means "resting"
LINK_WIDTH = 0.5  # in units of the segment radius, link width at rest length
RING_RADIUS = 1.7  # in units of the segment radius: the scheduled-rest ring's outer radius
LABEL_OFFSET = 3.0  # in units of the segment radius: a point's number from its centre
#: The marks row's words where there is no uphill arrow (flat ground).
FLAT_TEXT = "flat: no uphill"
HEAD_LABEL_OFFSET = 4.0  # in units of the segment radius: the word "head" ahead of the head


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
#: The legend's fills: the measured state, and the ring of the scheduled rest.
FILL_LEGEND = ((RESTING_RGBA, "fill: resting"), (MOVING_RGBA, "fill: moving forward"),
               (SLIDING_BACK_RGBA, "fill: sliding back"),
               (SCHEDULED_REST_RGBA, "ring: gait says rest"))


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


def add_connector(scene: mujoco.MjvScene, kind: int, width: float, start: np.ndarray,
                  end: np.ndarray, rgba: np.ndarray) -> bool:
    """Add a decoration to the scene: a capsule or cylinder (``kind``) of radius ``width``
    from ``start`` to ``end`` (m); False when the scene is full."""
    if scene.ngeom >= scene.maxgeom:
        return False
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, kind, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba)
    mujoco.mjv_connector(geom, kind, width, start, end)
    geom.objtype = mujoco.mjtObj.mjOBJ_UNKNOWN  # mjv_initGeom leaves these unset
    geom.objid = -1
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    geom.segid = scene.ngeom
    scene.ngeom += 1
    return True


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
        centre = centres[i]
        if away is None:
            direction = centre - eye
            direction /= max(float(np.linalg.norm(direction)), 1e-12)
        else:
            direction = away
        if not add_connector(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, RING_RADIUS * r,
                             centre + behind * r * direction,
                             centre + (behind + 0.06) * r * direction, rgba):
            return


class Follower:
    """A camera that follows a body: free, at azimuth 90 deg (the world's x to the right of
    the picture) and ``elevation`` deg, and the tangents of half its view, vertical and
    horizontal, for frames of ``options``' size (to frame the body with). A body's scene aims
    it at every frame."""

    def __init__(self, model: mujoco.MjModel, options, radius: float,
                 elevation: float) -> None:
        self.options, self.radius = options, radius
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.azimuth, self.camera.elevation = 90.0, elevation
        self.tan_v = math.tan(math.radians(float(model.vis.global_.fovy)) / 2)
        self.tan_h = self.tan_v * options.width / options.height


class Overlay:
    """Text (top left) and colour legend (bottom right) drawn on frames with Pillow.

    The label, the legend and the panel sizes are drawn or measured once; each frame only
    draws the lines of numbers and, given :class:`FrameMarks`, the uphill arrow and the scale
    bar (on the label's row) and the point numbers on the body, and blends small patches.
    """

    RING = SCHEDULED_REST_RGBA
    WIDEST_MARKS = FLAT_TEXT  # the widest usual word of the marks row

    def __init__(self, width: int, height: int, label: str, *,
                 legend: tuple[tuple[tuple[float, ...] | None, str], ...],
                 text: Callable[[Mapping], str], widest: tuple[Mapping, ...]) -> None:
        """``text(state)`` gives the lines of numbers; ``widest`` the states whose text is
        the widest; ``legend`` the colours and their names (a colour None: a line of text)."""
        self.legend_rows = legend
        self.text = text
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
        #: px, where the marks start: on the label's row, after the label
        self.marks_left = self.pad + self._text_width([label]) + 3 * self.pad
        self.arrow = self.line  # px, the uphill arrow's length
        marks_width = (self.marks_left + self.arrow + 3 * self.pad
                       + self._text_width([self.WIDEST_MARKS]) + SCALE_BAR_PX
                       + self._text_width(["500 mm"]) - self.pad)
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
        text_w = self._text_width([text for _, text in self.legend_rows])
        panel, draw = self._panel(text_w + s + pad, len(self.legend_rows), 120)
        for k, (rgba, text) in enumerate(self.legend_rows):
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
        if marks is not None:
            image = self._draw_labels(image, marks)
        _blend(image, _premultiplied(np.asarray(panel)), 0, 0)
        if marks is not None:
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


#: A point's state code in the viewer: its measured state (:data:`MOVING`, :data:`RESTING` or
#: :data:`SLIDING_BACK`, what the fill shows) plus SCHEDULED_REST where the gait has it
#: resting (the ring).
SCHEDULED_REST = 4


def segment_codes(spike_force: np.ndarray, v: np.ndarray,
                  scheduled: np.ndarray | None) -> np.ndarray:
    """Each segment's state code (N,): resting, moving or sliding back as the video's fill,
    plus :data:`SCHEDULED_REST` where the gait has it resting (the video's ring)."""
    codes = measured_state(spike_force, v).astype(float)
    if scheduled is not None:
        codes += SCHEDULED_REST * np.asarray(scheduled, dtype=bool)
    return codes


def code_rgba(codes: np.ndarray) -> np.ndarray:
    """The fills (N, 4) of state codes (:func:`segment_codes`): their measured state."""
    return np.array([STATE_RGBA[int(code) & ~SCHEDULED_REST] for code in codes])
