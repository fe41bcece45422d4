r"""Physical ↔ dimensionless units of the paper (Sec. 5.3, 6.3, 7.3).

Lengths are divided by :math:`z_0`, times multiplied by :math:`\omega_0`, velocities
divided by :math:`\omega_0 z_0`, torques by :math:`m\omega_0^2 z_0^2 = m g z_0`, inertias by
:math:`m z_0^2`. Every converter has an inverse; a round trip returns its input.

Examples
--------
>>> s = Scales(z0=0.95, g=9.81, mass=70.0)
>>> round(s.time_to_dimless(0.3), 4)
0.964
>>> s.length_from_dimless(s.length_to_dimless(0.7))
0.7
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _validate as v
from .state import Lunge, State

__all__ = ["Scales", "state_from_dimless", "state_to_dimless"]


@dataclass(frozen=True)
class Scales:
    """Reference scales: CoM height z0 (m), gravity g (m/s²), body mass (kg)."""

    z0: float
    g: float = 9.81
    mass: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "z0", v.scalar("z0", self.z0, unit="m", positive=True))
        object.__setattr__(self, "g", v.scalar("g", self.g, unit="m/s^2", positive=True))
        object.__setattr__(self, "mass", v.scalar("mass", self.mass, unit="kg", positive=True))

    @classmethod
    def of(cls, model: Any) -> Scales:
        """Scales of a gait model (mass 1 kg when the model has none)."""
        return cls(model.z0, model.g, getattr(model, "mass_value", 1.0))

    @property
    def omega0(self) -> float:
        return math.sqrt(self.g / self.z0)

    def length_to_dimless(self, x: Any) -> Any:
        return np.asarray(x, dtype=float) / self.z0 if np.ndim(x) else float(x) / self.z0

    def length_from_dimless(self, x: Any) -> Any:
        return np.asarray(x, dtype=float) * self.z0 if np.ndim(x) else float(x) * self.z0

    def time_to_dimless(self, t: Any) -> Any:
        return np.asarray(t, dtype=float) * self.omega0 if np.ndim(t) else float(t) * self.omega0

    def time_from_dimless(self, t: Any) -> Any:
        return np.asarray(t, dtype=float) / self.omega0 if np.ndim(t) else float(t) / self.omega0

    def velocity_to_dimless(self, x: Any) -> Any:
        return np.asarray(x, dtype=float) / (self.omega0 * self.z0)

    def velocity_from_dimless(self, x: Any) -> Any:
        return np.asarray(x, dtype=float) * (self.omega0 * self.z0)

    def torque_to_dimless(self, tau: Any) -> Any:
        return np.asarray(tau, dtype=float) / (self.mass * self.omega0**2 * self.z0**2)

    def torque_from_dimless(self, tau: Any) -> Any:
        return np.asarray(tau, dtype=float) * (self.mass * self.omega0**2 * self.z0**2)

    def inertia_to_dimless(self, j: Any) -> Any:
        return np.asarray(j, dtype=float) / (self.mass * self.z0**2)

    def inertia_from_dimless(self, j: Any) -> Any:
        return np.asarray(j, dtype=float) * (self.mass * self.z0**2)


def _lunge_convert(lunge: Lunge, s: Scales, to: bool) -> Lunge:
    if lunge.status != "in_progress":
        return lunge
    t = s.time_to_dimless if to else s.time_from_dimless
    tq = s.torque_to_dimless if to else s.torque_from_dimless
    return Lunge("in_progress", start_time=float(t(lunge.start_time)), direction=lunge.direction,
                 torque=None if lunge.torque is None else float(tq(lunge.torque)),
                 duration=None if lunge.duration is None else float(t(lunge.duration)))


def state_to_dimless(state: State, scales: Scales) -> State:
    """A state in dimensionless units (positions / z0, velocities / (ω0 z0), times · ω0)."""
    s = scales
    return State(com=s.length_to_dimless(state.com), com_velocity=s.velocity_to_dimless(state.com_velocity),
                 ankle=s.length_to_dimless(state.ankle), foot_yaw=state.foot_yaw,
                 time_since_step=s.time_to_dimless(state.time_since_step),
                 cop=None if state.cop is None else s.length_to_dimless(state.cop),
                 lunge=_lunge_convert(state.lunge, s, True), time=float(s.time_to_dimless(state.time)))


def state_from_dimless(state: State, scales: Scales) -> State:
    """Inverse of :func:`state_to_dimless`."""
    s = scales
    return State(com=s.length_from_dimless(state.com), com_velocity=s.velocity_from_dimless(state.com_velocity),
                 ankle=s.length_from_dimless(state.ankle), foot_yaw=state.foot_yaw,
                 time_since_step=s.time_from_dimless(state.time_since_step),
                 cop=None if state.cop is None else s.length_from_dimless(state.cop),
                 lunge=_lunge_convert(state.lunge, s, False), time=float(s.time_from_dimless(state.time)))
