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
