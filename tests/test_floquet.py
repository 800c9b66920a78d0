"""Floquet multipliers: Mathieu's equation, the time-invariant limit, a linear periodic system with known
multipliers (both monodromy methods of ``verify``), agreement of the two methods on the vehicle, the cache of the
verification (a second call builds nothing), the growth of simulated perturbations, and mode periods that depend
on no setting."""

import math

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

import ornithopter_ocp as oo
from ornithopter_ocp.analysis.modes import vehicle_floquet
from ornithopter_ocp.periodic import floquet as floquet_module
from ornithopter_ocp.periodic import refine, variational
from ornithopter_ocp.analysis.trim import TrimProblem
from ornithopter_ocp.periodic.collocation import Mesh
from ornithopter_ocp.periodic.floquet import Mode, jacobian_at_nodes
from ornithopter_ocp.periodic.monodromy import monodromy_collocation, monodromy_sensitivity, product_qr


def _mathieu(a, q):
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    return ca.Function("mathieu", [t, x, p], [ca.vertcat(x[1], -(a - 2 * q * ca.cos(2 * t)) * x[0])])


def _colloc_monodromy(ode, period, n=40, d=4):
    t = np.concatenate([(k + np.concatenate([[0.0], np.array(ca.collocation_points(d, "legendre"))])) / n
                        for k in range(n)]) * period
    idx = np.array([k * (d + 1) + r for k in range(n) for r in range(1, d + 1)])
    ts, xs, ps = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    J = ca.Function("J", [ts, xs, ps], [ca.jacobian(ode(ts, xs, ps), xs)])
    A = np.array([np.array(J(t[i], [0, 0], 0)) for i in idx])  # linear: the Jacobian is the system matrix
    return monodromy_collocation(A, n, d, "legendre", period)


@pytest.mark.parametrize("a,q,stable", [(0.5, 0.1, True), (1.0, 0.1, False), (2.5, 0.5, True), (4.0, 0.3, False)])
def test_mathieu_stability_both_methods(a, q, stable):
    """Mathieu x'' + (a - 2q cos 2t) x = 0, period pi: |trace| < 2 inside the stable regions, > 2 in
    the tongues (a = 1 and 4 for small q); det = 1 (Liouville)."""
    ode = _mathieu(a, q)
    phi_s, _ = monodromy_sensitivity(ode, [0.0, 0.0], [0.0], 0.0, math.pi)
    phi_c = _colloc_monodromy(ode, math.pi)
    assert np.abs(phi_s - phi_c).max() < 1e-8
    for phi in (phi_s, phi_c):
        assert np.linalg.det(phi) == pytest.approx(1.0, abs=1e-8)
        assert (abs(np.trace(phi)) < 2.0) == stable
        mu = np.linalg.eigvals(phi)
        assert (np.abs(mu).max() <= 1 + 1e-8) == stable


def test_time_invariant_limit_multipliers_are_exp_AT():
    """A constant-coefficient system: the collocation monodromy equals expm(A T)."""
    A = np.array([[-0.3, 2.0], [-1.5, -0.1]])
    phi = monodromy_collocation(np.repeat(A[None], 20 * 4, axis=0), 20, 4, "legendre", 1.7)
    assert np.abs(phi - scipy.linalg.expm(A * 1.7)).max() < 1e-12


def test_qr_accumulated_product_equals_plain_product():
    rng = np.random.default_rng(3)
    mats = [np.eye(4) + 0.3 * rng.normal(size=(4, 4)) for _ in range(30)]
    plain = np.eye(4)
    for m in mats:
        plain = m @ plain
    assert np.abs(product_qr(mats) - plain).max() < 1e-10 * np.abs(plain).max()


#: Markus and Yamabe's coefficient a: the solutions e^{(a - 1) t} (-cos t, sin t) and e^{-t} (sin t, cos t)
MY_A = 0.5


def _markus_yamabe():
    """x' = A(t) x + p (cos 2t, 0) with Markus and Yamabe's pi-periodic A(t): over one period the multipliers are
    -exp((a - 1) pi) and -exp(-pi) (the two solutions change sign with cos t and sin t), whatever the forcing."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    c, s = ca.cos(t), ca.sin(t)
    A = ca.vertcat(ca.horzcat(-1 + MY_A * c**2, 1 - MY_A * s * c), ca.horzcat(-1 - MY_A * s * c, -1 + MY_A * s**2))
    return ca.Function("markus_yamabe", [t, x, p], [ca.mtimes(A, x) + p[0] * ca.vertcat(ca.cos(2 * t), 0)])


def _my_orbit(forcing):
    ts = np.linspace(0.0, math.pi, 9)
    return oo.periodic_orbit(_markus_yamabe(), (ts, np.zeros((2, ts.size))), period=math.pi, p=[forcing])


def test_verified_multipliers_of_a_linear_periodic_system_are_the_known_ones():
    known = np.sort([-math.exp((MY_A - 1) * math.pi), -math.exp(-math.pi)])
    f = oo.floquet(_my_orbit(1.0), verify=True)
    assert f.success, f.record.describe()
    assert np.abs(np.sort(f.multipliers.real) - known).max() < 1e-10  # collocation condensation
    assert np.abs(f.multipliers.imag).max() < 1e-12
    integrated = np.linalg.eigvals(f.monodromy_sensitivity)  # CVODES on the variational equations
    assert np.abs(np.sort(integrated.real) - known).max() < 1e-10
    assert f.method_agreement < 1e-10 and f.multiplier_agreement < 1e-10
    assert "variational equations" in f.record.check("method_agreement").description


class _Counted:
    """Counts the constructions of the classes and calls of the functions it replaces."""

    def __init__(self, monkeypatch):
        self.builds: dict = {}
        self.monkeypatch = monkeypatch

    def cls(self, module, name):
        base = getattr(module, name)
        builds = self.builds

        class Counted(base):
            def __init__(self, *args, **kwargs):
                builds[name] = builds.get(name, 0) + 1
                super().__init__(*args, **kwargs)

        self.monkeypatch.setattr(module, name, Counted)

    def fn(self, module, name):
        base = getattr(module, name)

        def counted(*args, **kwargs):
            self.builds[name] = self.builds.get(name, 0) + 1
            return base(*args, **kwargs)

        self.monkeypatch.setattr(module, name, counted)


def test_a_second_verified_floquet_of_the_same_system_builds_nothing(monkeypatch):
    """The integrated monodromy, the refined problem and the Jacobian are kept in the system's engine: another
    orbit of the same ODE (other forcing) is verified without building an integrator, a problem or a solver."""
    first = oo.floquet(_my_orbit(1.0), verify=True)
    count = _Counted(monkeypatch)
    count.cls(variational, "VariationalMonodromy")
    count.cls(refine, "PeriodicBVP")
    count.fn(floquet_module, "jacobian_function")
    count.fn(ca, "integrator")
    count.fn(ca, "nlpsol")
    second = oo.floquet(_my_orbit(2.0), verify=True)
    assert second.success and count.builds == {}
    assert np.abs(second.multipliers - first.multipliers).max() < 1e-10  # linear: the forcing changes no multiplier


def test_a_second_verified_vehicle_floquet_builds_no_monodromy_or_problem(monkeypatch, model, paper_trim, paper_modes):
    count = _Counted(monkeypatch)
    count.cls(variational, "VariationalMonodromy")
    count.cls(refine, "PeriodicBVP")
    f = vehicle_floquet(model, paper_trim, verify=True, confirm=False)
    assert f.success and count.builds == {}
    assert f.method_agreement == paper_modes.method_agreement


def _per(model):
    return model.description.indices("states", model.description.periodic_states)


def test_vehicle_monodromy_methods_agree_and_cyclic_multipliers_are_one(model, paper_modes):
    f = paper_modes
    assert f.success, f.record.describe()
    assert f.method_agreement < 1e-6
    assert f.multiplier_agreement < 1e-6
    assert f.mesh_change < 1e-6
    # x_E, z_E are cyclic: the trivial multipliers are exactly 1
    assert f.trivial == 2 and np.allclose(f.multipliers[:2], 1.0, atol=1e-12)
    cyc = [i for i in range(6) if i not in _per(model)]
    assert np.abs(f.monodromy[:, cyc] - np.eye(6)[:, cyc]).max() < 1e-10
    assert np.abs(f.monodromy_sensitivity[:, cyc] - np.eye(6)[:, cyc]).max() < 1e-9
    # Liouville: det Phi = exp(integral of trace A)
    assert f.record.check("liouville").passed


def test_simulated_perturbation_grows_by_the_multiplier(paper_modes):
    f = paper_modes
    assert len(f.modes) >= 2
    for m in f.modes:
        assert abs(m.growth_per_period_simulated - abs(m.multiplier)) < 1e-3, m.label


def test_modes_are_labelled_and_resolved(paper_trim, paper_modes):
    r, f = paper_trim, paper_modes
    ph, sp = f.mode("phugoid"), f.mode("short period")
    assert ph.period_s > sp.period_s > r.period_s  # neither is the flapping period
    for m in f.modes:  # the branch-resolved exponents reproduce the multipliers
        assert np.exp(m.exponent * r.period_s) == pytest.approx(m.multiplier, abs=1e-10)
    # Lanchester's estimate within 25 % for the phugoid
    assert ph.period_s == pytest.approx(math.pi * math.sqrt(2) * r.means["airspeed"] / 9.81, rel=0.25)
    for m in (ph, sp):  # the harmonic analysis carries the branch, and the continuation agrees with it
        assert m.branch_energy_share > 0.9 and not m.branch_ambiguous
        assert m.continuation_branch == m.branch
        assert len(m.candidate_periods_s) == 2 and m.period_s in m.candidate_periods_s


@pytest.mark.parametrize("steps", [pytest.param(2, marks=pytest.mark.slow), 4, pytest.param(8, marks=pytest.mark.slow), 16])
def test_mode_periods_do_not_depend_on_the_continuation_steps(model, paper_trim, paper_modes, steps):
    """The settings that flipped the short period between 0.289 s and its 0.220 s alias."""
    f = vehicle_floquet(model, paper_trim, verify=True, continuation_steps=steps, refine=False, confirm=False)
    for label in ("phugoid", "short period"):
        assert f.mode(label).period_s == pytest.approx(paper_modes.mode(label).period_s, rel=1e-9), (label, steps)
        assert f.mode(label).branch_ambiguous is False


@pytest.mark.parametrize("mesh", [Mesh(96, 6), Mesh(48, 6, "radau"), Mesh(64, 5)])
def test_mode_periods_do_not_depend_on_the_mesh(model, paper_trim, paper_modes, mesh):
    r = TrimProblem(model, mesh=mesh).solve([0.0], p=paper_trim.p, altitude=10.5, guess=paper_trim)
    f = oo.floquet(model, r)
    for label in ("phugoid", "short period"):
        assert f.mode(label).period_s == pytest.approx(paper_modes.mode(label).period_s, rel=1e-6), label
        assert abs(f.mode(label).multiplier - paper_modes.mode(label).multiplier) < 1e-7


def test_the_fast_path_gives_the_verified_answer(model, paper_trim, paper_modes):
    fast = oo.floquet(model, paper_trim)
    assert fast.success and {c.name for c in fast.record.checks} == {"liouville"}
    assert np.abs(fast.multipliers - paper_modes.multipliers).max() < 1e-12
    assert [m.period_s for m in fast.modes] == [m.period_s for m in paper_modes.modes]


def test_jacobian_at_nodes_matches_finite_differences(model, paper_trim):
    r = paper_trim
    system = model.periodic_system()
    node = 7
    A = jacobian_at_nodes(system, r.t, r.X, r.orbit.p, np.array([node]))[0]
    x = r.X[:, node]
    flow = system.flow
    fd = np.zeros((6, 6))
    for j in range(6):
        h = 1e-6 * max(1, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        fd[:, j] = (np.array(flow(r.t[node], xp, r.orbit.p)[0]) - np.array(flow(r.t[node], xm, r.orbit.p)[0])).ravel() / (2 * h)
    assert np.abs(fd - A).max() < 1e-5 * max(1, np.abs(A).max())


def test_floquet_refuses_an_unverified_trim(model, paper_trim):
    import dataclasses

    from ornithopter_ocp.core.record import Check

    bad_record = dataclasses.replace(paper_trim.record, checks=paper_trim.record.checks + (
        Check(name="periodicity", value=13.0, tolerance=1e-8, description="injected"),))
    bad = dataclasses.replace(paper_trim, record=bad_record)
    assert not bad.success
    with pytest.raises(ValueError, match="verified"):
        oo.floquet(model, bad)


def test_floquet_result_round_trips_through_json(paper_modes):
    d = paper_modes.to_json()
    for m in d["modes"]:
        assert {"branch_energy_share", "branch_ambiguous", "candidate_periods_s", "period_s"} <= set(m)
    for m, md in zip(paper_modes.modes, d["modes"]):
        back = Mode.from_json(md)
        assert back.period_s == m.period_s and back.multiplier == m.multiplier and back.label == m.label


def test_the_whole_floquet_result_round_trips_through_json(paper_trim, paper_modes):
    from ornithopter_ocp.core.io import to_jsonable
    from ornithopter_ocp.periodic.floquet import FloquetResult

    d = to_jsonable(paper_modes.to_json())
    back = FloquetResult.from_json(d, orbit=paper_trim)
    assert back.success and back.record == paper_modes.record
    assert np.array_equal(back.multipliers, paper_modes.multipliers)
    assert np.array_equal(back.monodromy, paper_modes.monodromy)
    assert [m.period_s for m in back.modes] == [m.period_s for m in paper_modes.modes]
    assert back.max_abs_multiplier == paper_modes.max_abs_multiplier
    reloaded = FloquetResult.from_json(d)  # the trim from the JSON itself
    assert reloaded.orbit is not None and reloaded.orbit.tail_pitch == paper_trim.tail_pitch
