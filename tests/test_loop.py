"""The step pipeline's own pieces: the slope trigger's mean, stop reasons, stretches."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from mjworm.core.loop import ClosedLoop, StopReason, mean_of
from mjworm.engines.ode import OdePhysics
from mjworm.errors import ParameterError
from mjworm.sim import scenario


@settings(max_examples=200, deadline=None)
@given(hnp.arrays(np.float64, st.integers(1, 1000),
                  elements=st.floats(-1e6, 1e6, allow_nan=False)))
def test_mean_of_is_numpy_mean_bitwise(values: np.ndarray) -> None:
    """The compiled slope trigger and the Python bookkeeping agree to the last bit."""
    assert mean_of(values) == np.mean(values)


def _loop_and_physics(overrides: list[str]) -> tuple[ClosedLoop, OdePhysics]:
    sc = scenario.load("example1", ["worm.n=4", "gait.start=[1]", *overrides])
    loop = ClosedLoop(sc)
    physics = OdePhysics(sc.worm, dt=sc.integration.dt, gravity=sc.ramp.gravity,
                         x0=loop.initial_positions())
    return loop, physics


def test_advance_in_pieces_equals_one_stretch() -> None:
    """Stopping anywhere (records, single steps) does not change the result, bitwise."""
    overrides = ["transition.enabled=true", "ramp.changes=[{at_mean_distance=0.5,slope_deg=45}]"]
    whole, whole_physics = _loop_and_physics(overrides)
    maxima = whole.new_maxima()
    step, reason = whole.advance(whole_physics, 0, 20000, maxima)
    assert (step, reason) == (20000, StopReason.END)
    parts, parts_physics = _loop_and_physics(overrides)
    part_maxima = parts.new_maxima()
    step, reasons = 0, []
    while step < 20000:
        stop = step + 1 if step % 997 < 3 else 20000
        step, reason = parts.advance(parts_physics, step, stop, part_maxima, record_every=250)
        reasons.append(reason)
    assert StopReason.RECORD in reasons
    assert whole.slope_changes == parts.slope_changes and len(whole.slope_changes[0]) == 1
    assert whole.gait_changes == parts.gait_changes
    assert np.array_equal(whole_physics.x, parts_physics.x)
    assert np.array_equal(whole.gain, parts.gain)
    for a, b in zip(maxima, part_maxima, strict=True):
        assert np.array_equal(a, b)


def test_held_force_is_applied_without_the_controller() -> None:
    """With the controller off, u is what the caller holds, and the gain stays k0."""
    loop, physics = _loop_and_physics(["duration=1.0"])
    loop.controlled = False
    loop.signals.actuator_force[:] = 5.0
    k0 = loop.gain.copy()
    loop.advance(physics, 0, 1000, loop.new_maxima())
    assert np.all(loop.actuator_force == 5.0)
    assert np.array_equal(loop.gain, k0)


def test_a_live_slope_change_equals_the_scheduled_one() -> None:
    """set_slope_deg (a viewer's slider) at a step does what a scheduled change there does.

    The scheduled change is put at the mean advance the worm has at that step, so it fires
    right after it; both runs then agree bitwise, and record the same change.
    """
    s, end = 3000, 8000
    live, live_physics = _loop_and_physics(["transition.enabled=true"])
    maxima = live.new_maxima()
    live.advance(live_physics, 0, s, maxima)
    advance = float(np.mean(live_physics.x) - np.mean(live.initial_positions()))
    assert advance > 0
    assert live.set_slope_deg(0, 45.0, s * live.dt, live_physics.x)
    assert not live.set_slope_deg(0, 45.0, s * live.dt, live_physics.x)  # no change
    live_physics.set_slope(live.slope_rad)
    assert live.terrain.sin_slope[0] == np.sin(np.radians(45.0))
    live.advance(live_physics, s, end, maxima)

    change = f"ramp.changes=[{{at_mean_distance={advance!r},slope_deg=45}}]"
    scheduled, scheduled_physics = _loop_and_physics(["transition.enabled=true", change])
    scheduled.advance(scheduled_physics, 0, end, scheduled.new_maxima())
    assert scheduled.slope_changes[0][0]["t"] == s * scheduled.dt  # it fired at step s
    assert live.slope_changes == scheduled.slope_changes
    assert np.array_equal(live_physics.x, scheduled_physics.x)
    assert live.gait_changes == scheduled.gait_changes


def test_a_live_slope_outside_the_range_is_refused() -> None:
    loop, physics = _loop_and_physics([])
    with pytest.raises(ParameterError, match="ramp.slope_deg"):
        loop.set_slope_deg(0, 90.0, 0.0, physics.x)
