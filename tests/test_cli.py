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
                     "models", "bench", "train"]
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
