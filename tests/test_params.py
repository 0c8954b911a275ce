"""Parameter dataclasses: the paper's Table 4 defaults, and validation naming field and value."""

from __future__ import annotations

import dataclasses
import math

import pytest

from mjworm.core.params import ControllerParams, GaitParams, RampParams, Scenario, WormParams
from mjworm.errors import ParameterError
from mjworm.sim import scenario


def test_defaults_are_table_4() -> None:
    worm, controller, gait, ramp = WormParams(), ControllerParams(), GaitParams(), RampParams()
    assert (worm.mass, worm.stiffness, worm.damping, worm.rest_length) == (1.0, 10.0, 5.0, 1.0)
    assert (controller.lam, controller.kappa, controller.t_d) == (0.05, 1.0, 2.0)
    assert (controller.gamma, controller.sigma, controller.k0) == (500.0, 0.2, 10.0)
    assert gait.epsilon == 0.4
    assert ramp.slope_deg == 30.0 and ramp.gravity == 9.806
    assert Scenario().duration == 40.0


def test_dataclasses_are_frozen_and_keyword_only() -> None:
    for cls in (WormParams, ControllerParams, GaitParams, RampParams, Scenario):
        params = dataclasses.fields(cls)
        assert all(f.kw_only for f in params), cls
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(cls(), params[0].name, params[0].default)
        with pytest.raises(TypeError):
            cls(1)


@pytest.mark.parametrize("cls, key, value", [
    (WormParams, "n", 1), (WormParams, "mass", 0.0), (WormParams, "stiffness", -1.0),
    (WormParams, "damping", math.nan), (WormParams, "n", 2.5),
    (ControllerParams, "gamma", 0.0), (ControllerParams, "lam", -0.1),
    (GaitParams, "epsilon", 1.0), (GaitParams, "epsilon", 0.0), (GaitParams, "direction", "x"),
    (GaitParams, "frequency", -0.1), (GaitParams, "frequency", "fast"),
    (RampParams, "slope_deg", 90.0), (RampParams, "slope_deg", -95.0),
    (Scenario, "duration", 0.0),
])
def test_validation_names_field_and_value(cls, key, value) -> None:
    with pytest.raises(ParameterError) as info:
        cls(**{key: value})
    message = str(info.value)
    assert key in message and repr(value) in message


def test_scenario_round_trips_through_its_dict() -> None:
    sc = scenario.load("example1")
    assert scenario.from_dict(scenario.to_dict(sc)) == sc


def test_overrides_by_dotted_key_in_toml_syntax() -> None:
    sc = scenario.load("example1", ["worm.n=7", "gait.a=3", "gait.start=[2,3,4]",
                                    "ramp.slope_deg=45", "gait.direction=l"])
    assert sc.worm.n == 7 and sc.gait.start == (2, 3, 4) and sc.ramp.slope_deg == 45.0
    assert sc.gait.direction == "l"


@pytest.mark.parametrize("overrides, key", [
    (["gait.a=10", "gait.start=[0,1,2,3,4,5,6,7,8,9]"], "gait.a"), (["gait.a=0"], "gait.a"),
    (["gait.a=2", "gait.start=[1,3]"], "gait.start"), (["worm.nn=3"], "worm.nn"),
    (["ramp.slope_deg=0"], "ramp.slope_deg"), (["worm.n=true"], "worm.n"),
    (["novalue"], "--set"),
])
def test_bad_overrides_name_the_key(overrides, key) -> None:
    with pytest.raises(ParameterError) as info:
        scenario.load("example1", overrides)
    assert key in str(info.value)
