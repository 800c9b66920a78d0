"""Direct collocation on toy problems with exact answers: the periodic response of a forced damped
oscillator, superconvergence orders of Gauss-Legendre (2d) and Radau IIA (2d - 1) at the end of
the horizon, exactness of the Lagrange coefficients, quadrature, a free period found by IPOPT,
the layout of the decision vector, SX/MX agreement and bad input."""

import math

import casadi as ca
import numpy as np
import pytest

from ornithopter_ocp.core.solver import NlpSolver
from ornithopter_ocp.periodic.bvp_split import prolongation
from ornithopter_ocp.periodic.collocation import Mesh, Transcription, coefficients, collocation_points

SCHEMES = ("legendre", "radau")


# ---------------------------------------------------------------- helpers


def solve_linear(g, tr, p_value):
    """Solve the square system g(w, p) = 0, affine in w, exactly (one dense linear solve)."""
    system = ca.Function("linear_system", [tr.w, tr.p], [ca.jacobian(g, tr.w), g])
    J, g0 = system(np.zeros(tr.w.numel()), p_value)
    J = np.array(J)
    assert J.shape == (tr.w.numel(), tr.w.numel()), "the test system must be square"
    return np.linalg.solve(J, -np.array(g0).ravel())


def unpack(tr, w, p_value):
    t, X = tr.unpack(w, p_value)
    return np.array(t).ravel(), np.array(X)


def oscillator_ode():
    """x'' + 2 zeta omega x' + omega^2 x = F cos(Omega t), p = (Omega, omega, zeta, F)."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 4)
    Om, om, ze, F = ca.vertsplit(p)
    xdot = ca.vertcat(x[1], -2 * ze * om * x[1] - om**2 * x[0] + F * ca.cos(Om * t))
    return ca.Function("oscillator", [t, x, p], [xdot], ["t", "x", "p"], ["xdot"])


def oscillator_steady_state(t, Om, om, ze, F):
    """Exact periodic response X cos(Omega t - phi) and its derivative."""
    amp = F / math.hypot(om**2 - Om**2, 2 * ze * om * Om)
    phase = math.atan2(2 * ze * om * Om, om**2 - Om**2)
    return np.vstack([amp * np.cos(Om * t - phase), -amp * Om * np.sin(Om * t - phase)])


def periodic_oscillator(intervals, degree, scheme):
    tr = Transcription(oscillator_ode(), intervals=intervals, degree=degree, scheme=scheme,
                       horizon=lambda p: 2 * ca.pi / p[0])
    g = ca.vertcat(tr.defects, tr.continuity, tr.x_end - tr.x_start)
    return tr, g


def forced_decay_ode():
    """x' = -x + sin t (no parameters)."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x"), ca.SX.sym("p", 0)
    return ca.Function("decay", [t, x, p], [-x + ca.sin(t)])


def forced_decay_exact(t, t0, x0):
    """Solution of x' = -x + sin t with x(t0) = x0."""
    particular = lambda s: (np.sin(s) - np.cos(s)) / 2
    return (x0 - particular(t0)) * np.exp(-(t - t0)) + particular(t)


OSC_P = [1.3, 2.0, 0.1, 0.7]  # Omega, omega, zeta, F (amplitude 0.296, phase 12.7 deg)


# ---------------------------------------------------------------- 1. periodic forced oscillator


@pytest.mark.parametrize("scheme", SCHEMES)
def test_periodic_oscillator_matches_exact_steady_state_at_all_nodes(scheme):
    tr, g = periodic_oscillator(20, 4, scheme)
    w = solve_linear(g, tr, OSC_P)
    t, X = unpack(tr, w, OSC_P)
    assert t[0] == 0.0 and t[-1] == pytest.approx(2 * math.pi / OSC_P[0], rel=1e-15)
    err = np.abs(X - oscillator_steady_state(t, *OSC_P))
    # interior collocation points carry the stage error O(h^(d+1)); interval ends are superconvergent
    assert err.max() < 1e-7
    ends = err[:, ::tr.degree + 1]
    assert ends.max() < (1e-10 if scheme == "legendre" else 5e-9)


def test_periodic_oscillator_via_nlpsolver_zero_objective_tracks_parameters():
    """One IPOPT solver, built once, solves the periodic problem for two parameter sets (including
    a different forcing frequency, hence a different horizon) to the exact response."""
    tr, g = periodic_oscillator(20, 4, "legendre")
    nd, nc = tr.defects.numel(), tr.continuity.numel()
    groups = {"defects": slice(0, nd), "continuity": slice(nd, nd + nc), "periodic": slice(nd + nc, None)}
    solver = NlpSolver("oscillator", {"x": tr.w, "p": tr.p, "f": 0, "g": g}, groups)
    for p_value in (OSC_P, [2.1, 2.0, 0.05, 1.5]):  # below and just above resonance
        sol = solver.solve(x0=np.zeros(tr.w.numel()), p=p_value, lbx=-np.inf, ubx=np.inf, lbg=0, ubg=0)
        assert sol.success, sol.status
        assert set(sol.residuals) == set(groups) and max(v[0] for v in sol.residuals.values()) < 1e-9
        t, X = unpack(tr, sol.x, p_value)
        assert t[-1] == pytest.approx(2 * math.pi / p_value[0], rel=1e-15)
        exact = oscillator_steady_state(t, *p_value)
        assert np.abs(X - exact).max() < 3e-7 * np.abs(exact[0]).max()  # relative to the amplitude


# ---------------------------------------------------------------- 2. convergence orders


@pytest.mark.parametrize("scheme, degree, order", [
    ("legendre", 2, 4), ("legendre", 3, 6),  # Gauss: 2d at interval ends
    ("radau", 2, 3), ("radau", 3, 5),  # Radau IIA: 2d - 1
])
def test_end_point_error_converges_at_superconvergent_order(scheme, degree, order):
    """x' = -x + sin t from x(t0) = 1 at t0 = 0.5 over T = 2 (free end): the end-point error falls
    as h^order. A nonzero t0 also checks that the ODE sees the absolute time."""
    ode, t0, T, x0 = forced_decay_ode(), 0.5, 2.0, 1.0
    errors = []
    for n in (4, 8, 16):
        tr = Transcription(ode, intervals=n, degree=degree, scheme=scheme, horizon=lambda p: T, t0=t0)
        w = solve_linear(ca.vertcat(tr.defects, tr.continuity, tr.x_start - x0), tr, [])
        t, X = unpack(tr, w, [])
        assert t[-1] == pytest.approx(t0 + T, abs=1e-15)
        errors.append(abs(X[0, -1] - forced_decay_exact(t0 + T, t0, x0)))
    errors = np.array(errors)
    assert errors.min() > 1e-13, "errors near round-off: the observed order would be meaningless"
    observed = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(observed - order) < 0.6), observed


# ---------------------------------------------------------------- 3. coefficients


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
def test_derivative_matrix_differentiates_polynomials_up_to_degree_d_exactly(scheme, degree):
    cf = coefficients(degree, scheme)
    tau = cf.tau
    for m in range(degree + 1):
        exact = m * tau ** (m - 1) if m else np.zeros_like(tau)
        np.testing.assert_allclose((tau**m) @ cf.C, exact, atol=1e-11)
    # degree d + 1 is not exact: the interpolation error prod(tau - tau_j) has nonzero slope at every node
    wrong = (tau ** (degree + 1)) @ cf.C - (degree + 1) * tau**degree
    assert np.all(np.abs(wrong) > 1e-6)


@pytest.mark.parametrize("old, new", [(Mesh(10, 6), Mesh(40, 6)), (Mesh(12, 4), Mesh(48, 6)),
                                      (Mesh(5, 3, "radau"), Mesh(7, 5))], ids=["10x6->40x6", "12x4->48x6", "radau"])
def test_prolongation_reproduces_polynomials_of_degree_d_minus_1_within_each_old_interval(old, new):
    """Values at the old collocation points of a polynomial of degree d - 1 on each old interval (a different
    one per interval) land exactly on the polynomial at the new collocation points."""
    P = prolongation(old, new)
    s_old, s_new = (m.nodes()[m.collocation_index()] for m in (old, new))
    assert P.shape == (s_new.size, s_old.size)
    rng = np.random.default_rng(0)
    c = rng.standard_normal((old.intervals, old.degree))  # coefficients of each interval's polynomial

    def poly(s, k):
        return np.array([np.polyval(c[ki], si) for ki, si in zip(k, s)])

    k_old = np.repeat(np.arange(old.intervals), old.degree)  # a Radau point ending an interval belongs to it
    k_new = np.minimum((s_new * old.intervals).astype(int), old.intervals - 1)
    np.testing.assert_allclose(P @ poly(s_old, k_old), poly(s_new, k_new), atol=1e-10)
    np.testing.assert_allclose(P.sum(axis=1), 1.0, atol=1e-13)


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
def test_end_vector_reproduces_polynomial_value_at_tau_1(scheme, degree):
    cf = coefficients(degree, scheme)
    for m in range(degree + 1):
        assert (cf.tau**m) @ cf.D == pytest.approx(1.0, abs=1e-11)
    if scheme == "radau":  # the last Radau point is tau = 1: D picks it out
        assert cf.tau[-1] == 1.0
        np.testing.assert_allclose(cf.D, np.eye(degree + 1)[-1], atol=1e-12)
    else:  # Gauss points are interior: the end value is a genuine extrapolation, exact only to degree d
        assert abs((cf.tau ** (degree + 1)) @ cf.D - 1.0) > 1e-6


@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
def test_legendre_quadrature_weights_are_gauss_weights_exact_to_degree_2d_minus_1(degree):
    cf = coefficients(degree, "legendre")
    nodes, weights = np.polynomial.legendre.leggauss(degree)
    np.testing.assert_allclose(cf.tau[1:], (nodes + 1) / 2, atol=1e-14)
    np.testing.assert_allclose(cf.B, np.r_[0.0, weights / 2], atol=1e-13)  # the start node has no weight
    for m in range(2 * degree):
        assert (cf.tau**m) @ cf.B == pytest.approx(1 / (m + 1), abs=1e-13)
    assert abs((cf.tau ** (2 * degree)) @ cf.B - 1 / (2 * degree + 1)) > 1e-8


@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
def test_radau_quadrature_weights_are_exact_to_degree_max_d_and_2d_minus_2(degree):
    """Interpolatory on (0, tau_1..tau_d): exact to degree d always; for d >= 2 the weight of tau = 0
    vanishes and the rule is Radau IIA's, exact to 2d - 2 (d = 1 is the trapezoidal rule)."""
    cf = coefficients(degree, "radau")
    exact_to = max(degree, 2 * degree - 2)
    for m in range(exact_to + 1):
        assert (cf.tau**m) @ cf.B == pytest.approx(1 / (m + 1), abs=1e-13)
    assert abs((cf.tau ** (exact_to + 1)) @ cf.B - 1 / (exact_to + 2)) > 1e-8
    if degree >= 2:
        assert abs(cf.B[0]) < 1e-13
    else:
        np.testing.assert_allclose(cf.B, [0.5, 0.5])


def test_collocation_points_lie_in_unit_interval_radau_ending_at_1():
    for d in range(1, 7):
        leg, rad = collocation_points(d, "legendre"), collocation_points(d, "radau")
        assert leg.shape == rad.shape == (d,)
        assert np.all(np.diff(leg) > 0) and 0 < leg[0] and leg[-1] < 1
        assert np.all(np.diff(rad) > 0) and 0 < rad[0] and rad[-1] == 1.0


# ---------------------------------------------------------------- 4. quadrature over the horizon


@pytest.mark.parametrize("scheme, order, tol", [("legendre", 8, 1e-11), ("radau", 7, 1e-8)])
def test_integral_of_smooth_time_function_matches_exact_integral_at_quadrature_order(scheme, order, tol):
    """int_{t0}^{t0+T} e^t cos 3t dt with T = p[0] (through the parameter-dependent horizon), d = 4:
    the error falls as h^(2d) for Gauss weights and h^(2d-1) for Radau's."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x"), ca.SX.sym("p")
    ode = ca.Function("ode", [t, x, p], [-x])
    g = ca.Function("g", [t, x, p], [ca.exp(t) * ca.cos(3 * t)])
    F = lambda s: np.exp(s) * (np.cos(3 * s) + 3 * np.sin(3 * s)) / 10  # antiderivative
    errors = []
    for n in (8, 16):
        tr = Transcription(ode, intervals=n, degree=4, scheme=scheme, horizon=lambda p: p[0], t0=0.3)
        value = float(ca.Function("q", [tr.w, tr.p], [tr.integral(g)])(np.zeros(tr.w.numel()), 2.5))
        errors.append(abs(value - (F(2.8) - F(0.3))))
    assert tol / 100 < errors[1] < tol  # above round-off, so the order below is meaningful
    assert abs(math.log2(errors[0] / errors[1]) - order) < 0.6, errors


def test_integral_of_state_polynomial_is_exact_and_vector_integrands_work():
    """With the states at the nodes sampled from x(t) = t^2 - 1 (initial_guess), the Gauss rule of
    degree 3 integrates x^2 (degree 4 <= 2d - 1 = 5) exactly; a vector integrand gives a column."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x"), ca.SX.sym("p", 0)
    ode = ca.Function("ode", [t, x, p], [2 * t])
    T, t0 = 1.7, -0.4
    tr = Transcription(ode, intervals=3, degree=3, scheme="legendre", horizon=lambda p: T, t0=t0)
    w = tr.initial_guess(lambda s: t0 + s * T, lambda tt: [tt**2 - 1])
    g = ca.Function("g", [t, x, p], [ca.vertcat(1, x**2, t * x)])
    value = np.array(ca.Function("q", [tr.w], [tr.integral(g)])(w)).ravel()
    a, b = t0, t0 + T
    prim = lambda s: np.array([s, s**5 / 5 - 2 * s**3 / 3 + s, s**4 / 4 - s**2 / 2])
    np.testing.assert_allclose(value, prim(b) - prim(a), rtol=0, atol=1e-13)


# ---------------------------------------------------------------- layout of w and the time grid


def test_initial_guess_layout_round_trips_through_unpack_and_time_grid_is_correct():
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    ode = ca.Function("ode", [t, x, p], [x * p[0]])
    n, d, t0 = 4, 3, 1.25
    tr = Transcription(ode, intervals=n, degree=d, scheme="radau", horizon=lambda p: p[0] * p[1], t0=t0)
    p_value = [0.5, 3.0]
    T = p_value[0] * p_value[1]
    history = lambda tt: [tt, np.sin(tt), tt**2]
    w = tr.initial_guess(lambda s: t0 + s * T, history)
    tgrid, X = unpack(tr, w, p_value)
    assert tr.points == n * (d + 1) + 1 == tgrid.size == X.shape[1] == w.size // 3
    tau = coefficients(d, "radau").tau
    expected_t = t0 + T * np.r_[np.concatenate([(k + tau) / n for k in range(n)]), 1.0]
    np.testing.assert_allclose(tgrid, expected_t, atol=1e-14)
    np.testing.assert_allclose(X, np.array([history(s) for s in tgrid]).T, atol=1e-14)
    x_start, x_end = ca.Function("ends", [tr.w], [tr.x_start, tr.x_end])(w)
    np.testing.assert_array_equal(np.array(x_start).ravel(), X[:, 0])
    np.testing.assert_array_equal(np.array(x_end).ravel(), X[:, -1])
    assert tr.defects.numel() == n * d * 3 and tr.continuity.numel() == n * 3


def test_mx_transcription_gives_the_same_equations_as_sx():
    rng = np.random.default_rng(0)
    parts = []
    for symbolic in ("SX", "MX"):
        tr = Transcription(oscillator_ode(), intervals=5, degree=3, scheme="legendre",
                           horizon=lambda p: 2 * ca.pi / p[0], t0=0.2, symbolic=symbolic)
        assert isinstance(tr.w, getattr(ca, symbolic))
        parts.append(ca.Function("g", [tr.w, tr.p], [tr.defects, tr.continuity, tr.x_end - tr.x_start]))
    w, p_value = rng.normal(size=parts[0].size1_in(0)), OSC_P
    for a, b in zip(parts[0](w, p_value), parts[1](w, p_value)):
        np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-13, atol=1e-13)


# ---------------------------------------------------------------- 5. free period found by IPOPT


@pytest.mark.parametrize("scheme", SCHEMES)
def test_free_period_of_hopf_limit_cycle_found_as_unknown_horizon(scheme):
    """x' = x - omega y - x r^2, y' = omega x + y - y r^2 has the limit cycle r = 1 with period
    2 pi / omega. With T = p[0] a decision variable, periodicity and the phase condition y(0) = 0,
    IPOPT recovers T and the circle from a guess 15 % too long with radius 0.8."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 2)
    om, r2 = p[1], x[0] ** 2 + x[1] ** 2
    ode = ca.Function("hopf", [t, x, p], [ca.vertcat(x[0] - om * x[1] - x[0] * r2, om * x[0] + x[1] - x[1] * r2)])
    tr = Transcription(ode, intervals=16, degree=4, scheme=scheme, horizon=lambda p: p[0])
    g = ca.vertcat(tr.defects, tr.continuity, tr.x_end - tr.x_start, tr.x_start[1])
    nd, nc = tr.defects.numel(), tr.continuity.numel()
    groups = {"defects": slice(0, nd), "continuity": slice(nd, nd + nc),
              "periodic": slice(nd + nc, nd + nc + 2), "phase": slice(nd + nc + 2, nd + nc + 3)}
    solver = NlpSolver("hopf", {"x": ca.vertcat(tr.w, tr.p[0]), "p": tr.p[1], "f": 0, "g": g}, groups)
    omega = 2.5
    T_true, T_guess = 2 * math.pi / omega, 1.15 * 2 * math.pi / omega
    w0 = tr.initial_guess(lambda s: s * T_guess,
                          lambda tt: 0.8 * np.array([np.cos(2 * np.pi * tt / T_guess), np.sin(2 * np.pi * tt / T_guess)]))
    nw = tr.w.numel()
    sol = solver.solve(x0=np.r_[w0, T_guess], p=omega, lbx=np.r_[np.full(nw, -np.inf), 0.1], ubx=np.inf,
                       lbg=0, ubg=0)
    assert sol.success, sol.status
    assert sol.x[-1] == pytest.approx(T_true, abs=1e-8)
    tgrid, X = unpack(tr, sol.x[:-1], [sol.x[-1], omega])
    assert tgrid[-1] == pytest.approx(sol.x[-1], rel=1e-15)
    np.testing.assert_allclose(X, np.vstack([np.cos(omega * tgrid), np.sin(omega * tgrid)]), atol=1e-6)


# ---------------------------------------------------------------- 6. bad input


def _simple_ode(n_in=3, n_out=1):
    syms = [ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 1), ca.SX.sym("u")][:n_in]
    return ca.Function("simple", syms, [syms[min(1, n_in - 1)]] * n_out)


@pytest.mark.parametrize("kwargs, match", [
    (dict(scheme="gauss"), "scheme"),
    (dict(scheme="Legendre"), "scheme"),
    (dict(degree=0), "degree"),
    (dict(degree=-2), "degree"),
    (dict(intervals=0), "intervals"),
    (dict(intervals=-3), "intervals"),
    (dict(symbolic="DM"), "symbolic"),
    (dict(ode=_simple_ode(n_in=2)), "ode 'simple' has 2 inputs"),
    (dict(ode=_simple_ode(n_in=4)), "ode 'simple' has 4 inputs"),
    (dict(ode=_simple_ode(n_out=2)), "ode 'simple' has 3 inputs and 2 outputs"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_bad_transcription_arguments_raise_value_error_naming_the_argument(kwargs, match):
    args = dict(ode=_simple_ode(), intervals=3, degree=2, scheme="legendre", horizon=lambda p: 1.0)
    args.update(kwargs)
    ode = args.pop("ode")
    with pytest.raises(ValueError, match=match):
        Transcription(ode, **args)


def test_bad_coefficient_arguments_raise_value_error_naming_the_argument():
    with pytest.raises(ValueError, match="scheme"):
        coefficients(3, "chebyshev")
    with pytest.raises(ValueError, match="degree"):
        coefficients(0, "radau")
    with pytest.raises(ValueError, match="degree"):
        collocation_points(0, "legendre")
