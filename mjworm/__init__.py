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

from mjworm._gymnasium import register_envs as _register_gymnasium_envs  # noqa: E402
from mjworm.core.params import (
    ControllerParams,
    GaitParams,
    IntegrationParams,
    RampParams,
    Scenario,
    SlopeChange,
    SpikeParams,
    TransitionParams,
    WormParams,
)
from mjworm.errors import ParameterError  # noqa: E402
from mjworm.sim.run import simulate  # noqa: E402
from mjworm.sim.scenario import load as load_scenario  # noqa: E402

_register_gymnasium_envs()  # mjworm/WormGait-v0, ...: gymnasium.make builds them lazily

__version__ = "0.1.0"

__all__ = [
    "ControllerParams",
    "GaitParams",
    "IntegrationParams",
    "ParameterError",
    "RampParams",
    "Scenario",
    "SlopeChange",
    "SpikeParams",
    "TransitionParams",
    "WormParams",
    "__version__",
    "load_scenario",
    "simulate",
]
