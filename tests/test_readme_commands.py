"""The commands of the README's (and the docs overview's) command block that write run
folders, figures and videos (``run``, ``plot``, ``render``) run in the order given, after
``make example``'s command from the Makefile, each succeeding: no command refuses an output
an earlier one wrote. Each run is shortened to a fraction of a second (``--set
duration=...``), which changes no output's name."""

from __future__ import annotations

import re
import shlex

import pytest

from mjworm import cli
from tests.test_docs import DOCS, README, ROOT

#: The subcommands whose outputs can collide.
WRITERS = ("run", "plot", "render")
SHORT = ["--set", "duration=0.4", "--quiet"]


def make_example_command() -> list[str]:
    """The arguments ``make example`` gives mjworm."""
    text = (ROOT / "Makefile").read_text(encoding="utf-8")
    match = re.search(r"^example:.*\n\t\$\(BIN\)/mjworm (.+)$", text, re.M)
    assert match, "the Makefile has no example target running mjworm"
    return shlex.split(match.group(1))


def block_commands(markdown: str) -> list[list[str]]:
    """The mjworm commands of the first sh block that holds ``mjworm run``, continuation
    lines joined, comments dropped, without the leading ``mjworm``."""
    for block in re.findall(r"^```sh\n(.*?)^```", markdown, re.S | re.M):
        if "mjworm run" in block:
            lines = block.replace("\\\n", " ").splitlines()
            commands = [shlex.split(line, comments=True) for line in lines]
            return [words[1:] for words in commands if words and words[0] == "mjworm"]
    raise AssertionError("no sh block with mjworm run")


pytestmark = pytest.mark.slow  # simulations and videos, about 50 s in all


@pytest.mark.parametrize("page", [README, DOCS / "index.md"], ids=["README", "index"])
def test_the_commands_run_in_sequence_after_make_example(page, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    commands = [make_example_command()] + [
        words for words in block_commands(page.read_text(encoding="utf-8"))
        if words[0] in WRITERS]
    assert [words[0] for words in commands].count("run") >= 3, commands
    for words in commands:
        extra = SHORT if words[0] == "run" else []
        code = cli.main([*words, *extra])
        err = capsys.readouterr().err
        assert code == 0, f"mjworm {shlex.join(words)} failed after the commands before: {err}"


def test_the_check_finds_a_collision(tmp_path, monkeypatch, capsys):
    """The README's old third command, right after make example, is refused."""
    monkeypatch.chdir(tmp_path)
    assert cli.main([*make_example_command(), *SHORT]) == 0
    assert cli.main(["run", "example3", "--plots", "--video", "ex3.mp4", *SHORT]) == 2
    assert "--force" in capsys.readouterr().err
