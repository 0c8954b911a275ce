"""Package data: tasks/ and models/ ship as mjworm.tasks and mjworm.models, found by importlib.

``make wheel-check`` runs the same lookups from an installed wheel; these tests hold for the
editable install, and check that pyproject.toml lists every package of the tree.
"""

from __future__ import annotations

import importlib.resources
import tomllib
from pathlib import Path

import mujoco
import pytest

from mjworm.engines.mujoco import model
from mjworm.errors import ScenarioError
from mjworm.sim import scenario

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def bundled(monkeypatch):
    """The bundled scenarios' folder, with ``$MJWORM_TASKS`` unset."""
    monkeypatch.delenv(scenario.TASKS_ENV, raising=False)
    return importlib.resources.files(scenario.TASKS_PACKAGE)


def test_every_bundled_scenario_is_found_and_loads(bundled):
    names = sorted(p.name.removesuffix(".toml") for p in bundled.iterdir()
                   if p.name.endswith(".toml"))
    assert names == scenario.list_tasks()
    assert {"example1", "example2", "example3", "example4", "example5", "demo3"} <= set(names)
    for name in names:
        path = scenario.resolve(name)
        assert path.read_bytes() == bundled.joinpath(f"{name}.toml").read_bytes()
        assert scenario.load(name).name == name


def test_unknown_scenario_lists_the_bundled_ones(bundled):
    with pytest.raises(ScenarioError, match="example1"):
        scenario.resolve("no_such_scenario")


def test_mjworm_tasks_names_another_folder(tmp_path, monkeypatch):
    (tmp_path / "mine.toml").write_text('duration = 1.0\n[worm]\nn = 3\n', encoding="utf-8")
    monkeypatch.setenv(scenario.TASKS_ENV, str(tmp_path))
    assert scenario.tasks_dir() == tmp_path
    assert scenario.list_tasks() == ["mine"]
    assert scenario.resolve("mine") == tmp_path / "mine.toml"
    assert scenario.load("mine").worm.n == 3


@pytest.mark.parametrize("n", model.SCENE_SIZES)
def test_bundled_scene_files_compile(n: int) -> None:
    scenes = importlib.resources.files("mjworm.models")
    loaded = mujoco.MjModel.from_xml_string(scenes.joinpath(f"worm_n{n}.xml").read_text())
    assert loaded.nq == n


def test_pyproject_lists_every_package_and_maps_the_data():
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    tree = sorted(".".join(p.parent.relative_to(ROOT).parts)
                  for p in (ROOT / "mjworm").rglob("__init__.py"))
    assert sorted(setuptools["packages"]) == sorted([*tree, "mjworm.tasks", "mjworm.models"])
    assert setuptools["package-dir"] == {"mjworm.tasks": "tasks", "mjworm.models": "models"}
    for package, folder in setuptools["package-dir"].items():
        assert (ROOT / folder / "__init__.py").is_file(), f"{folder}/ needs an __init__.py"
        assert setuptools["package-data"][package]
