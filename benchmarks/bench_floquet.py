"""Time the Floquet analysis of the paper trim: ``oo.floquet(model, trim)`` and the collocation monodromy,
against a finite-differenced ``solve_ivp`` monodromy in the same run, with the multipliers checked against a
tight CVODES sensitivity monodromy.

Trim: the paper trim of the shipped scenario (``ornithopter_ocp.study.stages_trim.paper_trim(model, scenario,
search_others=False)``; free tail pitch, level flight, ``Mesh(48, 6)``). The multipliers compared are the
eigenvalues of the periodic-state block of the monodromy Phi = dx(T)/dx(0), matched nearest to the reference.

Timed (the trim itself not included):

* ``floquet`` -- the default ``oo.floquet(model, trim)`` (fast path: condensation, modes and labels, the
  Liouville check); its first call in the process is shown apart;
* ``collocation`` -- the default path's monodromy: ``ornithopter_ocp.modes.variational_jacobians`` (df/dx
  from the vehicle's compiled Jacobian ``model.compiled_jacobian()``, mapped on threads, at the collocation
  points of the trim's mesh with every interval halved, the states from the trim's collocation polynomial)
  + ``monodromy_collocation`` (condensation, no integration); the condensation alone is shown too;
* for comparison, the same on the trim's own mesh, with df/dx from the compiled Jacobian and from an SX
  Jacobian Function (the earlier default);
* ``variational (verify check)`` -- the ``method_agreement`` check of ``floquet(..., verify=True)``: CVODES
  (Adams, rtol = atol = 1e-12) on the orbit and its variational equations with the compiled Jacobian
  (``ornithopter_ocp.analysis.mode_checks.compiled_monodromy``, built once per model);
* ``sensitivity (earlier check)`` -- ``monodromy_sensitivity`` (CVODES forward sensitivities of an SX flow,
  rtol = atol = 1e-12: the check ``verify=True`` ran before; a third of the rounds, like the baseline);
* ``floquet verify`` -- ``oo.floquet(model, trim, verify=True)`` (every cross-check: the integrated monodromy,
  the refined mesh, the branch continuation, the flown perturbations): its first call in the process, right after the
  trim (the refined problem, the continuation problem and the integrator built), repeated calls on the same trim, and a
  call on another trim of the same definition (a climbing trim, 0.3 m/s) that builds nothing;
* baseline ``fd_dop853`` -- central differences (step 1e-6 max(1, |x0_i|)) of one period of
  ``scipy.integrate.solve_ivp(method="DOP853", rtol=1e-10, atol=1e-12)`` on the numpy wrapper of
  ``model.rhs`` from the trim's x0 (12 integrations).

Reference multipliers: ``monodromy_sensitivity`` at rtol = atol = :data:`REF_TOL` from the trim's x0 (its
own floor, against rtol = atol = 1e-12, is printed); the multipliers of the refined trim ``Mesh(96, 6)``
are printed beside as a second opinion.

Targets (MET / MISSED): ``floquet`` under :data:`FLOQUET_TARGET` s; collocation monodromy under
:data:`COLLOC_TARGET` s with multiplier error below :data:`MULT_ACCURACY`; ``floquet(verify=True)`` under
:data:`VERIFY_TARGET` s, first call and repeated. Ratios are baseline / method.

Run as ``python benchmarks/bench_floquet.py [--repeats 15]``; writes ``benchmarks/results/bench_floquet.json``.
"""

from __future__ import annotations

import argparse
import sys
import time

import casadi as ca
import numpy as np
from _common import header, stats, target_line, timed, write_results
from scipy.integrate import solve_ivp

import ornithopter_ocp as oo
from ornithopter_ocp.analysis.mode_checks import compiled_monodromy, variational_jacobians
from ornithopter_ocp.analysis.scenario import load_scenario
from ornithopter_ocp.periodic.collocation import Mesh
from ornithopter_ocp.periodic.floquet import jacobian_at_nodes
from ornithopter_ocp.periodic.monodromy import monodromy_collocation, monodromy_sensitivity
from ornithopter_ocp.study.stages_trim import paper_trim

REF_TOL = 1e-13
SENS_TOL = 1e-12
FD_RTOL, FD_ATOL, FD_STEP = 1e-10, 1e-12, 1e-6
FLOQUET_TARGET = 0.050
COLLOC_TARGET = 0.010
MULT_ACCURACY = 1e-9
VERIFY_TARGET = 2.0
VERIFY_REPEATS = 3


def match_error(ref: np.ndarray, mu: np.ndarray) -> float:
    """max |mu - mu_ref| with mu matched greedily nearest to each reference multiplier."""
    rest = list(mu)
    err = 0.0
    for v in ref:
        j = int(np.argmin([abs(v - w) for w in rest]))
        err = max(err, abs(v - rest.pop(j)))
    return float(err)


def jacobian_function(system) -> ca.Function:
    """df/dx of the periodic system (the Function ``floquet`` builds on each call)."""
    t, x, p = ca.MX.sym("t"), ca.MX.sym("x", system.nx), ca.MX.sym("p", len(system.description.params))
    xdot, _ = system.evaluate(t, x, p)
    return ca.Function("flow_jac_x", [t, x, p], [ca.jacobian(xdot, x)], ["t", "x", "p"], ["A"])


def flight_ode(model) -> ca.Function:
    """``f(t, x, [p, tail_pitch])`` in SX from ``model.rhs`` (independent of the collocation system)."""
    npar = len(model.param_names)
    t, x, th = ca.SX.sym("t"), ca.SX.sym("x", model.nx), ca.SX.sym("th", npar + 1)
    return ca.Function("flight_ode", [t, x, th], [model.rhs(t, x, th[npar:], th[:npar])])


def other_trims_errors(model) -> dict:
    """oo.floquet's multiplier error against CVODES (rtol 1e-13) on more orbits: level-free trims of the
    reference vehicle at other speeds and a trim of ``problems/big_ornithopter.toml``."""
    from pathlib import Path

    big = Path(__file__).resolve().parents[1] / "problems" / "big_ornithopter.toml"
    cases = [("reference vehicle", model, v) for v in (7.0, 9.0, 10.0, 12.0)]
    cases.append(("big_ornithopter.toml", oo.build_model(oo.load_vehicle(big)), 7.7))
    errs = {}
    print("oo.floquet multiplier error on other trims (tail pitch free, given mean airspeed, climb free):")
    for label, m, v in cases:
        name = f"{label} {v:g} m/s"
        r = oo.trim(m, targets={"mean_airspeed": v}, search_others=False)
        per = m.description.indices("states", m.description.periodic_states)
        theta = np.concatenate([r.p, [r.tail_pitch]])
        ref, _ = monodromy_sensitivity(flight_ode(m), r.x0, theta, 0.0, r.period_s, rtol=REF_TOL, atol=REF_TOL)
        mu = np.linalg.eigvals(oo.floquet(m, r).monodromy[np.ix_(per, per)])
        errs[name] = match_error(np.linalg.eigvals(ref[np.ix_(per, per)]), mu)
        print(f"  {name:<40} |mu - mu_ref| = {errs[name]:.2e}")
    return errs


def verify_timings(model, tr, mesh) -> dict:
    """``oo.floquet(model, trim, verify=True)``: the first call, repeated calls and a call on another trim of the
    same definition (climbing at 0.3 m/s, warm from the paper trim), with each call's internal timings."""
    first, t_first = timed(lambda: oo.floquet(model, tr, verify=True))
    runs = [timed(lambda: oo.floquet(model, tr, verify=True)) for _ in range(VERIFY_REPEATS)]
    climb = oo.TrimProblem(model, mesh=mesh).solve([0.3], p=tr.p, altitude=float(model.altitude_of(tr.x0)), guess=tr)
    other, t_other = timed(lambda: oo.floquet(model, climb, verify=True))
    rep = stats([dt for _, dt in runs])
    print(f"oo.floquet(verify=True): first call {t_first:.2f} s, repeated median {rep['median_s']:.2f} s (best "
          f"{rep['best_s']:.2f}), another trim (climb 0.3 m/s) {t_other:.2f} s; all checks passed: "
          f"{first.success and all(r.success for r, _ in runs) and other.success}")
    for label, r in (("first", first), ("repeated", runs[-1][0]), ("another trim", other)):
        print(f"  {label:<13} " + ", ".join(f"{k} {v:.3f} s" for k, v in r.timings.items()))
    print(f"  method_agreement max |Phi_colloc - Phi_CVODES| {first.method_agreement:.2e}, multipliers "
          f"{first.multiplier_agreement:.2e}; {first.record.check('method_agreement').description}")
    return {"first_s": t_first, "repeated": rep, "another_trim_s": t_other, "success": bool(first.success),
            "method_agreement": first.method_agreement, "multiplier_agreement": first.multiplier_agreement,
            "check": first.record.check("method_agreement").description,
            "timings_first_s": dict(first.timings), "timings_repeated_s": dict(runs[-1][0].timings),
            "timings_another_trim_s": dict(other.timings)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15, help="timing rounds (the baseline: a third of them)")
    args = ap.parse_args(argv)
    repeats = max(1, args.repeats)
    t_script = time.perf_counter()
    mach = header("bench_floquet")
    scenario = load_scenario()
    model = oo.build_model(scenario.vehicle())
    tr, t_trim = timed(lambda: paper_trim(model, scenario, search_others=False))
    d = model.description
    per = d.indices("states", d.periodic_states)
    mesh, T = tr.mesh, tr.period_s
    system = model.periodic_system()
    idx = mesh.collocation_index()
    print(f"paper trim ({t_trim:.2f} s): {mesh.intervals} x {mesh.degree} {mesh.scheme}, T = {T:g} s, tail pitch "
          f"{np.degrees(tr.tail_pitch):.4f} deg, periodicity residual {tr.periodicity_residual:.1e}")

    # first: nothing of the verification built yet in this process (the refined trim below would build its problem)
    verify = verify_timings(model, tr, mesh)

    def mults(phi):
        return np.linalg.eigvals(np.asarray(phi)[np.ix_(per, per)])

    # --- reference ------------------------------------------------------------------------------------
    ode = flight_ode(model)
    theta = np.concatenate([tr.p, [tr.tail_pitch]])
    phi_ref, _ = monodromy_sensitivity(ode, tr.x0, theta, 0.0, T, rtol=REF_TOL, atol=REF_TOL)
    mu_ref = mults(phi_ref)
    phi_12, _ = monodromy_sensitivity(ode, tr.x0, theta, 0.0, T, rtol=SENS_TOL, atol=SENS_TOL)
    floor = match_error(mu_ref, mults(phi_12))
    fine = oo.TrimProblem(model, mesh=Mesh(mesh.intervals * 2, mesh.degree, mesh.scheme)).solve(
        [0.0], p=tr.p, altitude=float(model.altitude_of(tr.x0)), guess=tr)
    jac = jacobian_function(system)
    A_f = jacobian_at_nodes(system, fine.t, fine.X, fine.orbit.p, fine.mesh.collocation_index(), jac)
    mu_fine = mults(monodromy_collocation(A_f, fine.mesh.intervals, fine.mesh.degree, fine.mesh.scheme, fine.period_s))
    print(f"reference: CVODES sensitivities rtol=atol={REF_TOL:g} from the trim's x0; multipliers "
          + ", ".join(f"{complex(m):.10f}" for m in sorted(mu_ref, key=abs)))
    print(f"  its floor |mu(1e-12) - mu(1e-13)| = {floor:.1e}; refined trim {fine.mesh.intervals} x "
          f"{fine.mesh.degree}: |mu - mu_ref| = {match_error(mu_ref, mu_fine):.1e}")

    # --- the timed calls -------------------------------------------------------------------------------
    def colloc():
        vm, A = variational_jacobians(model, tr)
        return monodromy_collocation(A[vm.collocation_index()], vm.intervals, vm.degree, vm.scheme, T)

    vmesh, A0 = variational_jacobians(model, tr)
    A0 = A0[vmesh.collocation_index()]

    def condense_only():
        return monodromy_collocation(A0, vmesh.intervals, vmesh.degree, vmesh.scheme, T)

    def colloc_trim_mesh_sx():
        A = jacobian_at_nodes(system, tr.t, tr.X, tr.orbit.p, idx, jac)
        return monodromy_collocation(A, mesh.intervals, mesh.degree, mesh.scheme, T)

    jmap = model.compiled_jacobian().function.map(idx.size)  # flow_jac_xu(t, x, u, p) -> xdot, A, B per point
    u_trim = np.atleast_1d(tr.u).astype(float)

    def colloc_compiled_jac():
        A = np.asarray(jmap(tr.t[idx][None, :], tr.X[:, idx], u_trim, tr.p)[1], float)
        A = A.reshape(model.nx, idx.size, model.nx).transpose(1, 0, 2)
        return monodromy_collocation(A, mesh.intervals, mesh.degree, mesh.scheme, T)

    def sensitivity():
        return monodromy_sensitivity(flight_ode(model), tr.x0, theta, 0.0, T, rtol=SENS_TOL, atol=SENS_TOL)[0]

    def fd_baseline():
        f, delta, p = model.rhs, tr.tail_pitch, tr.p
        fun = lambda t, x: np.array(f(t, x, delta, p)).ravel()  # noqa: E731  (the user-level wrapper)
        x0 = np.asarray(tr.x0, float)
        phi = np.zeros((model.nx, model.nx))
        for i in range(model.nx):
            h = FD_STEP * max(1.0, abs(x0[i]))
            e = np.zeros(model.nx)
            e[i] = h
            xp = solve_ivp(fun, (0.0, T), x0 + e, method="DOP853", rtol=FD_RTOL, atol=FD_ATOL).y[:, -1]
            xm = solve_ivp(fun, (0.0, T), x0 - e, method="DOP853", rtol=FD_RTOL, atol=FD_ATOL).y[:, -1]
            phi[:, i] = (xp - xm) / (2 * h)
        return phi

    fq_first, t_fq_first = timed(lambda: oo.floquet(model, tr))

    def variational():
        return compiled_monodromy(model)(tr.x0, theta, T)[0]

    methods = {"floquet": lambda: oo.floquet(model, tr), "collocation": colloc, "condensation only": condense_only,
               "collocation, trim's mesh, compiled Jacobian": colloc_compiled_jac,
               "collocation, trim's mesh, SX Jacobian": colloc_trim_mesh_sx,
               "variational (verify check)": variational, "sensitivity (earlier check)": sensitivity,
               "fd_dop853 (baseline)": fd_baseline}
    for fn in methods.values():  # warm-up
        fn()
    times = {k: [] for k in methods}
    out = {}
    n_base = max(1, repeats // 3)
    for rnd in range(repeats):
        for k, fn in methods.items():
            if (k.startswith("fd_") or k.startswith("sensitivity")) and rnd >= n_base:
                continue
            out[k], dt = timed(fn)
            times[k].append(dt)
    st = {k: stats(v) for k, v in times.items()}
    med = {k: v["median_s"] for k, v in st.items()}
    phis = {k: (v.monodromy if k == "floquet" else v) for k, v in out.items()}
    errs = {k: match_error(mu_ref, mults(phi)) for k, phi in phis.items()}
    fd = med["fd_dop853 (baseline)"]
    print(f"variational mesh {vmesh.intervals} x {vmesh.degree} {vmesh.scheme} (the trim's, intervals halved)")
    others = other_trims_errors(model)
    print(f"\ntiming: median of the interleaved rounds (best, runs); first oo.floquet call {t_fq_first * 1e3:.1f} ms")
    print(f"  {'method':<50} {'median ms':>10} {'best ms':>8} {'runs':>4} {'|mu - mu_ref|':>13} {'baseline/this':>13}")
    for k in methods:
        print(f"  {k:<50} {1e3 * med[k]:10.2f} {1e3 * st[k]['best_s']:8.2f} {st[k]['runs']:4d} {errs[k]:13.2e} "
              f"{fd / med[k]:12.1f}x")
    fq = out["floquet"]
    print(f"  floquet internal timings: " + ", ".join(f"{k} {1e3 * v:.1f} ms" for k, v in fq.timings.items())
          + f"; modes: " + ", ".join(f"{m.label} {m.period_s:.3f} s |mu| {abs(m.multiplier):.4f}" for m in fq.modes))
    print("targets:")
    targets = [
        target_line("oo.floquet(model, trim) (default, fast path)", 1e3 * med["floquet"], 1e3 * FLOQUET_TARGET, " ms"),
        target_line("collocation monodromy (Jacobian at nodes + condensation)", 1e3 * med["collocation"],
                    1e3 * COLLOC_TARGET, " ms"),
        target_line("collocation multiplier error vs CVODES 1e-13", errs["collocation"], MULT_ACCURACY, "",
                    fmt=".2e"),
        target_line("oo.floquet multiplier error vs CVODES 1e-13", errs["floquet"], MULT_ACCURACY, "", fmt=".2e"),
        target_line("oo.floquet multiplier error, worst of the other trims", max(others.values()), MULT_ACCURACY, "",
                    fmt=".2e"),
        target_line("oo.floquet(model, trim, verify=True), first call", verify["first_s"], VERIFY_TARGET, " s"),
        target_line("oo.floquet(model, trim, verify=True), repeated (median)", verify["repeated"]["median_s"],
                    VERIFY_TARGET, " s"),
        target_line("verify check: integrated vs collocation multipliers", verify["multiplier_agreement"],
                    MULT_ACCURACY, "", fmt=".2e"),
    ]
    total = time.perf_counter() - t_script
    print(f"total script time {total:.1f} s")
    write_results("bench_floquet", {
        "benchmark": "bench_floquet", "machine": mach, "mesh": str(mesh), "period_s": T,
        "reference": {"method": f"CVODES sensitivities rtol=atol={REF_TOL:g}", "multipliers": mu_ref,
                      "floor_vs_1e-12": floor, "refined_trim_error": match_error(mu_ref, mu_fine)},
        "first_floquet_call_s": t_fq_first, "times": st, "multiplier_errors": errs,
        "ratios_baseline_over": {k: fd / med[k] for k in methods}, "floquet_timings_s": dict(fq.timings),
        "other_trims_errors": others, "verify": verify, "targets": targets, "total_time_s": total})
    return 0


if __name__ == "__main__":
    sys.exit(main())
