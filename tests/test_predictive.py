"""The predictive controller: its QP against an independent QP solver, its model's derivatives against finite
differences, its first command against the time-varying LQR's gain as the update interval shrinks (the same
cost: the unconstrained sampled controller tends to the continuous one), the servo's rate as a constraint,
and the model-error and gust cases tracked no worse than the LQR."""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

import ornithopter_ocp as oo
from ornithopter_ocp.control.predictive import MpcSettings, PredictiveController, predictive_setup, track_controller
from ornithopter_ocp.control.predictive.prediction import interval_function
from ornithopter_ocp.control.predictive.qp import HorizonQp
from ornithopter_ocp.control.predictive.setup import STEPS_PER_PERIOD
from ornithopter_ocp.control.stabilize.law import Gust
from ornithopter_ocp.control.stabilize.track import TrackingCase, tracking_law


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


@pytest.mark.slow  # about 16 s
def test_model_error_and_a_gust_are_tracked_no_worse_than_by_the_lqr(setup):
    """On the heavier vehicle and through the gust, the predictive controller's final altitude error is the
    time-varying LQR's or better (to 1 % and the plan's own 1 mm: on this short plan the gust's recovery is still
    under way at the end; the 20 s comparison is benchmarks/bench_mpc.py's), its commanded rates within the servo's
    limit."""
    cases = (TrackingCase("mass +10 %", 1.1), TrackingCase("gust", gust=Gust(1.0, 0.5, 1.0)))
    mpc = track_controller(setup, "mpc", cases=cases)
    lqr = track_controller(setup, "lqr", cases=cases)
    assert mpc.success, mpc.message
    for a, b in zip(mpc.rows(), lqr.rows()):
        assert abs(a["final_altitude_error_m"]) <= 1.01 * abs(b["final_altitude_error_m"]) + 1e-3, (a, b)
        assert a["max_tail_rate_rad_s"] <= setup.servo.rate_limit * (1 + 1e-6)
    d = mpc.to_json()
    assert set(d["solve_time_s"]) == {"median", "p95", "max"} and d["controller"] == "mpc"
    assert {"case", "final_altitude_error_m", "max_altitude_deviation_m", "max_tail_rate_rad_s"} <= set(d["cases"][0])
    assert d["rate_limit_rad_s"] == setup.servo.rate_limit


def test_bad_settings_are_refused_before_anything_runs():
    with pytest.raises(ValueError, match="updates_per_beat"):
        MpcSettings(updates_per_beat=1)
    with pytest.raises(ValueError, match="max_commanded_rate"):
        MpcSettings(max_commanded_rate=-1.0)
    with pytest.raises(ValueError, match="jacobians"):
        MpcSettings(jacobians="secant")
    with pytest.raises(ValueError, match="controller"):
        track_controller(None, "pid")
