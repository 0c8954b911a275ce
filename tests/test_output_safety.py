"""Output safety: atomic writes, no silent overwrite, Ctrl-C and killed processes lose nothing."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mjworm import cli
from mjworm.cli.options import LOCK_NAME
from mjworm.sim import recording
from tests.bodies import BodyCase, mean_advance

MJWORM = Path(sys.executable).with_name("mjworm")
#: A short, valid run of a body's case (2 s).
SHORT = ("duration=2",)
#: s, a guard against a hung child process only; no test measures time.
HANG_GUARD = 300.0


def snapshot(folder: Path) -> dict[str, bytes]:
    """The files of a result folder (not the lock file of a run that writes there)."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())
            if p.is_file() and p.name != LOCK_NAME}


def test_existing_result_is_not_replaced_without_force(body, tmp_path, capsys):
    short = body.run_args(*SHORT)
    out = tmp_path / "out"
    assert cli.main(["run", *short, "--out", str(out)]) == 0
    before = snapshot(out)
    assert set(before) == {"summary.json", "trajectory.npz"}
    assert sorted(p.name for p in out.iterdir()) == sorted(before)  # the lock file is gone
    code = cli.main(["run", *short, "--set", "duration=1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "--force" in err and "summary.json" in err
    assert len(err.strip().splitlines()) == 1
    assert snapshot(out) == before and not (out / LOCK_NAME).exists()
    assert cli.main(["run", *short, "--set", "duration=1", "--out", str(out), "--force"]) == 0
    assert not (out / LOCK_NAME).exists()
    assert json.loads((out / "summary.json").read_text())["t_end"] == pytest.approx(1.0)
    assert np.load(out / "trajectory.npz")["t"][-1] == pytest.approx(1.0)
    assert not (out / cli.STREAM_NAME).exists()


def test_the_lock_file_goes_when_the_run_ends(tmp_path):
    """A folder's lock file exists while a run holds it; one a killed run left is taken."""
    from mjworm.cli.options import lock_folder

    out = tmp_path / "out"
    out.mkdir()
    (out / LOCK_NAME).write_bytes(b"")  # as a killed run leaves it: free
    with lock_folder(out):
        assert (out / LOCK_NAME).exists()
        (out / "result").write_text("x")
    assert sorted(p.name for p in out.iterdir()) == ["result"]


def test_out_must_be_a_writable_folder(body, tmp_path, capsys):
    afile = tmp_path / "file"
    afile.write_text("x")
    assert cli.main(["run", *body.run_args(*SHORT), "--out", str(afile)]) == 2
    assert "is a file" in capsys.readouterr().err
    assert afile.read_text() == "x"


def test_a_failing_write_leaves_the_previous_file_whole(body, tmp_path, monkeypatch):
    short = body.run_args(*SHORT)
    out = tmp_path / "out"
    assert cli.main(["run", *short, "--out", str(out)]) == 0
    before = snapshot(out)

    def broken(handle, **arrays):
        handle.write(b"PK partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", broken)
    code = cli.main(["run", *short, "--set", "duration=1", "--out", str(out), "--force"])
    assert code == 1
    stream = out / cli.STREAM_NAME
    after = snapshot(out)
    assert after == before  # no temporary file left, old result intact
    assert recording.read_stream(stream)["t"][-1] == pytest.approx(1.0)  # the samples are kept


def _start(body: BodyCase, out: Path) -> subprocess.Popen:
    return subprocess.Popen([str(MJWORM), "run", *body.endless_run_args()[0], "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_samples(process: subprocess.Popen, stream: Path, samples: int) -> None:
    """Wait until the child's stream holds ``samples`` complete samples."""
    limit = time.monotonic() + HANG_GUARD
    while time.monotonic() < limit and process.poll() is None:
        try:
            if len(recording.read_stream(stream)["t"]) >= samples:
                return
        except (FileNotFoundError, ValueError, json.JSONDecodeError):
            pass
        time.sleep(0.05)
    process.kill()
    raise AssertionError(f"no stream in {stream}: {process.communicate()}")


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupt_saves_what_was_computed(body, tmp_path, signum):
    out = tmp_path / "out"
    process = _start(body, out)
    _wait_for_samples(process, out / cli.STREAM_NAME, 2 * recording.CHUNK_SAMPLES)
    process.send_signal(signum)
    _, err = process.communicate(timeout=HANG_GUARD)
    assert process.returncode == cli.EXIT_INTERRUPTED
    assert "Traceback" not in err and "interrupted at t = " in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True
    trajectory = np.load(out / "trajectory.npz")
    t = trajectory["t"]
    assert len(t) >= 2 * recording.CHUNK_SAMPLES
    record_dt = body.endless_run_args()[1]
    steps = np.diff(t)  # every record_dt, and the state where the run stopped
    assert np.allclose(steps[:-1], record_dt) and 0 < steps[-1] <= record_dt * (1 + 1e-9)
    assert summary["t_end"] == t[-1]
    assert summary["mean_distance"] == pytest.approx(mean_advance(trajectory["x"]), rel=1e-12)
    assert np.all(np.isfinite(trajectory["x"]))
    assert trajectory["x"].shape[:2] == (len(t), body.scenario().worm.n)
    assert not (out / cli.STREAM_NAME).exists()


@pytest.mark.slow
def test_killed_process_keeps_previous_result_and_a_readable_stream(body, tmp_path):
    out = tmp_path / "out"
    assert cli.main(["run", *body.run_args(*SHORT), "--out", str(out)]) == 0
    before = snapshot(out)
    args, record_dt = body.endless_run_args()
    process = subprocess.Popen([str(MJWORM), "run", *args, "--out", str(out), "--force"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    stream = out / cli.STREAM_NAME
    _wait_for_samples(process, stream, 3 * recording.CHUNK_SAMPLES)
    os.kill(process.pid, signal.SIGKILL)
    process.communicate(timeout=HANG_GUARD)
    assert process.returncode == -signal.SIGKILL
    assert snapshot(out) == before  # the previous result is untouched
    partial = recording.read_stream(stream)
    rows = len(partial["t"])
    assert rows >= 3 * recording.CHUNK_SAMPLES
    assert all(len(partial[k]) == rows for k in partial)
    assert np.allclose(partial["t"], np.arange(rows) * record_dt)
    assert np.all(np.isfinite(partial["x"]))
    if partial["x"].ndim == 2:  # the line worm's masses never move back
        assert np.all(np.diff(partial["x"], axis=0) >= -1e-12)
    manifest = json.loads((stream / recording.STREAM_MANIFEST).read_text())
    assert manifest["scenario"]["duration"] == 1e6 and manifest["backend"] == "ode"
    # the partial stream counts as a result: a new run refuses to replace it without --force
    assert cli.main(["run", *body.run_args(*SHORT), "--out", str(out)]) == 2
    assert stream.exists()
