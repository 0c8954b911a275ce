"""The MJCF generator: element counts, names, parameters, geometry, and the models/ files."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjworm import cli
from mjworm.core.params import (
    IntegrationParams,
    RampParams,
    Scenario,
    SpikeParams,
    WormParams,
)
from mjworm.engines.mujoco import model

MODELS = Path(__file__).resolve().parent.parent / "models"

# Element types that must all carry a unique, non-empty name.
NAMED = {
    "body": "nbody", "joint": "njnt", "geom": "ngeom", "site": "nsite", "tendon": "ntendon",
    "actuator": "nu", "camera": "ncam", "light": "nlight", "material": "nmat",
    "texture": "ntex",
}


def scenario(n: int = 10, **kwargs) -> Scenario:
    kwargs.setdefault("integration", IntegrationParams(scheme="explicit", dt=2e-4))
    return Scenario(worm=WormParams(n=n), **kwargs)


def names(m: mujoco.MjModel, kind: str) -> list[str]:
    count = getattr(m, NAMED[kind])
    return [mujoco.mj_id2name(m, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"), i)
            for i in range(count)]


@pytest.mark.parametrize("n", [2, 3, 4, 7, 10])
@pytest.mark.parametrize("batch", [1, 3])
def test_element_counts(n: int, batch: int) -> None:
    m = model.build_model(scenario(n), batch=batch)
    assert m.nbody == 1 + batch * (n + 1)  # world, then per worm: ramp + N segments
    assert m.njnt == m.nq == m.nv == batch * n
    assert m.ntendon == m.nu == batch * (n - 1)
    assert m.nsite == batch * n
    assert m.ngeom == 1 + batch * (n + 1)  # floor, then ramp surface + N spheres
    assert m.ncam == 1 + 2 * batch
    assert m.nlight == 1
    assert np.all(m.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE)
    assert np.all(m.tendon_num == 2)  # spatial: two sites each


@pytest.mark.parametrize("batch", [1, 4])
def test_every_element_named_and_unique(batch: int) -> None:
    m = model.build_model(scenario(5), batch=batch)
    for kind in NAMED:
        found = names(m, kind)
        if kind == "body":
            assert found[0] == "world"
            found = found[1:]
        assert all(found), f"unnamed {kind}: {found}"
        assert len(set(found)) == len(found), f"duplicate {kind} names: {found}"


def test_single_worm_uses_plain_names() -> None:
    n = 4
    m = model.build_model(scenario(n))
    assert names(m, "body")[1:] == ["ramp"] + [f"segment_{i}" for i in range(n)]
    assert names(m, "joint") == [f"slide_{i}" for i in range(n)]
    assert names(m, "tendon") == [f"link_{j}" for j in range(1, n)]
    assert names(m, "actuator") == [f"motor_{j}" for j in range(1, n)]
    assert {"track", "chase", "overview"} <= set(names(m, "camera"))


def test_batch_names_carry_prefix() -> None:
    m = model.build_model(scenario(3), batch=2)
    assert names(m, "actuator") == ["w0/motor_1", "w0/motor_2", "w1/motor_1", "w1/motor_2"]
    assert m.body("w1/segment_2").id > m.body("w0/segment_0").id
    with pytest.raises(ValueError):
        model.build_spec(scenario(3), batch=0)


def test_worm_camera_tracks_the_centre_of_mass() -> None:
    m = model.build_model(scenario(6))
    track = m.camera("track")
    assert track.mode == mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    # the ramp body itself has no mass, so its subtree centre of mass is the worm's
    assert m.body_mass[m.body("ramp").id] == 0.0


def test_mechanical_parameters_come_from_the_scenario() -> None:
    worm = WormParams(n=5, mass=2.0, stiffness=7.0, damping=3.0, rest_length=0.5)
    sc = Scenario(worm=worm, integration=IntegrationParams(dt=5e-4),
                  ramp=RampParams(slope_deg=30.0, gravity=9.0))
    m = model.build_model(sc)
    segments = [m.body(f"segment_{i}").id for i in range(5)]
    assert np.all(m.body_mass[segments] == 2.0)
    assert np.all(m.tendon_stiffness == 7.0)
    assert np.all(m.tendon_damping == 3.0)
    assert np.all(m.tendon_lengthspring == 0.5)
    assert np.all(m.actuator_gear[:, 0] == -1.0)
    assert np.all(m.actuator_trntype == mujoco.mjtTrn.mjTRN_TENDON)
    assert not m.actuator_ctrllimited.any() and not m.actuator_forcelimited.any()
    assert m.opt.timestep == 5e-4
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert np.allclose(m.opt.gravity, [0.0, 0.0, -9.0])
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_AUTORESET
    assert np.allclose(m.qpos0, -0.5 * np.arange(5))  # the slide joints' ref


def test_reference_pose_is_the_initial_state() -> None:
    """At qpos0 every link is l0 long and the segments lie l0 apart along the ramp."""
    l0 = 0.8
    m = model.build_model(Scenario(worm=WormParams(n=6, rest_length=l0)))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert np.allclose(d.qpos, -l0 * np.arange(6))
    assert np.allclose(d.ten_length, l0)
    head = d.xpos[m.body("segment_0").id]
    tail = d.xpos[m.body("segment_5").id]
    slope = math.radians(30.0)
    assert np.allclose(head - tail, 5 * l0 * np.array([math.cos(slope), 0.0, math.sin(slope)]))


@pytest.mark.parametrize("slope_deg", [0.0, 30.0, 60.0, -20.0])
def test_gravity_along_the_ramp_is_physical(slope_deg: float) -> None:
    """World gravity on the tilted ramp pulls each segment by -m g sin(alpha) along it."""
    sc = Scenario(worm=WormParams(n=4, mass=1.5), ramp=RampParams(slope_deg=slope_deg))
    m = model.build_model(sc)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    expected = 1.5 * sc.ramp.gravity * math.sin(math.radians(slope_deg))
    assert np.allclose(d.qfrc_bias, expected, rtol=1e-12, atol=1e-12)
    assert np.allclose(d.qfrc_passive, 0.0)


def test_spike_modes_set_the_joint_limits() -> None:
    exact = model.build_model(scenario(4, spikes=SpikeParams(mode="exact")))
    assert not exact.jnt_limited.any()
    ratchet = model.build_model(scenario(4, spikes=SpikeParams(mode="ratchet")))
    assert ratchet.jnt_limited.all()
    assert np.allclose(ratchet.jnt_range[:, 0], -np.arange(4))
    assert np.allclose(ratchet.jnt_solref, [0.002, 1.0])
    assert np.allclose(ratchet.jnt_solimp[:, :3], [0.9999, 0.9999, 0.001])


def test_lights_cast_no_shadows() -> None:
    m = model.build_model(scenario(3))
    assert not m.light_castshadow.any()


@pytest.mark.parametrize("n", model.SCENE_SIZES)
def test_models_files_are_up_to_date(n: int) -> None:
    """The golden scene files equal what the generator writes now."""
    path = model.scene_path(MODELS, n)
    assert path.is_file(), f"missing {path}; run mjworm models"
    assert path.read_text(encoding="utf-8") == model.scene_xml(n), (
        f"{path} is stale; run mjworm models")


@pytest.mark.parametrize("n", model.SCENE_SIZES)
def test_models_files_load_and_match_the_spec(n: int) -> None:
    loaded = mujoco.MjModel.from_xml_path(str(model.scene_path(MODELS, n)))
    built = model.build_model(model.scene_scenario(n))
    for field in ("body_mass", "body_pos", "body_quat", "jnt_range", "qpos0",
                  "tendon_stiffness", "tendon_damping", "tendon_lengthspring",
                  "actuator_gear", "cam_pos", "cam_quat"):
        assert np.allclose(getattr(loaded, field), getattr(built, field)), field
    assert loaded.opt.disableflags == built.opt.disableflags


def test_write_scenes(tmp_path: Path) -> None:
    paths = model.write_scenes(tmp_path, sizes=(3,))
    assert paths == [tmp_path / "worm_n3.xml"]
    assert cli.main(["models", "--write", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"worm_n{n}.xml" for n in model.SCENE_SIZES)


def test_models_command_defaults_and_prints_one_scene(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    assert cli.main(["models", "--n", "3"]) == 0
    assert capsys.readouterr().out == model.scene_xml(3)
    assert not (tmp_path / "models").exists()
    assert cli.main(["models"]) == 0
    assert sorted(p.name for p in (tmp_path / "models").iterdir()) == sorted(
        f"worm_n{n}.xml" for n in model.SCENE_SIZES)
    assert cli.main(["models", "--write", "one", "--n", "4"]) == 0
    assert [p.name for p in (tmp_path / "one").iterdir()] == ["worm_n4.xml"]
    assert cli.main(["models", "--n", "1"]) == 2
    assert "argument --n: '1': must be an integer >= 2" in capsys.readouterr().err
