"""The wind the closed-loop flights meet: a 1-cosine vertical gust, as numbers (for RK4 flights) and as a CasADi
expression (for a plant integrated by CVODES), one formula."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["Gust"]


@dataclass(frozen=True)
class Gust:
    """A 1-cosine vertical gust: ``w_g = amplitude/2 (1 - cos(2 pi (t - start)/duration))`` within
    [start, start + duration], zero outside. ``amplitude`` [m/s] is upward positive (an updraft); the
    model's ``wind_z`` (down +) is ``-w_g``.

    Attributes
    ----------
    amplitude : float
        Peak updraft [m/s] (upward positive).
    duration : float
        [s].
    start : float
        Start time [s].

    Examples
    --------
    >>> import numpy as np
    >>> import ornithopter_ocp as oo
    >>> gust = oo.Gust(amplitude=1.0, duration=0.5, start=1.0)   # 1 m/s up for 0.5 s from t = 1 s
    >>> wind_x, wind_z = gust(np.array([0.9, 1.25, 1.6]))   # the wind before, at mid-gust and after [m/s]
    >>> float(wind_z[1])                                    # z down: an up-gust is negative
    -1.0
    """

    amplitude: float
    duration: float
    start: float

    def __post_init__(self) -> None:
        for name in ("amplitude", "duration", "start"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"Gust.{name} = {v!r}; expected a finite number (SI)")
        if self.duration <= 0:
            raise ValueError(f"Gust.duration = {self.duration!r}; expected a time > 0 [s]")

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray]:
        """``(wind_x, wind_z)`` [m/s] at times t (inertial; wind_z down +)."""
        t = np.asarray(t, float)
        s = (t - self.start) / self.duration
        wg = np.where((s >= 0) & (s <= 1), 0.5 * self.amplitude * (1.0 - np.cos(2 * np.pi * s)), 0.0)
        return np.zeros_like(t), -wg

    @staticmethod
    def symbolic_wind_z(t, amplitude, duration, start):
        """The same 1-cosine vertical wind as a CasADi expression of time and the gust's values [m/s, down +].

        Parameters
        ----------
        t : casadi expression
            Time [s].
        amplitude, duration, start : casadi expression or float
            Peak [m/s] (up +), length [s] and onset [s].
        """
        s = (t - start) / duration
        return ca.if_else(ca.logic_and(s >= 0, s <= 1), -0.5 * amplitude * (1.0 - ca.cos(2 * ca.pi * s)), 0.0)

    def to_json(self) -> dict:
        """``amplitude_mps`` (up +), ``duration_s``, ``start_s``, the shape."""
        return {"shape": "1-cosine", "direction": "vertical, upward positive", "amplitude_mps": self.amplitude,
                "duration_s": self.duration, "start_s": self.start}
