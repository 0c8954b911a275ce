"""The planar body's bending gaits: a travelling wave along the body of bending angles
(lateral undulation, tracked by the controller) or of muscle torques (open loop, PyElastica's
``MuscleTorques``), and steering by a curvature offset.

Inner point ``i = 1..N-2`` sits at the arc coordinate ``s_i = i / (N-1)`` from the head
(0) to the tail (1). With ``omega = 2 pi f`` and the wave number ``K = 2 pi / wave_length``
(``wave_length`` in body lengths), the phase ``omega t - K s_i`` runs from the head to the
tail, so the body pushes against the ground and moves head first.

- **serpenoid**: ``theta_ref,i = r(t) A sin(omega t - K s_i) + offset``, the serpenoid curve's
  discrete angles (Hirose), with amplitude ``A = gait.bending_amplitude`` ramped up as the
  torques are (``r(t)`` below), so that the straight body starts on its reference.
- **muscle_torque**: the actuator torque ``tau_i = -r(t) beta(s_i) sin(omega t - K s_i)``, with
  ``beta`` the cubic B-spline of PyElastica's ``MuscleTorques`` through the control values
  ``gait.torque_coefficients`` times ``gait.torque_scale``, and ``r(t) = min(1, t / T_up)``
  its ramp-up. The sign makes a positive ``beta sin`` the couple PyElastica applies at that
  node (docs/planar.md): it bends the body to the left ahead of the point.
- **offset** (``gait.bending_offset``) steers: tracked gaits add it to every reference angle;
  the muscle torques add ``-k_b offset``, which moves each joint's rest angle to it.

This module imports no MuJoCo.
"""

from __future__ import annotations

import math

import numpy as np

from mjworm.core.kernel import kernel

#: Codes of the planar gaits in the compiled loop.
RECTILINEAR = 0  # gait.reference = "wave": the rest-move wave on the link lengths
SERPENOID = 1
MUSCLE_TORQUE = 2
PLANAR_GAIT_CODES = {"wave": RECTILINEAR, "serpenoid": SERPENOID,
                     "muscle_torque": MUSCLE_TORQUE}


def arc_coordinates(n: int) -> np.ndarray:
    """-, ``s_i = i / (N-1)`` of the inner points i = 1..N-2, head 0, tail 1 (N-2,)."""
    return np.arange(1, n - 1) / (n - 1)


def muscle_torque_profile(coefficients: tuple[float, ...] | np.ndarray,
                          s: np.ndarray) -> np.ndarray:
    """N m, PyElastica's muscle-torque amplitude ``beta(s)`` at the arc coordinates ``s``.

    A cubic B-spline whose coefficients are the control values and whose knots are
    ``len(coefficients) - 2`` points spread evenly over [0, 1], the ends repeated to full
    multiplicity (PyElastica 1.0's ``elastica.utils._bspline``; 0 outside [0, 1]).
    """
    from scipy.interpolate import BSpline

    values = np.asarray(coefficients, dtype=float)
    if values.ndim != 1 or values.size < 4:
        raise ValueError(f"coefficients = {values.tolist()}: a cubic spline needs at least 4")
    degree = 3
    inner = np.linspace(0.0, 1.0, values.size - 2)
    knots = np.concatenate([np.zeros(degree), inner, np.ones(degree)])
    spline = BSpline(knots, values, degree, extrapolate=False)
    return np.nan_to_num(spline(np.asarray(s, dtype=float)), nan=0.0)


@kernel(inline="always")
def serpenoid_angle(t: float, s: float, omega: float, wave_number: float, amplitude: float,
                    offset: float) -> tuple[float, float]:
    """(theta_ref, dtheta_ref/dt) in rad and rad/s of the joint at ``s`` at time ``t``."""
    phase = omega * t - wave_number * s
    return amplitude * math.sin(phase) + offset, amplitude * omega * math.cos(phase)


@kernel(inline="always")
def muscle_torque(t: float, s: float, omega: float, wave_number: float, profile: float,
                  ramp_up: float) -> float:
    """N m, the muscle torque ``tau`` of the joint at ``s`` (profile = beta(s) times the
    torque scale) at time ``t``, ramped up over ``ramp_up`` seconds."""
    ramp = min(1.0, t / ramp_up)
    return -(ramp * profile * math.sin(omega * t - wave_number * s))
