"""What the suite's environments and physics refuse, with a clear error: copies and pickles
(:class:`NotCopyable`), and frame sizes that are not a picture (:func:`check_frame_size`)."""

from __future__ import annotations

from typing import NoReturn

import numpy as np

from mjworm.errors import ParameterError


class NotCopyable:
    """``copy.copy``, ``copy.deepcopy`` and ``pickle`` refused with a TypeError that says how
    to get another: the object holds a MuJoCo model and data, compiled state outside them
    (the closed loop, the planar engine) and perhaps an OpenGL context, which do not copy
    faithfully (a dm_control Physics copy lost the scenario, a shallow copy shared the
    physics; neither dm_control's nor Gymnasium's MuJoCo environments promise copies).
    :attr:`rebuild` (the end of the message) says how to build another."""

    #: How to get another instead of a copy (the message's advice).
    rebuild = "build another with gymnasium.make(env.spec) and reset it with the same seed"

    def _refuse(self, what: str) -> TypeError:
        return TypeError(f"{type(self).__name__} cannot be {what}: it holds a MuJoCo "
                         f"physics and compiled state; {self.rebuild}")

    def __copy__(self) -> NoReturn:
        raise self._refuse("copied")

    def __deepcopy__(self, memo: dict) -> NoReturn:
        raise self._refuse("copied")

    def __reduce_ex__(self, protocol: object) -> NoReturn:
        raise self._refuse("pickled")


def check_frame_size(width: object, height: object) -> None:
    """The size of a rendered frame: ``width`` and ``height`` integers >= 1 (pixels); a
    ParameterError naming the bad one (a 0 gave a (360, 0, 3) image)."""
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
            raise ParameterError(name, value, "must be an integer >= 1 (pixels)")

