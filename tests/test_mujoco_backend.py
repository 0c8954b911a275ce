"""The MuJoCo backend: spikes in both modes, signs, slopes, batches, warnings, determinism."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from mjworm.core.params import (
    GaitParams,
    IntegrationParams,
    RampParams,
    Scenario,
    SpikeParams,
    WormParams,
)
from mjworm.engines.mujoco.physics import MujocoPhysics
from mjworm.engines.ode import OdePhysics
from mjworm.errors import SimulationDiverged
from mjworm.sim import run as runner

MODES = ("exact", "ratchet")


def scenario(mode: str = "exact", n: int = 10, **kwargs) -> Scenario:
    """The engines' own tests step the explicit scheme (the ratchet has no other)."""
    kwargs.setdefault("integration", IntegrationParams(scheme="explicit", dt=2e-4))
    return Scenario(worm=WormParams(n=n), spikes=SpikeParams(mode=mode), **kwargs)


def start(n: int, batch: int = 1, l0: float = 1.0) -> np.ndarray:
    return np.tile(-l0 * np.arange(n), (batch, 1))


def slopes(deg: float | list[float], batch: int = 1) -> np.ndarray:
    return np.radians(np.broadcast_to(np.asarray(deg, dtype=float), (batch,))).copy()


def noisy_controls(steps: int, batch: int, links: int, seed: int = 0,
                   scale: float = 15.0) -> np.ndarray:
    """Random actuator forces (N), smooth plus noise, (steps, B, links).

    At the default scale the links stay positive: a spatial tendon's length is a distance,
    so folded links (l_j < 0) are outside what the MuJoCo model represents.
    """
    rng = np.random.default_rng(seed)
    knots = rng.normal(0.0, scale, size=(steps // 500 + 2, batch, links))
    t = np.arange(steps) / 500
    i = t.astype(int)
    w = (t - i)[:, None, None]
    noise = rng.normal(0.0, 0.1 * scale, (steps, batch, links))
    return (1 - w) * knots[i] + w * knots[i + 1] + noise


def test_attributes_have_the_physics_shape() -> None:
    p = MujocoPhysics(scenario(n=5), x0=start(5, batch=3))
    assert p.x.shape == p.v.shape == (3, 5)
    assert np.array_equal(p.x, start(5, 3))
    assert np.all(p.v == 0.0)
    spike = p.step(np.zeros((3, 4)), slopes(30.0, 3))
    assert spike.shape == (3, 5)
    with pytest.raises(ValueError):
        MujocoPhysics(scenario(n=5), x0=np.zeros((2, 4)))


def test_make_physics_selects_this_backend() -> None:
    sc = scenario(n=4)
    assert isinstance(runner.make_physics(sc, "mujoco", start(4)), MujocoPhysics)


def test_exact_spikes_agree_with_the_ode_step_by_step() -> None:
    """Under the same noisy forces the exact mode follows the ODE backend to rounding."""
    n, batch, steps = 6, 2, 3000
    sc = scenario("exact", n=n)
    ode = OdePhysics(sc.worm, dt=sc.integration.dt, gravity=sc.ramp.gravity, x0=start(n, batch))
    mj = MujocoPhysics(sc, x0=start(n, batch))
    controls = noisy_controls(steps, batch, n - 1)
    alpha = slopes([30.0, 10.0], batch)
    for u in controls:
        f_ode = ode.step(u, alpha).copy()
        f_mj = mj.step(u, alpha)
        np.testing.assert_allclose(f_mj, f_ode, rtol=0, atol=1e-8)
    np.testing.assert_allclose(mj.x, ode.x, rtol=0, atol=1e-10)
    np.testing.assert_allclose(mj.v, ode.v, rtol=0, atol=1e-10)
    assert np.ptp(mj.x[:, 0]) > 0 or np.any(mj.x != start(n, batch))  # something moved


def test_ratchet_spikes_agree_with_the_ode_closely() -> None:
    n, steps = 6, 3000
    sc = scenario("ratchet", n=n)
    ode = OdePhysics(sc.worm, dt=sc.integration.dt, gravity=sc.ramp.gravity, x0=start(n))
    mj = MujocoPhysics(sc, x0=start(n))
    alpha = slopes(30.0)
    moved = 0.0
    for u in noisy_controls(steps, 1, n - 1, seed=1):
        ode.step(u, alpha)
        mj.step(u, alpha)
        moved = max(moved, float(np.max(np.abs(ode.x - start(n)))))
        assert np.max(np.abs(mj.x - ode.x)) < 1e-4
    assert moved > 0.01


@pytest.mark.parametrize("mode", MODES)
def test_ratchet_limit_is_the_running_maximum(mode: str) -> None:
    n = 5
    p = MujocoPhysics(scenario(mode, n=n), x0=start(n))
    peak = start(n)
    for u in noisy_controls(1000, 1, n - 1, seed=2):
        previous = peak
        p.step(u, slopes(30.0))
        peak = np.maximum(peak, p.x)
        # spikes: no backward motion (the ratchet's limit is soft and acts a step late)
        assert np.all(p.x >= previous - (1e-15 if mode == "exact" else 1e-5))
    if mode == "ratchet":
        assert np.array_equal(p.model.jnt_range[:, 0], peak[0])
    else:
        assert not p.model.jnt_limited.any()


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("slope_deg", [30.0, 60.0])
def test_static_hold(mode: str, slope_deg: float) -> None:
    """Without actuation every spike carries m g sin(alpha) and nothing moves."""
    n, mass = 7, 1.3
    sc = scenario(mode, n=n, ramp=RampParams(slope_deg=slope_deg))
    sc = dataclasses.replace(sc, worm=WormParams(n=n, mass=mass))
    p = MujocoPhysics(sc, x0=start(n))
    weight = mass * sc.ramp.gravity * math.sin(math.radians(slope_deg))
    for _ in range(2500):
        spike = p.step(np.zeros((1, n - 1)), slopes(slope_deg))
    np.testing.assert_allclose(spike, weight, rtol=1e-6)
    assert np.max(np.abs(p.x - start(n))) < 1e-6
    assert np.max(np.abs(p.v)) < 1e-9


def test_no_spike_force_downhill_free_of_load() -> None:
    """On a downhill ramp the unloaded worm slides: the spikes only hold backward motion."""
    n = 4
    p = MujocoPhysics(scenario("exact", n=n, ramp=RampParams(slope_deg=-10.0)), x0=start(n))
    for _ in range(500):
        spike = p.step(np.zeros((1, n - 1)), slopes(-10.0))
    assert np.all(spike == 0.0)
    assert np.all(p.v > 0.0)


@pytest.mark.parametrize("mode", MODES)
def test_positive_control_shortens_the_link(mode: str) -> None:
    n = 3
    sc = scenario(mode, n=n, ramp=RampParams(slope_deg=0.0))
    p = MujocoPhysics(sc, x0=start(n))
    u = np.array([[5.0, 0.0]])
    p.step(u, slopes(0.0))
    d = p.data
    # the motor force pulls the head back (held by its spike) and segment 1 forward
    assert d.qfrc_actuator[0] == pytest.approx(-5.0)
    assert d.qfrc_actuator[1] == pytest.approx(5.0)
    assert d.qfrc_actuator[2] == pytest.approx(0.0)
    for _ in range(200):
        p.step(u, slopes(0.0))
    length = p.x[0, 0] - p.x[0, 1]
    assert length < sc.worm.rest_length - 1e-3
    mujoco.mj_forward(p.model, d)
    assert d.ten_length[0] == pytest.approx(length)
    assert p.x[0, 0] == pytest.approx(0.0, abs=1e-6)  # the head did not move backward
    p2 = MujocoPhysics(sc, x0=start(n))
    for _ in range(200):
        p2.step(-u, slopes(0.0))
    assert p2.x[0, 0] - p2.x[0, 1] > sc.worm.rest_length + 1e-3


@pytest.mark.parametrize("mode", MODES)
def test_noisy_controls_raise_no_warning(mode: str) -> None:
    """1 s of stepping under noisy controls: no MuJoCo warning, finite state."""
    n, batch = 10, 2
    sc = scenario(mode, n=n)
    p = MujocoPhysics(sc, x0=start(n, batch))
    steps = round(1.0 / sc.integration.dt)
    alpha = slopes([30.0, 45.0], batch)
    for u in noisy_controls(steps, batch, n - 1, seed=3):
        spike = p.step(u, alpha)
    assert not p.data.warning.number.any()
    assert np.all(np.isfinite(p.x)) and np.all(np.isfinite(spike))
    assert p.time == pytest.approx(1.0)


@pytest.mark.parametrize("mode", MODES)
def test_warning_raises_simulation_diverged(mode: str) -> None:
    p = MujocoPhysics(scenario(mode, n=4), x0=start(4))
    p.step(np.zeros((1, 3)), slopes(30.0))
    with pytest.raises(SimulationDiverged, match="BADCTRL"):
        p.step(np.full((1, 3), np.nan), slopes(30.0))


def test_autoreset_is_off() -> None:
    p = MujocoPhysics(scenario(n=4), x0=start(4))
    assert p.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_AUTORESET


@pytest.mark.parametrize("mode", MODES)
def test_slope_change_turns_the_ramp(mode: str) -> None:
    """After a change to 60 deg each spike carries m g sin 60, and the worm stays in place."""
    n = 5
    p = MujocoPhysics(scenario(mode, n=n), x0=start(n))
    for _ in range(100):
        p.step(np.zeros((1, n - 1)), slopes(30.0))
    centre = p.data.xipos[1 + 1:].mean(axis=0).copy()  # the segments, after world and ramp
    steep = slopes(60.0)
    for _ in range(2000):
        spike = p.step(np.zeros((1, n - 1)), steep)
    np.testing.assert_allclose(spike, 9.806 * math.sin(math.radians(60.0)), rtol=1e-6)
    np.testing.assert_allclose(p.data.xipos[2:].mean(axis=0), centre, atol=1e-6)
    ramp = p.model.body("ramp").id
    np.testing.assert_allclose(p.data.xmat[ramp].reshape(3, 3)[:, 0],
                               [math.cos(math.radians(60)), 0, math.sin(math.radians(60))],
                               atol=1e-12)


def test_batch_worms_have_their_own_slopes() -> None:
    n, batch = 4, 3
    p = MujocoPhysics(scenario("exact", n=n), x0=start(n, batch))
    degrees = [10.0, 30.0, 60.0]
    for _ in range(300):
        spike = p.step(np.zeros((batch, n - 1)), slopes(degrees, batch))
    expected = 9.806 * np.sin(np.radians(degrees))
    np.testing.assert_allclose(spike, np.repeat(expected[:, None], n, axis=1), rtol=1e-9)


def test_batch_equals_single_worms() -> None:
    """Each chain of a batch moves exactly like the same worm alone."""
    n, batch, steps = 4, 3, 1500
    sc = scenario("ratchet", n=n)
    controls = noisy_controls(steps, batch, n - 1, seed=4)
    together = MujocoPhysics(sc, x0=start(n, batch))
    alone = [MujocoPhysics(sc, x0=start(n)) for _ in range(batch)]
    alpha = slopes(30.0, batch)
    for u in controls:
        together.step(u, alpha)
        for b, p in enumerate(alone):
            p.step(u[b : b + 1], alpha[b : b + 1])
    for b, p in enumerate(alone):
        np.testing.assert_allclose(together.x[b], p.x[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("mode", MODES)
def test_runs_are_bitwise_repeatable(mode: str) -> None:
    sc = Scenario(duration=1.0, spikes=SpikeParams(mode=mode),
                  gait=GaitParams(a=2, start=(2, 3)),
                  integration=IntegrationParams(dt=2e-4, record_dt=0.01, scheme="explicit"))
    first = runner.simulate(sc, "mujoco")
    second = runner.simulate(sc, "mujoco")
    assert first.error is None and second.error is None
    assert first.trajectory.keys() == second.trajectory.keys()
    for key, value in first.trajectory.items():
        assert np.array_equal(value, second.trajectory[key]), key
    assert first.summary["head_distance"] == second.summary["head_distance"]
    assert np.ptp(first.trajectory["x"][:, 0]) > 0.0
