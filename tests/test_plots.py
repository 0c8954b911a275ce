"""The figures of a run: every file written, a real non-blank image, slope changes marked."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.image import imread

from mjworm import cli
from mjworm.sim import recording, results
from mjworm.sim import run as runner
from mjworm.sim.scenario import load
from mjworm.viz import plots

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def short_run():
    """Example 3 shortened to 4 s, its first slope change moved to 0.3 m so that it happens."""
    sc = load("example3", ["duration=4.0",
                           "ramp.changes=[{at_mean_distance=0.3, slope_deg=60.0}]"])
    result = runner.simulate(sc, "ode")
    assert result.error is None and len(result.summary["slope_changes"]) == 1
    return result


def red_pixels(path) -> int:
    """Pixels of the slope-change red (1, 0, 0)."""
    image = imread(path)
    rgb = image[..., :3]
    return int(np.sum((rgb[..., 0] > 0.9) & (rgb[..., 1] < 0.15) & (rgb[..., 2] < 0.15)))


def test_plot_run_writes_every_figure(short_run, tmp_path):
    paths = plots.plot_run(short_run, tmp_path)
    assert [p.name for p in paths] == list(plots.FIGURES)
    for path in paths:
        assert path.read_bytes()[:8] == PNG_SIGNATURE
        image = imread(path)
        assert image.shape[0] > 200 and image.shape[1] > 400
        assert np.std(image[..., :3]) > 0.05, f"{path.name} looks blank"
        assert red_pixels(path) > 50, f"{path.name} does not mark the slope change"


def test_without_slope_changes_there_are_no_red_lines(short_run, tmp_path):
    summary = {**short_run.summary, "slope_changes": []}
    for path in plots.plot_arrays(short_run.trajectory, summary, short_run.scenario, tmp_path):
        assert red_pixels(path) == 0, path.name


def test_replot_from_saved_files(short_run, tmp_path):
    results.write_outputs(short_run, tmp_path / "run")
    paths = plots.plot_saved(tmp_path / "run", tmp_path / "figures")
    assert all(p.parent == tmp_path / "figures" and p.stat().st_size > 10_000 for p in paths)


def test_plot_command_redraws_a_run(short_run, tmp_path, capsys):
    results.write_outputs(short_run, tmp_path / "run")
    assert cli.main(["plot", str(tmp_path / "run"), "--out", str(tmp_path / "figures")]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(tmp_path / "figures" / name) for name in plots.FIGURES]
    assert cli.main(["plot", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mjworm: error: ") and "summary.json" in err


def test_plot_command_keeps_existing_figures_without_force(short_run, tmp_path, capsys):
    """Re-drawing in place, as ``run`` refuses to overwrite: the first figure there named."""
    run = tmp_path / "run"
    results.write_outputs(short_run, run)
    assert cli.main(["plot", str(run)]) == 0
    capsys.readouterr()
    first = run / plots.FIGURES[0]
    first.write_bytes(b"kept")
    assert cli.main(["plot", str(run)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("mjworm: error: ") and str(first) in err and "--force" in err
    assert first.read_bytes() == b"kept"
    assert cli.main(["plot", str(run), "--force"]) == 0
    assert first.read_bytes()[:8] == PNG_SIGNATURE


def test_replot_names_a_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="summary.json"):
        plots.plot_saved(tmp_path)


def test_a_run_without_samples_is_refused(short_run, tmp_path):
    empty = {key: np.zeros((0,)) for key in recording.TRAJECTORY_FIELDS}
    with pytest.raises(ValueError, match="no samples"):
        plots.plot_arrays(empty, short_run.summary, short_run.scenario, tmp_path)


@pytest.mark.parametrize("n", [2, 12, 13, 30])
def test_facet_groups_cover_the_points_in_order(n):
    groups = plots.facet_groups(n)
    assert [i for group in groups for i in group] == list(range(n))
    assert len(groups) == min(n, plots.MAX_FACETS)
    assert max(map(len, groups)) - min(map(len, groups)) <= 1
