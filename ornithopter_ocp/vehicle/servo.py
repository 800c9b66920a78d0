"""The actuators: one servo model for every control surface and every controller.

Each control (tail pitch, rudder, differential flapping amplitude) is moved by a servo: a first-order lag of time
constant tau towards its command, its rate limited to ``rate_limit``, its travel the control's ``[limits]`` bound.
The rate is smooth (C-infinity) so that optimisers see smooth functions::

    position_dot = rate_limit * tanh((command - position) / (tau * rate_limit))

which is the lag ``(command - position) / tau`` for small errors and tends to +/- ``rate_limit`` for large ones.
The planner, the regulators and the trackers all take their actuator from here
(:func:`servo_of`, :func:`servo_rate`).

Defaults (a vehicle file without a ``[servo]`` section): a 9 g class micro servo, 0.10 s per 60 deg at 4.8 V
no-load (600 deg/s) per its datasheet (TowerPro SG90 class), with a position-loop time constant of 0.04 s
(bandwidth about 4 Hz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

__all__ = ["Servo", "DEFAULT_TIME_CONSTANT_S", "DEFAULT_RATE_LIMIT_DEG_S", "SERVO_CONTROLS", "servo_of",
           "servo_rate"]

#: default position-loop time constant [s] (micro servo)
DEFAULT_TIME_CONSTANT_S = 0.04
#: default rate limit [deg/s]: 0.10 s per 60 deg (micro-servo datasheet, 4.8 V, no load)
DEFAULT_RATE_LIMIT_DEG_S = 600.0
#: the controls a servo moves
SERVO_CONTROLS = ("tail_pitch", "rudder", "flap_differential")


@dataclass(frozen=True, kw_only=True)
class Servo:
    """One actuator (SI units, radians).

    Attributes
    ----------
    control : str
        The control it moves.
    time_constant : float
        First-order lag time constant [s].
    rate_limit : float
        Largest rate [rad/s].
    lower, upper : float
        Travel [rad] (the control's ``[limits]`` bound).
    """

    control: str
    time_constant: float
    rate_limit: float
    lower: float
    upper: float

    def __post_init__(self) -> None:
        for name in ("time_constant", "rate_limit"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"Servo({self.control}).{name} = {v!r}; expected a finite value > 0 (SI)")
        if not self.lower < self.upper:
            raise ValueError(f"Servo({self.control}) travel [{self.lower!r}, {self.upper!r}]; expected lower < upper "
                             "[rad]")

    @property
    def linear_error(self) -> float:
        """The command error at which the lag alone would reach the rate limit, ``tau * rate_limit`` [rad]."""
        return self.time_constant * self.rate_limit

    def to_json(self) -> dict:
        """``time_constant_s``, ``rate_limit_rad_s`` (and deg/s), ``travel_rad``."""
        return {"control": self.control, "time_constant_s": self.time_constant, "rate_limit_rad_s": self.rate_limit,
                "rate_limit_deg_s": math.degrees(self.rate_limit), "travel_rad": [self.lower, self.upper]}


def servo_of(vehicle, control: str) -> Servo:
    """The servo of a control on a vehicle (its ``[servo]`` values, else the defaults; its ``[limits]`` travel).

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle.
    control : str
        One of :data:`SERVO_CONTROLS`.
    """
    if control not in SERVO_CONTROLS:
        raise ValueError(f"control = {control!r}; expected one of {list(SERVO_CONTROLS)}")
    table = dict(getattr(vehicle, "servo", None) or {})
    tau = table.get(f"{control}_time_constant", DEFAULT_TIME_CONSTANT_S)
    rate = table.get(f"{control}_rate_limit", math.radians(DEFAULT_RATE_LIMIT_DEG_S))
    lo, hi = vehicle.limits.of(control)
    return Servo(control=control, time_constant=float(tau), rate_limit=float(rate), lower=lo, upper=hi)


def servo_rate(command, position, servo: Servo):
    """The servo's rate [rad/s]: ``rate_limit tanh((command - position) / (tau rate_limit))``.

    Parameters
    ----------
    command, position : float or casadi expression
        Commanded and actual deflection [rad].
    servo : Servo
        The actuator.
    """
    r = servo.rate_limit
    return r * ca.tanh((command - position) / (servo.time_constant * r))
