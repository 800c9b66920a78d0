"""The predictive controller: its QP against an independent QP solver, its model's derivatives against finite
differences, its first command against the time-varying LQR's gain as the update interval shrinks (the same
cost: the unconstrained sampled controller tends to the continuous one), the servo's rate as a constraint,
the offset-free controller's disturbance estimate and its cost-to-go (the LQ solution of a known disturbance),
a constant model error estimated exactly and its altitude offset removed, and the model-error and gust cases
tracked no worse than the LQR."""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

import ornithopter_ocp as oo
from ornithopter_ocp.control.predictive import MpcSettings, PredictiveController, predictive_setup, track_controller
from ornithopter_ocp.control.predictive.offset import DisturbanceEstimate, disturbance_gains
from ornithopter_ocp.control.predictive.prediction import interval_function
from ornithopter_ocp.control.predictive.qp import HorizonQp
from ornithopter_ocp.control.predictive.setup import STEPS_PER_PERIOD
from ornithopter_ocp.control.stabilize.law import Gust
from ornithopter_ocp.control.stabilize.track import TrackingCase, tracking_law
from ornithopter_ocp.control.stabilize.tracking_riccati import TrackingRiccati


def _random_qp(seed: int, n: int = 5, N: int = 6):
    rng = np.random.default_rng(seed)
    A = np.eye(n) + 0.05 * rng.standard_normal((N, n, n))
    A[:, n - 1, :] = 0.0
    A[:, n - 1, n - 1] = 0.6
    B = 0.1 * rng.standard_normal((N, n, 1))
    B[:, n - 1, 0] = 0.4
    W = np.tile(np.diag(rng.uniform(0.5, 2.0, n)), (N, 1, 1))
    x0 = 0.3 * rng.standard_normal(n)
    x0[n - 1] = 0.05  # the servo within reach of the travel (a feasible QP)
    kw = dict(x0=x0, A=A, B=B, c=0.02 * rng.standard_normal((N, n)), W=W, R=0.2,
              PN=3 * np.eye(n), r=0.1 * rng.standard_normal((N + 1, n)), v=0.05 * rng.standard_normal(N), dt=0.05,
              u_bounds=(-0.15, 0.15), e_max=0.1, rate_weight=0.5)
    return kw


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_structured_qp_agrees_with_an_active_set_solver(seed):
    """HPIPM's solution of the stage-wise QP equals CasADi's active-set qrqp's on the same matrices, with active
    travel and rate constraints, and satisfies them and the dynamics."""
    kw = _random_qp(seed)
    n, N = kw["x0"].size, kw["v"].size
    qp = HorizonQp(nx=n, intervals=N, servo_row=n - 1)
    seen = {}
    solver = qp.solver

    class Spy:
        def __call__(self, **args):
            seen.update(args)
            return solver(**args)

        def stats(self):
            return solver.stats()

    qp.solver = Spy()
    X, u = qp.solve(**kw)
    ref = ca.conic("ref", "qrqp", {"h": qp.sp_h, "a": qp.sp_a}, {"print_iter": False, "print_header": False})
    w = np.asarray(ref(**seen)["x"], float).ravel()
    assert np.abs(w[qp._xi[:N] + n] + kw["v"] - u).max() < 1e-5  # an interior point: 1e-6 from an active bound
    assert max(np.abs(X[k + 1] - kw["A"][k] @ X[k] - kw["B"][k, :, 0] * u[k] - kw["c"][k]).max()
               for k in range(N)) < 1e-7
    assert np.abs(X[0] - kw["x0"]).max() < 1e-9
    assert np.all(u <= 0.15 + 1e-7) and np.all(u >= -0.15 - 1e-7)
    assert np.abs(u - X[:N, n - 1]).max() <= 0.1 + 1e-7
    assert np.isclose(np.abs(u).max(), 0.15, atol=1e-6) or np.isclose(np.abs(u - X[:N, n - 1]).max(), 0.1, atol=1e-6)


def test_the_gust_expression_is_the_gust():
    t = ca.SX.sym("t")
    g = Gust(1.3, 0.4, 0.7)
    f = ca.Function("f", [t], [Gust.symbolic_wind_z(t, g.amplitude, g.duration, g.start)])
    ts = np.linspace(0.0, 1.5, 61)
    assert np.abs(np.array([float(f(v)) for v in ts]) - g(ts)[1]).max() < 1e-14


@pytest.fixture(scope="module")
def setup(model, paper_trim):
    """A 20-wingbeat climb of 0.2 m, planned on the model with its tail servo."""
    return predictive_setup(model, paper_trim, target_altitude=10.7, duration=2.5,
                            settings=MpcSettings(horizon_beats=2))


def test_the_interval_map_derivatives_are_exact(setup):
    F = interval_function(setup.model, dt=setup.trim.period_s / 8, substeps=4)
    x = setup.start_state() + 0.01
    u, zr, p = setup.trim.tail_pitch + 0.02, [-10.5, -10.49], setup.trim.p
    _, A, B = (np.asarray(v, float) for v in F(x, u, 0.01, zr, p))
    eps = 1e-6
    fd = np.column_stack([(np.asarray(F(x + eps * e, u, 0.01, zr, p)[0]) - np.asarray(F(x - eps * e, u, 0.01, zr, p)[0]))
                          .ravel() / (2 * eps) for e in np.eye(x.size)])
    fdu = (np.asarray(F(x, u + eps, 0.01, zr, p)[0]) - np.asarray(F(x, u - eps, 0.01, zr, p)[0])).ravel() / (2 * eps)
    assert np.abs(A - fd).max() < 1e-6 * max(1.0, np.abs(A).max())
    assert np.abs(B.ravel() - fdu).max() < 1e-6


def test_the_first_command_is_the_lqr_gain_where_no_constraint_is_active(setup):
    """The predictive controller minimises the tracking LQR's cost (its cost-to-go at the horizon's end), its
    command held over each update: its response to a small state error tends to the continuous law's as the
    update interval shrinks, at first order (measured: 17 % off at 8 updates per wingbeat, 4.5 % at 32)."""
    law = tracking_law(setup.model, setup.trim, setup.schedule, setup.terminal, weights=setup.weights,
                       steps_per_period=STEPS_PER_PERIOD, states=setup.tracked_states, integral="z_E")
    d = setup.model.description
    x0 = setup.start_state()
    x = x0.copy()
    x[d.index("states", "u")] += 0.1
    x[d.index("states", "theta")] += 0.01
    lqr = float(np.diff(law.command(np.zeros(2), np.vstack([x0[:-1], x[:-1]]), np.zeros(2))[0])[0])
    gaps = []
    for upb in (8, 32):
        response = []
        for start in (x0, x):
            ctrl = PredictiveController(setup.model, setup.trim.p, setup.riccati, setup.servo,
                                        MpcSettings(updates_per_beat=upb, horizon_beats=1))
            response.append(ctrl.update(0, start))
        gaps.append(abs(response[1] - response[0] - lqr))
    assert abs(lqr) > 0.005
    assert gaps[1] < 0.4 * gaps[0] and gaps[1] < 0.08 * abs(lqr), (gaps, lqr)


def test_bad_controller_inputs_are_refused_naming_them(setup, model):
    with pytest.raises(ValueError, match="no tail servo"):
        PredictiveController(model, setup.trim.p, setup.riccati, setup.servo, MpcSettings())
    ctrl = setup.controller()
    with pytest.raises(ValueError, match="k = -1"):
        ctrl.update(-1, setup.start_state())
    with pytest.raises(ValueError, match="finite values"):
        ctrl.update(0, setup.start_state()[:-1])
    with pytest.raises(ValueError, match="gains of shape"):
        PredictiveController(setup.model, setup.trim.p, setup.riccati, setup.servo, setup.settings,
                             gains=np.zeros((3, 16, 7, 7)))
    with pytest.raises(ValueError, match="cases"):
        track_controller(setup, "mpc", cases=())
    with pytest.raises(ValueError, match="duration"):
        predictive_setup(setup.model, setup.trim, target_altitude=10.7, duration=3.0, schedule=setup.schedule)
    with pytest.raises(ValueError, match="schedule"):
        predictive_setup(setup.model, setup.trim, target_altitude=10.7, duration=2.5,
                         schedule=oo.TailSchedule.constant(0.16))


def test_the_jacobians_along_the_plan_and_at_the_iterate_agree_near_the_plan(setup):
    """Near the planned flight the two linearisations are nearly the same QP: their first commands agree (measured:
    3 % of the response to a 0.05 m/s error in w)."""
    x = setup.start_state()
    x[setup.model.description.index("states", "w")] += 0.05
    u = [PredictiveController(setup.model, setup.trim.p, setup.riccati, setup.servo, MpcSettings(jacobians=j))
         .update(0, x) for j in ("plan", "iterate")]
    assert abs(u[0] - u[1]) < 0.05 * abs(u[1] - setup.trim.tail_pitch) + 1e-6


def test_the_servo_rate_is_a_constraint(setup):
    """A large pitch upset asks for more tail than the servo can slew in one lag: the command stays within
    ``tau * rate_limit`` of the deflection (the LQR's only limit is the travel)."""
    slow = replace(setup.servo, rate_limit=0.5)
    ctrl = PredictiveController(setup.model, setup.trim.p, setup.riccati, slow, MpcSettings(max_commanded_rate=None))
    free = PredictiveController(setup.model, setup.trim.p, setup.riccati, setup.servo,
                                MpcSettings(max_commanded_rate=None))
    x = setup.start_state()
    x[setup.model.description.index("states", "q")] += 2.0
    s = x[ctrl.servo_row]
    assert abs(free.update(0, x) - s) > slow.linear_error
    assert abs(ctrl.update(0, x) - s) <= slow.linear_error * (1 + 1e-6)


@pytest.fixture(scope="module")
def hold(model, paper_trim):
    """The trim held for 8 s (a constant tail plan: nothing to plan), the default settings."""
    plan = oo.TailSchedule.linear([0.0, 8.0], [paper_trim.tail_pitch] * 2)
    return predictive_setup(model, paper_trim, target_altitude=10.5, duration=8.0, schedule=plan)


@pytest.mark.slow  # about 25 s
def test_model_error_and_a_gust_are_tracked_no_worse_than_by_the_lqr(hold):
    """Holding the trim on the 10 % heavier vehicle and through the gust (the plant flown by CVODES), with the
    offset-free predictive controller: on the heavier vehicle its altitude error after 8 s is a fraction of the
    time-varying LQR's (measured: +0.015 m against -0.883 m; largest deviation 0.86 m against 0.96 m); through the gust its largest deviation is the LQR's
    or better (to 1 % and the plan's own 1 mm; 0.3235 m against 0.3207 m) and its final error within 2 mm of the
    LQR's (-0.0284 m against -0.0271 m, the recovery crossing the plan at 27 mm/s at that moment; without the
    estimate -0.0280 m); its commanded rates within the servo's limit. On a plan of a few seconds the heavier
    vehicle is not: the controller anticipates the weight error with a deeper sink at first (-0.91 m against -0.73
    m after 2.5 s of a 0.2 m climb), and is back at the plan sooner; the 20 s comparison is
    benchmarks/bench_mpc.py's."""
    cases = (TrackingCase("mass +10 %", 1.1), TrackingCase("gust", gust=Gust(1.0, 0.5, 1.0)))
    mpc = track_controller(hold, "mpc", cases=cases)
    lqr = track_controller(hold, "lqr", cases=cases)
    assert mpc.success, mpc.message
    (mass, gust), (mass_lqr, gust_lqr) = mpc.rows(), lqr.rows()
    assert abs(mass["final_altitude_error_m"]) < 0.1 * abs(mass_lqr["final_altitude_error_m"]), (mass, mass_lqr)
    assert mass["max_altitude_deviation_m"] <= mass_lqr["max_altitude_deviation_m"], (mass, mass_lqr)
    assert gust["max_altitude_deviation_m"] <= 1.01 * gust_lqr["max_altitude_deviation_m"] + 1e-3, (gust, gust_lqr)
    assert abs(gust["final_altitude_error_m"] - gust_lqr["final_altitude_error_m"]) < 2e-3, (gust, gust_lqr)
    assert max(mass["max_tail_rate_rad_s"], gust["max_tail_rate_rad_s"]) <= hold.servo.rate_limit * (1 + 1e-6)
    d = mpc.to_json()
    assert set(d["solve_time_s"]) == {"median", "p95", "max"} and d["controller"] == "mpc"
    assert {"case", "final_altitude_error_m", "max_altitude_deviation_m", "max_tail_rate_rad_s"} <= set(d["cases"][0])
    assert d["rate_limit_rad_s"] == hold.servo.rate_limit


def test_bad_settings_are_refused_before_anything_runs():
    with pytest.raises(ValueError, match="updates_per_beat"):
        MpcSettings(updates_per_beat=1)
    with pytest.raises(ValueError, match="max_commanded_rate"):
        MpcSettings(max_commanded_rate=-1.0)
    with pytest.raises(ValueError, match="jacobians"):
        MpcSettings(jacobians="secant")
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="disturbance_window"):
            MpcSettings(disturbance_window=bad)
    for bad in (0.0, 1.5, math.nan, "0.3"):
        with pytest.raises(ValueError, match="disturbance_gain"):
            MpcSettings(disturbance_gain=bad)
    assert MpcSettings(disturbance_window=None).to_json()["disturbance_window_beats"] is None
    with pytest.raises(ValueError, match="controller"):
        track_controller(None, "pid")


def test_the_estimate_follows_a_periodic_error_and_ignores_a_gust():
    """Each phase's estimate converges to that phase's persistent error (a wingbeat-periodic one, as a model error
    makes it) at the filter's rate, ``(1 - gain)`` per wingbeat; a transient shorter than half the median's window
    (a gust) does not move it."""
    phases, beats = 8, 30
    error = np.column_stack([np.sin(2 * np.pi * np.arange(phases) / phases), np.full(phases, 0.2)])  # (phase, state)
    est = DisturbanceEstimate(nx=2, phases=phases, window=16, gain=0.3)
    for k in range(beats * phases):
        gust = 5.0 if 10 * phases <= k < 14 * phases else 0.0  # four wingbeats of a large error
        est.add(k, error[k % phases] + gust)
    assert np.abs(est.d - (1 - 0.7 ** beats) * error).max() < 1e-12  # the median never saw the gust
    assert np.array_equal(est.horizon(3, phases), np.roll(est.d, -3, axis=0))  # the phases of intervals 3, 4, ...
    est.reset()
    for k in range(5 * phases):
        est.add(k, error[k % phases])
    assert np.allclose(est.d, (1 - 0.7 ** 5) * error)


def _lti_riccati(n_nodes: int, h: float, seed: int = 3):
    """A stable time-invariant 3-state system with its LQR, as a TrackingRiccati on a grid of half steps h/2."""
    rng = np.random.default_rng(seed)
    A = np.array([[-0.5, 1.0, 0.0], [-1.0, -0.3, 0.5], [0.0, 0.2, -0.8]]) + 0.05 * rng.standard_normal((3, 3))
    B = np.array([[0.0], [1.0], [0.3]])
    Q, R = np.diag([2.0, 1.0, 0.5]), np.array([[0.4]])
    P = solve_continuous_are(A, B, Q, R)
    K = -(np.linalg.solve(R, B.T @ P))[0]
    L = 2 * n_nodes + 1

    def tile(M):
        return np.tile(M, (L,) + (1,) * M.ndim)

    return TrackingRiccati(t=0.5 * h * np.arange(L), X=np.zeros((L, 3)), tail_pitch=np.zeros(L),
                           names=("a", "b", "c"), rows=(0, 1, 2), P=tile(P), K=tile(K), Q=Q, R=R, integral=None,
                           A=tile(A), B=tile(B)), A, B, P, K


def test_the_disturbance_cost_to_go_is_the_lq_solution():
    """A constant forcing w on a time-invariant LQR: the cost-to-go's linear term is ``s = -(A + B K)'^-1 P w``
    (the steady solution of ``-ds/dt = (A + B K)' s + P w``); per phase, the gains add up to it, and a forcing at
    one phase alone gives the share of it that the integration says."""
    phases, per, h = 4, 2, 0.01
    dt = per * h
    ric, A, B, P, K = _lti_riccati(phases * per * 50, h)
    G = disturbance_gains(ric, phases=phases, stride=2 * per, dt=dt)
    w = np.array([0.3, -1.0, 0.5])
    s_exact = -np.linalg.solve((A + B @ K[None, :]).T, P @ w)
    s = np.einsum("inm,m->n", G[0], w * dt)  # every phase's disturbance per interval is w dt
    assert np.abs(s - s_exact).max() < 1e-9 * np.abs(s_exact).max()
    assert np.abs(G[0] - G[-1]).max() < 1e-9 * np.abs(G).max()  # time-invariant and periodic: one solution
    with pytest.raises(ValueError, match="stride"):
        disturbance_gains(ric, phases=phases, stride=3, dt=dt)


def _fly_with_a_model_error(setup, settings, dw: float):
    """The controller's own RK4 model as the plant, with a constant error in the w equation of dw [m/s] per update:
    returns the times [s], the altitude errors [m] at them and the controller."""
    ctrl = PredictiveController(setup.model, setup.trim.p, setup.riccati, setup.servo, settings)
    iw, iz = (setup.model.description.index("states", n) for n in ("w", "z_E"))
    zref = setup.riccati.X[::ctrl.stride, iz]
    x = setup.start_state()
    K = int(round(setup.duration / ctrl.dt))
    err = np.empty(K)
    for k in range(K):
        u = ctrl.update(k, x)
        x = np.asarray(ctrl.predict(x, u, k * ctrl.dt, zref[k:k + 2], setup.trim.p), float).ravel()
        x[iw] += dw
        err[k] = zref[k + 1] - x[iz]  # altitude minus the planned altitude
    return ctrl.dt * np.arange(1, K + 1), err, ctrl


def test_a_constant_model_error_is_estimated_exactly(setup):
    """A constant model error (the body's w gains 1 m/s^2 times the update interval more per update than the model
    predicts: a vehicle sinking faster) on the controller's own model: each phase's estimate is exactly that error
    times ``1 - (1 - gain)^n`` after its n errors (the median of a constant is the constant; the filter's law), and
    no other state is disturbed."""
    s = MpcSettings(horizon_beats=2)
    dw = 1.0 * setup.trim.period_s / s.updates_per_beat
    t, _, ctrl = _fly_with_a_model_error(setup, s, dw)
    n = np.bincount(np.arange(t.size - 1) % s.updates_per_beat)  # errors taken in per phase
    expected = np.zeros((s.updates_per_beat, ctrl.nx))
    expected[:, setup.model.description.index("states", "w")] = dw * (1 - (1 - s.disturbance_gain) ** n)
    assert np.abs(ctrl.estimate.d - expected).max() < 1e-9 * dw, ctrl.estimate.d


@pytest.mark.slow  # about 15 s
def test_the_offset_of_a_constant_model_error_is_removed(model, paper_trim):
    """Holding the trim for 8 s with the constant model error above (a sink of 1 m/s^2, 8 updates per wingbeat):
    the offset-free controller is back at the planned altitude within 6 s and ends less than half as far from it as
    the controller on the nominal model alone, whose altitude's integral is still working the offset off (measured:
    -0.31 m against +0.105 m at 8 s, the latter the integral's own overshoot, settling)."""
    s = MpcSettings(updates_per_beat=8)
    hold = oo.TailSchedule.linear([0.0, 8.0], [paper_trim.tail_pitch] * 2)
    su = predictive_setup(model, paper_trim, target_altitude=10.5, duration=8.0, schedule=hold, settings=s)
    dw = 1.0 * su.trim.period_s / s.updates_per_beat
    t, without, _ = _fly_with_a_model_error(su, replace(s, disturbance_window=None), dw)
    _, with_, _ = _fly_with_a_model_error(su, s, dw)
    assert without[t >= 1.0].max() < 0.0 and without[-1] < -0.25, without[-1]  # never back up; 0.25 m low at 8 s
    assert with_[t <= 6.0].max() > 0.0, with_[t <= 6.0].max()  # back at (and through) the plan within 6 s
    assert abs(with_[-1]) < abs(without[-1]) / 2, (with_[-1], without[-1])
