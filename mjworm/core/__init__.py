"""The model's pure parts: parameters, gaits, controller, transition, spikes, the closed loop.

numpy and numba only: no MuJoCo, no files. Importing the package registers every body
(:mod:`mjworm.core.bodies`) with the closed loop.
"""

from mjworm.core import bodies  # noqa: F401  (registers the bodies)
