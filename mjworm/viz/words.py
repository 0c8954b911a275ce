"""The words the figures and the console share for a run's quantities, by ground and body
(no matplotlib: ``mjworm run`` prints its summary without importing the figures)."""

from __future__ import annotations

from mjworm.core.params import Scenario

#: What the sign of a quantity across the planar body's initial heading means.
ACROSS_SIGN = "> 0: to the left of the initial heading"


def on_friction(scenario: Scenario) -> bool:
    """Whether the line worm stands on a friction ground (else on the paper's spikes)."""
    return scenario.ground.model != "spikes"


def ground_force_name(scenario: Scenario) -> str:
    """What the ground force of a point is called: the spike force F_Z on spikes, the holding
    force (the ground's friction) on a friction ground."""
    return "holding force" if on_friction(scenario) else "spike force F_Z"
