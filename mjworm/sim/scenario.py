"""Scenario files: TOML in ``tasks/``, with ``--set`` overrides by dotted key.

Schema (every key optional; defaults are the paper's Table 4)::

    name, description, duration            # s
    [worm]        n, mass, stiffness, damping, rest_length
    [controller]  lam, kappa, t_d, gamma, sigma, k0
    [gait]        a, start, direction, epsilon, frequency (Hz or "max"), reference
    [ramp]        slope_deg, gravity, changes = [{at_mean_distance, slope_deg}, ...]
    [transition]  enabled, gaits, gait_table, weight_spike, weight_actuator, gain_spike,
                  gain_actuator, spike_force_max, actuator_force_max, safety_factor,
                  actuator_limit, load_measure, frequency_floor
    [spikes]      mode ("exact" | "ratchet")
    [ground]      model ("spikes" | "coulomb"), mu_forward, mu_backward, mu_static_forward,
                  mu_static_backward (inf allowed for the backward ones), solver
    [integration] dt, record_dt            # s

Every error is a :class:`ScenarioError` (a :class:`~mjworm.core.params.ParameterError`) whose
message names the key and the value.
"""

from __future__ import annotations

import dataclasses
import difflib
import errno
import functools
import importlib.resources
import math
import os
import re
import stat
import tomllib
import types
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mjworm.core import gait as gaits
from mjworm.core.loop import body_named, scenario_gait, start_frequency
from mjworm.core.params import (
    ControllerParams,
    GaitParams,
    GroundParams,
    IntegrationParams,
    RampParams,
    Scenario,
    SlopeChange,
    SpikeParams,
    TransitionParams,
    WormParams,
)
from mjworm.errors import ParameterError, ScenarioError, short_repr

#: The scenario's tables and the dataclass behind each.
SECTIONS: dict[str, type] = {
    "worm": WormParams,
    "controller": ControllerParams,
    "gait": GaitParams,
    "ramp": RampParams,
    "transition": TransitionParams,
    "spikes": SpikeParams,
    "ground": GroundParams,
    "integration": IntegrationParams,
}
#: Keys whose value may be inf (TOML ``inf``): no backward motion.
INFINITE_KEYS = ("ground.mu_backward", "ground.mu_static_backward")
TOP_LEVEL = ("name", "description", "duration")
NESTED: dict[str, dict[str, type]] = {
    "ramp.changes": {"at_mean_distance": float, "slope_deg": float},
    "transition.gait_table": {"a": int, "start": list, "direction": str},
}


#: The package of the bundled scenario files: the repository's ``tasks/``, mapped into the
#: package at build time (pyproject.toml), in an editable install and in a wheel alike.
TASKS_PACKAGE = "mjworm.tasks"
#: The environment variable naming another folder of scenario files.
TASKS_ENV = "MJWORM_TASKS"


def tasks_dir() -> Path:
    """The folder of the bundled scenario files (``$MJWORM_TASKS`` overrides it)."""
    env = os.environ.get(TASKS_ENV)
    if env:
        return Path(env)
    # An installed package (wheel or editable) lies on disk, so its files are a real folder.
    return Path(os.fspath(importlib.resources.files(TASKS_PACKAGE)))


def list_tasks() -> list[str]:
    """Names of the scenario files in :func:`tasks_dir`."""
    return sorted(p.stem for p in tasks_dir().glob("*.toml"))


def is_bare_name(name_or_path: str | os.PathLike) -> bool:
    """True for a name like ``example1``: no folder separator and no suffix."""
    text = os.fspath(name_or_path)
    separators = [os.sep] + ([os.altsep] if os.altsep else [])
    return (bool(text) and text not in (".", "..") and not any(c in text for c in separators)
            and Path(text).suffix == "")


def resolve(name_or_path: str | os.PathLike) -> Path:
    """The scenario file for a path, or for the bare name of a file in ``tasks/``.

    Only a bare name (:func:`is_bare_name`) is looked up in ``tasks/``; anything else is a
    path and must be a file.
    """
    text = os.fspath(name_or_path)
    if is_bare_name(text):
        candidate = tasks_dir() / f"{text}.toml"
        if candidate.is_file():
            return candidate
        known = list_tasks()
        hint = difflib.get_close_matches(text, known, n=1)
        suggestion = f"did you mean {hint[0]!r}?" if hint else f"known: {', '.join(known)}"
        raise ScenarioError("scenario", text,
                            f"no scenario of that name in {tasks_dir()} ({suggestion}); a "
                            f"file needs its path, e.g. ./{text}.toml")
    path = Path(text)
    try:
        info = path.stat()
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            reason = "is a loop of symbolic links"
        elif exc.errno in (errno.ENOENT, errno.ENOTDIR):
            toml = path.with_name(path.name + ".toml")
            reason = "no such file" + (f"; did you mean {str(toml)!r}?" if toml.is_file()
                                       else "")
        else:
            reason = f"cannot be read ({exc.strerror or exc})"
        raise ScenarioError("scenario", text, reason) from None
    if stat.S_ISDIR(info.st_mode):
        raise ScenarioError("scenario", text, "is a folder, not a scenario file")
    if not stat.S_ISREG(info.st_mode):
        raise ScenarioError("scenario", text, "is not a regular file")
    return path


def parse_toml(text: str, source: str = "<string>") -> dict[str, Any]:
    """Parse TOML text, turning a syntax error into a ScenarioError naming the place.

    The error's key is ``source:LINE`` and its value the offending line.
    """
    text = text.removeprefix("\ufeff")  # a UTF-8 byte-order mark, as some editors write
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        reason = str(exc)
        match = re.search(r"\(at line (\d+), column \d+\)", reason)
        lines = text.splitlines()
        if match is None:  # "(at end of document)"
            number = max(1, len(lines))
        else:
            number = int(match.group(1))
        line = lines[number - 1] if 0 < number <= len(lines) else ""
        raise ScenarioError(f"{source}:{number}", line, f"malformed TOML: {reason}") from None


def load_raw(name_or_path: str | os.PathLike) -> dict[str, Any]:
    """The scenario file's TOML as a dict."""
    path = resolve(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError("scenario", str(path), f"cannot be read: {exc}") from None
    raw = parse_toml(text, str(path))
    raw.setdefault("name", path.stem)
    return raw


#: A ``--set`` value taken as a string without quotes, e.g. ``spikes.mode=ratchet``.
_BARE_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*")
_KEY_PART = re.compile(r"[A-Za-z0-9_-]+")


def parse_override(assignment: str) -> tuple[str, Any]:
    """``KEY=VALUE`` with VALUE in TOML syntax; a bare word is taken as a string."""
    if not isinstance(assignment, str) or "=" not in assignment:
        raise ScenarioError("--set", assignment, "must have the form KEY=VALUE, e.g. worm.n=7")
    key, text = assignment.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if not all(_KEY_PART.fullmatch(p) for p in parts):
        raise ScenarioError("--set", assignment, "KEY must be a dotted name, e.g. ramp.slope_deg")
    text = text.strip()
    if not text:
        raise ScenarioError("--set", assignment, "VALUE is empty")
    try:
        parsed = tomllib.loads(f"value = {text}")
    except tomllib.TOMLDecodeError:
        parsed = None
    if parsed is not None and list(parsed) == ["value"]:
        value = parsed["value"]
    elif parsed is None and _BARE_WORD.fullmatch(text):
        value = text
    else:
        raise ScenarioError("--set", assignment,
                            "VALUE must be one value in TOML syntax, e.g. [2,3,4], 0.5 or \"l\"")
    return key, value


def apply_overrides(raw: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict:
    """A copy of ``raw`` with each ``KEY=VALUE`` override set by its dotted key."""
    result = _deep_copy(raw)
    for assignment in overrides:
        key, value = parse_override(assignment)
        *tables, last = key.split(".")
        node = result
        for i, part in enumerate(tables):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ScenarioError("--set", assignment,
                                    f"{'.'.join(tables[: i + 1])} is not a table")
            node = child
        node[last] = value
    return result


def _deep_copy(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _deep_copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_deep_copy(v) for v in value]
    return value


def _unknown(key: str, known: list[str], value: Any) -> ScenarioError:
    name = key.rsplit(".", 1)[-1]
    hint = difflib.get_close_matches(name, known, n=1)
    prefix = key.rsplit(".", 1)[0] + "." if "." in key else ""
    suggestion = f"; did you mean {prefix}{hint[0]}?" if hint else f"; known: {', '.join(known)}"
    return ScenarioError(key, value, f"unknown key{suggestion}")


def _check_type(key: str, value: Any, hint: Any) -> Any:
    """Check ``value`` against a field's type hint; returns it converted (lists to tuples)."""
    origin = typing.get_origin(hint)
    if origin is typing.Literal:
        if value not in typing.get_args(hint):
            choices = " or ".join(repr(c) for c in typing.get_args(hint))
            raise ScenarioError(key, value, f"must be {choices}")
        return value
    if origin in (typing.Union, types.UnionType):
        errors = []
        for option in typing.get_args(hint):
            try:
                return _check_type(key, value, option)
            except ScenarioError as exc:
                if _is_of(value, option):  # the right kind, a bad value: say only why
                    raise
                errors.append(exc.reason)
        raise ScenarioError(key, value, " or ".join(dict.fromkeys(errors)))
    if hint is type(None):
        if value is not None:
            raise ScenarioError(key, value, "must be absent")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ScenarioError(key, value, "must be true or false")
        return value
    if hint is int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise ScenarioError(key, value, "must be an integer")
        return value
    if hint is float:
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise ScenarioError(key, value, "must be a number")
        try:
            number = float(value)
        except OverflowError:
            raise ScenarioError(key, value, "is too large") from None
        if not math.isfinite(number) and key not in INFINITE_KEYS:
            raise ScenarioError(key, value, "must be finite")
        return number
    if hint is str:
        if not isinstance(value, str):
            raise ScenarioError(key, value, "must be a string")
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ScenarioError(key, value, "must be a list")
        args = typing.get_args(hint)
        item = args[0] if args else Any
        if item is Any or (len(args) == 2 and args[1] is Ellipsis and item is Any):
            return tuple(value)
        if item in (int, float, str, bool):
            return tuple(_check_type(f"{key}[{i}]", v, item) for i, v in enumerate(value))
        return tuple(value)
    return value


def _is_of(value: Any, hint: Any) -> bool:
    """Whether ``value`` is of the plain kind of ``hint`` (a number for float, and so on)."""
    if typing.get_origin(hint) is typing.Literal:
        return any(type(value) is type(choice) for choice in typing.get_args(hint))
    if hint is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if hint in (int, str, bool):
        return type(value) is hint
    return False


@functools.cache
def _fields_of(cls: type) -> tuple[dict[str, Any], list[str]]:
    """A section dataclass's type hints and field names (resolved once: a large sweep loads
    a scenario per grid point)."""
    return typing.get_type_hints(cls), [f.name for f in dataclasses.fields(cls)]


def _section(section: str, table: Any) -> Any:
    cls = SECTIONS[section]
    if not isinstance(table, dict):
        raise ScenarioError(section, table, "must be a table")
    hints, names = _fields_of(cls)
    kwargs: dict[str, Any] = {}
    for key, value in table.items():
        full = f"{section}.{key}"
        if key not in names:
            raise _unknown(full, names, value)
        nested = NESTED.get(full)
        if nested is not None:
            value = _nested_list(full, value, nested)
        else:
            value = _check_type(full, value, hints[key])
        kwargs[key] = value
    if section == "ramp" and "changes" in kwargs:
        kwargs["changes"] = tuple(SlopeChange(**c) for c in kwargs["changes"])
    if section == "transition" and "gait_table" in kwargs:
        kwargs["gait_table"] = tuple(
            (c["a"], tuple(c["start"]), c["direction"]) for c in kwargs["gait_table"])
    try:
        return cls(**kwargs)
    except ParameterError as exc:
        raise ScenarioError(exc.key, exc.value, exc.reason) from None


def _nested_list(key: str, value: Any, fields: dict[str, type]) -> list[dict]:
    if not isinstance(value, list):
        raise ScenarioError(key, value, "must be a list of tables")
    entries = []
    for i, entry in enumerate(value):
        where = f"{key}[{i}]"
        if not isinstance(entry, dict):
            raise ScenarioError(where, entry, "must be a table")
        for name in entry:
            if name not in fields:
                raise _unknown(f"{where}.{name}", list(fields), entry[name])
        for name, kind in fields.items():
            if name not in entry:
                raise ScenarioError(f"{where}.{name}", None, "is missing")
            item = entry[name]
            if kind is list:
                if not isinstance(item, list) or not all(
                        isinstance(i, int) and not isinstance(i, bool) for i in item):
                    raise ScenarioError(f"{where}.{name}", item, "must be a list of integers")
            else:
                entry = {**entry, name: _check_type(f"{where}.{name}", item, kind)}
        entries.append(entry)
    return entries


def from_dict(raw: dict[str, Any]) -> Scenario:
    """Build and validate a Scenario from a TOML-like dict."""
    if not isinstance(raw, dict):
        raise ScenarioError("scenario", raw, "must be a table")
    known = list(TOP_LEVEL) + list(SECTIONS)
    kwargs: dict[str, Any] = {}
    for key, value in raw.items():
        if not isinstance(key, str):
            raise ScenarioError("scenario", key, "keys must be strings")
        if key in SECTIONS:
            kwargs[key] = _section(key, value)
        elif key in TOP_LEVEL:
            hint = float if key == "duration" else str
            kwargs[key] = _check_type(key, value, hint)
        else:
            raise _unknown(key, known, value)
    try:
        scenario = Scenario(**kwargs)
    except ParameterError as exc:
        raise ScenarioError(exc.key, exc.value, exc.reason) from None
    check(scenario)
    return scenario


#: The most steps a run may take: beyond 2**53 the step counter and ``t = step * dt`` are no
#: longer exact (and no one means a run that long).
MAX_STEPS = 2**53


def step_count(scenario: Scenario) -> int:
    """The number of steps of the scenario's run; a ParameterError if it is absurdly many,
    or if ``duration`` is not a whole number of steps (within rounding)."""
    dt = scenario.integration.dt
    count = scenario.duration / dt
    if not count < MAX_STEPS:
        raise ParameterError("duration", scenario.duration,
                             f"is {count:.3g} steps of integration.dt = {dt:g} s, more than "
                             f"2^53 = {MAX_STEPS:.3g}, the most a run counts exactly")
    steps = round(count)
    if abs(count - steps) > 1e-9 * max(1.0, count):  # never rounded silently, as record_dt
        below, above = math.floor(count) * dt, math.ceil(count) * dt
        nearest = f"{below:.10g} or {above:.10g}" if below > 0 else f"{above:.10g}"
        raise ParameterError("duration", scenario.duration,
                             f"must be a multiple of integration.dt = {dt:g} s, "
                             f"e.g. {nearest}")
    return int(steps)


def check(scenario: Scenario) -> None:
    """Cross-field checks of a scenario; raises ScenarioError naming the key and value.

    The gait against N, a frequency of "max" against the slope, the intervals ``T/N`` against
    ``dt``, and ``dt`` against the stability bound of the explicit step
    (:func:`mjworm.core.params.max_stable_dt` at :func:`mjworm.core.params.expected_gain`).
    """
    try:
        step_count(scenario)
        _check_ground(scenario)
        _check_gaits(scenario)
        body_named(scenario.worm.body).check_step(scenario)
    except ParameterError as exc:
        raise ScenarioError(exc.key, exc.value, exc.reason) from None
    except ArithmeticError as exc:  # extreme but finite values, e.g. 1e-300 * 1e-300
        raise ScenarioError("gait.frequency", scenario.gait.frequency,
                            f"cannot be computed from these parameters ({exc})") from None


def _check_ground(scenario: Scenario) -> None:
    """The ground against the MuJoCo spike mode, and a passive worm against the transition."""
    if scenario.ground.model == "coulomb" and scenario.spikes.mode == "ratchet":
        raise ParameterError("spikes.mode", scenario.spikes.mode,
                             'the ratchet realises the ideal spikes only; with ground.model = '
                             '"coulomb" use spikes.mode = "exact"')
    if not scenario.controller.enabled and scenario.transition.enabled:
        raise ParameterError("transition.enabled", True,
                             "needs the controller: controller.enabled is false")


def _check_gaits(scenario: Scenario) -> None:

    if scenario.gait.reference != "wave":
        _check_frequency(scenario, start_frequency(scenario, None))
        return
    start = scenario_gait(scenario)
    _check_frequency(scenario, start_frequency(scenario, start))
    tp = scenario.transition
    if not tp.enabled:
        return
    n = scenario.worm.n
    for a in tp.gaits:
        if not 1 <= a < n:
            raise ParameterError("transition.gaits", list(tp.gaits),
                                 f"a = {a} is outside [1, N-1] = [1, {n - 1}]")
    if tp.gaits and start.a not in tp.gaits:
        raise ParameterError("gait.a", start.a,
                             f"must be one of transition.gaits = {list(tp.gaits)}")
    for i, (a, s, d) in enumerate(tp.gait_table):
        try:
            gaits.Gait(n=n, a=a, start=s, direction=d)
        except ParameterError as exc:
            name = exc.key.rsplit(".", 1)[-1]
            raise ParameterError(f"transition.gait_table[{i}].{name}", exc.value,
                                 exc.reason) from None
    # The transition may raise f up to f_max(a) of the fastest gait on the steepest slope.
    ramp = scenario.ramp
    slope = max([ramp.slope_deg] + [c.slope_deg for c in ramp.changes])
    if slope > 0:
        fastest = min(tp.gaits) if tp.gaits else 1
        f_top = gaits.f_max(n, fastest, scenario.gait.epsilon, scenario.worm.rest_length,
                            math.radians(slope), ramp.gravity)
        _check_frequency(scenario, f_top, f"f_max(a = {fastest}) at {slope:g} deg")
    _check_frequency_floor(scenario)


def _check_frequency_floor(scenario: Scenario) -> None:
    """The transition's floor must lie below every f_max(a) it may clip to, and its interval
    T/N must last at least one step."""
    tp = scenario.transition
    n = scenario.worm.n
    floor = tp.frequency_floor
    dt = scenario.integration.dt
    if 1.0 / (floor * n) < dt:
        raise ParameterError("transition.frequency_floor", floor,
                             f"an interval T/N = {1.0 / (floor * n):.3g} s at the floor is "
                             f"shorter than integration.dt = {dt:g} s")
    ramp = scenario.ramp
    slopes = [s for s in [ramp.slope_deg] + [c.slope_deg for c in ramp.changes] if s > 0]
    if not slopes:
        return
    slowest = max(tp.gaits) if tp.gaits else n - 1
    f_low = gaits.f_max(n, slowest, scenario.gait.epsilon, scenario.worm.rest_length,
                        math.radians(min(slopes)), ramp.gravity)
    if floor >= f_low:
        raise ParameterError("transition.frequency_floor", floor,
                             f"must be below f_max(a = {slowest}) = {f_low:.4g} Hz at "
                             f"{min(slopes):g} deg, the slowest gait's top frequency")


def _check_frequency(scenario: Scenario, frequency: float, what: str = "") -> None:
    """The frequency must be finite and > 0, and an interval T/N must last at least one step."""
    value = scenario.gait.frequency
    label = f" ({what} = {frequency:.4g} Hz)" if what else ""
    if not (math.isfinite(frequency) and frequency > 0):
        raise ParameterError("gait.frequency", value,
                             f"gives f = {frequency!r} Hz{label}; must be finite and > 0")
    interval = 1.0 / (frequency * scenario.worm.n)
    dt = scenario.integration.dt
    if interval < dt:
        raise ParameterError("gait.frequency", value,
                             f"an interval T/N = {interval:.3g} s{label} is shorter than "
                             f"integration.dt = {dt:g} s")


def load(name_or_path: str | os.PathLike, overrides: list[str] | tuple[str, ...] = ()
         ) -> Scenario:
    """Load a scenario by path or ``tasks/`` name, apply ``--set`` overrides, validate.

    ``name_or_path`` is a str or path, ``overrides`` a list of ``"KEY=VALUE"`` strings (a
    single string is refused, not read letter by letter).
    """
    return from_input(load_raw(checked_name(name_or_path)), checked_overrides(overrides))


def from_input(raw: dict[str, Any], overrides: Sequence[str] = ()) -> Scenario:
    """:func:`from_dict` of what a user wrote (a scenario file and its ``--set`` overrides):
    also refuses what a written scenario must not say (:func:`check_written`)."""
    raw = apply_overrides(raw, list(overrides))
    check_written(raw)
    return from_dict(raw)


def check_written(raw: dict[str, Any]) -> None:
    """What a scenario written by a user must not say, though :func:`to_dict` may write it:
    ``transition.gaits = []`` (leave the key out for all gaits)."""
    transition = raw.get("transition") if isinstance(raw, dict) else None
    if isinstance(transition, dict) and transition.get("gaits", None) == []:
        raise ScenarioError("transition.gaits", [],
                            "list at least one gait, or leave it out for all")


def checked_name(name_or_path: Any) -> str | os.PathLike:
    """A scenario name or path: a str or ``os.PathLike``; a TypeError naming it if not."""
    if isinstance(name_or_path, bytes) or not isinstance(name_or_path, str | os.PathLike):
        raise TypeError(f"scenario = {short_repr(name_or_path)}: must be the name of a "
                        "scenario in tasks/ or a path (a str or pathlib.Path)")
    return name_or_path


def checked_overrides(overrides: Any, name: str = "overrides") -> list[str]:
    """``overrides`` as a list of ``"KEY=VALUE"`` strings (None: none); a ParameterError
    naming ``name`` for a single string (it would be read letter by letter), or a
    non-string item."""
    if overrides is None:
        return []
    if isinstance(overrides, str | bytes) or not isinstance(overrides, list | tuple) \
            or not all(isinstance(o, str) for o in overrides):
        raise ParameterError(name, overrides,
                             'must be a list of "KEY=VALUE" strings, e.g. ["duration=10"]')
    return list(overrides)


def check_override(base: dict[str, Any], key: str, value: Any, *, alone: bool = True
                   ) -> None:
    """Check one ``KEY=VALUE`` over the scenario ``base`` (a raw dict) as far as it can be
    checked by itself: the key is known and the value of its type (and finite); when
    ``alone`` (no other key of its section varies with it), also its section, as ``base``
    has it, with the value. A ScenarioError naming the key and the value if not
    (:mod:`mjworm.studies.sweep` checks each grid value so, before it expands the grid)."""
    section, _, name = key.partition(".")
    if not name:
        if key not in TOP_LEVEL:
            raise _unknown(key, list(TOP_LEVEL) + list(SECTIONS), value)
        _check_type(key, value, float if key == "duration" else str)
        return
    if section not in SECTIONS:
        unknown = _unknown(section, list(TOP_LEVEL) + list(SECTIONS), value)
        raise ScenarioError(key, value, unknown.reason.replace("unknown key", "unknown table"))
    if "." in name:
        raise ScenarioError(key, value, f"{section}.{name.split('.')[0]} is not a table")
    check_written({section: {name: value}})
    table = base.get(section, {})
    try:
        _section(section, {**(table if isinstance(table, dict) and alone else {}),
                           name: value})
    except ScenarioError as exc:
        if alone or exc.reason.startswith(_TYPE_REASONS):
            raise


#: How :func:`_check_type` begins the reason of a value of the wrong type.
_TYPE_REASONS = ("must be a", "must be true", "must be finite", "unknown key", "is too large",
                 "must be absent", "must be '", "must be \"")


def to_dict(scenario: Scenario) -> dict[str, Any]:
    """The scenario as a JSON/TOML-ready dict (tuples as lists, None left out)."""

    def clean(value: Any) -> Any:
        if dataclasses.is_dataclass(value):
            return {f.name: clean(getattr(value, f.name)) for f in dataclasses.fields(value)
                    if getattr(value, f.name) is not None}
        if isinstance(value, tuple | list):
            return [clean(v) for v in value]
        return value

    result = clean(scenario)
    table = result["transition"]["gait_table"]
    result["transition"]["gait_table"] = [
        {"a": a, "start": start, "direction": d} for a, start, d in table]
    return result
