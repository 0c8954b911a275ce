"""The bodies a worm can have (``worm.body``), each registered with the one closed loop.

:mod:`mjworm.core.bodies.line` is the paper's chain along the ramp, :mod:`.planar` the chain in
the ramp's plane. A body supplies its bundles, record fields and samples
(:class:`mjworm.core.loop.Body`) and its compiled parts of a step (the ``body_*`` functions
of :mod:`mjworm.core.loop`, overloaded for its readings' type); everything else (the loop,
the runner, the recorder, the summary's common part) is shared.
"""

from mjworm.core.bodies.line import LINE
from mjworm.core.bodies.planar import PLANAR

__all__ = ["LINE", "PLANAR"]
