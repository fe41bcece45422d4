"""States of the gait models (Sec. 3): CoM, velocity, stance foot, timing, CoP and lunge.

The paper analyses only states "just after a step" (Sec. 5.6). A :class:`State` here can
be any state of the hybrid system: mid-swing (``time_since_step < dt_step``), a step
already allowed, a CoP anywhere in the foot, a lunge available, in progress or used.
Arrays of states are states whose fields carry batch dimensions: ``com`` of shape
``(..., 2)``, ``time_since_step`` of shape ``(...)``, all broadcast together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from . import _validate as v
from .errors import InvalidParameterError, InvalidTypeError

__all__ = ["Lunge", "LungeStatus", "State"]

LungeStatus = Literal["available", "in_progress", "used"]
_STATUSES = ("available", "in_progress", "used")


@dataclass(frozen=True)
class Lunge:
    """Status of the single bang-bang lunge of the reaction-mass models (Sec. 7.2).

    Parameters
    ----------
    status : {"available", "in_progress", "used"}
        The lunge can be used once (Sec. 7).
    start_time : float, optional
        For ``"in_progress"``: the time (s, same clock as :attr:`State.time`) at which the
        first bang started.
    direction : float, optional
        For ``"in_progress"``: direction (rad) of the CMP displacement during the first bang,
        :math:`\\hat{\\mathbf e}_\\tau\\times\\hat{\\mathbf e}_z`; lunging toward the ICP pulls it back.
    torque : float, optional
        Hip torque magnitude (N m); ``None`` means the model's ``tau_hip_max``.
    duration : float, optional
        Duration of each bang (s); ``None`` means the longest allowed, eq. (32).
    """

    status: LungeStatus = "available"
    start_time: float | None = None
    direction: float | None = None
    torque: float | None = None
    duration: float | None = None

    def __post_init__(self) -> None:
        if self.status not in _STATUSES:
            raise InvalidParameterError("lunge.status", f"lunge.status must be one of {_STATUSES} (got {self.status!r})")
        if self.status == "in_progress":
            if self.start_time is None or self.direction is None:
                raise InvalidParameterError(
                    "lunge", "a lunge in progress needs start_time (s) and direction (rad)")
            object.__setattr__(self, "start_time", v.scalar("lunge.start_time", self.start_time, unit="s"))
            object.__setattr__(self, "direction", v.scalar("lunge.direction", self.direction, unit="rad"))
        if self.torque is not None:
            object.__setattr__(self, "torque", v.scalar("lunge.torque", self.torque, unit="N m", positive=True))
        if self.duration is not None:
            object.__setattr__(self, "duration", v.scalar("lunge.duration", self.duration, unit="s", positive=True))

    @classmethod
    def available(cls) -> Lunge:
        return cls("available")

    @classmethod
    def used(cls) -> Lunge:
        return cls("used")

    @classmethod
    def in_progress(cls, start_time: float, direction: float, torque: float | None = None,
                    duration: float | None = None) -> Lunge:
        return cls("in_progress", start_time, direction, torque, duration)

    def to_dict(self) -> dict[str, Any]:
        return {"status": self.status, "start_time": self.start_time, "direction": self.direction,
                "torque": self.torque, "duration": self.duration}


def _vec(name: str, value: Any, unit: str) -> np.ndarray:
    arr = v.array(name, value, last=2, unit=unit)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class State:
    """A state of a gait model, SI units, world frame.

    Parameters
    ----------
    com : array_like, shape (..., 2)
        Horizontal CoM position :math:`\\mathbf P\\mathbf r` (m).
    com_velocity : array_like, shape (..., 2)
        Horizontal CoM velocity (m/s).
    ankle : array_like, shape (..., 2), default (0, 0)
        Stance ankle, the contact reference point (m).
    foot_yaw : array_like, shape (...), default 0
        Yaw of the stance foot (rad); ignored by point-foot models.
    time_since_step : array_like, shape (...), default 0
        Time since the stance foot was placed (s), >= 0. A step is allowed once it reaches
        the model's ``dt_step`` (Sec. 5.2).
    cop : array_like, shape (..., 2), optional
        Current CoP (m), inside the foot; ``None`` when not set (the analysis does not depend
        on it, Theorem 2; simulations start it at the ankle).
    lunge : Lunge, default available
        Status of the reaction-mass lunge (reaction-mass models only).
    time : float, default 0
        Clock time (s); only used to relate ``lunge.start_time`` to the present.
    """

    com: Any
    com_velocity: Any
    ankle: Any = (0.0, 0.0)
    foot_yaw: Any = 0.0
    time_since_step: Any = 0.0
    cop: Any = None
    lunge: Lunge = field(default_factory=Lunge)
    time: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "com", _vec("com", self.com, "m"))
        object.__setattr__(self, "com_velocity", _vec("com_velocity", self.com_velocity, "m/s"))
        object.__setattr__(self, "ankle", _vec("ankle", self.ankle, "m"))
        yaw = v.array("foot_yaw", self.foot_yaw, unit="rad")
        tss = v.array("time_since_step", self.time_since_step, unit="s", nonnegative=True)
        object.__setattr__(self, "foot_yaw", yaw)
        object.__setattr__(self, "time_since_step", tss)
        if self.cop is not None:
            object.__setattr__(self, "cop", _vec("cop", self.cop, "m"))
        if not isinstance(self.lunge, Lunge):
            raise InvalidTypeError("lunge", f"lunge must be a Lunge (got {type(self.lunge).__name__})")
        object.__setattr__(self, "time", v.scalar("time", self.time, unit="s"))
        if self.lunge.status == "in_progress" and self.lunge.start_time is not None and self.lunge.start_time > self.time:
            raise InvalidParameterError(
                "lunge.start_time", f"lunge.start_time must be <= time (got {self.lunge.start_time} > {self.time} s)")
        arrays = {"com": (self.com, 1), "com_velocity": (self.com_velocity, 1), "ankle": (self.ankle, 1),
                  "foot_yaw": (yaw, 0), "time_since_step": (tss, 0)}
        if self.cop is not None:
            arrays["cop"] = (self.cop, 1)
        shape, _ = v.broadcast(**arrays)
        object.__setattr__(self, "_shape", shape)

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape of the state (``()`` for a single state)."""
        return self._shape  # type: ignore[attr-defined,no-any-return]

    def broadcast(self) -> dict[str, np.ndarray]:
        """Fields broadcast to the batch shape."""
        arrays = {"com": (self.com, 1), "com_velocity": (self.com_velocity, 1), "ankle": (self.ankle, 1),
                  "foot_yaw": (self.foot_yaw, 0), "time_since_step": (self.time_since_step, 0)}
        if self.cop is not None:
            arrays["cop"] = (self.cop, 1)
        return v.broadcast(**arrays)[1]

    def replace(self, **changes: Any) -> State:
        """A copy with some fields changed (states are immutable)."""
        return replace(self, **changes)

    def __getitem__(self, index: Any) -> State:
        """One state (or a sub-batch) of an array of states."""
        b = self.broadcast()
        return State(com=b["com"][index], com_velocity=b["com_velocity"][index], ankle=b["ankle"][index],
                     foot_yaw=b["foot_yaw"][index], time_since_step=b["time_since_step"][index],
                     cop=None if self.cop is None else b["cop"][index], lunge=self.lunge, time=self.time)

    def transformed(self, rotation_angle: float = 0.0, translation: Any = (0.0, 0.0)) -> State:
        """The whole state rotated by ``rotation_angle`` (rad) about the origin, then translated (m)."""
        a = v.scalar("rotation_angle", rotation_angle, unit="rad")
        t = v.array("translation", translation, last=2, unit="m")
        c, s = math.cos(a), math.sin(a)
        rot = np.array([[c, -s], [s, c]])

        def tf(p: np.ndarray) -> np.ndarray:
            return p @ rot.T + t

        lunge = self.lunge
        if lunge.status == "in_progress" and lunge.direction is not None:
            lunge = replace(lunge, direction=lunge.direction + a)
        return State(com=tf(self.com), com_velocity=self.com_velocity @ rot.T, ankle=tf(self.ankle),
                     foot_yaw=self.foot_yaw + a, time_since_step=self.time_since_step,
                     cop=None if self.cop is None else tf(self.cop), lunge=lunge, time=self.time)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (lists and floats)."""
        return {"com": self.com.tolist(), "com_velocity": self.com_velocity.tolist(), "ankle": self.ankle.tolist(),
                "foot_yaw": self.foot_yaw.tolist(), "time_since_step": self.time_since_step.tolist(),
                "cop": None if self.cop is None else self.cop.tolist(), "lunge": self.lunge.to_dict(),
                "time": self.time}

    @classmethod
    def from_dict(cls, data: Any) -> State:
        """Inverse of :meth:`to_dict`; raises typed errors on malformed input."""
        if not isinstance(data, dict):
            raise InvalidTypeError("state", f"state must be a JSON object (got {type(data).__name__})")
        known = {"com", "com_velocity", "ankle", "foot_yaw", "time_since_step", "cop", "lunge", "time"}
        unknown = set(data) - known
        if unknown:
            raise InvalidParameterError("state", f"unknown state fields: {sorted(unknown)}; allowed: {sorted(known)}")
        for req in ("com", "com_velocity"):
            if req not in data:
                raise InvalidParameterError(req, f"state field {req!r} is required")
        kw = dict(data)
        lunge = kw.pop("lunge", None)
        if lunge is None:
            kw["lunge"] = Lunge()
        elif isinstance(lunge, dict):
            try:
                kw["lunge"] = Lunge(**lunge)
            except TypeError as exc:
                raise InvalidParameterError("lunge", f"malformed lunge: {exc}") from exc
        elif isinstance(lunge, str):
            kw["lunge"] = Lunge(lunge)  # type: ignore[arg-type]
        else:
            raise InvalidTypeError("lunge", "lunge must be an object or a status string")
        return cls(**kw)

    def __repr__(self) -> str:
        if self.shape:
            return f"State(batch shape {self.shape}, lunge={self.lunge.status})"
        return (f"State(com={self.com.tolist()}, com_velocity={self.com_velocity.tolist()}, ankle={self.ankle.tolist()}, "
                f"foot_yaw={float(self.foot_yaw):.4g}, time_since_step={float(self.time_since_step):.4g}, "
                f"lunge={self.lunge.status})")
