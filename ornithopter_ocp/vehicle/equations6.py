"""The six-degree-of-freedom flight equations as named CasADi Functions: Newton-Euler momentum balance of the
lumped parts about the hinge, each wing flapping with its own amplitude, per-side strip aerodynamics, the
horizontal tail, the vertical fin and rudder, and the body.

With v and omega = (p, q, r) the body-axis velocity of the hinge and the body rates, each part i (mass m_i,
mass centre r_i(t) and inertia J_i(t) in body axes, angular velocity omega_i^rel(t) relative to the body)
contributes to the linear momentum and to the angular momentum about the (moving) hinge::

    P   = sum m_i (v + omega x r_i + dr_i/dt)
    H_O = sum m_i r_i x (v + omega x r_i + dr_i/dt) + J_i (omega + omega_i^rel)

Both are linear in (v, omega): ``(P, H_O) = M(t) (v, omega) + b(t)``. The balance in body axes,
``dP/dt + omega x P = F`` and ``dH_O/dt + omega x H_O + v x P = M_O``, with ``d/dt = M (vdot, omegadot) +
partial_t`` (the prescribed relative motion), gives the accelerations by one 6 x 6 solve. The time-varying mass
centre and inertia and every relative-motion (Coriolis and relative-acceleration) term follow from the explicit
time dependence, as in the longitudinal model's Lagrange equations; the tests compare both, and an independent
Lagrange derivation in Euler angles.

State order: ``x = (x_E, y_E, z_E, phi, theta, psi, u, v, w, p, q, r)`` (Euler 3-2-1, inertial x forward,
y right, z down). Controls: ``tail_pitch``, ``rudder`` (when the vehicle has a fin), ``flap_differential``
(left minus right amplitude, [rad]); with ``wind``, ``wind_x, wind_y, wind_z`` (inertial, [m/s]).
"""

from __future__ import annotations

import casadi as ca

from .aero.common import strips_of
from .aero.extended import wing_side_loads
from .aero.lateral import body_loads_3d, fin_loads, tail_roll_damping
from .aero.tables import normal_force_interpolant
from .aero.tail_body import tail_loads
from .equations import PARAM_NAMES
from .kinematics import SINUSOID, FlappingSchedule
from .mass import inertia_3d_expr, parts_3d

__all__ = ["STATE_NAMES_6", "STATE_UNITS_6", "OUTPUT_NAMES_6", "control_names_6", "euler_dcm", "euler_rates",
           "flight_functions_6"]

STATE_NAMES_6 = ("x_E", "y_E", "z_E", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
STATE_UNITS_6 = ("m", "m", "m", "rad", "rad", "rad", "m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
#: outputs of the 6-DOF ``flow`` (the longitudinal model's first, then the lateral ones)
OUTPUT_NAMES_6 = ("airspeed", "alpha", "flight_path_angle", "altitude", "climb_rate", "power", "pitch",
                  "sideslip", "bank", "turn_rate", "lateral_speed")


def control_names_6(vehicle, wind: bool = False) -> tuple[str, ...]:
    """Controls of the 6-DOF model of a vehicle: the tail pitch, the rudder (with a fin), the differential
    flapping amplitude, and the wind velocity with ``wind``.

    Parameters
    ----------
    vehicle : Vehicle
        Whether it has a fin.
    wind : bool
        Add the wind components.
    """
    names = ("tail_pitch",) + (("rudder",) if vehicle.fin is not None else ()) + ("flap_differential",)
    return names + (("wind_x", "wind_y", "wind_z") if wind else ())


def euler_dcm(phi, theta, psi):
    """Body -> inertial rotation matrix of Euler 3-2-1 angles (yaw psi, pitch theta, roll phi).

    Parameters
    ----------
    phi, theta, psi : casadi expression
        Roll, pitch, yaw [rad].
    """
    cf, sf, ct, st, cp, sp = ca.cos(phi), ca.sin(phi), ca.cos(theta), ca.sin(theta), ca.cos(psi), ca.sin(psi)
    return ca.vertcat(
        ca.horzcat(ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp),
        ca.horzcat(ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp),
        ca.horzcat(-st, sf * ct, cf * ct))


def euler_rates(phi, theta, p, q, r):
    """Euler-angle rates (phidot, thetadot, psidot) of body rates (p, q, r) [rad/s].

    Parameters
    ----------
    phi, theta : casadi expression
        Roll and pitch [rad].
    p, q, r : casadi expression
        Body rates [rad/s].
    """
    cf, sf = ca.cos(phi), ca.sin(phi)
    return (p + (q * sf + r * cf) * ca.tan(theta), q * cf - r * sf, (q * sf + r * cf) / ca.cos(theta))


def _vec(seq):
    return ca.vertcat(*seq)


def momentum_expr(vehicle, schedule, t, v, omega, f, amp_right, amp_left, xcg):
    """``(P, H_O, parts)``: linear momentum and angular momentum about the hinge, body axes, of the lumped parts
    at body velocity v and rates omega (casadi 3-vectors)."""
    phr, phl = schedule.angle(t, f, amp_right, 0), schedule.angle(t, f, amp_left, 0)
    rr, rl = schedule.angle(t, f, amp_right, 1), schedule.angle(t, f, amp_left, 1)
    P, H = ca.SX.zeros(3), ca.SX.zeros(3)
    ps = parts_3d(vehicle, phr, phl, rr, rl, xcg)
    for part in ps:
        r = _vec(part.position)
        rdot = ca.jacobian(r, t)
        vel = v + ca.cross(omega, r) + rdot
        P = P + part.mass * vel
        H = H + part.mass * ca.cross(r, vel) + ca.mtimes(part.inertia, omega + _vec(part.relative_rate))
    return P, H, ps


def _aero(vehicle, strips, schedule, t, vel, rates, controls, names, p0, cn):
    """Aerodynamic force and moment about the hinge (body axes) and the reported aerodynamic quantities."""
    f, amp, tw, psi, inc, xcg = (p0[PARAM_NAMES.index(n)] for n in PARAM_NAMES)
    diff = controls[names.index("flap_differential")]
    right = wing_side_loads(vehicle, strips, schedule, t, vel, rates, f, amp - 0.5 * diff, tw, psi, inc, side=1,
                            cn_table=cn)
    left = wing_side_loads(vehicle, strips, schedule, t, vel, rates, f, amp + 0.5 * diff, tw, psi, inc, side=-1,
                           cn_table=cn)
    tail = tail_loads(vehicle, vel[0], vel[2], rates[1], controls[names.index("tail_pitch")], cn_table=cn)
    body = body_loads_3d(vehicle, vel, rates, xcg)
    force = [right["force"][i] + left["force"][i] + body["force"][i] for i in range(3)]
    moment = [right["moment"][i] + left["moment"][i] + body["moment"][i] for i in range(3)]
    force[0] += tail["force_x"]
    force[2] += tail["force_z"]
    moment[1] += tail["moment"]
    moment[0] += tail_roll_damping(vehicle, vel, rates, tail["alpha"])
    fin_alpha = ca.SX(0.0)
    if vehicle.fin is not None:
        fin = fin_loads(vehicle, vel, rates, controls[names.index("rudder")], cn_table=cn)
        force = [force[i] + fin["force"][i] for i in range(3)]
        moment = [moment[i] + fin["moment"][i] for i in range(3)]
        fin_alpha = fin["alpha"]
    power = right["power"] + left["power"]
    return _vec(force), _vec(moment), power, tail["alpha"], fin_alpha


def flight_functions_6(vehicle, *, strips: int | None = None, schedule: FlappingSchedule = SINUSOID,
                       aerodynamics: bool = True, gravity: bool = True, wind: bool = False) -> dict:
    """The named Functions ``rhs, aero, outputs, flow, mass, momentum`` of the 6-DOF flight equations.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle (its fin, when it has one, and its three radii of gyration are used).
    strips : int, optional
        Strips per wing (the vehicle's setting by default).
    schedule : FlappingSchedule
        Flapping-angle schedule (both wings; each with its own amplitude).
    aerodynamics, gravity : bool
        Switch the aerodynamic forces / gravity off (conservation checks).
    wind : bool
        The wind velocity (inertial, [m/s]) as three more controls.
    """
    names = control_names_6(vehicle, wind)
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", len(STATE_NAMES_6))
    u = ca.SX.sym("u", len(names))
    p0 = ca.SX.sym("p", len(PARAM_NAMES))
    f, amp, tw, psi, inc, xcg = (p0[PARAM_NAMES.index(n)] for n in PARAM_NAMES)
    phi, theta, yaw = x[3], x[4], x[5]
    v, omega = x[6:9], x[9:12]
    C = euler_dcm(phi, theta, yaw)
    diff = u[names.index("flap_differential")]
    amp_r, amp_l = amp - 0.5 * diff, amp + 0.5 * diff

    v_air = v - ca.mtimes(C.T, u[names.index("wind_x"):names.index("wind_z") + 1]) if wind else v
    vel, rates = tuple(v_air[i] for i in range(3)), tuple(omega[i] for i in range(3))
    cn = normal_force_interpolant(vehicle.aero.normal_force_coefficient_90)
    if aerodynamics:
        F, M, power, tail_alpha, fin_alpha = _aero(vehicle, strips_of(vehicle, strips), schedule, t, vel, rates, u,
                                                   names, p0, cn)
    else:
        F, M, power = ca.SX.zeros(3), ca.SX.zeros(3), ca.SX(0.0)
        tail_alpha = tail_loads(vehicle, vel[0], vel[2], rates[1], u[0])["alpha"]
        fin_alpha = ca.SX(0.0)

    P, H, ps = momentum_expr(vehicle, schedule, t, v, omega, f, amp_r, amp_l, xcg)
    g = vehicle.air.gravity if gravity else 0.0
    g_body = ca.mtimes(C.T, ca.vertcat(0.0, 0.0, g))
    F_aero, M_aero = F, M
    for part in ps:
        r = _vec(part.position)
        F = F + part.mass * g_body
        M = M + ca.cross(r, part.mass * g_body)

    PH = ca.vertcat(P, H)
    mass_matrix = ca.jacobian(PH, x[6:12])
    explicit = ca.jacobian(PH, t)
    rhs_acc = ca.vertcat(F - ca.cross(omega, P), M - ca.cross(omega, H) - ca.cross(v, P)) - explicit
    acc = ca.solve(mass_matrix, rhs_acc)
    pos_dot = ca.mtimes(C, v)
    att_dot = euler_rates(phi, theta, omega[0], omega[1], omega[2])
    xdot = ca.vertcat(pos_dot, *att_dot, acc)

    names_in = ["t", "x", "u", "p"]
    rhs = ca.Function("rhs6", [t, x, u, p0], [xdot], names_in, ["xdot"], {"cse": True})
    aero_fn = ca.Function("aero6", [t, x, u, p0], [F_aero, M_aero, power, tail_alpha, fin_alpha], names_in,
                          ["force", "moment", "wing_power", "tail_alpha", "fin_alpha"])

    airspeed = ca.sqrt(vel[0]**2 + vel[1]**2 + vel[2]**2)
    alpha = ca.atan2(vel[2], vel[0])
    air_e = ca.mtimes(C, v_air)
    gamma = ca.atan2(-air_e[2], ca.sqrt(air_e[0]**2 + air_e[1]**2))
    sideslip = ca.asin(vel[1] / airspeed)
    y = ca.vertcat(airspeed, alpha, gamma, -x[2], -pos_dot[2], power, theta, sideslip, phi, att_dot[2], pos_dot[1])
    outputs = ca.Function("outputs6", [t, x, u, p0], [y[i] for i in range(y.numel())], names_in,
                          list(OUTPUT_NAMES_6))
    flow = ca.Function("flow6", [t, x, u, p0], [xdot, y], names_in, ["xdot", "y"], {"cse": True})

    phr, phl = schedule.angle(t, f, amp_r, 0), schedule.angle(t, f, amp_l, 0)
    cg, inertia = inertia_3d_expr(vehicle, phr, phl, xcg)
    mass_fn = ca.Function("mass6", [t, u, p0], [cg, inertia], ["t", "u", "p"], ["cg", "inertia"])
    r_e = x[0:3]
    lin = ca.mtimes(C, P)
    ang = ca.mtimes(C, H) + ca.cross(r_e, lin)  # about the inertial origin
    momentum = ca.Function("momentum6", [t, x, u, p0], [lin, ang, r_e + ca.mtimes(C, cg)],
                           ["t", "x", "u", "p"], ["linear", "angular_origin", "cg_inertial"])
    return {"rhs": rhs, "aero": aero_fn, "outputs": outputs, "flow": flow, "mass": mass_fn, "momentum": momentum}
