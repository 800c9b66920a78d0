"""Loads that only the six-degree-of-freedom model sees: the vertical fin and rudder, the horizontal tail's roll
damping, and the body drag in three dimensions (body axes, moments about the hinge).

Every one of them vanishes or reduces to the longitudinal model's in symmetric flight (v = p = r = 0, no rudder):
the fin's angle is then zero and its friction drag is counted in the body drag, the tail's roll damping is
proportional to p, and the body drag's side component to the side velocity of its mass centre.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..types import Vehicle
from .common import smooth_abs
from .tail_body import plate_coefficients

__all__ = ["fin_loads", "tail_roll_damping", "body_loads_3d"]

_SPEED_EPS = 1e-3


def _cross(r, f):
    return (r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0])


def fin_loads(vehicle: Vehicle, velocity, rates, rudder, *, cn_table: ca.Function) -> dict:
    """Loads of the vertical fin: a flat plate in the body's x-z plane at its mid-height point.

    The fin's angle of attack is the angle of the local velocity in the x-y plane (sideslip at the fin,
    including ``r x_f - p z_f``), minus the sidewash ``d(sigma)/d(beta) * beta`` and minus
    ``rudder_effectiveness * rudder`` (rudder positive trailing edge left, a nose-left command). Lift slope
    ``2 pi AR_f / (AR_f + 2)`` on the effective aspect ratio, the same smooth stall and post-stall table as the
    tail; no friction drag (it is in the body drag), so a fin at zero angle adds nothing.

    Parameters
    ----------
    vehicle : Vehicle
        With a fin (``vehicle.fin``).
    velocity : tuple of casadi.SX
        (u, v, w) of the hinge through the air, body axes [m/s].
    rates : tuple of casadi.SX
        (p, q, r) [rad/s].
    rudder : casadi.SX
        Rudder deflection [rad], trailing edge left +.
    cn_table : casadi.Function
        Post-stall normal-force interpolant.

    Returns
    -------
    dict
        ``force`` (3,) [N], ``moment`` (3,) about the hinge [N m], ``alpha`` [rad].
    """
    fin = vehicle.fin
    u, v, w = velocity
    p, q, r = rates
    pos = (fin.quarter_chord_x, 0.0, fin.centre_z)
    vx = u + q * pos[2]
    vy = v + r * pos[0] - p * pos[2]
    speed = ca.sqrt(vx**2 + vy**2 + _SPEED_EPS**2)
    beta = ca.atan2(v, u)
    alpha = ca.atan2(vy, vx) - fin.sidewash_gradient * beta - fin.rudder_effectiveness * rudder
    cl, cd, _ = plate_coefficients(vehicle, alpha, speed, fin.aspect_ratio, fin.chord, cn_table, friction=False)
    qs = 0.5 * vehicle.air.density * speed**2 * fin.area
    lift, drag = qs * cl, qs * cd
    # lift normal to the local velocity in the x-y plane (to the left for flow from the right), drag against it
    force = ((lift * vy - drag * vx) / speed, (-lift * vx - drag * vy) / speed, 0.0)
    return {"force": force, "moment": _cross(pos, force), "alpha": alpha}


def tail_roll_damping(vehicle: Vehicle, velocity, rates, tail_alpha) -> ca.SX:
    """Rolling moment of the horizontal tail's roll rate [N m]: strip theory on the attached lift slope,
    ``-rho U a_t c_t p b_t^3 / 24`` (the angle change ``p y / U`` across the span), faded out as the tail stalls.

    Parameters
    ----------
    vehicle : Vehicle
        Tail planform, stall.
    velocity : tuple of casadi.SX
        (u, v, w) of the hinge through the air [m/s].
    rates : tuple of casadi.SX
        (p, q, r) [rad/s].
    tail_alpha : casadi.SX
        The tail's angle of attack [rad] (its stall blend).
    """
    tail, a = vehicle.tail, vehicle.aero
    u, _, w = velocity
    speed = ca.sqrt(u**2 + w**2 + _SPEED_EPS**2)
    ar = tail.aspect_ratio
    slope = 2.0 * np.pi * ar / (ar + 2.0)
    attached = 0.5 * (1.0 - ca.tanh((smooth_abs(tail_alpha, 1e-3) - a.stall_angle) / a.stall_blend_width))
    return -attached * vehicle.air.density * speed * slope * tail.chord * rates[0] * tail.span**3 / 24.0


def body_loads_3d(vehicle: Vehicle, velocity, rates, mass_centre_x) -> dict:
    """Drag of the body, ``C_D S |v| v / 2`` against the three-dimensional velocity of its mass centre.

    Parameters
    ----------
    vehicle : Vehicle
        Body drag coefficient and area.
    velocity, rates : tuple of casadi.SX
        (u, v, w) [m/s] and (p, q, r) [rad/s].
    mass_centre_x : casadi.SX
        Body x of the body mass centre [m].

    Returns
    -------
    dict
        ``force`` (3,) [N], ``moment`` (3,) about the hinge [N m].
    """
    b = vehicle.body
    u, v, w = velocity
    p, q, r = rates
    pos = (mass_centre_x, 0.0, b.mass_centre_z)
    vel = (u + q * pos[2], v + r * pos[0] - p * pos[2], w - q * pos[0])
    speed = ca.sqrt(vel[0]**2 + vel[1]**2 + vel[2]**2 + _SPEED_EPS**2)
    k = -0.5 * vehicle.air.density * b.drag_coefficient * b.drag_area * speed
    force = tuple(k * c for c in vel)
    return {"force": force, "moment": _cross(pos, force)}
