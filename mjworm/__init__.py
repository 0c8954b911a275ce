"""mjworm: multi-segmented worm-like crawling robots on MuJoCo.

Reproduces Kraeml & Behn, *Multi-segmented artificial locomotion systems with adaptively
controlled gait transitions*: a chain of N mass points on a ramp, spring-damper links with an
actuator each, ideal spikes, an adaptive lambda-tracking controller, rest-move wave gaits and a
gait-transition algorithm. See README.md.
"""

import os as _os

if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY") \
        and not _os.environ.get("WAYLAND_DISPLAY"):
    # Headless: render with EGL (Mesa llvmpipe works without a GPU). Set before MuJoCo and
    # dm_control are imported, since both read it then.
    _os.environ["MUJOCO_GL"] = "egl"

from importlib import import_module as _import_module  # noqa: E402
from typing import TYPE_CHECKING  # noqa: E402

from mjworm._gymnasium import register_envs_when_imported as _register_gym_ids  # noqa: E402
from mjworm._on_import import bundled_ffmpeg_unless_found as _bundled_ffmpeg  # noqa: E402
from mjworm._on_import import call_when_imported as _call_when_imported  # noqa: E402
from mjworm.errors import ParameterError  # noqa: E402

__version__ = "0.1.0"

#: What ``mjworm.NAME`` loads on first use: ``import mjworm`` (and so ``mjworm --help``)
#: stays light, and numba, MuJoCo and the kernels load with the first simulation.
_LAZY = {
    **dict.fromkeys(("ControllerParams", "GaitParams", "IntegrationParams", "RampParams",
                     "Scenario", "SlopeChange", "SpikeParams", "SteeringParams",
                     "TransitionParams", "WormParams"), ("mjworm.core.params", None)),
    "simulate": ("mjworm.sim.run", None),
    "load_scenario": ("mjworm.sim.scenario", "load"),
}

if TYPE_CHECKING:
    from mjworm.core.params import (
        ControllerParams,
        GaitParams,
        IntegrationParams,
        RampParams,
        Scenario,
        SlopeChange,
        SpikeParams,
        SteeringParams,
        TransitionParams,
        WormParams,
    )
    from mjworm.sim.run import simulate
    from mjworm.sim.scenario import load as load_scenario


def __getattr__(name: str) -> object:
    """``mjworm.simulate``, ``mjworm.Scenario``, ...: imported on first use."""
    if name not in _LAZY:
        raise AttributeError(f"module 'mjworm' has no attribute {name!r}")
    module, attribute = _LAZY[name]
    value = getattr(_import_module(module), attribute or name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


_register_gym_ids()  # mjworm/WormGait-v0, ...: at once, or when gymnasium is imported
# mediapy.read_video on the videos mjworm writes works without a system ffmpeg: at once, or
# when mediapy is imported (docs/video.md)
_call_when_imported("mediapy", _bundled_ffmpeg)

__all__ = [
    "ControllerParams",
    "GaitParams",
    "IntegrationParams",
    "ParameterError",
    "RampParams",
    "Scenario",
    "SlopeChange",
    "SpikeParams",
    "SteeringParams",
    "TransitionParams",
    "WormParams",
    "__version__",
    "load_scenario",
    "simulate",
]
