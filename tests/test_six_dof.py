"""The six-degree-of-freedom model: it is the planar model in symmetric flight, its mechanics pass the
conservation checks for asymmetric flapping too, an independent Lagrange derivation in Euler angles agrees, and
its aerodynamics have the signs and symmetries of a real vehicle."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from ornithopter_ocp import build_model
from ornithopter_ocp.vehicle.dynamics6 import LATERAL_STATES, LONGITUDINAL_STATES, embed_planar, system_inertia
from ornithopter_ocp.vehicle.equations6 import euler_dcm
from ornithopter_ocp.vehicle.mass import parts_3d

deg = math.radians

LON_RATES = ("u", "w", "q")


@pytest.fixture(scope="module")
def m6(vehicle):
    return build_model(vehicle, dof=6, backend="sx")


@pytest.fixture(scope="module")
def m3(vehicle):
    return build_model(vehicle, backend="sx")


def _planar_states(rng, n):
    base = np.array([0.3, -2.0, 0.1, 8.0, 1.0, 0.5])
    return [base + rng.normal(0, [1.0, 1.0, 0.3, 1.5, 0.8, 2.0]) for _ in range(n)]


def _rhs(model, t, x, u, p=None):
    return np.array(model.rhs(t, x, u, model.default_p if p is None else p)).ravel()


def test_state_control_and_parameter_names(m6, m3):
    assert m6.state_names == ("x_E", "y_E", "z_E", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
    assert m6.control_names == ("tail_pitch", "rudder", "flap_differential")
    assert m6.param_names == m3.param_names
    assert m6.description.periodic_states == ("phi", "theta", "u", "v", "w", "p", "q", "r")
    assert set(m6.description.cyclic) == {"x_E", "y_E", "z_E", "psi"}
    assert m6.dof == 6 and m3.dof == 3


@pytest.mark.parametrize("wind", [False, True])
def test_symmetric_flight_is_the_planar_model_to_round_off(vehicle, wind):
    """Zero lateral state and controls: the longitudinal right-hand side equals the planar one to 1e-12
    (relative) and the lateral one is zero, at random states and phases (with a symmetric wind too)."""
    m6 = build_model(vehicle, dof=6, backend="sx", wind=wind)
    m3 = build_model(vehicle, backend="sx", wind=wind)
    rng = np.random.default_rng(3)
    d = m6.description
    lon, lat = d.indices("states", LONGITUDINAL_STATES), d.indices("states", LATERAL_STATES)
    for x3 in _planar_states(rng, 6):
        t = rng.uniform(0, 0.125)
        delta = rng.uniform(-0.2, 0.3)
        wx, wz = rng.normal(0, 1.0, 2)
        u3 = np.array([delta, wx, wz]) if wind else np.array([delta])
        u6 = np.array([delta, 0.0, 0.0, wx, 0.0, wz]) if wind else np.array([delta, 0.0, 0.0])
        xd3 = _rhs(m3, t, x3, u3)
        xd6 = _rhs(m6, t, embed_planar(x3, m6), u6)
        assert np.abs(xd6[lon] - xd3).max() <= 1e-12 * max(1.0, np.abs(xd3).max())
        assert np.abs(xd6[lat]).max() <= 1e-12 * max(1.0, np.abs(xd3).max())


def test_lateral_and_longitudinal_derivatives_decouple_in_symmetric_flight(m6):
    """d(lateral)/d(longitudinal) and d(longitudinal)/d(lateral, lateral controls) vanish at a symmetric state:
    the mode sets separate exactly."""
    d = m6.description
    t, x, u = ca.SX.sym("t"), ca.SX.sym("x", 12), ca.SX.sym("u", 3)
    f = m6.rhs(t, x, u, m6.default_p)
    jac = ca.Function("j", [t, x, u], [ca.jacobian(f, x), ca.jacobian(f, u)])
    lon = d.indices("states", LONGITUDINAL_STATES)
    lat = d.indices("states", LATERAL_STATES)
    rng = np.random.default_rng(5)
    for x3 in _planar_states(rng, 3):
        A, B = (np.array(v) for v in jac(rng.uniform(0, 0.125), embed_planar(x3, m6), [0.1, 0.0, 0.0]))
        scale = np.abs(A).max()
        assert np.abs(A[np.ix_(lat, lon)]).max() <= 1e-12 * scale
        assert np.abs(A[np.ix_(lon, lat)]).max() <= 1e-12 * scale
        assert np.abs(B[np.ix_(lon, [1, 2])]).max() <= 1e-12 * scale
        assert np.abs(B[np.ix_(lat, [0])]).max() <= 1e-12 * scale
        assert np.abs(A[np.ix_(lat, lat)]).max() > 1.0  # the lateral dynamics are there


def _mirror(x):
    """Reflection in the x-z plane: y_E, phi, psi, v, p, r change sign."""
    out = np.array(x, float).copy()
    out[[1, 3, 5, 7, 9, 11]] *= -1
    return out


def test_mirror_symmetry_of_the_full_model(m6):
    """The mirrored state with mirrored controls (rudder and differential amplitude reversed) gives the
    mirrored motion: left and right are the same physics."""
    rng = np.random.default_rng(7)
    for _ in range(4):
        x = embed_planar(_planar_states(rng, 1)[0], m6) + _mirror(np.zeros(12))
        x[[1, 3, 5, 7, 9, 11]] = rng.normal(0, [1.0, 0.2, 0.3, 1.0, 2.0, 1.0])
        u = np.array([0.1, rng.normal(0, 0.2), rng.normal(0, 0.1)])
        t = rng.uniform(0, 0.125)
        a = _rhs(m6, t, x, u)
        b = _rhs(m6, t, _mirror(x), u * np.array([1.0, -1.0, -1.0]))
        assert np.abs(b - _mirror(a)).max() <= 1e-11 * max(1.0, np.abs(a).max())


def _cvodes(model, x0, u, duration, n=6):
    t, x = ca.SX.sym("t"), ca.SX.sym("x", model.nx)
    ode = model.rhs(t, x, ca.DM(u), ca.DM(model.default_p))
    grid = list(np.linspace(0, duration, n + 1)[1:])
    integ = ca.integrator("i", "cvodes", {"x": x, "t": t, "ode": ode}, 0.0, grid, {"abstol": 1e-12, "reltol": 1e-12})
    return np.array(grid), np.array(integ(x0=x0)["xf"]).T


@pytest.fixture(scope="module")
def m6_no_aero(vehicle):
    return build_model(vehicle, dof=6, backend="sx", aerodynamics=False)


@pytest.fixture(scope="module")
def m6_free(vehicle):
    return build_model(vehicle, dof=6, backend="sx", aerodynamics=False, gravity=False)


def _tumbling_start():
    return np.array([0.0, 0.0, 0.0, 0.3, 0.2, -0.4, 6.0, 1.0, 0.5, 2.0, -1.0, 3.0])


def test_mass_centre_falls_at_g_with_asymmetric_flapping(m6_no_aero, vehicle):
    """Aerodynamics off: the inertial linear momentum grows at m g downwards whatever the wings do (one flapping
    10 deg more than the other, the body tumbling)."""
    u = np.array([0.0, 0.0, deg(10)])
    x0 = _tumbling_start()
    ts, xs = _cvodes(m6_no_aero, x0, u, 0.3)
    P0 = np.array(m6_no_aero.momentum(0.0, x0, u, m6_no_aero.default_p)[0]).ravel()
    m, g = vehicle.mass, vehicle.air.gravity
    for t, x in zip(ts, xs):
        P = np.array(m6_no_aero.momentum(t, x, u, m6_no_aero.default_p)[0]).ravel()
        assert np.abs(P - P0 - m * g * t * np.array([0.0, 0.0, 1.0])).max() < 1e-9


def test_momentum_is_conserved_without_aerodynamics_and_gravity(m6_free):
    """Linear and angular momentum (about the inertial origin) are constant for asymmetric flapping, while the
    body rotates by the reaction to the wings."""
    u = np.array([0.0, 0.0, deg(15)])
    x0 = _tumbling_start()
    ts, xs = _cvodes(m6_free, x0, u, 0.3)
    lin0, ang0, _ = (np.array(v).ravel() for v in m6_free.momentum(0.0, x0, u, m6_free.default_p))
    for t, x in zip(ts, xs):
        lin, ang, _ = (np.array(v).ravel() for v in m6_free.momentum(t, x, u, m6_free.default_p))
        assert np.abs(lin - lin0).max() < 1e-10
        assert np.abs(ang - ang0).max() < 1e-10
    assert np.abs(xs[-1, 3:6] - x0[3:6]).max() > 0.1  # it did move


def _lagrange_accelerations(vehicle, model, t_val, x_val, u_val):
    """Independent derivation: Lagrange's equations in the generalised coordinates (x_E, y_E, z_E, phi, theta,
    psi) with the prescribed wing motion, the aerodynamic force and moment of the model entering as generalised
    forces; returns the body-axis accelerations (udot ... rdot)."""
    p = model.default_p
    f, amp = p[0], p[1]
    diff = u_val[2]
    sch = model.schedule
    t = ca.SX.sym("t")
    qg, qd = ca.SX.sym("q", 6), ca.SX.sym("qd", 6)
    phi, th, psi = qg[3], qg[4], qg[5]
    C = euler_dcm(phi, th, psi)
    # body rates from Euler rates (3-2-1)
    E = ca.vertcat(ca.horzcat(1, 0, -ca.sin(th)), ca.horzcat(0, ca.cos(phi), ca.sin(phi) * ca.cos(th)),
                   ca.horzcat(0, -ca.sin(phi), ca.cos(phi) * ca.cos(th)))
    omega = ca.mtimes(E, qd[3:6])
    ar, al = amp - 0.5 * diff, amp + 0.5 * diff
    ps = parts_3d(vehicle, sch.angle(t, f, ar, 0), sch.angle(t, f, al, 0), sch.angle(t, f, ar, 1),
                  sch.angle(t, f, al, 1), p[5])
    g = vehicle.air.gravity
    lag = 0
    for part in ps:
        r = ca.vertcat(*part.position)
        vel_e = qd[0:3] + ca.mtimes(C, ca.cross(omega, r) + ca.jacobian(r, t))
        w_i = omega + ca.vertcat(*part.relative_rate)
        lag += 0.5 * part.mass * ca.dot(vel_e, vel_e) + 0.5 * ca.dot(w_i, ca.mtimes(part.inertia, w_i))
        lag += part.mass * g * (qg[2] + ca.mtimes(C, r)[2])
    dl = ca.gradient(lag, qd)
    M = ca.jacobian(dl, qd)
    rest = ca.gradient(lag, qg) - ca.mtimes(ca.jacobian(dl, qg), qd) - ca.jacobian(dl, t)
    F, Mo = (np.array(v).ravel() for v in model.aero(t_val, x_val, u_val, p)[:2])
    Q = ca.vertcat(ca.mtimes(C, F), ca.mtimes(E.T, Mo))
    qdd = ca.solve(M, rest + Q)
    # body velocities of the generalised ones (v = C^T xdot_E, omega = E etadot), differentiated in time
    both = ca.vertcat(ca.mtimes(C.T, qd[0:3]), omega)
    acc = ca.mtimes(ca.jacobian(both, qd), qdd) + ca.mtimes(ca.jacobian(both, qg), qd)
    # at the state: generalised velocities from (u, v, w) and (p, q, r)
    xs = ca.SX.sym("x", 12)
    Ex = ca.substitute(E, qg, xs[0:6])
    qd_x = ca.vertcat(ca.mtimes(euler_dcm(xs[3], xs[4], xs[5]), xs[6:9]), ca.solve(Ex, xs[9:12]))
    acc_x = ca.substitute(acc, ca.vertcat(qg, qd), ca.vertcat(xs[0:6], qd_x))
    return np.array(ca.Function("acc", [t, xs], [acc_x])(t_val, x_val)).ravel()


def test_an_independent_lagrange_derivation_agrees_at_random_states(vehicle):
    """Lagrange in Euler angles (kinetic energy of every part, the aerodynamic loads as generalised forces)
    against the model's Newton-Euler momentum balance, aerodynamics on, wings flapping asymmetrically."""
    model = build_model(vehicle, dof=6, backend="sx")
    rng = np.random.default_rng(11)
    for _ in range(3):
        x = np.concatenate([rng.normal(0, 1, 3), rng.normal(0, 0.3, 3), [8.0, 0.0, 1.0] + rng.normal(0, 0.5, 3),
                            rng.normal(0, 1.0, 3)])
        u = np.array([0.1, rng.normal(0, 0.1), rng.normal(0, 0.15)])
        t = rng.uniform(0, 0.125)
        ref = _lagrange_accelerations(vehicle, model, t, x, u)
        got = _rhs(model, t, x, u)[6:12]
        assert np.abs(got - ref).max() <= 1e-9 * max(1.0, np.abs(ref).max())


def test_inertia_moves_with_the_flapping_and_has_a_product_term(m6, m3):
    """With the wings flapped down the yaw inertia falls (the wing mass leaves the x-y plane) and the pitch
    inertia rises; I_yy is the planar model's pitch inertia at every phase; I_xz is not zero (the body mass
    centre lies below the hinge line and ahead of the tail)."""
    T = 1.0 / m6.default_p[0]
    up = system_inertia(m6, 0.0)
    down = system_inertia(m6, T / 4)
    assert down["I_zz"] < up["I_zz"] and down["I_yy"] > up["I_yy"]
    for t in np.linspace(0, T, 7):
        planar = float(m3.mass(t, m3.default_p)[2])
        assert system_inertia(m6, t)["I_yy"] == pytest.approx(planar, rel=1e-12)
    assert abs(up["I_xz"]) > 1e-7


def test_fin_signs_weathercock_and_rudder(m6):
    """Sideslip from the right (v > 0) gives a side force to the left and a nose-right yawing moment
    (weathercock stability); a positive rudder yaws the nose left; at zero sideslip the fin adds nothing."""
    x = embed_planar(np.array([0, -10, 0.1, 8.0, 0.8, 0.0]), m6)

    def loads(v=0.0, rudder=0.0):
        xx = x.copy()
        xx[7] = v
        F, M = (np.array(o).ravel() for o in m6.aero(0.0, xx, [0.1, rudder, 0.0], m6.default_p)[:2])
        return F, M

    F0, M0 = loads()
    F1, M1 = loads(v=0.5)
    Fr, Mr = loads(rudder=deg(10))
    assert abs(F0[1]) < 1e-14 and abs(M0[0]) < 1e-14 and abs(M0[2]) < 1e-14
    assert F1[1] < 0 and M1[2] > 0
    assert Mr[2] < 0


def _cycle_mean_loads(m6, trim3, u):
    idx = trim3.mesh.collocation_index()
    w = trim3.mesh.quadrature_weights()
    X = embed_planar(trim3.X, m6)
    loads = [np.concatenate([np.array(v).ravel() for v in m6.aero(trim3.t[i], X[:, i], u, trim3.p)[:2]])
             for i in idx]
    return w @ np.array(loads)


def test_differential_amplitude_yaws_and_rolls_linearly_and_antisymmetrically(m6, paper_trim):
    """On the paper trim orbit, the wing that flaps more (flap_differential > 0: the left) pulls harder and yaws
    the nose right, and its cycle-mean normal-force moment is lower, so the vehicle rolls towards it (left): the
    moments are odd in the differential amplitude, linear for small ones, and the vertical force is even."""
    tail = paper_trim.tail_pitch
    base = _cycle_mean_loads(m6, paper_trim, [tail, 0.0, 0.0])
    plus = _cycle_mean_loads(m6, paper_trim, [tail, 0.0, deg(2)])
    minus = _cycle_mean_loads(m6, paper_trim, [tail, 0.0, -deg(2)])
    double = _cycle_mean_loads(m6, paper_trim, [tail, 0.0, deg(4)])
    assert abs(base[3]) < 1e-12 and abs(base[5]) < 1e-12
    assert plus[3] < -1e-3 and plus[5] > 1e-3  # roll left, yaw right [N m]
    assert plus[3] == pytest.approx(-minus[3], rel=1e-9) and plus[5] == pytest.approx(-minus[5], rel=1e-9)
    assert double[3] == pytest.approx(2 * plus[3], rel=0.02)
    assert plus[2] == pytest.approx(minus[2], rel=1e-9)


def test_vehicle_without_fin_has_no_rudder(vehicle):
    from dataclasses import replace

    m = build_model(replace(vehicle, fin=None), dof=6, backend="sx")
    assert m.control_names == ("tail_pitch", "flap_differential")


def test_dof_and_lumping_are_checked(vehicle):
    with pytest.raises(ValueError, match="dof = 4"):
        build_model(vehicle, dof=4)
    with pytest.raises(ValueError, match="lumping"):
        build_model(vehicle, dof=6, lumping="midspan")


def test_jacobian_matches_finite_differences(m6):
    t, x, u = ca.SX.sym("t"), ca.SX.sym("x", 12), ca.SX.sym("u", 3)
    f = m6.rhs(t, x, u, m6.default_p)
    jac = ca.Function("j", [t, x, u], [ca.jacobian(f, x)])
    x0 = np.array([0, 0.1, -3, 0.1, 0.15, 0.2, 8.0, 0.4, 1.0, 0.5, -0.3, 0.2])
    u0 = np.array([0.1, 0.05, 0.02])
    A = np.array(jac(0.03, x0, u0))
    h = 1e-6
    for j in range(12):
        e = np.zeros(12)
        e[j] = h
        fd = (_rhs(m6, 0.03, x0 + e, u0) - _rhs(m6, 0.03, x0 - e, u0)) / (2 * h)
        assert np.abs(fd - A[:, j]).max() <= 1e-5 * max(1.0, np.abs(A[:, j]).max())


def test_angles_are_radians_in_the_model(m6):
    assert m6.description.params[1].unit == "rad"
    assert math.isclose(m6.default_p[1], deg(45))


def test_with_a_wind_the_heading_is_periodic_not_cyclic(vehicle):
    """A headwind turned is a crosswind: with wind controls the right-hand side depends on psi, so psi leaves the
    cyclic states."""
    m = build_model(vehicle, dof=6, backend="sx", wind=True)
    assert m.description.cyclic == ("x_E", "y_E", "z_E")
    assert "psi" in m.description.periodic_states
    x = embed_planar(np.array([0, -10, 0.1, 8.0, 0.8, 0.0]), m)
    u = np.array([0.1, 0.0, 0.0, 2.0, 0.0, 0.0])
    x2 = x.copy()
    x2[5] = 0.3
    assert np.abs(_rhs(m, 0.01, x2, u) - _rhs(m, 0.01, x, u))[6:].max() > 1e-3
    assert set(m.position_start(5.0)) == {"x_E", "y_E", "z_E"}
