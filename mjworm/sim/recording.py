"""Recording a run: samples streamed to disk in chunks, and reading a stream back."""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import weakref
from pathlib import Path
from typing import Any

import numpy as np

from mjworm.core.loop import BODIES, SAMPLE_FIELDS
from mjworm.sim.files import atomic_write

#: The arrays of a line worm's trajectory.npz, with their shapes per sample (N points,
#: L = N-1 links).
TRAJECTORY_FIELDS = SAMPLE_FIELDS
#: The field sets a stream may hold: one body's record fields.
STREAM_FIELD_SETS = tuple(frozenset(body.sample_shapes(1, 3)) for body in BODIES.values())


#: Samples a Recorder holds in memory before it appends them to its stream files.
CHUNK_SAMPLES = 500
#: The file describing a stream folder (fields, dtypes, shapes, scenario).
STREAM_MANIFEST = "stream.json"
STREAM_FORMAT = "mjworm-stream/1"


class Recorder:
    """Samples the run every ``record_every`` steps and streams the samples to disk in chunks.

    Each record field (the body's: :data:`TRAJECTORY_FIELDS` for the line worm) goes to its
    own raw file ``<field>.bin`` in
    ``stream_dir`` (rows appended in C order, described by ``stream.json``). Only
    ``chunk_samples`` rows are held in memory, so memory stays bounded however long the run,
    and a killed process loses at most the last chunk: :func:`read_stream` reads what is on
    disk. Without ``stream_dir`` the files go to a temporary folder that :meth:`close`
    removes (arrays already returned by :meth:`arrays` stay valid: they are mapped).
    """

    def __init__(self, record_every: int, *, stream_dir: str | os.PathLike | None = None,
                 chunk_samples: int = CHUNK_SAMPLES, metadata: dict[str, Any] | None = None
                 ) -> None:
        self.record_every = max(1, int(record_every))
        self.chunk_samples = max(1, int(chunk_samples))
        self.metadata = dict(metadata or {})
        temporary = stream_dir is None
        if temporary:
            self.stream_dir = Path(tempfile.mkdtemp(prefix="mjworm-stream-"))
        else:
            self.stream_dir = Path(stream_dir)
            self.stream_dir.mkdir(parents=True, exist_ok=True)
        self._buffers: dict[str, np.ndarray] = {}
        self._files: dict[str, Any] = {}
        self._on_disk: dict[str, int] = {}
        self._base = 0  # rows on disk before the buffers
        # rows in the buffers: an array, which the compiled loop advances as it writes rows
        self.count = np.zeros(1, dtype=np.int64)
        self.failed: OSError | None = None  # the write error that stopped the stream, if any
        self._finalizer = weakref.finalize(self, _close_stream, self._files,
                                           self.stream_dir if temporary else None)

    @property
    def samples(self) -> int:
        """Number of samples recorded so far."""
        return self._base + int(self.count[0])

    @property
    def columns(self) -> dict[str, np.ndarray]:
        """The chunk buffers, one (chunk_samples, ...) array per field (after :meth:`open`):
        :func:`mjworm.core.loop.new_samples` lets the compiled loop write into them, at row
        :attr:`count`, and stops when they are :attr:`full`, for :meth:`flush`."""
        return self._buffers

    @property
    def full(self) -> bool:
        """Whether the chunk buffers are full (:meth:`flush` empties them)."""
        return bool(self._buffers) and int(self.count[0]) >= self.chunk_samples

    def open(self, shapes: dict[str, tuple[tuple[int, ...], type]]) -> None:
        """Make the chunk buffers and the stream files, one per field of ``shapes`` (its
        shape per sample and dtype: :meth:`mjworm.core.loop.ClosedLoop.sample_shapes`), once."""
        if self._buffers:
            return
        fields = {k: {"dtype": np.dtype(dtype).str, "shape": list(shape)}
                  for k, (shape, dtype) in shapes.items()}
        manifest = {"format": STREAM_FORMAT, "fields": fields,
                    "record_every": self.record_every, **self.metadata}
        text = json.dumps(manifest, indent=1, allow_nan=True)
        atomic_write(self.stream_dir / STREAM_MANIFEST, lambda f: f.write(text), mode="w")
        for key, (shape, dtype) in shapes.items():
            self._buffers[key] = np.zeros((self.chunk_samples, *shape), dtype)
            self._files[key] = open(self.stream_dir / f"{key}.bin", "wb")
            self._on_disk[key] = 0

    def flush(self) -> None:
        """Append the buffered samples to the stream files (safe to repeat after Ctrl-C)."""
        base, count = self._base, int(self.count[0])
        end = base + count
        if self.failed is not None:  # e.g. the disk is full: keep what is whole on disk
            return
        try:
            for key, handle in self._files.items():
                done = self._on_disk[key]
                if done < end:
                    rows = self._buffers[key][done - base:count]
                    handle.seek(done * rows[0].nbytes)
                    handle.write(rows.tobytes())
                    handle.flush()
                    self._on_disk[key] = end
        except OSError as exc:
            self.failed = exc
            raise
        self._base = end
        self.count[0] = 0

    @property
    def complete_rows(self) -> int:
        """Samples whole on disk in every field."""
        return min(self._on_disk.values()) if self._files else 0

    def arrays(self, worm: int | None = 0) -> dict[str, np.ndarray]:
        """The recorded arrays, time first; of one worm, or (T, B, ...) for ``worm=None``.

        They are mapped from the stream files (copy-on-write), not held in memory.
        """
        if self.failed is None:
            self.flush()
        if not self._buffers:
            return {key: np.zeros((0,)) for key in TRAJECTORY_FIELDS}
        shapes = {k: (b.dtype, b.shape[1:]) for k, b in self._buffers.items()}
        rows = self._base if self.failed is None else self.complete_rows
        return _map_stream(self.stream_dir, shapes, rows, worm)

    def close(self) -> None:
        """Flush, close the stream files, and remove the folder if it is a temporary one."""
        if self._buffers and self.failed is None:
            self.flush()
        self._finalizer()


def _close_stream(files: dict[str, Any], temporary: Path | None) -> None:
    for handle in files.values():
        handle.close()
    files.clear()
    if temporary is not None:
        shutil.rmtree(temporary, ignore_errors=True)


def _map_stream(folder: Path, shapes: dict[str, tuple[np.dtype, tuple[int, ...]]], rows: int,
                worm: int | None) -> dict[str, np.ndarray]:
    out = {}
    for key, (dtype, shape) in shapes.items():
        if rows == 0:
            array = np.zeros((0, *shape), dtype)
        else:
            array = np.asarray(np.memmap(folder / f"{key}.bin", dtype=dtype, mode="c",
                                         shape=(rows, *shape)))
        out[key] = array if key == "t" or worm is None else array[:, worm]
    return out


def read_stream(stream_dir: str | os.PathLike, worm: int | None = 0) -> dict[str, np.ndarray]:
    """The samples a :class:`Recorder` streamed to ``stream_dir``, e.g. of a killed run.

    Every field is cut to the number of complete samples that all fields have on disk.
    Raises FileNotFoundError if there is no such folder or it holds no stream, and
    ValueError for anything else that is not a readable stream (a file in place of the
    folder, a malformed manifest, a field file missing or unreadable, a field that is not of
    real numbers), never another OSError.
    """
    folder = Path(stream_dir)
    if not folder.is_dir():
        if folder.exists() or folder.is_symlink():
            raise ValueError(f"{folder}: is not a folder (a stream is a folder with "
                             f"{STREAM_MANIFEST})")
        raise FileNotFoundError(f"{folder}: no such stream folder")
    try:
        manifest = json.loads((folder / STREAM_MANIFEST).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileNotFoundError(f"{folder}: holds no stream ({STREAM_MANIFEST} is missing)"
                                ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{folder / STREAM_MANIFEST}: not readable "
                         f"({getattr(exc, 'strerror', None) or exc})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != STREAM_FORMAT:
        raise ValueError(f"{folder}: not an {STREAM_FORMAT} stream")
    try:
        shapes = {k: (np.dtype(f["dtype"]), tuple(int(n) for n in f["shape"]))
                  for k, f in manifest["fields"].items()}
        if frozenset(shapes) not in STREAM_FIELD_SETS or any(
                d.kind not in "iuf" or d.itemsize == 0 or min(s, default=1) < 0
                for d, s in shapes.values()):
            raise ValueError("unexpected fields")
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ValueError(f"{folder / STREAM_MANIFEST}: a malformed field list "
                         f"({' '.join(str(exc).split())})") from None
    try:
        rows = min((folder / f"{k}.bin").stat().st_size
                   // max(1, dtype.itemsize * math.prod(shape))
                   for k, (dtype, shape) in shapes.items())
        return _map_stream(folder, shapes, rows, worm)
    except OSError as exc:  # a field file missing, a folder in its place, unreadable
        raise ValueError(f"{folder}: a field file is not readable "
                         f"({exc.strerror or exc}: {exc.filename})") from None
