"""Periodic orbits and Floquet multipliers of any CasADi ODE, against answers computed independently here
(single shooting with SciPy's DOP853 and its own variational equations, no CasADi in the reference)."""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import root

import ornithopter_ocp as oo
from ornithopter_ocp.periodic.collocation import Mesh

TOL = dict(rtol=1e-12, atol=1e-12, method="DOP853")


# ----------------------------------------------------------------- reference implementations (numpy only)
def roessler(t, x, a=0.2, b=0.2, c=5.7):
    return np.array([-x[1] - x[2], x[0] + a * x[1], b + x[2] * (x[0] - c)])


def roessler_jac(x, a=0.2, c=5.7):
    return np.array([[0.0, -1.0, -1.0], [1.0, a, 0.0], [x[2], 0.0, x[0] - c]])


def vdp(t, x):
    return np.array([x[1], 4.0 * (1.0 - x[0] ** 2) * x[1] - x[0] + 0.5 * math.cos(1.8 * t)])


def vdp_jac(t, x):
    return np.array([[0.0, 1.0], [-8.0 * x[0] * x[1] - 1.0, 4.0 * (1.0 - x[0] ** 2)]])


def flow_and_monodromy(f, jac, x0, T, t0=0.0):
    """x(T) and dx(T)/dx(0) from the variational equations integrated with the state."""
    n = len(x0)

    def aug(t, y):
        x, P = y[:n], y[n:].reshape(n, n)
        J = jac(t, x) if jac.__code__.co_argcount == 2 else jac(x)
        return np.concatenate([f(t, x), (J @ P).ravel()])

    y = solve_ivp(aug, (t0, t0 + T), np.concatenate([x0, np.eye(n).ravel()]), **TOL).y[:, -1]
    return y[:n], y[n:].reshape(n, n)


@pytest.fixture(scope="module")
def roessler_reference():
    """Shooting on the section y = 0 (x, z free, period free), from a point of a long flight."""
    x = solve_ivp(roessler, (0, 600), [1.0, 1.0, 0.0], dense_output=True, **TOL).sol
    ts = np.linspace(100, 600, 1000001)
    ys = x(ts)
    up = np.nonzero((ys[1, :-1] < 0) & (ys[1, 1:] >= 0))[0]
    # the closest return after about one loop (the classical close-return start, independent of the package)
    dist = [np.abs(ys[:, b] - ys[:, a]).max() if 5.5 < ts[b] - ts[a] < 6.3 else np.inf for a, b in zip(up, up[1:])]
    k = up[int(np.argmin(dist))]
    start = ys[:, k]

    def res(u):
        x0 = np.array([u[0], 0.0, u[1]])
        xT = solve_ivp(roessler, (0, u[2]), x0, **TOL).y[:, -1]
        return xT - x0

    sol = root(res, [start[0], start[2], 5.9], method="hybr", options={"xtol": 1e-13})
    assert sol.success
    x0 = np.array([sol.x[0], 0.0, sol.x[1]])
    _, M = flow_and_monodromy(roessler, roessler_jac, x0, sol.x[2])
    return x0, sol.x[2], np.linalg.eigvals(M)


@pytest.fixture(scope="module")
def roessler_orbit():
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 3), ca.SX.sym("p", 3)
    ode = ca.Function("roessler", [t, x, p], [ca.vertcat(-x[1] - x[2], x[0] + p[0] * x[1], p[1] + x[2] * (x[0] - p[2]))])
    return oo.periodic_orbit(ode, [1.0, 1.0, 0.0], period_guess=6.0, p=[0.2, 0.2, 5.7])


def test_roessler_period_one_orbit_from_a_crude_start(roessler_orbit, roessler_reference):
    _, T_ref, _ = roessler_reference
    o = roessler_orbit
    assert o.success and o.autonomous
    assert o.periodicity_residual <= 1e-8
    assert o.period_s == pytest.approx(T_ref, abs=1e-6)
    assert T_ref == pytest.approx(5.8811, abs=1e-4)  # the known period-1 orbit


def test_roessler_multipliers_match_the_variational_equations(roessler_orbit, roessler_reference):
    _, _, mu_ref = roessler_reference
    f = oo.floquet(roessler_orbit, verify=True)
    assert f.success, f.record.describe()
    assert f.trivial == 1  # the flow direction
    assert abs(f.multipliers[0] - 1.0) < 1e-6
    big = max(mu_ref, key=abs)
    assert min(abs(m - big) for m in f.multipliers) < 1e-6 * max(1.0, abs(big))
    assert f.max_abs_multiplier == pytest.approx(abs(big), abs=1e-6)  # unstable: the period-1 orbit is a saddle


@pytest.fixture(scope="module")
def vdp_reference():
    T = 6 * math.pi / 1.8
    x = solve_ivp(vdp, (0, 60 * T), [1.0, 1.0], **TOL).y[:, -1]
    sol = root(lambda x0: solve_ivp(vdp, (0, T), x0, **TOL).y[:, -1] - x0, x, method="hybr",
               options={"xtol": 1e-13})
    assert sol.success
    _, M = flow_and_monodromy(vdp, vdp_jac, sol.x, T)
    return sol.x, T, np.linalg.eigvals(M)


def test_forced_van_der_pol_subharmonic(vdp_reference):
    x_ref, T, mu_ref = vdp_reference
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 2)
    ode = ca.Function("vdp", [t, x], [ca.vertcat(x[1], 4 * (1 - x[0] ** 2) * x[1] - x[0] + 0.5 * ca.cos(1.8 * t))])
    o = oo.periodic_orbit(ode, [1.0, 1.0], period=T)
    assert o.success and not o.autonomous
    assert o.period_s == pytest.approx(T, rel=1e-15)
    assert np.abs(o.x0 - x_ref).max() < 1e-6
    f = oo.floquet(o, verify=True)
    assert f.success, f.record.describe()
    assert np.abs(np.sort(np.abs(f.multipliers)) - np.sort(np.abs(mu_ref))).max() < 1e-6


def test_samples_as_the_guess_and_a_coarse_mesh_is_refined():
    """A forced linear oscillator from samples of a wrong guess: the mesh is refined until verified."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 0)
    ode = ca.Function("osc", [t, x, p], [ca.vertcat(x[1], -0.2 * x[1] - 4 * x[0] + ca.cos(3 * t))])
    T = 2 * math.pi / 3
    ts = np.linspace(0, T, 20)
    o = oo.periodic_orbit(ode, (ts, np.vstack([np.zeros(20), np.zeros(20)])), period=T, mesh=Mesh(2, 4))
    assert o.success and o.mesh.intervals > 2
    amp = 1 / math.hypot(4 - 9, 0.6)
    assert math.hypot(o.x0[0], o.x0[1] / 3) == pytest.approx(amp, rel=1e-7)


def test_orbit_round_trips_through_json(roessler_orbit):
    d = roessler_orbit.to_json()
    back = oo.PeriodicOrbit.from_json(d, roessler_orbit.system)
    assert back.period_s == roessler_orbit.period_s and np.array_equal(back.X, roessler_orbit.X)
    assert back.record == roessler_orbit.record
    assert oo.floquet(back).multipliers == pytest.approx(oo.floquet(roessler_orbit).multipliers)


@pytest.mark.parametrize("kwargs,match", [
    (dict(), "exactly one of period"),
    (dict(period=1.0, period_guess=1.0), "exactly one of period"),
    (dict(period=-1.0), "period"),
    (dict(period_guess=float("nan")), "period_guess"),
])
def test_bad_orbit_requests_are_rejected(kwargs, match):
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 2)
    ode = ca.Function("f", [t, x], [ca.vertcat(x[1], -x[0])])
    with pytest.raises(ValueError, match=match):
        oo.periodic_orbit(ode, [1.0, 0.0], **kwargs)


def test_wrong_ode_shapes_are_named():
    with pytest.raises(TypeError, match="casadi.Function"):
        oo.periodic_orbit(lambda t, x: x, [1.0], period=1.0)
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 2)
    ode = ca.Function("f", [t, x], [x[0]])
    with pytest.raises(ValueError, match="xdot as long as x"):
        oo.periodic_orbit(ode, [1.0, 0.0], period=1.0)
    ode = ca.Function("g", [t, x], [x])
    with pytest.raises(ValueError, match="x_guess has 3 entries; expected 2"):
        oo.periodic_orbit(ode, [1.0, 0.0, 0.0], period=1.0)


def test_a_flow_without_derivatives_is_refused_before_any_solve_saying_how_to_supply_them():
    import casadi as ca

    import ornithopter_ocp as oo

    class Flow(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct("opaque_flow", {})

        def get_n_in(self):
            return 3

        def get_n_out(self):
            return 1

        def get_sparsity_in(self, i):
            return ca.Sparsity.dense([1, 2, 1][i], 1)

        def get_sparsity_out(self, i):
            return ca.Sparsity.dense(2, 1)

        def eval(self, arg):
            t, x, _p = arg
            return [ca.vertcat(x[1], -x[0] + ca.cos(t))]

    with pytest.raises(ValueError, match=r"ode 'opaque_flow' has no derivatives: .*Newton.*has_jacobian"):
        oo.periodic_orbit(Flow(), [1.0, 0.0], period=2 * math.pi, p=[0.0])


def test_a_parameter_scan_builds_the_engine_once_and_gives_the_fresh_answers():
    """The built problems, solvers and integrators of an ODE are kept by its content: a second ODE Function with
    the same expressions reuses them (no build time), and the orbits equal those of a fresh build."""
    import casadi as ca

    import ornithopter_ocp as oo
    from ornithopter_ocp.periodic.orbit import clear_engines, engine_of

    def vdp():
        t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 1)
        return ca.Function("vdp_scan", [t, x, p], [ca.vertcat(x[1], 0.2 * (1 - x[0] ** 2) * x[1] - x[0]
                                                                 + p[0] * ca.cos(1.15 * t))])
    period = 2 * math.pi / 1.15
    clear_engines()
    first = oo.periodic_orbit(vdp(), [1.0, 0.0], period=period, p=[0.6])
    assert first.record.build_time_s > 0
    again = oo.periodic_orbit(vdp(), [1.0, 0.0], period=period, p=[0.65])  # another Function, same content
    assert again.record.build_time_s == 0.0 and again.success
    assert engine_of(vdp(), period=period) is engine_of(vdp(), period=period)
    clear_engines()
    fresh = oo.periodic_orbit(vdp(), [1.0, 0.0], period=period, p=[0.65])
    np.testing.assert_allclose(again.x0, fresh.x0, atol=1e-12)
    assert engine_of(vdp(), period=period) is not engine_of(vdp(), period=2 * period)  # the period is part of it


def test_the_loose_flight_from_a_state_guess_only_starts_newton():
    """The flight from a state guess runs at TRANSIENT_TOL (looser than the orbit's tolerance: it only makes
    Newton's starting orbit); the verified orbit is the one solved from samples of a tight flight (SciPy DOP853 at
    1e-12) over the same periods."""
    from ornithopter_ocp.periodic.orbit import TRANSIENT_TOL

    assert TRANSIENT_TOL > 1e-8
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    ode = ca.Function("duffing_loose", [t, x, p], [ca.vertcat(x[1], -0.1 * x[1] - x[0] - 0.5 * x[0] ** 3
                                                              + p[0] * ca.cos(1.2 * t))])
    T = 2 * math.pi / 1.2
    loose = oo.periodic_orbit(ode, [1.0, 0.0], period=T, p=[0.3])

    def f(tt, y):
        return [y[1], -0.1 * y[1] - y[0] - 0.5 * y[0] ** 3 + 0.3 * math.cos(1.2 * tt)]

    ts = np.linspace(20 * T, 21 * T, 201)
    X = solve_ivp(f, (0.0, 21 * T), [1.0, 0.0], t_eval=ts, **TOL).y
    tight = oo.periodic_orbit(ode, (ts - ts[0], X), period=T, p=[0.3])
    assert loose.success and tight.success and loose.periodicity_residual <= 1e-8
    np.testing.assert_allclose(loose.x0, tight.x0, atol=1e-9)


def _duffing_mx(damping: float = 0.1) -> ca.Function:
    """A forced Duffing oscillator as an MX Function (solved like a compiled ODE: the ODE apart from the algebra)."""
    t, x, p = ca.MX.sym("t"), ca.MX.sym("x", 2), ca.MX.sym("p", 1)
    return ca.Function("duffing_mx", [t, x, p], [ca.vertcat(x[1], -damping * x[1] - x[0] - 0.5 * x[0] ** 3
                                                            + p[0] * ca.cos(1.2 * t))])


def test_the_requested_mesh_starts_from_the_coarse_solution_s_ode_jacobians(monkeypatch):
    """An MX ODE: Newton on the requested mesh starts from the coarse solution's ODE Jacobians interpolated onto
    its collocation points (no ODE Jacobian is evaluated on the requested mesh), and finds the orbit that the
    start from the exact Jacobian finds."""
    from ornithopter_ocp.periodic.bvp import PeriodicBVP
    from ornithopter_ocp.periodic.newton import SparseNewton
    from ornithopter_ocp.periodic.orbit import DEFAULT_ORBIT_MESH, clear_engines, engine_of

    T = 2 * math.pi / 1.2
    sizes = []
    evaluate = SparseNewton.evaluate

    def counted(self, z, par):
        sizes.append(self.n)
        return evaluate(self, z, par)

    monkeypatch.setattr(SparseNewton, "evaluate", counted)
    clear_engines()
    prolonged = oo.periodic_orbit(_duffing_mx(), [1.0, 0.0], period=T, p=[0.3], transient=2.0)
    n_fine = engine_of(_duffing_mx(), period=T).problem(DEFAULT_ORBIT_MESH).nz
    assert prolonged.success and prolonged.mesh == DEFAULT_ORBIT_MESH and sizes and n_fine not in sizes
    monkeypatch.setattr(PeriodicBVP, "prolonged_start", lambda *args: None)
    clear_engines()
    exact = oo.periodic_orbit(_duffing_mx(), [1.0, 0.0], period=T, p=[0.3], transient=2.0)
    assert exact.success and n_fine in sizes
    np.testing.assert_allclose(prolonged.x0, exact.x0, atol=1e-10)
    assert prolonged.periodicity_residual <= 1e-8


def test_a_kept_mx_engine_gives_the_fresh_orbit_and_a_changed_ode_gets_its_own_engine():
    """The repeated call of an MX ODE on its kept engine gives the orbit of a fresh engine to 1e-12 (the result
    depends on the start alone, not on the calls before); an ODE of other content is not given the kept engine."""
    from ornithopter_ocp.periodic.orbit import clear_engines, engine_of

    T = 2 * math.pi / 1.2
    clear_engines()
    oo.periodic_orbit(_duffing_mx(), [1.0, 0.0], period=T, p=[0.3], transient=2.0)
    again = oo.periodic_orbit(_duffing_mx(), [1.0, 0.0], period=T, p=[0.35], transient=2.0)
    assert again.record.build_time_s == 0.0
    changed = oo.periodic_orbit(_duffing_mx(0.15), [1.0, 0.0], period=T, p=[0.35], transient=2.0)
    assert changed.record.build_time_s > 0
    assert engine_of(_duffing_mx(0.15), period=T) is not engine_of(_duffing_mx(), period=T)
    clear_engines()
    fresh = oo.periodic_orbit(_duffing_mx(), [1.0, 0.0], period=T, p=[0.35], transient=2.0)
    fresh_changed = oo.periodic_orbit(_duffing_mx(0.15), [1.0, 0.0], period=T, p=[0.35], transient=2.0)
    np.testing.assert_allclose(again.x0, fresh.x0, atol=1e-12)
    np.testing.assert_allclose(changed.x0, fresh_changed.x0, atol=1e-12)
    assert np.max(np.abs(changed.x0 - again.x0)) > 1e-3
