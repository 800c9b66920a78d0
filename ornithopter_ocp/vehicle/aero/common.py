"""Pieces shared by both strip-theory fidelities: strip stations, Jones/Scherer lag, friction."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..file import Vehicle

__all__ = ["Strips", "strips_of", "jones_lag", "friction_coefficient", "smooth_abs"]


@dataclass(frozen=True)
class Strips:
    """Spanwise strips of one wing: midpoints ``s`` and widths ``ds`` [m], chord [m]."""

    s: np.ndarray  #: strip midpoints, distance from the hinge along the wing [m]
    ds: float  #: strip width [m]
    chord: float  #: [m]
    semispan: float  #: [m]

    @property
    def count(self) -> int:
        """Number of strips."""
        return int(self.s.size)

    @property
    def span_fraction(self) -> np.ndarray:
        """s / s_tip at the strip midpoints."""
        return self.s / self.semispan


def strips_of(vehicle: Vehicle, count: int | None = None) -> Strips:
    """Equal-width strips of one wing, midpoint rule (the root strip starts at the hinge).

    Parameters
    ----------
    vehicle : Vehicle
    count : int, optional
        Number of strips; ``vehicle.aero.strips`` when omitted.
    """
    if count is not None and (isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1):
        raise ValueError(f"strips = {count!r}; expected an integer >= 1 (a count of strips, not rounded)")
    n = vehicle.aero.strips if count is None else int(count)
    semispan = vehicle.wing.semispan
    ds = semispan / n
    s = (np.arange(n) + 0.5) * ds
    return Strips(s=s, ds=ds, chord=vehicle.wing.chord, semispan=semispan)


def jones_lag(k, aspect_ratio: float):
    """Jones' modified Theodorsen function as Scherer writes it: ``F'``, and ``G'/k``.

    ``G'/k`` is returned instead of ``G'`` so that the quasi-steady limit k -> 0 stays finite.

    Parameters
    ----------
    k : float or casadi expression
        Reduced frequency omega c / (2 U) [-].
    aspect_ratio : float
        Wing aspect ratio [-].
    """
    c1 = 0.5 * aspect_ratio / (2.32 + aspect_ratio)
    c2 = 0.181 + 0.772 / aspect_ratio
    denom = k**2 + c2**2
    f_prime = 1.0 - c1 * k**2 / denom
    g_over_k = -c1 * c2 / denom
    return f_prime, g_over_k


def friction_coefficient(reynolds):
    """Turbulent flat-plate section friction drag coefficient ``0.89 / (log10 Re)^2.58`` [-]."""
    return 0.89 / (ca.log10(reynolds)) ** 2.58


def smooth_abs(x, eps: float):
    """C-infinity approximation of ``|x|``: ``sqrt(x^2 + eps^2) - eps`` (exact at 0)."""
    return ca.sqrt(x**2 + eps**2) - eps
