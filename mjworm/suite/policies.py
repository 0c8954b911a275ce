"""Policies of the paper on the suite's observations: its controller, and its gait transition.

:class:`PaperPolicy` drives the force-level tasks (``example1`` ... ``example5``) with the
paper's adaptive lambda-tracking controller and, where the scenario enables it, its gait
transition: it is :class:`mjworm.core.loop.ClosedLoop` fed with the observations. At a control
timestep equal to the scenario's dt it repeats the runner's loop call for call.

:class:`TransitionPolicy` is the baseline of the ``gait`` task: the paper's frequency control
and gear shifting (:class:`mjworm.core.transition.GaitTransition`) decides (a, f) from the running
interval's loads whenever the observation says an interval ends during the next control step;
on a friction ground it is the slip-aware transition (:mod:`mjworm.core.slip`), which reads the
mean of the observed positions, or where they are egocentric (the ``-v1`` observations) the
mean velocity integrated over the control steps.

Both are callables ``policy(time_step) -> action``; reset happens on a FIRST time step.
"""

from __future__ import annotations

import math

import dm_env
import numpy as np

from mjworm.core.loop import ClosedLoop, scenario_gait
from mjworm.core.params import Scenario, checked_scenario
from mjworm.core.transition import GaitTransition, IntervalLoads
from mjworm.errors import ParameterError
from mjworm.suite.worm import GAIT_CONTROL_TIMESTEP


class PaperPolicy:
    """The paper's controller (with the transition where enabled) as a force-task policy."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = checked_scenario(scenario)
        self.loop = ClosedLoop(scenario)

    def reset(self) -> None:
        """Start over: reference, gain and transition back to t = 0."""
        self.loop = ClosedLoop(self.scenario)

    def __call__(self, time_step: dm_env.TimeStep) -> np.ndarray:
        """N, actuator forces u (N-1,) from ``time``, ``positions``, ``velocities`` and loads."""
        obs = time_step.observation
        t = float(obs["time"])
        x = obs["positions"][None, :]
        if time_step.first():
            self.reset()
        else:
            self.loop.observe(t, x, obs["spike_forces"][None, :],
                              obs["actuator_forces"][None, :])
        return self.loop.control(t, x, obs["velocities"][None, :])[0].copy()


class TransitionPolicy:
    """The paper's gait transition as the baseline policy of the ``gait`` task."""

    def __init__(self, scenario: Scenario, control_timestep: float = GAIT_CONTROL_TIMESTEP
                 ) -> None:
        self.scenario = checked_scenario(scenario)
        if not (isinstance(control_timestep, int | float) and control_timestep > 0):
            raise ParameterError("control_timestep", control_timestep, "must be a number > 0 s")
        #: s, the environment's control step: the odometer's step where positions are not
        #: observed (the egocentric ``-v1`` observations)
        self.control_timestep = float(control_timestep)
        self.reset()

    def reset(self) -> None:
        """Start over in the scenario's starting gait."""
        sc = self.scenario
        self.odometer = 0.0  # m, the mean position integrated from the observed velocities
        self._mean_velocity = math.nan  # m/s, at the last observation
        self.start_slope = math.radians(sc.ramp.slope_deg)  # rad, where no slope is observed
        self.transition = GaitTransition(sc.transition, start=scenario_gait(sc),
                                         epsilon=sc.gait.epsilon,
                                         rest_length=sc.worm.rest_length,
                                         gravity=sc.ramp.gravity, ground=sc.ground)

    def __call__(self, time_step: dm_env.TimeStep) -> np.ndarray:
        """``(a, f)``: the current gait and frequency, or the transition's decision."""
        obs = time_step.observation
        if time_step.first():
            self.reset()
        frequency = float(obs["frequency"])
        velocity = float(np.mean(obs["velocities"]))
        if not math.isnan(self._mean_velocity):  # the trapezoid over the control step
            self.odometer += 0.5 * (self._mean_velocity + velocity) * self.control_timestep
        self._mean_velocity = velocity
        if obs["interval_ends"] > 0.5:
            spike, actuator = obs["interval_loads"]
            # the mean position lets the slip rules of a friction ground measure progress
            # (mjworm.core.slip): observed (-v0), or the odometer's (egocentric -v1)
            mean = float(np.mean(obs["positions"])) if "positions" in obs else self.odometer
            loads = IntervalLoads(spike_force=float(spike), actuator_force=float(actuator),
                                  mean_position=mean)
            period_end = int(obs["interval"]) == self.scenario.worm.n - 1
            slope = float(obs["slope"]) if "slope" in obs else self.start_slope
            decision = self.transition.decide(frequency, loads, slope, period_end)
            frequency = decision.frequency
        return np.array([float(self.transition.gait.a), frequency])
