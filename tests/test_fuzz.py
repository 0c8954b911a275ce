"""Fuzzing the scenario loader, ``--set`` parsing and gait construction with hypothesis.

Whatever the input, the only exception allowed is the validation error
(:class:`~mjworm.sim.scenario.ScenarioError`, a :class:`~mjworm.core.params.ParameterError`), and
its
message is one line naming a key.
"""

from __future__ import annotations

import dataclasses
import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mjworm.core.gait import Gait
from mjworm.core.params import Scenario
from mjworm.errors import ParameterError
from mjworm.sim import scenario

FUZZ = settings(max_examples=300, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])

#: Every key the schema knows, so that fuzzed tables often reach the value checks.
KNOWN = {name: [f.name for f in dataclasses.fields(cls)]
         for name, cls in scenario.SECTIONS.items()}
DOTTED = [f"{s}.{k}" for s, keys in KNOWN.items() for k in keys] + list(scenario.TOP_LEVEL)

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(), st.integers(min_value=-10, max_value=12),
    st.integers(min_value=10**300, max_value=10**400), st.floats(allow_nan=True),
    st.floats(min_value=-100, max_value=100), st.sampled_from([0.0, -0.0, 1e-300, 1e300]),
    st.text(max_size=12), st.sampled_from(["max", "l", "r", "wave", "sinusoid", "peak",
                                           "planar", "line", "serpenoid", "ellipse"]),
)
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=5),
    st.dictionaries(st.sampled_from(["a", "start", "direction", "at_mean_distance",
                                     "slope_deg", "x"]), inner, max_size=4)), max_leaves=12)


def _table(section: str) -> st.SearchStrategy:
    keys = st.one_of(st.sampled_from(KNOWN[section]), st.text(max_size=8))
    return st.dictionaries(keys, values, max_size=4)


raw_scenarios = st.fixed_dictionaries({}, optional={
    **{name: _table(name) for name in KNOWN},
    "name": values, "duration": values, "descripton": values,
}) | st.dictionaries(st.text(max_size=10), values, max_size=3)


def _only_validation_errors(call) -> Scenario | None:
    try:
        return call()
    except ParameterError as exc:
        assert isinstance(exc, scenario.ScenarioError), type(exc)
        message = str(exc)
        shown = exc.key if exc.key.isprintable() else repr(exc.key)
        assert message.isprintable() and message.startswith(f"{shown} = ")
        return None


@FUZZ
@given(raw_scenarios)
def test_from_dict_raises_only_scenario_errors(raw) -> None:
    result = _only_validation_errors(lambda: scenario.from_dict(raw))
    if result is not None:
        assert isinstance(result, Scenario)
        assert math.isfinite(result.duration) and result.duration > 0


@FUZZ
@given(st.text(max_size=200))
def test_toml_text_raises_only_scenario_errors(text) -> None:
    _only_validation_errors(lambda: scenario.from_dict(scenario.parse_toml(text, "fuzz.toml")))


toml_lines = st.lists(st.one_of(
    st.sampled_from(["[worm]", "[gait]", "[ramp]", "[integration]", "[[ramp.changes]]",
                     "[transition]", "[controller]", "[spikes]", "[wrom]"]),
    st.builds(lambda k, v: f"{k} = {v}", st.sampled_from(sum(KNOWN.values(), []) + ["n"]),
              st.sampled_from(["1", "0", "-3", "2.5", "1e400", "nan", "inf", '"x"', "[1,2]",
                               "true", '"max"', "[[1]]", "{a=1}", "9" * 30, ""])),
    st.text(max_size=15)), max_size=8)


@FUZZ
@given(toml_lines)
def test_toml_documents_raise_only_scenario_errors(lines) -> None:
    text = "\n".join(lines)
    _only_validation_errors(lambda: scenario.from_dict(scenario.parse_toml(text, "fuzz.toml")))


@FUZZ
@given(st.lists(st.text(max_size=30), max_size=3))
def test_arbitrary_overrides_raise_only_scenario_errors(body, assignments) -> None:
    _only_validation_errors(lambda: scenario.load(body.task, assignments))


override_values = st.one_of(
    st.text(max_size=20), st.integers().map(str), st.floats().map(repr),
    st.sampled_from(["[1,2]", "[0]", "[]", '"l"', "max", "true", "1e999", "-0", "[1,", "{a=1}",
                     "1\nworm.n=3", "3 # comment", "'single'", "[[1]]"]))


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(DOTTED + ["worm", "wrom.n", "worm.n.x", "a..b"]),
                          override_values), max_size=3))
def test_overrides_of_known_keys_raise_only_scenario_errors(body, pairs) -> None:
    assignments = [f"{key}={value}" for key, value in pairs]
    result = _only_validation_errors(lambda: scenario.load(body.task, assignments))
    if result is not None:
        scenario.check(result)  # a loaded scenario passes its own cross-field checks


@FUZZ
@given(st.text(max_size=40))
def test_parse_override_raises_only_scenario_errors(text) -> None:
    parsed = _only_validation_errors(lambda: scenario.parse_override(text))
    if parsed is not None:
        key, _ = parsed
        assert text.split("=", 1)[0].strip() == key


anything = st.one_of(st.integers(), st.integers(min_value=-3, max_value=12), st.floats(),
                     st.booleans(), st.none(), st.text(max_size=3))


@FUZZ
@given(n=st.integers(min_value=2, max_value=12) | anything,
       a=st.integers(min_value=1, max_value=11) | anything,
       start=st.one_of(st.lists(anything, max_size=12).map(tuple), st.lists(anything),
                       st.lists(st.integers(min_value=-2, max_value=12), max_size=12), anything),
       direction=st.sampled_from(["l", "r"]) | st.sampled_from(["L", "", "lr"]) | anything)
def test_gait_construction_raises_only_parameter_errors(n, a, start, direction) -> None:
    try:
        gait = Gait(n=n, a=a, start=start, direction=direction)
    except ParameterError as exc:
        assert exc.key in ("worm.n", "gait.a", "gait.start", "gait.direction")
        return
    # An accepted gait is what the paper allows: a consecutive resting points mod N.
    assert 1 <= gait.a < gait.n and gait.direction in ("l", "r")
    assert sorted(gait.start) == sorted({(gait.start[0] + i) % gait.n for i in range(gait.a)})
    assert gait.rest_table().sum(axis=1).tolist() == [gait.a] * gait.n


# -- the command line: any option values give a one-line error (exit 2) or reach the work --

class _ReachedTheWork(Exception):
    """Raised in place of a simulation: the options passed every check."""


def _cli_outcome(argv: list[str]) -> tuple[int | None, str]:
    """(exit code, stderr) of ``mjworm ARGV``; code None when the work would have started."""
    import contextlib
    import io

    from mjworm import cli

    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = cli.main(argv)
    except _ReachedTheWork:
        return None, err.getvalue()
    return code, err.getvalue()


option_values = st.one_of(
    st.text(max_size=12), st.sampled_from(["", " ", "0", "-1", "nan", "inf", "1e400", "1e-9",
                                           "3", "x.mp4", "x.txt", "/", "a,b", ",", "0,0,0"]),
    st.integers(min_value=-5, max_value=10**6).map(str), st.floats().map(repr))
run_options = st.lists(st.tuples(st.sampled_from(
    ["--fps", "--width", "--height", "--speed", "--camera", "--video", "--out", "--backend",
     "--set"]), option_values), max_size=4)
rank_options = st.lists(st.tuples(st.sampled_from(
    ["--n", "--a", "--weights", "--transient-periods", "--stationary-periods", "--threads",
     "--out", "--backend", "--set"]), option_values), max_size=4)


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(command=st.sampled_from(["run", "rank"]), data=st.data())
def test_cli_options_give_one_line_errors(body, command, data, tmp_path, monkeypatch) -> None:
    from mjworm.sim import run as runner
    from mjworm.studies import ranking

    def reached(*args, **kwargs):
        raise _ReachedTheWork

    monkeypatch.setattr(runner, "simulate", reached)
    monkeypatch.setattr(ranking, "rank", reached)
    monkeypatch.chdir(tmp_path)
    pairs = data.draw(run_options if command == "run" else rank_options)
    argv = [command] + ([body.task, "--quiet"] if command == "run" else ["--quiet"])
    if command == "rank" and not any(flag == "--n" for flag, _ in pairs):
        argv += ["--n", "4"]
    for flag, value in pairs:
        argv += [flag, value]
    code, err = _cli_outcome(argv)
    if code is None:
        return
    assert code == 2, (argv, err)
    assert "Traceback" not in err and len(err.strip().splitlines()) >= 1
    if not err.startswith("usage:"):  # argparse prints its usage, then one line
        assert len(err.strip().splitlines()) == 1, (argv, err)


# -- the files a run reads back: summary.json, trajectory.npz, stream folders ---------------

def _finished_run(folder, body):
    from mjworm.sim import results
    from mjworm.sim import run as runner

    sc = body.scenario("duration=0.2", "integration.record_dt=0.02")
    result = runner.simulate(sc, body.backend, stream_dir=folder / "trajectory.stream")
    results.write_outputs(result, folder)
    return folder


#: the files of each body's finished run (:func:`_run_bytes`), by body
_RUN_CACHE: dict[str, dict[str, bytes]] = {}


def _run_bytes(tmp_path_factory, body) -> dict[str, bytes]:
    if body.body not in _RUN_CACHE:
        folder = _finished_run(tmp_path_factory.mktemp("fuzzrun"), body)
        files = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
        stream = folder / "trajectory.stream"
        if stream.is_dir():
            files.update({f"stream/{p.name}": p.read_bytes() for p in stream.iterdir()})
        _RUN_CACHE[body.body] = files
    return _RUN_CACHE[body.body]


def _mutate(data: bytes, draw) -> bytes:
    kind = draw(st.sampled_from(["truncate", "flip", "replace", "append"]))
    if kind == "truncate":
        return data[:draw(st.integers(min_value=0, max_value=len(data)))]
    if kind == "flip" and data:
        i = draw(st.integers(min_value=0, max_value=len(data) - 1))
        return data[:i] + bytes([data[i] ^ draw(st.integers(1, 255))]) + data[i + 1:]
    if kind == "replace":
        return draw(st.binary(max_size=200))
    return data + draw(st.binary(max_size=50))


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_corrupt_run_folder_gives_one_line_errors(body, data, tmp_path_factory) -> None:
    from mjworm.errors import UsageError
    from mjworm.sim import results

    files = _run_bytes(tmp_path_factory, body)
    folder = tmp_path_factory.mktemp("corrupt")
    name = data.draw(st.sampled_from(["summary.json", "trajectory.npz"]))
    for file in ("summary.json", "trajectory.npz"):
        content = files[file]
        (folder / file).write_bytes(_mutate(content, data.draw) if file == name else content)
    try:
        summary, trajectory, sc = results.read_run(folder)
    except UsageError as exc:
        assert "\n" not in str(exc) and str(folder) in str(exc)
        return
    # what is accepted is whole: one worm of the scenario's N, every field per sample
    assert sc.worm.body == body.body
    assert results.trajectory_problem(trajectory, sc.worm.n, body=body.body) == ""


@settings(max_examples=100, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_corrupt_stream_folder_raises_only_clear_errors(body, data, tmp_path_factory
                                                          ) -> None:
    from mjworm.sim import recording

    files = {k[len("stream/"):]: v for k, v in _run_bytes(tmp_path_factory, body).items()
             if k.startswith("stream/")}
    assert files, "the run's stream folder is kept when stream_dir is given"
    folder = tmp_path_factory.mktemp("badstream")
    name = data.draw(st.sampled_from(sorted(files)))
    for file, content in files.items():
        (folder / file).write_bytes(_mutate(content, data.draw) if file == name else content)
    try:
        arrays = recording.read_stream(folder)
    except (FileNotFoundError, ValueError) as exc:
        assert "\n" not in str(exc)
        return
    rows = len(arrays["t"])
    assert all(len(arrays[k]) == rows for k in arrays)
