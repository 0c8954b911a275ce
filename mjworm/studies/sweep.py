"""Parameter sweeps: a scenario over the cartesian product of ``--grid KEY=V1,V2,...`` overrides.

With ``study = "gaits"`` each point runs the fixed-gait study of :mod:`mjworm.studies.gaits`
instead (every allowed gait at its f_max, and the transition, on each slope), whose flat
summary fills the row. Every grid point is validated before anything runs (a bad value raises a
:class:`~mjworm.sim.scenario.ScenarioError` naming the key and the value). Each point runs through
:func:`mjworm.sim.run.simulate` (no trajectory), on a local process pool over all cores or on a
dask.distributed cluster. As soon as a run finishes, the main process writes its summary to
``OUT/runs/<id>.json`` atomically; ``<id>`` hashes the point's resolved scenario and backend.
Run the same command again after an interruption: finished points are read back, not re-run,
and the final table is the same. The table (``sweep.csv``, and ``sweep.parquet`` when pyarrow
is importable) has one row per point in grid order: the override values, then the summary.json
fields, nested ones flattened (``gait_changes`` to ``gait_shifts``, ``a_final``, ``f_final`` and
its JSON text; ``scenario`` to ``scenario.<dotted key>`` columns). Every column is deterministic
but the timings (``wall_time_s``, ``compile_time_s``, ``simulation_time_s``).
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import itertools
import json
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from mjworm.core.params import Scenario
from mjworm.errors import ParameterError, ScenarioError, short_repr
from mjworm.sim import run as runner
from mjworm.sim.files import atomic_write
from mjworm.sim.scenario import (
    apply_overrides,
    check_override,
    checked_name,
    checked_overrides,
    from_input,
    load_raw,
    parse_override,
    to_dict,
)
from mjworm.studies import gaits

EXECUTORS = ("local", "dask")
#: s, how long a dask scheduler address may take to answer before the sweep gives up
SCHEDULER_TIMEOUT = 10.0
RUNS_DIR = "runs"
TABLE_CSV = "sweep.csv"
TABLE_PARQUET = "sweep.parquet"
MANIFEST = "sweep.json"


@dataclass(frozen=True, kw_only=True)
class GridAxis:
    """One ``--grid`` option: a dotted key and its values (TOML text and parsed)."""

    key: str
    texts: tuple[str, ...]  # the values as written, in TOML syntax
    values: tuple[Any, ...]  # the parsed values


@dataclass(frozen=True, kw_only=True)
class SweepPoint:
    """One run of the sweep: its overrides, its validated scenario and its id."""

    index: int
    overrides: tuple[tuple[str, Any], ...]  # (key, parsed value) per grid axis
    assignments: tuple[str, ...]  # "KEY=VALUE" texts, base --set first
    scenario: Scenario
    run_id: str


def split_values(text: str) -> list[str]:
    """Split ``V1,V2,...`` at the commas outside brackets, braces and quotes."""
    parts: list[str] = []
    depth = 0
    quote = ""
    current = ""
    for char in text:
        if quote:
            if char == quote:
                quote = ""
        elif char in "\"'":
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif char == "," and depth == 0:
            parts.append(current.strip())
            current = ""
            continue
        current += char
    parts.append(current.strip())
    return parts


def parse_grid(option: str) -> GridAxis:
    """``KEY=V1,V2,...`` (values in TOML syntax) as a :class:`GridAxis`."""
    if not isinstance(option, str) or "=" not in option:
        raise ScenarioError("--grid", option, "must have the form KEY=V1,V2,..., e.g. "
                            "ramp.slope_deg=20,30,40")
    key, text = option.split("=", 1)
    key = key.strip()
    texts = split_values(text)
    if any(not t for t in texts):
        raise ScenarioError("--grid", option, "has an empty value")
    values = tuple(parse_override(f"{key}={t}")[1] for t in texts)
    return GridAxis(key=key, texts=tuple(texts), values=values)


def run_id(scenario: Scenario, backend: str, study: str = "run") -> str:
    """A stable id of a run: a hash of its resolved scenario, its backend and (for another
    study than a run) the study."""
    key: dict[str, Any] = {"scenario": to_dict(scenario), "backend": backend}
    if study != "run":
        key["study"] = study
    canonical = json.dumps(key, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:16]


def grid_points(scenario: str | os.PathLike, axes: Sequence[GridAxis],
                base_overrides: Sequence[str] = (), backend: str = "ode",
                study: str = "run") -> list[SweepPoint]:
    """Every point of the grid (first axis slowest), each scenario loaded and validated.

    Each axis's values are checked once first (:func:`mjworm.sim.scenario.check_override`),
    so that a value bad by itself is reported at once however large the grid; then every
    point is loaded. Raises :class:`ScenarioError` naming the key and value of the first bad
    value, or point.
    """
    keys = [axis.key for axis in axes]
    duplicates = sorted({k for k in keys if keys.count(k) > 1})
    if duplicates:
        raise ScenarioError("--grid", duplicates[0], "is given twice; list all its values in "
                            "one --grid")
    base_overrides = checked_overrides(base_overrides, "base_overrides")
    raw = load_raw(checked_name(scenario))  # the file is read once
    base = apply_overrides(raw, base_overrides)
    sections = [axis.key.partition(".")[0] if "." in axis.key else "" for axis in axes]
    for axis, section in zip(axes, sections, strict=True):  # each value once, then the product
        alone = sections.count(section) == 1
        for text, value in zip(axis.texts, axis.values, strict=True):
            try:
                check_override(base, axis.key, value, alone=alone)
            except ScenarioError as exc:
                raise ScenarioError(exc.key, exc.value,
                                    f"{exc.reason} (--grid {axis.key}={text})") from None
    points = []
    combos = itertools.product(*[list(zip(a.texts, a.values, strict=True)) for a in axes])
    for index, combo in enumerate(combos):
        assignments = tuple(base_overrides) + tuple(
            f"{axis.key}={text}" for axis, (text, _) in zip(axes, combo, strict=True))
        try:
            sc = from_input(raw, assignments)
        except ScenarioError as exc:
            point = ", ".join(f"{a.key}={t}" for a, (t, _) in zip(axes, combo, strict=True))
            raise ScenarioError(exc.key, exc.value,
                                f"{exc.reason} (grid point {point})") from None
        overrides = tuple((axis.key, value) for axis, (_, value) in zip(axes, combo,
                                                                          strict=True))
        points.append(SweepPoint(index=index, overrides=overrides, assignments=assignments,
                                 scenario=sc, run_id=run_id(sc, backend, study)))
    return points


class RunInterrupted(Exception):
    """A run of the sweep was interrupted (Ctrl-C in a worker)."""


#: What a sweep runs at each grid point: the scenario (``"run"``, its summary.json), or the
#: fixed-gait study of :mod:`mjworm.studies.gaits` (``"gaits"``, its flat summary).
STUDIES = ("run", "gaits")


def run_point(sc: Scenario, backend: str, study: str = "run") -> dict[str, Any]:
    """Simulate one grid point without a trajectory; its summary.json fields (``"run"``) or
    the fixed-gait study's flat summary (``"gaits"``)."""
    if study == "gaits":
        return gaits.study(sc, backend).flat_summary()
    result = runner.simulate(sc, backend, record=False)
    if result.interrupted:
        raise RunInterrupted(f"{sc.name}: interrupted at t = {result.summary['t_end']:.3f} s")
    return result.summary


def _atomic_json(path: Path, data: Any) -> None:
    text = json.dumps(data, indent=1, allow_nan=True)
    atomic_write(path, lambda f: f.write(text + "\n"), mode="w")


def run_path(out: Path, point: SweepPoint) -> Path:
    """Where a point's finished summary is kept."""
    return out / RUNS_DIR / f"{point.run_id}.json"


def load_finished(out: Path, point: SweepPoint) -> dict[str, Any] | None:
    """The persisted record of a finished point, or None (also for an unreadable file, or
    one whose summary is not a dict of fields: the point is run again)."""
    path = run_path(out, point)
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("id") != point.run_id \
            or not isinstance(record.get("summary"), dict):
        return None
    return record


def _record(point: SweepPoint, summary: dict[str, Any]) -> dict[str, Any]:
    return {"id": point.run_id, "overrides": dict(point.overrides),
            "assignments": list(point.assignments), "summary": summary}


def _json_text(value: Any) -> str:
    return json.dumps(value, separators=(",", ":"))


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for key, item in value.items():
            _flatten(f"{prefix}.{key}", item, out)
    elif isinstance(value, list):
        out[prefix] = _json_text(value)
    else:
        out[prefix] = value


def _cell(value: Any) -> Any:
    return _json_text(value) if isinstance(value, list | dict) else value


def flatten_summary(summary: dict[str, Any]) -> dict[str, Any]:
    """The summary.json fields as flat columns (see the module docstring)."""
    row: dict[str, Any] = {"error": None}
    for key, value in summary.items():
        if key == "scenario":
            continue
        if key == "gait_changes":
            row["gait_shifts"] = max(len(value) - 1, 0)
            row["a_final"] = value[-1]["a"] if value else None
            row["f_final"] = value[-1]["f"] if value else None
            row["gait_changes"] = _json_text(value)
        elif key == "slope_changes":
            row["slope_change_count"] = len(value)
            row["slope_changes"] = _json_text(value)
        else:
            row[key] = _cell(value)
    _flatten("scenario", summary.get("scenario", {}), row)
    return row


def table_rows(points: Sequence[SweepPoint], records: dict[str, dict[str, Any]]
               ) -> list[dict[str, Any]]:
    """One row per point (grid order): run index and id, override values, summary columns."""
    rows = []
    for point in points:
        record = records[point.run_id]
        row: dict[str, Any] = {"run": point.index, "id": point.run_id}
        row.update({key: _cell(value) for key, value in point.overrides})
        row.update(flatten_summary(record["summary"]))
        rows.append(row)
    columns = list(dict.fromkeys(k for row in rows for k in row))
    return [{c: row.get(c) for c in columns} for row in rows]


def write_table(rows: list[dict[str, Any]], out: Path) -> dict[str, Path]:
    """Write ``sweep.csv`` and, when pyarrow is importable, ``sweep.parquet``."""
    paths = {"csv": out / TABLE_CSV}
    columns = list(rows[0]) if rows else []

    def write_csv(handle: Any) -> None:
        writer = csv.DictWriter(handle, fieldnames=columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)

    atomic_write(paths["csv"], write_csv, mode="w")
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return paths
    arrays = {c: _arrow_column([row[c] for row in rows]) for c in columns}
    table = pa.table(arrays)
    paths["parquet"] = out / TABLE_PARQUET
    atomic_write(paths["parquet"], lambda f: pq.write_table(table, f))
    return paths


def _arrow_column(values: list[Any]) -> list[Any]:
    """Values of one column in a single Arrow type: mixed ints and floats as floats, else text."""
    present = [v for v in values if v is not None]
    if all(isinstance(v, bool) for v in present):
        return values
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in present):
        if any(isinstance(v, float) for v in present):
            return [None if v is None else float(v) for v in values]
        return values
    if all(isinstance(v, str) for v in present):
        return values
    return [None if v is None else str(v) for v in values]


@dataclass
class SweepResult:
    """A finished sweep: its points, the table rows and the files written."""

    points: list[SweepPoint]
    rows: list[dict[str, Any]]
    paths: dict[str, Path]
    resumed: int  # points read back from an earlier, interrupted sweep
    ran: int  # points simulated now


ResultHook = Callable[[SweepPoint, dict[str, Any]], None]


def run_sweep(scenario: str | os.PathLike, grid: Sequence[str | GridAxis], out: str | Path, *,
              base_overrides: Sequence[str] = (), backend: str = "ode",
              executor: str = "local", scheduler: Any = None, workers: int | None = None,
              progress: bool = False, on_result: ResultHook | None = None,
              study: str = "run") -> SweepResult:
    """Run (or resume) a sweep and write its table; see the module docstring.

    ``scheduler`` (dask only) is an address, a ``dask.distributed.Client`` or a cluster; none
    starts a LocalCluster. ``workers`` sizes the local pool (default: all cores).
    ``on_result(point, summary)`` is called in this process after each run is persisted.
    ``study`` is what runs at each point (:data:`STUDIES`).
    """
    if study not in STUDIES:
        raise ScenarioError("--study", study, f"must be one of {', '.join(STUDIES)}")
    if executor not in EXECUTORS:
        raise ScenarioError("--executor", executor, f"must be one of {', '.join(EXECUTORS)}")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ScenarioError("--workers", workers, "must be an integer >= 1")
    if backend not in runner.BACKENDS:
        raise ScenarioError("--backend", backend, f"must be one of {', '.join(runner.BACKENDS)}")
    if isinstance(grid, str | bytes) or not isinstance(grid, Sequence) or not grid:
        raise ScenarioError("grid", grid, 'must be a non-empty list of "KEY=V1,V2,..." strings '
                            '(or GridAxis), e.g. ["worm.n=4,7"]')
    axes = [axis if isinstance(axis, GridAxis) else parse_grid(axis) for axis in grid]
    points = grid_points(scenario, axes, base_overrides, backend, study)
    out = Path(out)
    _check_backend(backend)
    _atomic_json(out / MANIFEST, {
        "scenario": str(scenario), "base_overrides": list(base_overrides), "backend": backend,
        "study": study,
        "grid": {a.key: list(a.texts) for a in axes},
        "runs": [{"run": p.index, "id": p.run_id, "overrides": dict(p.overrides)}
                 for p in points]})
    records: dict[str, dict[str, Any]] = {}
    for point in points:
        record = load_finished(out, point)
        if record is not None:
            records[point.run_id] = record
    resumed = len(records)
    pending = list({p.run_id: p for p in points if p.run_id not in records}.values())
    bar = _progress(len({p.run_id for p in points}), resumed, progress)
    try:
        def finished(point: SweepPoint, summary: dict[str, Any]) -> None:
            record = _record(point, summary)
            _atomic_json(run_path(out, point), record)
            records[point.run_id] = record
            bar.update(1)
            if on_result is not None:
                on_result(point, summary)

        if pending:
            runs = _run_local(pending, backend, workers, study) if executor == "local" \
                else _run_dask(pending, backend, scheduler, study)
            with contextlib.closing(runs):
                for point, summary in runs:
                    finished(point, summary)
    finally:
        bar.close()
    rows = table_rows(points, records)
    paths = write_table(rows, out)
    return SweepResult(points=points, rows=rows, paths=paths, resumed=resumed,
                       ran=len(pending))


def _check_backend(backend: str) -> None:
    if backend not in runner.BACKENDS:
        raise ScenarioError("--backend", backend,
                            f"must be one of {', '.join(runner.BACKENDS)}")


def _progress(total: int, done: int, enabled: bool) -> Any:
    return tqdm(total=total, initial=done, desc="sweep", unit="run", leave=False,
                disable=None if enabled else True, file=sys.stderr)


def _run_local(points: Sequence[SweepPoint], backend: str, workers: int | None,
               study: str = "run") -> Iterator[tuple[SweepPoint, dict[str, Any]]]:
    """Yield (point, summary) as runs finish on a process pool over all cores."""
    workers = workers or os.cpu_count() or 1
    pool = ProcessPoolExecutor(max_workers=min(workers, len(points)),
                               mp_context=multiprocessing.get_context("spawn"),
                               initializer=end_with_parent)
    finished = False
    try:
        futures = {pool.submit(run_point, p.scenario, backend, study): p for p in points}
        for future in as_completed(futures):
            yield futures[future], _result(future.result)
        finished = True
    finally:
        if not finished:  # Ctrl-C, an error, or the caller stopped: no run may go on
            stop_workers(pool)
        pool.shutdown(wait=False, cancel_futures=True)


#: prctl's option that sends the calling process a signal when its parent ends (Linux)
_PR_SET_PDEATHSIG = 1


def end_with_parent() -> None:
    """In a worker: get SIGTERM when the sweep's process ends, however it ends (also
    SIGKILL), so that no worker computes on for no one (Linux; elsewhere nothing)."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes  # noqa: PLC0415 -- Linux only

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() == 1:  # the parent ended before the call: nothing would tell us
        os.kill(os.getpid(), signal.SIGTERM)


#: s, how long a worker has to end after SIGTERM before it is killed
WORKER_GRACE = 5.0


def stop_workers(pool: ProcessPoolExecutor) -> None:
    """End the pool's worker processes now, whatever they run (:data:`WORKER_GRACE` s after
    SIGTERM, SIGKILL). Cancelling the futures alone leaves a running point to compute to
    its end, and the interpreter waits for it at exit: an interrupted sweep went on for
    minutes. The finished points are already written; the unfinished ones are run again
    by the next sweep into the folder."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        if process.is_alive():
            process.terminate()
    deadline = time.monotonic() + WORKER_GRACE
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join()


def _result(get: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    try:
        return get()
    except RunInterrupted:
        raise KeyboardInterrupt from None


def dask_client(scheduler: Any = None) -> tuple[Any, Callable[[], None]]:
    """A dask.distributed Client for an address, a cluster or a Client, and how to close it."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise ImportError("the dask executor needs dask.distributed: "
                          "pip install 'mjworm[dask]' (or dask[distributed])") from exc
    if isinstance(scheduler, Client):
        return scheduler, lambda: None
    if scheduler is None:
        cluster = LocalCluster()
        client = Client(cluster)

        def close() -> None:
            client.close()
            cluster.close()

        return client, close
    if not isinstance(scheduler, str):  # a cluster object (LocalCluster, ...)
        if not hasattr(scheduler, "scheduler_address"):
            raise ParameterError("scheduler", scheduler, "must be an address such as "
                                 "tcp://host:8786, a dask.distributed Client or a cluster")
        scheduler_text = scheduler.scheduler_address
    else:
        scheduler_text = scheduler
    try:
        client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:  # unreachable, malformed
        reason = short_repr(" ".join(str(exc).split()) or type(exc).__name__, 160)[1:-1]
        what = ("is not a dask scheduler address" if isinstance(exc, ValueError | TypeError)
                else f"no dask scheduler answered there within {SCHEDULER_TIMEOUT:g} s")
        raise ParameterError("scheduler", scheduler_text, f"{what} ({reason})") from None
    return client, client.close


def _run_dask(points: Sequence[SweepPoint], backend: str, scheduler: Any,
              study: str = "run") -> Iterator[tuple[SweepPoint, dict[str, Any]]]:
    """Yield (point, summary) as runs finish on a dask.distributed cluster."""
    from dask.distributed import as_completed as completed

    client, close = dask_client(scheduler)
    futures = {}
    try:
        for p in points:
            future = client.submit(run_point, p.scenario, backend, study, pure=False,
                                   key=f"mjworm-sweep-{p.run_id}")
            futures[future.key] = (future, p)
        for future in completed([f for f, _ in futures.values()]):
            yield futures[future.key][1], _result(future.result)
    finally:
        client.cancel([f for f, _ in futures.values()])
        close()
