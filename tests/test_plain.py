"""The library against the plain, independent implementation of DESIGN.md section 1."""

from __future__ import annotations

import pytest

from mjworm.sim import run as runner
from mjworm.sim import scenario
from mjworm.studies.plain import plain_run


@pytest.mark.parametrize("overrides, plain", [
    ([], {}),
    (["worm.n=4", "gait.a=2", "gait.start=[1,2]", "ramp.slope_deg=45", "gait.epsilon=0.3"],
     {"n": 4, "a": 2, "start": 1, "slope_deg": 45.0, "epsilon": 0.3}),
    (["worm.n=7", "gait.a=3", "gait.start=[2,3,4]", "gait.direction=l", "worm.damping=2.0"],
     {"n": 7, "a": 3, "start": 2, "direction": "l", "damping": 2.0}),
])
def test_library_matches_the_plain_implementation(overrides, plain) -> None:
    sc = scenario.load("example1", ["duration=8.0", 'integration.scheme="explicit"',
                                    "integration.dt=2e-4", *overrides])
    library = runner.simulate(sc, "ode", record=False).summary
    reference = plain_run(duration=8.0, **plain)
    for key, value in reference.items():
        assert library[key] == pytest.approx(value, rel=1e-9, abs=1e-9), key
