"""Lumped-mass model of the vehicle: part positions, inertias, system mass centre and pitch inertia.

Parts (body axes, origin at the hinge): the body (mass centre at (x_cg, 0, z_b), a planar pitch
inertia ``m k^2``); two wings, each a thin rectangular plate of the semi-span and the chord whose
mass centre sits at a fraction of the semi-span and of the chord behind the leading edge and
rotates with the flapping angle about the x axis; the tail, a point mass at its hinge. Twist is
ignored in the mass model (a membrane's twisting mass is small and mostly near the trailing edge).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .file import Vehicle

__all__ = ["Part", "parts", "Part3", "parts_3d", "mass_properties_expr", "mass_properties_function",
           "inertia_3d_expr"]


@dataclass(frozen=True)
class Part:
    """One lumped part: mass [kg], body-axis mass-centre position (casadi expressions) [m], its own
    pitch inertia about its mass centre [kg m^2] and its own roll inertia (wings) [kg m^2]."""

    name: str
    mass: float
    position: tuple  #: (x, y, z) in body axes [m]
    pitch_inertia: object  #: about the part's mass centre, body y axis [kg m^2]
    roll_inertia: float = 0.0  #: about the flapping (x) axis, for the flapping rotation [kg m^2]
    flap_sign: float = 0.0  #: +1 right wing, -1 left wing, 0 rigid with the body


def parts(vehicle: Vehicle, theta1, tail_pitch, mass_centre_x) -> list[Part]:
    """Lumped parts at flapping angle ``theta1`` [rad] and tail pitch [rad].

    Parameters
    ----------
    vehicle : Vehicle
    theta1 : float or casadi expression
        Flapping angle (positive down) [rad].
    tail_pitch : float or casadi expression
        Tail pitch [rad] (the tail mass sits on its pitch axis, so it does not move).
    mass_centre_x : float or casadi expression
        Body x of the body mass centre [m] (a model parameter).
    """
    del tail_pitch  # tail mass on its hinge: no dependence (docs/model.md)
    b, w, t = vehicle.body, vehicle.wing, vehicle.tail
    semispan, chord = w.semispan, w.chord
    ys = w.mass_centre_span_fraction * semispan
    xw = w.root_x - w.mass_centre_chord_fraction * chord
    # thin plate in wing axes (x chord, y span, z normal)
    i_chord = w.mass * chord**2 / 12.0  # about the spanwise axis
    i_span = w.mass * semispan**2 / 12.0  # about the chordwise axis
    i_normal = i_chord + i_span
    c, s = ca.cos(theta1), ca.sin(theta1)
    # pitch (body y) inertia of the flapped plate: span axis tilted by theta1 towards z
    i_pitch_wing = i_chord * c**2 + i_normal * s**2
    return [
        Part("body", b.mass, (mass_centre_x, 0.0, b.mass_centre_z), b.mass * b.radius_of_gyration**2),
        Part("right_wing", w.mass, (xw, ys * c, ys * s), i_pitch_wing, i_span, +1.0),
        Part("left_wing", w.mass, (xw, -ys * c, ys * s), i_pitch_wing, i_span, -1.0),
        Part("tail", t.mass, (t.hinge_x, 0.0, t.hinge_z), 0.0),
    ]


def mass_properties_expr(vehicle: Vehicle, theta1, tail_pitch, mass_centre_x):
    """System mass centre (x, z) in body axes [m] and pitch inertia about it [kg m^2]."""
    ps = parts(vehicle, theta1, tail_pitch, mass_centre_x)
    m = sum(p.mass for p in ps)
    xc = sum(p.mass * p.position[0] for p in ps) / m
    zc = sum(p.mass * p.position[2] for p in ps) / m
    inertia = sum(p.pitch_inertia + p.mass * ((p.position[0] - xc) ** 2 + (p.position[2] - zc) ** 2) for p in ps)
    return xc, zc, inertia


def mass_properties_function(vehicle: Vehicle) -> ca.Function:
    """Named Function ``mass_properties(theta1, tail_pitch, mass_centre_x) -> x_cg, z_cg, pitch_inertia``.

    Outputs: system mass centre in body axes [m] and the pitch inertia about it [kg m^2].
    """
    th, d, xb = ca.SX.sym("theta1"), ca.SX.sym("tail_pitch"), ca.SX.sym("mass_centre_x")
    out = mass_properties_expr(vehicle, th, d, xb)
    return ca.Function("mass_properties", [th, d, xb], list(out), ["theta1", "tail_pitch", "mass_centre_x"],
                       ["x_cg", "z_cg", "pitch_inertia"])


@dataclass(frozen=True)
class Part3:
    """One lumped part in three dimensions: mass [kg], body-axis mass-centre position [m], inertia tensor about
    its own mass centre in body axes (3 x 3) [kg m^2] and its angular velocity relative to the body [rad/s]."""

    name: str
    mass: float
    position: tuple  #: (x, y, z) in body axes [m]
    inertia: object  #: 3 x 3 casadi matrix, body axes, about the part's mass centre [kg m^2]
    relative_rate: tuple = (0.0, 0.0, 0.0)  #: angular velocity relative to the body, body axes [rad/s]


def _wing_inertia(w, theta1, side: float):
    """Thin-plate inertia of a wing flapped by theta1 (side +1 right, -1 left), body axes."""
    i_chord = w.mass * w.chord**2 / 12.0  # about the spanwise axis
    i_span = w.mass * w.semispan**2 / 12.0  # about the chordwise axis
    i_normal = i_chord + i_span
    c, s = ca.cos(theta1), ca.sin(theta1)
    e_span = (0.0, side * c, s)
    e_norm = (0.0, -side * s, c)
    m = ca.SX.zeros(3, 3) if isinstance(theta1, ca.SX) else ca.DM.zeros(3, 3)
    m[0, 0] = i_span
    for i in (1, 2):
        for j in (1, 2):
            m[i, j] = i_chord * e_span[i] * e_span[j] + i_normal * e_norm[i] * e_norm[j]
    return m


def parts_3d(vehicle: Vehicle, theta1_right, theta1_left, rate_right, rate_left, mass_centre_x) -> list[Part3]:
    """Lumped parts in three dimensions, each wing at its own flapping angle (positive down) and rate.

    The body is a rigid mass with the radii of gyration of the vehicle file (pitch; roll and yaw, with no
    product of inertia: the fuselage is taken symmetric about its x-y plane's principal axes), the wings thin
    plates rotating about the body x axis, the tail a point mass at its hinge. With both wings at the same angle
    this is the longitudinal model's :func:`parts`.

    Parameters
    ----------
    vehicle : Vehicle
    theta1_right, theta1_left : casadi expression
        Flapping angles [rad].
    rate_right, rate_left : casadi expression
        Their time derivatives [rad/s].
    mass_centre_x : casadi expression
        Body x of the body mass centre [m].
    """
    b, w, t = vehicle.body, vehicle.wing, vehicle.tail
    ys = w.mass_centre_span_fraction * w.semispan
    xw = w.root_x - w.mass_centre_chord_fraction * w.chord
    body_inertia = ca.diag(ca.vertcat(b.mass * b.roll_gyration**2, b.mass * b.radius_of_gyration**2,
                                      b.mass * b.yaw_gyration**2))
    cr, sr, cl, sl = ca.cos(theta1_right), ca.sin(theta1_right), ca.cos(theta1_left), ca.sin(theta1_left)
    return [
        Part3("body", b.mass, (mass_centre_x, 0.0, b.mass_centre_z), body_inertia),
        Part3("right_wing", w.mass, (xw, ys * cr, ys * sr), _wing_inertia(w, theta1_right, 1.0), (rate_right, 0.0, 0.0)),
        Part3("left_wing", w.mass, (xw, -ys * cl, ys * sl), _wing_inertia(w, theta1_left, -1.0), (-rate_left, 0.0, 0.0)),
        Part3("tail", t.mass, (t.hinge_x, 0.0, t.hinge_z), ca.DM.zeros(3, 3)),
    ]


def inertia_3d_expr(vehicle: Vehicle, theta1_right, theta1_left, mass_centre_x):
    """System mass centre (3,) in body axes [m] and the inertia tensor about it (3 x 3) [kg m^2].

    Parameters
    ----------
    vehicle : Vehicle
    theta1_right, theta1_left : casadi expression
        Flapping angles [rad].
    mass_centre_x : casadi expression
        Body x of the body mass centre [m].
    """
    ps = parts_3d(vehicle, theta1_right, theta1_left, 0.0, 0.0, mass_centre_x)
    m = sum(p.mass for p in ps)
    cg = [sum(p.mass * p.position[i] for p in ps) / m for i in range(3)]
    total = 0
    for p in ps:
        d = ca.vertcat(*[p.position[i] - cg[i] for i in range(3)])
        total = total + p.inertia + p.mass * (ca.dot(d, d) * ca.DM.eye(3) - ca.mtimes(d, d.T))
    return ca.vertcat(*cg), total
