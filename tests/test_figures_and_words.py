"""Every figure of every bundled task, on both bodies, shows what it draws: each line's,
collection's, patch's and image's data lie inside its axes (and a colour bar covers its
image), every text lies inside the picture, and the words follow the ground (spike force
and F_Z,max on spikes, holding force and the static limits on friction), in the figures and
in the console summary of ``mjworm run``, which prints no controller line for an open-loop
body.

The checks read matplotlib's own Figure objects (:func:`mjworm.viz.plots.draw_figures`), not
the code that set the limits: they would catch a limit set on one panel of shared axes
before the others had their data (the spike forces once showed 0-105 N for data up to
135 N)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from matplotlib.collections import Collection
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.text import Text

from mjworm.cli.run import format_summary
from mjworm.sim import BACKENDS
from mjworm.sim import run as runner
from mjworm.sim.scenario import list_tasks, load
from mjworm.viz import plots
from tests.test_docs import agrees

#: s, simulated of each line task: a few periods of every gait (the figures' shape, not the
#: run's); the planar tasks run in full (about a second each), so that their speeds are there.
DURATION = 3.0
#: The backend named in the titles: the longest name, for the widest title.
LONGEST_BACKEND = max(BACKENDS, key=len)
#: Relative slack on a limit: matplotlib's own rounding of the limits it was given.
SLACK = 1e-9


def _simulate(name: str, overrides: list[str]) -> runner.RunResult:
    result = runner.simulate(load(name, overrides), "ode")
    assert result.error is None, result.error
    return result


@pytest.fixture(scope="module")
def task_runs() -> dict[str, runner.RunResult]:
    """Every bundled task on the ODE engine: a line task for DURATION s, a planar one in full."""
    return {name: _simulate(name, [] if load(name).worm.body == "planar" else
                            [f"duration={DURATION}"]) for name in list_tasks()}


def draw(result: runner.RunResult) -> dict[str, Figure]:
    """The run's figures, titled as if run on the backend with the longest name."""
    return plots.draw_figures(result.trajectory, {**result.summary, "backend": LONGEST_BACKEND},
                              result.scenario)


@pytest.fixture(scope="module")
def overloaded() -> runner.RunResult:
    """Example 3 turned to 75 degrees at once: its spike forces pass F_Z,max (117.7 N at
    8.2 s) as they do after the slope change to 60 degrees of the full run (135 N)."""
    result = _simulate("example3", ["duration=10.0",
                                    "ramp.changes=[{at_mean_distance=0.3, slope_deg=75.0}]"])
    limit = result.scenario.transition.spike_force_max
    assert result.summary["max_spike_force"] > 1.1 * limit  # the case this run is for
    return result


def _inside(values: np.ndarray, limits: tuple[float, float]) -> np.ndarray:
    """The finite values outside ``limits`` (either order)."""
    values = np.asarray(values, dtype=float).ravel()
    values = values[np.isfinite(values)]
    low, high = sorted(limits)
    slack = SLACK * max(abs(low), abs(high), 1.0)
    return values[(values < low - slack) | (values > high + slack)]


def _data_points(artist) -> tuple[np.ndarray, np.ndarray] | None:
    """(x, y) of an artist in its own coordinates, or None for an artist without data."""
    if isinstance(artist, Line2D):
        return np.asarray(artist.get_xdata(), float), np.asarray(artist.get_ydata(), float)
    if isinstance(artist, Collection):
        points = [path.vertices for path in artist.get_paths() if len(path.vertices)]
        if not points:
            return None
        vertices = np.concatenate(points)
        return vertices[:, 0], vertices[:, 1]
    if isinstance(artist, Patch):
        vertices = artist.get_patch_transform().transform(artist.get_path().vertices)
        return vertices[:, 0], vertices[:, 1]
    return None


def _data_transform(artist):
    return artist.get_data_transform() if isinstance(artist, Patch) else artist.get_transform()


def outside_problems(figure: Figure) -> list[str]:
    """Every artist whose data leave its axes, every image its colour bar does not cover, and
    every axes or title that leaves the picture; as readable lines."""
    problems = []
    renderer = figure.canvas.get_renderer()
    figure.canvas.draw()
    box = figure.bbox
    for k, axes in enumerate(figure.axes):
        name = f"axes {k} ({axes.get_ylabel()!r})"
        tight = axes.get_tightbbox(renderer)
        if tight is not None and (tight.x0 < box.x0 - 1 or tight.y0 < box.y0 - 1
                                  or tight.x1 > box.x1 + 1 or tight.y1 > box.y1 + 1):
            problems.append(f"{name} with its labels leaves the picture: {tight} in {box}")
        if axes.get_label() == "<colorbar>":
            continue
        artists = [*axes.lines, *axes.collections, *axes.patches]
        for artist in artists:
            points = _data_points(artist)
            if points is None:
                continue
            x_is_data, y_is_data = _data_transform(artist).contains_branch_seperately(
                axes.transData)
            for is_data, values, limits, axis in ((x_is_data, points[0], axes.get_xlim(), "x"),
                                                  (y_is_data, points[1], axes.get_ylim(), "y")):
                out = _inside(values, limits) if is_data else []
                if len(out):
                    problems.append(f"{name}: {artist.get_label()!r} has {axis} = "
                                    f"{out.min():g}..{out.max():g} outside {axis}lim "
                                    f"{limits[0]:g}..{limits[1]:g}")
        for image in axes.images:
            assert isinstance(image, AxesImage)
            left, right, bottom, top = image.get_extent()
            for values, limits, axis in (((left, right), axes.get_xlim(), "x"),
                                         ((bottom, top), axes.get_ylim(), "y")):
                if len(_inside(np.array(values), limits)):
                    problems.append(f"{name}: the image's {axis} extent {values} leaves "
                                    f"{limits}")
            out = _inside(np.ma.filled(image.get_array(), np.nan), image.get_clim())
            if len(out):
                problems.append(f"{name}: the colour bar {image.get_clim()} leaves out the "
                                f"image's values {out.min():g}..{out.max():g}")
    title = figure.get_suptitle()
    if title:
        extent = figure._suptitle.get_window_extent(renderer)
        if extent.x0 < box.x0 - 1 or extent.x1 > box.x1 + 1 or extent.y1 > box.y1 + 1:
            problems.append(f"the title {title!r} leaves the picture")
    return problems


def _texts(figure: Figure) -> str:
    """Every text of the figure, legends included, one a line."""
    return "\n".join(t.get_text() for t in figure.findobj(Text) if t.get_text())


def _check_run(result: runner.RunResult) -> dict[str, Figure]:
    figures = draw(result)
    assert list(figures) == list(plots.figure_names(result.scenario))
    problems = [f"{name}: {problem}" for name, figure in figures.items()
                for problem in outside_problems(figure)]
    assert not problems, "\n".join(problems)
    return figures


@pytest.mark.parametrize("task", list_tasks())
def test_every_figure_holds_its_data(task_runs, task):
    _check_run(task_runs[task])


def test_spike_forces_past_f_z_max_are_shown(overloaded):
    """The forces above F_Z,max and the summary's maximum (over every step) are inside."""
    figures = _check_run(overloaded)
    axes = figures["spike_forces.png"].axes
    top = axes[0].get_ylim()[1]
    assert top >= overloaded.summary["max_spike_force"]
    assert top >= float(np.max(overloaded.trajectory["spike_force"]))


def test_the_check_catches_data_outside(task_runs):
    """A panel cut at 0-105 N with its data at 135 N is found, as is a title too wide."""
    result = task_runs["example3"]
    figure = draw(result)[
        "spike_forces.png"]
    figure.axes[0].plot([0.0, 1.0], [0.0, 135.0])
    figure.axes[0].set_ylim(0.0, 105.0)
    assert any("135" in problem for problem in outside_problems(figure))
    figure = draw(result)[
        "positions.png"]
    figure.axes[0].set_title("x" * 400)
    assert any("leaves the picture" in problem for problem in outside_problems(figure))


@pytest.mark.parametrize("task", [name for name in list_tasks()
                                  if load(name).worm.body == "line"])
def test_the_words_follow_the_ground(task_runs, task):
    result = task_runs[task]
    figures = draw(result)
    forces, gait = _texts(figures["spike_forces.png"]), _texts(figures["gait_frequency.png"])
    if result.scenario.ground.model == "spikes":
        assert "spike forces F_Z" in forces and "F_Z,max" in forces
        assert "active spikes a" in gait
    else:
        every = "\n".join(_texts(figure) for figure in figures.values())
        assert "spike" not in every.lower() and "F_Z" not in every
        assert "holding" in forces and "resting points a" in gait
        mu = result.scenario.ground.mu_backward
        lines = [line for line in figures["spike_forces.png"].axes[0].lines
                 if "holding limit" in line.get_label()]
        assert len(lines) == 1
        slope = np.radians(result.trajectory["slope_deg"])
        np.testing.assert_allclose(lines[0].get_ydata(), mu * result.scenario.worm.mass
                                   * result.scenario.ramp.gravity * np.cos(slope))


def test_the_curvature_title_names_the_colour_bar(task_runs):
    for task in ("elastica_snake", "snake_serpenoid", "planar_worm"):
        figure = _check_run(task_runs[task])["planar_curvature.png"]
        image = figure.axes[0].images[0]
        shown = re.search(r"max \|κ\| (\S+) 1/m", figure.get_suptitle()).group(1)
        low, high = image.get_clim()
        peak = float(np.nanmax(np.abs(image.get_array())))
        assert agrees(shown, peak), (task, shown, peak)
        assert low == -high and (high == pytest.approx(peak) or peak == 0 < high), task


def test_the_plane_axes_say_where_the_slope_is(task_runs):
    for task in ("elastica_snake", "planar_worm"):
        result = task_runs[task]
        axes = _check_run(result)["planar_path.png"].axes[0]
        slope = result.scenario.ramp.slope_deg
        assert ("up the" in axes.get_xlabel()) == (slope != 0), (task, axes.get_xlabel())
        if slope:
            assert f"{slope:g}°" in axes.get_xlabel()


def test_velocities_and_forces_have_one_panel_per_point(task_runs):
    """Each point's (each link's) curve in a panel of its own, on one scale: x_0 first."""
    result = task_runs["example3"]
    tr, n = result.trajectory, result.scenario.worm.n
    figures = draw(result)
    for name, field, symbol, first in (("velocities.png", "v", "v", 0),
                                       ("spike_forces.png", "spike_force", "x", 0),
                                       ("actuator_forces.png", "actuator_force", "u", 1)):
        panels = figures[name].axes
        columns = tr[field].shape[1]
        assert len(panels) == columns == (n if first == 0 else n - 1)
        for k, axes in enumerate(panels):
            label = f"${symbol}_{{{k + first}}}$"
            lines = [line for line in axes.get_lines() if line.get_label() == label]
            assert len(lines) == 1 and label in axes.get_ylabel(), (name, k)
            np.testing.assert_array_equal(lines[0].get_ydata(), tr[field][:, k])
        assert len({axes.get_ylim() for axes in panels}) == 1, name


def test_the_frequency_band_covers_a_period_either_side():
    """Alternating periods give a band over both; a frequency held for many periods a band of
    its own value, but within one period of a change."""
    t = np.arange(0.0, 40.0, 0.01)
    f = np.where(t < 10, np.where((t // 2) % 2 == 0, 0.5, 0.25), 1.0)
    low, high = plots.period_envelope(t, f)
    assert np.all(low <= f) and np.all(f <= high)
    early = t < 6  # (0.25 Hz: a period of 4 s, which from 6 s on reaches the change)
    assert np.all(low[early] == 0.25) and np.all(high[early] == 0.5)
    held = t > 11.01  # a period (1 s) past the change to 1 Hz
    assert np.all(low[held] == 1.0) and np.all(high[held] == 1.0)
    assert np.all(low[(t > 10) & (t < 10.99)] < 1.0)
    rng = np.random.default_rng(1)
    values = rng.random(50)
    first = rng.integers(0, 50, 200)
    last = np.minimum(first + rng.integers(0, 50, 200), 49)
    expected = [values[a:b + 1].min() for a, b in zip(first, last, strict=True)]
    np.testing.assert_array_equal(plots._range_reduce(values, first, last, np.fmin), expected)


def test_f_max_is_drawn_above_f(task_runs):
    """f_max(a) dashed in black above f's range (solid blue), which holds f at every sample."""
    result = task_runs["example3"]
    axes = draw(result)["gait_frequency.png"].axes[1]
    lines = {line.get_label(): line for line in axes.get_lines()}
    f_max, f = lines["f_max(a), eq. 12"], lines["f: its range over a period either side"]
    assert f_max.get_zorder() > f.get_zorder()
    assert f_max.get_linestyle() != f.get_linestyle() and f_max.get_color() != f.get_color()
    low = [line for line in axes.get_lines() if line.get_label() == "_nolegend_"][0]
    frequency = result.trajectory["frequency"]
    assert np.all(low.get_ydata() <= frequency) and np.all(frequency <= f.get_ydata())


@pytest.mark.parametrize("task", list_tasks())
def test_the_console_summary_follows_the_run(task_runs, task):
    result = task_runs[task]
    sc = result.scenario
    text = format_summary(result.summary)
    if sc.worm.body == "planar":
        open_loop = not sc.controller.enabled or sc.gait.reference == "muscle_torque"
        assert ("gain" in text) == ("actuator force" in text) == (not open_loop), text
        assert "to the left" in text  # which side "across" counts positive
    elif sc.ground.model == "spikes":
        assert "max spike force F_Z" in text and "holding" not in text
    else:
        assert "spike" not in text.lower() and "max holding force" in text
    if sc.worm.body == "line":
        assert ("gain" in text) == sc.controller.enabled


def test_an_open_loop_snake_prints_no_controller(task_runs):
    """The snake of PyElastica has no controller: no gain, no actuator force (both 0)."""
    result = task_runs["elastica_snake"]
    assert result.summary["max_abs_actuator_force"] == 0
    assert result.summary["gain_final"] == result.summary["gain_max"]
    text = format_summary(result.summary)
    assert "gain" not in text and "actuator" not in text and "bending torque" in text
