"""Closed-loop stabilisation: periodic Riccati equations, the periodic LQR of the paper trim, its nonlinear
closed loop, saturation, the gust, tracking, and the CLI/stage (slow)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg as sl

from ornithopter_ocp.periodic.collocation import Mesh
from ornithopter_ocp.periodic.riccati import (
    LqrWeights, condensed_monodromy, periodic_riccati_collocation, periodic_riccati_discrete, sampled_system)

# --- pure numerics: known answers ------------------------------------------------------------------------


def _stack(M, mesh):
    return np.repeat(np.atleast_2d(M)[None], mesh.intervals * (mesh.degree + 1) + 1, axis=0)


@pytest.mark.parametrize("scheme", ["legendre", "radau"])
def test_collocation_riccati_of_lti_system_is_the_algebraic_one(scheme):
    """Constant (A, B): the periodic solution is the constant CARE solution (scipy), for an unstable pair."""
    A = np.array([[0.3, 1.0], [-2.0, 0.1]])
    B = np.array([[0.0], [1.0]])
    Q, R = np.diag([2.0, 0.5]), np.array([[0.3]])
    mesh = Mesh(6, 4, scheme)
    sol = periodic_riccati_collocation(_stack(A, mesh), _stack(B, mesh), Q, R, mesh=mesh, period=0.7,
                                       P_guess=np.eye(2))
    assert sol.converged and sol.residual < 1e-10
    np.testing.assert_allclose(sol.P, np.broadcast_to(sl.solve_continuous_are(A, B, Q, R), sol.P.shape), rtol=1e-9)


def test_scalar_riccati_closed_form():
    """x' = a x + b v: P = (a + sqrt(a^2 + b^2 q / r)) r / b^2."""
    a, b, q, r = 0.8, 2.0, 3.0, 0.5
    mesh = Mesh(4, 3)
    sol = periodic_riccati_collocation(_stack(a, mesh), _stack(b, mesh), [[q]], [[r]], mesh=mesh, period=1.0)
    assert sol.P[:, 0, 0] == pytest.approx((a + math.sqrt(a * a + b * b * q / r)) * r / b ** 2, rel=1e-10)


def test_discrete_periodic_riccati_with_one_sample_is_the_dare():
    """N = 1: the discrete periodic Riccati equation is the DARE with a cross term (scipy)."""
    rng = np.random.default_rng(3)
    Phi = np.array([[1.1, 0.2], [0.0, 0.9]])
    G = np.array([[0.0], [0.4]])
    M = rng.normal(size=(3, 3))
    W = M @ M.T + 0.5 * np.eye(3)
    P, K, _, conv = periodic_riccati_discrete(Phi[None], G[None], W[None])
    assert conv
    ref = sl.solve_discrete_are(Phi, G, W[:2, :2], W[2:, 2:], s=W[:2, 2:])
    np.testing.assert_allclose(P[0], ref, rtol=1e-10)
    assert np.abs(np.linalg.eigvals(Phi + G @ K[0])).max() < 1


def test_sampled_lti_system_and_monodromy_are_exact():
    """Collocation's condensed transition of a constant system is expm(A T) to collocation accuracy."""
    A = np.array([[0.0, 1.0], [-4.0, -0.3]])
    mesh = Mesh(8, 5)
    np.testing.assert_allclose(condensed_monodromy(_stack(A, mesh), mesh=mesh, period=2.0), sl.expm(2.0 * A),
                               atol=1e-10)
    Phi, G, _ = sampled_system(_stack(A, mesh), _stack([[0.0], [1.0]], mesh), np.eye(2), [[1.0]], mesh=mesh,
                               period=2.0)
    h = 2.0 / 8
    np.testing.assert_allclose(Phi[0], sl.expm(h * A), atol=1e-11)
    Gref = np.linalg.solve(A, (sl.expm(h * A) - np.eye(2))) @ np.array([[0.0], [1.0]])
    np.testing.assert_allclose(G[0], Gref, atol=1e-11)


def _mathieu(mesh, period, eps=1.5):
    """An unstable periodic system (inverted Mathieu): x'' = (1 + eps cos(2 pi t/T)) x + v."""
    from ornithopter_ocp.periodic.collocation import coefficients

    tau = coefficients(mesh.degree, mesh.scheme).tau
    h = period / mesh.intervals
    t = np.concatenate([k * h + h * np.asarray(tau) for k in range(mesh.intervals)] + [[period]])
    A = np.zeros((t.size, 2, 2))
    A[:, 0, 1] = 1.0
    A[:, 1, 0] = 1.0 + eps * np.cos(2 * np.pi * t / period)
    B = np.zeros((t.size, 2, 1))
    B[:, 1, 0] = 1.0
    return A, B


def test_two_periodic_riccati_methods_agree_on_a_periodic_system():
    """Continuous (collocation) and sampled (discrete) periodic solutions agree to O(h); both stabilise."""
    Q, R, T = np.diag([1.0, 0.1]), np.array([[0.2]]), 2.0
    diffs = []
    for n in (20, 40):
        mesh = Mesh(n, 4)
        A, B = _mathieu(mesh, T)
        Phi, G, W = sampled_system(A, B, Q, R, mesh=mesh, period=T)
        Pd, Kd, _, conv = periodic_riccati_discrete(Phi, G, W)
        assert conv
        sol = periodic_riccati_collocation(A, B, Q, R, mesh=mesh, period=T)
        assert sol.converged
        bnd = np.arange(n + 1) * (mesh.degree + 1)
        diffs.append(np.abs(sol.P[bnd] - Pd).max() / np.abs(Pd).max())
        Md = np.eye(2)
        for k in range(n):
            Md = (Phi[k] + G[k] @ Kd[k]) @ Md
        assert np.abs(np.linalg.eigvals(Md)).max() < 1
        K = -np.linalg.solve(R, np.swapaxes(B, -1, -2) @ sol.P)
        assert np.abs(np.linalg.eigvals(condensed_monodromy(A + B @ K, mesh=mesh, period=T))).max() < 1
    assert np.abs(np.linalg.eigvals(condensed_monodromy(A, mesh=mesh, period=T))).max() > 1
    assert diffs[1] < 0.6 * diffs[0] and diffs[1] < 1e-2  # first order in h


@pytest.mark.parametrize("kwargs", [{"max_deviation": {"theta": -0.1}}, {"max_deviation": {"u": math.inf}},
                                    {"max_tail_pitch": 0.0}, {"max_tail_pitch": 3.0}])
def test_bad_weights_raise(kwargs):
    with pytest.raises(ValueError, match="expected"):
        LqrWeights(**kwargs)


def test_bad_riccati_weights_raise():
    mesh = Mesh(2, 2)
    A, B = _stack(np.eye(2), mesh), _stack([[0.0], [1.0]], mesh)
    with pytest.raises(ValueError, match="positive semi-definite"):
        periodic_riccati_collocation(A, B, -np.eye(2), [[1.0]], mesh=mesh, period=1.0)
    with pytest.raises(ValueError, match="positive definite"):
        periodic_riccati_collocation(A, B, np.eye(2), [[0.0]], mesh=mesh, period=1.0)
    with pytest.raises(ValueError, match="max_deviation"):
        LqrWeights().Q(("theta", "nonsense"))


# --- the paper trim ----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def lqr(model, paper_trim):
    from ornithopter_ocp.control.stabilize.lqr import periodic_lqr

    return periodic_lqr(model, paper_trim)


@pytest.fixture(scope="module")
def closed_loop(model, paper_trim, lqr):
    from ornithopter_ocp.control.stabilize.closed_loop import closed_loop_floquet

    return closed_loop_floquet(model, paper_trim, lqr)


def test_periodic_lqr_of_paper_trim(lqr, paper_trim):
    assert lqr.success, lqr.record.describe()
    assert lqr.K.shape == (paper_trim.mesh.intervals + 1, 4) and lqr.gain_names == ("theta", "u", "w", "q")
    np.testing.assert_allclose(lqr.K[0], lqr.K[-1], atol=1e-9)  # periodic
    assert 0.9 < lqr.max_abs_open_loop < 1.0  # the trim is (slowly) stable open loop
    assert lqr.max_abs_closed_loop < 0.85
    assert lqr.record.check("method_agreement").value < 1e-2
    assert np.abs(lqr.P - np.swapaxes(lqr.P, -1, -2)).max() < 1e-12
    assert np.linalg.eigvalsh(lqr.P).min() > 0


def test_nonlinear_closed_loop_multipliers_match_linear_and_simulation(closed_loop, lqr):
    """Floquet multipliers of the nonlinear closed loop = those of the linearised law = the RK4 beat map."""
    assert all(c.passed for c in closed_loop.checks), [c.summary() for c in closed_loop.checks]
    mu = np.sort(np.abs(closed_loop.multipliers))
    np.testing.assert_allclose(mu, np.sort(np.abs(lqr.closed_loop_multipliers)), atol=1e-4)
    np.testing.assert_allclose(mu, np.sort(np.abs(closed_loop.simulated_multipliers)), atol=1e-3)
    assert closed_loop.simulated_decay_per_beat == pytest.approx(mu[-1], abs=0.01)
    assert closed_loop.orbit_shift < 1e-8  # the trim orbit is the closed loop's orbit


def test_saturation_holds_in_closed_loop_flight(model, paper_trim, lqr):
    """A large pitch upset: the command exceeds the limits, the applied tail pitch never does."""
    from ornithopter_ocp.control.stabilize.law import fly

    d = model.description
    x0 = paper_trim.x0.copy()
    x0[d.index("states", "theta")] += 0.4
    f = fly(model, lqr.law(model), x0, 1.0, p=paper_trim.p)
    assert f.saturated_fraction > 0
    assert f.limit_violation == 0.0
    assert f.tail_pitch.min() >= lqr.tail_lower and f.tail_pitch.max() <= lqr.tail_upper
    assert lqr.tail_upper - lqr.tail_lower == pytest.approx(2 * math.radians(10.0))


def test_gust_rejection(model, paper_trim, lqr):
    from ornithopter_ocp import build_model
    from ornithopter_ocp.control.stabilize.law import Gust
    from ornithopter_ocp.control.stabilize.stabilization import _gust_flights

    gust = Gust(1.0, 0.5, 1.0)
    assert gust(np.array([0.9, 1.25, 1.6]))[1] == pytest.approx([0.0, -1.0, 0.0])  # up +, wind_z down +
    fo, fc = _gust_flights(model, paper_trim, lqr, gust, build_model(model.vehicle, wind=True))
    assert np.abs(fc.tail_pitch - lqr.tail_pitch).max() <= math.radians(10.0) + 1e-12
    assert fc.limit_violation == 0.0
    assert np.ptp(fc.x[:, 2]) < np.ptp(fo.x[:, 2])  # smaller pitch excursion closed loop


def test_tracking_reproduces_reference_and_rejects_model_error(model, paper_trim):
    """A hold-the-trim 'plan' of 8 beats: the nominal re-flight tracks it, a lighter vehicle is held closer."""
    from ornithopter_ocp.control.stabilize.lqr import periodic_lqr
    from ornithopter_ocp.control.stabilize.stabilization import tracking_weights
    from ornithopter_ocp.control.stabilize.track import TRACKING_STATES, TrackingCase, track_plan
    from ornithopter_ocp.vehicle.tail_schedule import TailSchedule

    w = tracking_weights()
    term = periodic_lqr(model, paper_trim, weights=w, states=TRACKING_STATES, integral="z_E", reintegrate=False)
    H = 8 * paper_trim.period_s
    sched = TailSchedule.linear([0.0, H], [paper_trim.tail_pitch] * 2)
    h0 = float(model.altitude_of(paper_trim.x0))
    tr = track_plan(model, paper_trim, sched, target_altitude=h0, terminal=term, weights=w,
                    cases=[TrackingCase("nominal"), TrackingCase("mass -10 %", 0.9)])
    nominal, light = tr.rows()
    assert abs(nominal["closed_loop_final_altitude_error_m"]) < 1e-3
    assert abs(light["closed_loop_final_altitude_error_m"]) < abs(light["open_loop_final_altitude_error_m"])
    assert all(f.limit_violation == 0.0 for f in tr.closed_loop)
    with pytest.raises(ValueError, match="terminal LQR states"):
        track_plan(model, paper_trim, sched, target_altitude=h0, terminal=periodic_lqr(
            model, paper_trim, reintegrate=False), weights=w, cases=[])


def test_periodic_lqr_rejects_bad_inputs(model, paper_trim):
    from dataclasses import replace

    from ornithopter_ocp.control.stabilize.lqr import StabilizationError, periodic_lqr
    from ornithopter_ocp.core.solver import SolverError

    assert issubclass(StabilizationError, SolverError)
    with pytest.raises(ValueError, match="expected distinct names"):
        periodic_lqr(model, paper_trim, states=("theta", "flap"))
    with pytest.raises(ValueError, match="LqrWeights"):
        periodic_lqr(model, paper_trim, weights={"theta": 0.1})
    with pytest.raises(ValueError, match="tail_range"):
        periodic_lqr(model, paper_trim, tail_range=-0.1)
    with pytest.raises(ValueError, match="integral"):
        periodic_lqr(model, paper_trim, integral="z_E")
    bad = replace(paper_trim, record=replace(paper_trim.record, converged=False))
    with pytest.raises(ValueError, match="not verified"):
        periodic_lqr(model, bad)


# --- end to end (slow) -----------------------------------------------------------------------------------


@pytest.mark.slow
def test_stabilize_cli_end_to_end(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ornithopter_ocp.cli", "stabilize", "--out", str(tmp_path), "--json"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    d = json.loads(out.stdout)
    assert set(d) >= {"trim", "orbit", "gain", "open_loop_multipliers", "closed_loop_multipliers", "weights"}
    # the study's law commands the tail servo: its deflection is a state of the orbit and of the law
    assert np.asarray(d["orbit"]["X"]).shape[0] == 7 and np.asarray(d["gain"]["K"]).shape[1] == 5
    assert d["within_servo_rate_limit"] and d["max_commanded_tail_rate_rad_s"] < d["servo_rate_limit_rad_s"]
    assert d["gain"]["interpolation"] == "linear"
    assert d["targets"]["max_abs_closed_loop_multiplier"]["met"]
    assert d["tracking"]["worst_improvement"] >= 5.0
    for f in ("stabilize.json", "stabilize_gain.png", "stabilize_multipliers.png", "stabilize_gust.png"):
        assert (tmp_path / f).exists()


@pytest.mark.slow
def test_stabilize_stage_quick(tmp_path):
    from ornithopter_ocp.study.reproduce import reproduce

    assert reproduce(tmp_path, quick=True, only=["stabilize"], progress=False) == 0
    assert "Closed-loop stabilisation" in (tmp_path / "REPORT.md").read_text()
