"""Work that ``import mjworm`` does for a module only once that module is imported (so that
``import mjworm`` stays light): :func:`call_when_imported`.

Two uses: registering the Gymnasium ids (:mod:`mjworm._gymnasium`) and pointing mediapy at
imageio-ffmpeg's ffmpeg binary when mediapy finds none (:func:`bundled_ffmpeg_unless_found`).
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys
from collections.abc import Callable
from types import ModuleType


def call_when_imported(module: str, callback: Callable[[], None]) -> None:
    """Call ``callback()`` now if ``module`` is imported, else right after its first import
    has run (once; a second request for the same pair adds nothing)."""
    if module in sys.modules:
        callback()
    elif not any(isinstance(finder, _CallOnImport) and (finder.module, finder.callback)
                 == (module, callback) for finder in sys.meta_path):
        sys.meta_path.insert(0, _CallOnImport(module, callback))


class _CallOnImport(importlib.abc.MetaPathFinder):
    """Finds ``module`` with the other finders and calls ``callback`` right after it has run;
    then leaves ``sys.meta_path``."""

    def __init__(self, module: str, callback: Callable[[], None]) -> None:
        self.module = module
        self.callback = callback

    def find_spec(self, name: str, path=None, target=None) -> importlib.machinery.ModuleSpec | None:
        if name != self.module:
            return None
        sys.meta_path.remove(self)
        for finder in sys.meta_path:
            spec = finder.find_spec(name, path, target) if hasattr(finder, "find_spec") else None
            if spec is not None and spec.loader is not None:
                spec.loader = _ThenCall(spec.loader, self.callback)
                return spec
        return None


class _ThenCall(importlib.abc.Loader):
    """A module's own loader, and a callback once the module has run."""

    def __init__(self, loader: importlib.abc.Loader, callback: Callable[[], None]) -> None:
        self.loader = loader
        self.callback = callback

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return self.loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        self.loader.exec_module(module)
        self.callback()

    def __getattr__(self, name: str):  # get_source, get_filename, ...: the module's loader's
        return getattr(self.loader, name)


def bundled_ffmpeg_unless_found() -> str | None:
    """Point mediapy at imageio-ffmpeg's ffmpeg binary if mediapy finds no ffmpeg of its own
    (none on PATH, none set with ``mediapy.set_ffmpeg``); the path set, or None.

    imageio-ffmpeg is pinned below 0.8, whose ffmpeg 9 rejects the ``-vsync`` flag that
    ``mediapy.read_video`` passes (docs/DESIGN.md section 2)."""
    import shutil

    import mediapy

    search = getattr(mediapy, "_search_for_ffmpeg_path", None)  # mediapy 1.x's own search
    found = search() if search is not None else shutil.which(
        mediapy._config.ffmpeg_name_or_path)
    if found:
        return None
    try:
        import imageio_ffmpeg

        exe = imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):  # no bundled binary either: mediapy says so itself
        return None
    mediapy.set_ffmpeg(exe)
    return exe
