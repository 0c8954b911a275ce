"""The command line: every subcommand answers --help, and only mjworm.cli knows argparse."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from mjworm import cli

PACKAGE = Path(cli.__file__).resolve().parent.parent
NAMES = [command.NAME for command in cli.COMMANDS]


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, anywhere in the file (also inside functions)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
    return found


def _library_modules() -> list[Path]:
    """Every module of the package but mjworm/cli/ and the ``python -m mjworm`` entry."""
    return sorted(p for p in PACKAGE.rglob("*.py")
                  if (PACKAGE / "cli") not in p.parents and p != PACKAGE / "__main__.py")


def test_the_registry_holds_every_command_once() -> None:
    assert NAMES == ["run", "validate", "rank", "gaits", "sweep", "plot", "render", "view",
                     "models", "bench", "train", "compile"]
    for command in cli.COMMANDS:
        assert command.HELP and callable(command.add_arguments) and callable(command.main)


@pytest.mark.parametrize("name", NAMES)
def test_every_subcommand_has_help(name: str, capsys: pytest.CaptureFixture) -> None:
    assert cli.main([name, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: mjworm {name}")


def test_top_level_help_lists_every_subcommand(capsys: pytest.CaptureFixture) -> None:
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in NAMES)


def test_no_or_unknown_command_is_bad_input(capsys: pytest.CaptureFixture) -> None:
    assert cli.main([]) == cli.EXIT_BAD_INPUT
    assert cli.main(["fly"]) == cli.EXIT_BAD_INPUT
    assert "invalid choice: 'fly'" in capsys.readouterr().err


#: What ``mjworm --help`` and ``--version`` must not load: each costs tenths of a second.
HEAVY = ("numpy", "numba", "llvmlite", "mujoco", "dm_control", "matplotlib", "mediapy",
         "gymnasium", "scipy", "PIL", "torch", "filelock")


def _loaded_after(argv: list[str]) -> tuple[str, list[str]]:
    """stdout of ``mjworm ARGV`` in a fresh interpreter, and the heavy packages it loaded."""
    script = ("import sys, contextlib, io\n"
              "from mjworm import cli\n"
              "out = io.StringIO()\n"
              "with contextlib.redirect_stdout(out):\n"
              f"    code = cli.main({argv!r})\n"
              "assert code == 0, code\n"
              "print(out.getvalue())\n"
              f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r})))\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0, done.stderr
    *text, loaded = done.stdout.rstrip("\n").split("\n")
    return "\n".join(text), eval(loaded)  # noqa: S307 -- a list of names printed above


@pytest.mark.parametrize("argv", [["--help"], ["--version"], ["run", "--help"],
                                  ["render", "--help"], ["train", "--help"]])
def test_help_and_version_load_no_library(argv: list[str]) -> None:
    """``mjworm --help`` lists the subcommands without importing what they use."""
    text, loaded = _loaded_after(argv)
    assert loaded == []
    assert text.startswith("mjworm 0.1.0" if argv == ["--version"] else "usage: mjworm")


def test_version_is_the_package_version(capsys: pytest.CaptureFixture) -> None:
    import mjworm

    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"mjworm {mjworm.__version__}"


def test_import_mjworm_registers_the_gymnasium_ids_in_either_order() -> None:
    for first in ("import mjworm; import gymnasium", "import gymnasium; import mjworm"):
        script = (f"{first}\n"
                  "print(gymnasium.spec('mjworm/WormGait-v0').entry_point)")
        done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                              check=False)
        assert done.returncode == 0, done.stderr
        assert done.stdout.strip() == "mjworm.suite.gym:WormEnv", first


def test_python_dash_m_mjworm_runs_the_command_line() -> None:
    done = subprocess.run([sys.executable, "-m", "mjworm", "models", "--help"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage: mjworm models")


def test_only_the_cli_imports_argparse() -> None:
    modules = _library_modules()
    assert len(modules) > 10
    offenders = [str(p.relative_to(PACKAGE)) for p in modules if "argparse" in _imports(p)]
    assert offenders == []


def test_the_library_does_not_import_the_cli() -> None:
    offenders = [str(p.relative_to(PACKAGE)) for p in _library_modules()
                 if any(m == "mjworm.cli" or m.startswith("mjworm.cli.") for m in _imports(p))]
    assert offenders == []


def test_the_library_has_no_main_blocks() -> None:
    offenders = [str(p.relative_to(PACKAGE)) for p in _library_modules()
                 if 'if __name__ == "__main__"' in p.read_text(encoding="utf-8")]
    assert offenders == []


def test_the_stream_folder_is_named_as_the_results_layer_names_it() -> None:
    from mjworm.sim import results

    assert cli.STREAM_NAME == results.STREAM_NAME


def _numeric_options() -> list[tuple[str, str, list[str]]]:
    """(command, option, positional arguments) of every option that takes a number."""
    found = []
    for name in NAMES:
        parser = cli.build_parser(name)
        sub = next(a for a in parser._actions if a.dest == "command").choices[name]
        positionals = ["x" for a in sub._actions if not a.option_strings and a.nargs is None]
        for action in sub._actions:
            kind = action.type
            if action.option_strings and kind is not None and (
                    kind in (int, float) or getattr(kind, "__name__", "") in ("int", "float")):
                found.append((name, action.option_strings[-1], positionals))
    return found


NUMERIC_OPTIONS = _numeric_options()


def test_every_numeric_option_is_found() -> None:
    """The list the tests below run over is not empty by mistake: every subcommand's
    numbers (26 options when written)."""
    options = {(name, option) for name, option, _ in NUMERIC_OPTIONS}
    assert {("run", "--fps"), ("gaits", "--window"), ("view", "--port"), ("rank", "--n"),
            ("sweep", "--workers"), ("train", "--seed"), ("render", "--end"),
            ("bench", "--repeats"), ("models", "--n")} <= options
    assert len(options) >= 25


@pytest.mark.parametrize(("name", "option", "positionals"), NUMERIC_OPTIONS,
                         ids=[f"{n} {o}" for n, o, _ in NUMERIC_OPTIONS])
@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e400", "-1e400", "", "0x10"])
def test_every_numeric_option_refuses_what_is_not_a_finite_number(
        name, option, positionals, value, capsys) -> None:
    """Issue 33: numeric options were argparse's bare int and float, so that NaN and
    infinities reached the work (gaits --window nan, --slope inf: ValueError)."""
    argv = [name, *positionals, option, value]
    assert cli.main(argv) == cli.EXIT_BAD_INPUT, argv
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and option in err and "Traceback" not in err, err


@pytest.mark.parametrize(("name", "option", "value"), [
    ("run", "--fps", "0"), ("run", "--width", "-3"), ("run", "--speed", "0"),
    ("render", "--start", "-1"), ("render", "--end", "0"), ("view", "--port", "65536"),
    ("view", "--speed", "-1"), ("rank", "--n", "1"), ("rank", "--transient-periods", "0"),
    ("rank", "--threads", "0"), ("sweep", "--workers", "0"), ("train", "--envs", "0"),
    ("train", "--seed", "-1"), ("train", "--seed", str(2**32)), ("train", "--minutes", "0"),
    ("train", "--time-limit", "-5"), ("gaits", "--window", "0"), ("bench", "--repeats", "0"),
    ("models", "--n", "1")])
def test_numeric_options_are_checked_against_their_range(name, option, value, capsys) -> None:
    positionals = next(p for n, o, p in NUMERIC_OPTIONS if (n, o) == (name, option))
    assert cli.main([name, *positionals, option, value]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and f"argument {option}: {value!r}" in err, err


@pytest.mark.parametrize(("argv", "words"), [
    (["--window", "1e-9"], ["--window", "recorded interval"]),
    (["--slope", "inf"], ["--slope", "finite"]),
    (["--slope", "nan"], ["--slope", "finite"]),
    (["--slope", "30,0"], ["--slope", "(0, 90)"]),
    (["--slope", "90"], ["--slope", "(0, 90)"]),
])
def test_the_gait_study_refuses_what_it_cannot_measure(argv, words, capsys, tmp_path) -> None:
    """Issue 33: --window 1e-9 gave every speed nan and exit 0, --slope inf a math domain
    error, --slope 1e-9 a ZeroDivisionError."""
    out = tmp_path / "study"
    assert cli.main(["gaits", "example2_coulomb", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert all(word in err for word in words), err
    assert not out.exists()


@pytest.mark.parametrize("name", ["run", "render"])
def test_camera_help_names_every_camera(name: str, capsys: pytest.CaptureFixture) -> None:
    """--camera's help names the cameras of both bodies' models (the planar body's top too)."""
    from mjworm.sim.scenario import load
    from mjworm.viz.video import camera_names

    assert cli.main([name, "--help"]) == 0
    words = " ".join(capsys.readouterr().out.split())
    help_text = words[words.rindex("--camera"):]  # the option, not the usage line
    help_text = help_text[:help_text.index("--speed")]
    for task in ("example1", "elastica_snake"):
        for camera in camera_names(load(task)):
            assert f" {camera}" in help_text, (task, camera, help_text)


def test_a_slope_where_no_gait_moves_is_studied_without_dividing_by_zero(tmp_path) -> None:
    """Issue 33: --slope 1e-9 (f_max about 1e-6 Hz: no worm moves in the run, every speed
    0) raised ZeroDivisionError on the speeds relative to the best; they are NaN."""
    import json
    import math

    out = tmp_path / "study"
    argv = ["gaits", "example2_coulomb", "--slope", "1e-9", "--set", "duration=1",
            "--window", "0.5", "--out", str(out), "--quiet"]
    assert cli.main(argv) == 0
    rows = json.loads((out / "gaits.json").read_text())["rows"]
    assert rows and all(row["speed"] == 0.0 for row in rows)
    assert all(row["relative_speed"] is None or math.isnan(row["relative_speed"])
               for row in rows)


def test_a_run_without_figures_or_video_loads_neither(tmp_path) -> None:
    """``mjworm run`` imports matplotlib and mediapy only for ``--plots`` and ``--video``
    (they cost about 0.7 s of CPU in a run of 0.3 s; issue 32)."""
    import subprocess
    import sys

    code = ("import sys; from mjworm import cli; "
            "code = cli.main(['run', 'example1', '--backend', 'ode', '--set', 'duration=0.5', "
            f"'--out', {str(tmp_path / 'out')!r}, '--quiet']); "
            "print(code, *(m in sys.modules for m in ('matplotlib', 'mediapy')))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["0", "False", "False"], done.stdout
