"""Bad input gets a one-line error naming the key and the value, exit code 2, no traceback;
a run that diverges says when and in what, and keeps what it computed (exit code 1)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mjworm import cli
from mjworm.core import params
from mjworm.core.loop import ClosedLoop, StopReason
from mjworm.engines.ode import OdePhysics
from mjworm.sim import run as runner
from mjworm.sim import scenario

MJWORM = Path(sys.executable).with_name("mjworm")


def run_cli(capsys: pytest.CaptureFixture, *argv: str) -> tuple[int, str]:
    code = cli.main(list(argv))
    return code, capsys.readouterr().err


def assert_one_line_error(err: str, *needles: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("mjworm: error: ") and "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


# (override, text the message must contain: the key, then the value)
BAD_OVERRIDES = [
    ("worm.nn=3", "worm.nn", "did you mean worm.n"),
    ("wrom.n=3", "wrom", "did you mean worm"),
    ("gait.frequncy=0.1", "gait.frequncy", "did you mean gait.frequency"),
    ("duraton=5", "duraton", "did you mean duration"),
    ('worm.n="ten"', "worm.n", "'ten'", "integer"),
    ("worm.mass=true", "worm.mass", "True", "number"),
    ('gait.start="1"', "gait.start", "'1'", "list"),
    ("gait.start=[1.5]", "gait.start[0]", "1.5", "integer"),
    ("worm=3", "worm", "3", "table"),
    ("worm.n=1", "worm.n", "1", ">= 2"),
    ("worm.mass=0", "worm.mass", "0", "> 0"),
    ("worm.stiffness=-1", "worm.stiffness", "-1", "> 0"),
    ("worm.damping=0.0", "worm.damping", "0.0", "> 0"),
    ("worm.mass=nan", "worm.mass", "nan", "finite"),
    ("worm.mass=1e999", "worm.mass", "inf", "finite"),
    ("gait.epsilon=1", "gait.epsilon", "1", "(0, 1)"),
    ("gait.epsilon=0", "gait.epsilon", "0", "(0, 1)"),
    ("gait.epsilon=-0.2", "gait.epsilon", "-0.2", "(0, 1)"),
    ("gait.a=0", "gait.a", "0"),
    ("gait.direction=x", "gait.direction", "'x'", "'l' or 'r'"),
    ("gait.direction=R", "gait.direction", "'R'"),
    ("gait.frequency=0", "gait.frequency", "0", "> 0"),
    ("gait.frequency=-0.1", "gait.frequency", "-0.1"),
    ("gait.frequency=fast", "gait.frequency", "'fast'"),
    ("gait.frequency=1e6", "gait.frequency", "1000000", "shorter than integration.dt"),
    ("ramp.slope_deg=0", "ramp.slope_deg", "0", "uphill"),
    ("ramp.slope_deg=-20", "ramp.slope_deg", "-20", "uphill"),
    ("ramp.slope_deg=90", "ramp.slope_deg", "90", "(-90, 90)"),
    ("ramp.slope_deg=-90", "ramp.slope_deg", "-90", "(-90, 90)"),
    ("ramp.slope_deg=120.5", "ramp.slope_deg", "120.5", "(-90, 90)"),
    ("integration.dt=0", "integration.dt", "0", "> 0"),
    ("integration.dt=-2e-4", "integration.dt", "-0.0002", "> 0"),
    ("integration.scheme=explicit", "integration.dt", "0.001", "too large for a stable run"),
    ("integration.scheme=trapezoid", "integration.scheme", "'trapezoid'", "'implicit'"),
    ("duration=0", "duration", "0", "> 0"),
    ("duration=-40", "duration", "-40", "> 0"),
    ("worm.n=99999999999999999999999", "worm.n", "99999999999999999999999", "<= 1000"),
]


@pytest.mark.parametrize("override, needles", [(o, n) for o, *n in BAD_OVERRIDES],
                         ids=[o for o, *_ in BAD_OVERRIDES])
def test_bad_value_is_one_line_naming_key_and_value(capsys, tmp_path, override, needles):
    code, err = run_cli(capsys, "run", "example1", "--backend", "ode", "--set", override,
                        "--out", str(tmp_path / "out"))
    assert code == 2
    assert_one_line_error(err, *needles)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("overrides, needles", [
    (["gait.a=10", "gait.start=[0,1,2,3,4,5,6,7,8,9]"], ("gait.a", "10", "[1, N-1]")),
    (["worm.n=4", "gait.a=4", "gait.start=[0,1,2,3]"], ("gait.a", "4", "[1, 3]")),
    (["gait.a=2", "gait.start=[1,3]"], ("gait.start", "[1, 3]", "consecutive")),
    (["gait.a=3", "gait.start=[9,0,2]"], ("gait.start", "[9, 0, 2]", "consecutive")),
    (["gait.start=[1,2]"], ("gait.start", "[1, 2]", "a = 1")),
    (["gait.a=2", "gait.start=[4]"], ("gait.start", "[4]", "a = 2")),
    (["gait.start=[10]"], ("gait.start", "[10]", "[0, N-1]")),
    (["ramp.slope_deg=0", "gait.frequency=0.1"], ()),  # valid: f given in Hz on flat ground
], ids=["a=N", "a=N small", "gap", "gap wrapped", "too many", "too few", "index", "flat Hz"])
def test_gait_against_the_worm(capsys, tmp_path, overrides, needles):
    argv = ["run", "example1", "--backend", "ode", "--out", str(tmp_path), "--quiet",
            "--set", "duration=0.01"]
    code, err = run_cli(capsys, *argv, *sum((["--set", o] for o in overrides), []))
    if not needles:
        assert code == 0, err
        return
    assert code == 2
    assert_one_line_error(err, *needles)


@pytest.mark.parametrize("assignment, needle", [
    ("worm.n", "KEY=VALUE"), ("=3", "dotted name"), ("worm..n=3", "dotted name"),
    ("worm.n=", "VALUE is empty"), ("gait.start=[1,", "TOML syntax"),
    ("worm.n=3\nworm.mass=2", "one value"), ("gait.direction=l r", "TOML syntax"),
    ("worm.n w=3", "dotted name"),
])
def test_bad_set_syntax(capsys, tmp_path, assignment, needle):
    code, err = run_cli(capsys, "run", "example1", "--backend", "ode", "--set", assignment,
                        "--out", str(tmp_path))
    assert code == 2
    assert_one_line_error(err, "--set", needle)


@pytest.mark.parametrize("text, line", [
    ("[worm\nn = 3\n", 1), ("[worm]\nn = = 3\n", 2), ('name = "x"\n[gait]\nstart = [1,\n', 3),
    ("duration = 40\nduration = 20\n", 2),
])
def test_malformed_toml_names_the_file_and_line(capsys, tmp_path, text, line):
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    code, err = run_cli(capsys, "run", str(path), "--backend", "ode", "--out", str(tmp_path))
    assert code == 2
    assert_one_line_error(err, f"{path}:{line}", "malformed TOML")


def test_unknown_scenario_name_suggests_one(capsys, tmp_path):
    code, err = run_cli(capsys, "run", "exampel1", "--backend", "ode", "--out", str(tmp_path))
    assert code == 2
    assert_one_line_error(err, "'exampel1'", "did you mean 'example1'")


def test_console_script_exits_2_with_one_line_and_no_traceback(tmp_path):
    done = subprocess.run([str(MJWORM), "run", "example1", "--backend", "ode", "--set",
                           "worm.n=1", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 2
    assert done.stdout == ""
    assert_one_line_error(done.stderr, "worm.n = 1", ">= 2")


# -- the stability bound of the explicit step ---------------------------------------------

def _step_matrix(worm: params.WormParams, gain: float, kappa: float, dt: float) -> np.ndarray:
    """The linear map of one OdePhysics step under u = k (e + kappa e'), by finite differences.

    All masses move forward fast, so no spike acts and the map is affine in (x, v).
    """
    n = worm.n
    base = np.concatenate([-np.arange(n) * worm.rest_length, np.full(n, 50.0)])

    def step(state: np.ndarray) -> np.ndarray:
        physics = OdePhysics(worm, dt=dt, gravity=0.0, x0=state[None, :n])
        physics.v[:] = state[n:]
        length = physics.x[:, :-1] - physics.x[:, 1:]
        rate = physics.v[:, :-1] - physics.v[:, 1:]
        u = gain * (length - worm.rest_length + kappa * rate)
        physics.step(u, np.zeros(1))
        return np.concatenate([physics.x[0], physics.v[0]])

    origin = step(base)
    return np.stack([step(base + 1e-3 * e) - origin for e in np.eye(2 * n)], axis=1) / 1e-3


@pytest.mark.parametrize("n, gain", [(10, 766.0), (4, 300.0), (7, 10.0)])
def test_stability_bound_is_where_the_step_turns_unstable(n, gain):
    """The spectral radius of the real integrator's step crosses 1 at max_stable_dt."""
    worm = params.WormParams(n=n)
    controller = params.ControllerParams()
    limit = params.max_stable_dt(worm, controller, gain)
    radius = {f: max(abs(np.linalg.eigvals(_step_matrix(worm, gain, controller.kappa,
                                                         f * limit))))
              for f in (0.98, 1.02)}
    # (the rigid translation is a double eigenvalue 1; finite differences blur it by ~1e-8)
    assert radius[0.98] <= 1.0 + 1e-6 < 1.001 < radius[1.02]
    assert params.max_stable_gain(worm, controller, limit) == pytest.approx(gain, rel=1e-9)


def test_example1_bound_matches_design_numerics(example1):
    """DESIGN §1: a damper k kappa of 700-800 N s/m; the explicit step must be below ~6.6e-4 s
    at the measured k = 766 N/m (the paper's runs took 2e-4 s); Example 1's implicit step,
    1e-3 s, is far inside the implicit bound."""
    limit = params.max_stable_dt(example1.worm, example1.controller, 766.0)
    assert 6.0e-4 < limit < 7.0e-4
    assert 2e-4 < limit
    assert params.expected_gain(example1) < 766.0  # conservative: never above the real gain
    assert example1.integration.scheme == "implicit"
    assert 10 * example1.integration.dt < params.max_stable_dt(
        example1.worm, example1.controller, params.expected_gain(example1), "implicit")


def test_a_too_large_implicit_step_is_refused():
    """Above the springs' limit 2 / w the implicit step is refused too, naming the value."""
    with pytest.raises(params.ParameterError, match="integration.dt = 0.05: too large"):
        scenario.load("example1", ["integration.dt=0.05", "integration.record_dt=0.05"])


def test_run_stops_when_the_gain_passes_the_bound(example1, tmp_path, monkeypatch):
    """dt = 7e-4 passes the load check, but Example 1's gain rises past the bound (727 N/m):
    the run stops there, and without the check the state really blows up."""
    from dataclasses import replace

    sc = replace(example1, duration=39.9,  # 57000 steps: a duration is a multiple of dt
                 integration=replace(example1.integration, dt=7e-4, record_dt=0.014,
                                     scheme="explicit"))
    scenario.check(sc)
    guarded = runner.simulate(sc, "ode")
    assert guarded.error and "gain k" in guarded.error and "stability limit" in guarded.error
    limit = params.max_stable_gain(sc.worm, sc.controller, sc.integration.dt, "explicit")
    assert guarded.trajectory["gain"][-1] > limit >= guarded.trajectory["gain"][-2]
    assert np.all(np.isfinite(guarded.trajectory["x"]))
    monkeypatch.setattr(params, "max_stable_gain", lambda *args: math.inf)
    from mjworm.core.bodies import line  # the line body's gain limit, which the guard reads
    monkeypatch.setattr(line, "max_stable_gain", lambda *args: math.inf)
    unguarded = runner.simulate(sc, "ode")
    assert unguarded.error and "not finite" not in unguarded.error.split(":")[0]
    assert " is nan" in unguarded.error or " is inf" in unguarded.error
    assert unguarded.summary["t_end"] > guarded.summary["t_end"]


# -- divergence: a NaN injected mid-run ------------------------------------------------------

class FaultyPhysics(OdePhysics):
    """The ODE physics whose gravity turns NaN from one exact step on (see _faulty_advance)."""

    fault_step = 12_345  # the NaN enters in the step that ends at fault_step * dt
    faulty = False


def _faulty_advance(original):
    """ClosedLoop.advance that ends a stretch before the fault step and then sets the NaN.

    The engine's state keeps its type (no new compiled signature in the package's cache).
    """
    def advance(self, physics, step, stop, maxima, **options):
        fault = FaultyPhysics.fault_step - 1
        if isinstance(physics, FaultyPhysics) and not physics.faulty and step <= fault < stop:
            step, reason = original(self, physics, step, fault, maxima, **options)
            if reason != StopReason.END:
                return step, reason
            physics.state = physics.state._replace(gravity=math.nan)
            physics.faulty = True
        return original(self, physics, step, stop, maxima, **options)
    return advance


def test_nan_mid_run_stops_with_time_and_quantity_and_keeps_the_trajectory(
        capsys, tmp_path, monkeypatch):
    def make(sc, backend, x0):
        return FaultyPhysics(sc.worm, dt=sc.integration.dt, gravity=sc.ramp.gravity, x0=x0)

    monkeypatch.setattr(runner, "make_physics", make)
    monkeypatch.setattr(ClosedLoop, "advance", _faulty_advance(ClosedLoop.advance))
    out = tmp_path / "out"
    code, err = run_cli(capsys, "run", "example1", "--backend", "ode", "--set", "duration=5",
                        "--set", "integration.scheme=explicit", "--set", "integration.dt=2e-4",
                        "--out", str(out), "--quiet")
    assert code == 1
    dt, record_dt = 2e-4, 0.01
    t_fault = FaultyPhysics.fault_step * dt  # the NaN enters in the step that ends here
    summary = json.loads((out / "summary.json").read_text())
    message = summary["error"]
    assert message in err and "velocity v is nan" in message.replace("position x", "velocity v")
    t_reported = float(message.split("t = ")[1].split(" s")[0])
    assert t_fault <= t_reported <= t_fault + record_dt
    trajectory = np.load(out / "trajectory.npz")
    t = trajectory["t"]
    assert t[-1] == pytest.approx(t_reported)
    finite = np.all(np.isfinite(trajectory["x"]), axis=1)
    assert finite[:-1].all() and not finite[-1]  # every sample up to the fault is kept
    assert len(t) == math.floor(t_reported / record_dt + 1e-9) + 1
    # the summary describes one instant, the last finite sample (the error says when it broke)
    assert summary["t_end"] == pytest.approx(t[-2]) and t[-2] < t_fault
    x = trajectory["x"]
    assert summary["head_distance"] == pytest.approx(x[-2, 0] - x[0, 0], abs=1e-12)
    assert summary["gain_final"] == pytest.approx(trajectory["gain"][-2])
    assert summary["gain_max"] >= np.max(trajectory["gain"][:-1])
    assert summary["max_spike_force"] >= np.max(trajectory["spike_force"][:-1])
    assert np.isfinite([summary[k] for k in ("max_spike_force", "max_abs_actuator_force",
                                              "gain_max", "mean_distance")]).all()


# One instance of every error class of mjworm.errors, built as the library builds it;
# test_every_error_class_has_an_example fails when a class is added without one.
ERROR_EXAMPLES = {
    "ParameterError": ("worm.n", 1, "must be an integer >= 2"),
    "ScenarioError": ("worm.nn", 3, "unknown key; did you mean worm.n?"),
    "UsageError": ("--out x: is a file, not a folder",),
    "SimulationDiverged": (2.47, "position x is nan (mass 0)", "all finite at t = 2.46 s"),
}


def _error_classes() -> dict[str, type[BaseException]]:
    import inspect

    from mjworm import errors

    return {name: cls for name, cls in vars(errors).items()
            if inspect.isclass(cls) and issubclass(cls, BaseException)
            and cls.__module__ == errors.__name__}


def test_every_error_class_has_an_example() -> None:
    assert set(_error_classes()) == set(ERROR_EXAMPLES)


def _same_error(back: BaseException, error: BaseException) -> None:
    assert type(back) is type(error)
    assert str(back) == str(error) and back.args == error.args
    assert vars(back) == vars(error)


@pytest.mark.parametrize("name", sorted(ERROR_EXAMPLES))
def test_every_error_pickles_to_an_equal_error(name) -> None:
    """Issue 33: a ParameterError raised in a sweep's worker broke the pool when unpickled
    (its __init__ takes three arguments, the default reduction passes one)."""
    import copy
    import pickle

    error = _error_classes()[name](*ERROR_EXAMPLES[name])
    error.__notes__ = ["a note added on the way"]
    for protocol in range(pickle.HIGHEST_PROTOCOL + 1):
        _same_error(pickle.loads(pickle.dumps(error, protocol)), error)
    _same_error(copy.copy(error), error)
    _same_error(copy.deepcopy(error), error)


def test_an_error_with_an_unpicklable_value_pickles_with_its_repr() -> None:
    import pickle

    from mjworm.errors import ParameterError, short_repr

    error = ParameterError("callback", lambda t: t, "must be None")
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is ParameterError and str(back) == str(error)
    assert back.key == "callback" and back.reason == "must be None"
    assert repr(back.value) == short_repr(error.value)


def test_an_error_raised_in_a_worker_process_arrives_whole() -> None:
    """The trip a sweep's errors take: raised in a spawned worker, unpickled here."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from mjworm.errors import ParameterError

    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, mp_context=context) as pool:
        future = pool.submit(scenario.load, "example1", ["worm.n=1"])
        with pytest.raises(ParameterError) as caught:
            future.result()
    assert caught.value.key == "worm.n" and caught.value.value == 1
