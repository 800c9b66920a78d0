"""Time the altitude-change planner and check its targets on this machine.

Start: the paper trim (the scenario ``problems/paper.toml``: tail pitch 9.6 deg, level at 8 m/s, 10.5 m).
Planner: :class:`ornithopter_ocp.planner.Planner` with its default settings (8 intervals of degree 4 per
wingbeat on the adapted mesh, piecewise-linear tail pitch per beat, exact Hessian, IPOPT + MUMPS), one
NLP built per horizon and solved from the linearised (LQ) guess. Every plan is re-flown by CVODES.

Printed, with MET / NOT MET:

* the 20 s / 160-wingbeat climb to 14.7 m: solve time (IPOPT wall, excluding the NLP build, the LQ guess
  and the re-flight, which are printed beside) under 10 s and under 40 iterations;
* convergence for horizons 10, 20, 30, 40 s and targets 8 m (descent), 12, 14.7, 17 m;
* cost linear in wingbeats: the 40 s solve of the 14.7 m target within 2.5 x the 20 s solve;
* the tail-pitch total variation in the final second under 3 deg and the re-flight within 1 cm of the
  target, for every converged plan;
* the baseline in the same run: the Gauss-Newton Hessian (the previous formulation's choice) on the
  20 s problem, its iterations and time, as a ratio.

Run: ``python benchmarks/bench_levelup.py [--horizons 10 20 30 40] [--targets 8 12 14.7 17] [--no-baseline]``
(about 5 minutes).
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import casadi as ca

from ornithopter_ocp import build_model, trim
from ornithopter_ocp.planner import PlanError, Planner, PlannerSettings
from ornithopter_ocp.solver import IPOPT_DEFAULTS
from ornithopter_ocp.study.scenario import load_scenario

SOLVE_TARGET_S = 10.0
ITER_TARGET = 40
LINEAR_RATIO = 2.5
TV_TARGET_DEG = 3.0
ALT_TARGET_M = 0.01


def paper_trim(model, scen):
    """The scenario's paper trim (free tail pitch, level flight)."""
    t = scen.trim
    return trim(model, tail_pitch=t.tail_pitch, altitude=t.altitude_m, guess_speed=t.airspeed_mps,
                guess_alpha=t.alpha, search_others=False)


def run(model, tr, horizon: float, target: float, settings=PlannerSettings(), ipopt=None):
    """One plan: (result or None, status, build s, guess+solve wall s)."""
    beats = int(round(horizon / tr.period_s))
    t0 = time.perf_counter()
    planner = Planner(model, tr, beats, settings, progress=None, ipopt_options=ipopt)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    try:
        r = planner.solve(target)
        status = "converged"
    except PlanError as exc:
        r, status = exc.result, f"NOT converged ({exc.status})"
    return r, status, build, time.perf_counter() - t0, planner


def gauss_newton_baseline(model, tr, horizon: float, target: float):
    """The same problem with the Gauss-Newton Hessian (the objective's only)."""
    beats = int(round(horizon / tr.period_s))
    planner = Planner(model, tr, beats, PlannerSettings(), progress=None, ipopt_options={"max_iter": 300})
    nlp = planner.nlp
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", planner.lbg.size)
    H = ca.Function("hess_gn", [nlp.z, nlp.par, lam_f, lam_g], [ca.triu(lam_f * ca.hessian(nlp.f_scaled, nlp.z)[0])],
                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    ipopt = dict(IPOPT_DEFAULTS, mumps_pivot_order=7, tol=1e-6, constr_viol_tol=1e-8, acceptable_tol=1e-4,
                 max_iter=300)
    planner.solver = ca.nlpsol("planner_gn", "ipopt", {"x": nlp.z, "p": nlp.par, "f": nlp.f_scaled,
                                                       "g": planner.g_fun(nlp.z, nlp.par)},
                               {"ipopt": ipopt, "print_time": False, "error_on_fail": False, "hess_lag": H})
    try:
        r = planner.solve(target)
        return r, "converged"
    except PlanError as exc:
        return exc.result, f"NOT converged ({exc.status})"


def main(argv=None) -> int:
    """Run the benchmark; print the table and the targets."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizons", type=float, nargs="+", default=[10.0, 20.0, 30.0, 40.0])
    ap.add_argument("--targets", type=float, nargs="+", default=[8.0, 12.0, 14.7, 17.0])
    ap.add_argument("--no-baseline", action="store_true")
    args = ap.parse_args(argv)
    scen = load_scenario()
    model = build_model(scen.vehicle())
    tr = paper_trim(model, scen)
    print(f"paper trim: tail pitch {math.degrees(tr.tail_pitch):.3f} deg, {tr.means['airspeed']:.3f} m/s, "
          f"period {tr.period_s:g} s; planner {PlannerSettings()}")
    print(f"{'horizon s':>9} {'target m':>8} {'beats':>5} {'build s':>7} {'solve s':>7} {'iter':>4} {'wall s':>6} "
          f"{'alt err mm':>10} {'TV deg':>6} {'orbit':>8}  status")
    rows = {}
    for H in args.horizons:
        for tgt in args.targets:
            r, status, build, wall, _ = run(model, tr, H, tgt)
            v = r.verification if r is not None else {}
            rows[(H, tgt)] = (r, status)
            print(f"{H:9.1f} {tgt:8.2f} {int(round(H / tr.period_s)):5d} {build:7.2f} {r.record.solve_time_s:7.2f} "
                  f"{r.record.iterations:4d} {wall:6.2f} {1e3 * v.get('final_altitude_error_m', float('nan')):10.2f} "
                  f"{v.get('tail_pitch_total_variation_final_second_deg', float('nan')):6.2f} "
                  f"{v.get('terminal_periodicity_residual', float('nan')):8.1e}  {status}", flush=True)
    ok = all(r is not None and r.success for r, _ in rows.values())
    print(f"target: converges for every horizon and target: {'MET' if ok else 'NOT MET'}")
    main_key = (20.0, 14.7)
    if main_key in rows:
        r = rows[main_key][0]
        met = r.success and r.record.solve_time_s < SOLVE_TARGET_S and r.record.iterations < ITER_TARGET
        print(f"target: 20 s / 160 wingbeats to 14.7 m in under {SOLVE_TARGET_S:g} s and {ITER_TARGET} iterations: "
              f"{'MET' if met else 'NOT MET'} ({r.record.solve_time_s:.2f} s, {r.record.iterations} iterations)")
        if (40.0, 14.7) in rows:
            r40 = rows[(40.0, 14.7)][0]
            ratio = r40.record.solve_time_s / r.record.solve_time_s
            print(f"target: 40 s solve at most {LINEAR_RATIO:g} x the 20 s solve: "
                  f"{'MET' if ratio <= LINEAR_RATIO else 'NOT MET'} (ratio {ratio:.2f}; "
                  f"{r40.record.solve_time_s:.2f} s against {r.record.solve_time_s:.2f} s)")
        if not args.no_baseline:
            gn, st = gauss_newton_baseline(model, tr, 20.0, 14.7)
            print(f"baseline (Gauss-Newton Hessian, same NLP): {gn.record.iterations} iterations, "
                  f"{gn.record.solve_time_s:.2f} s, {st}; exact Hessian is {gn.record.solve_time_s / r.record.solve_time_s:.1f} x "
                  "faster")
    conv = [r for r, _ in rows.values() if r is not None and r.success]
    tv = max((r.verification["tail_pitch_total_variation_final_second_deg"] for r in conv), default=float("nan"))
    err = max((abs(r.verification["final_altitude_error_m"]) for r in conv), default=float("nan"))
    print(f"target: tail-pitch total variation in the final second under {TV_TARGET_DEG:g} deg: "
          f"{'MET' if tv < TV_TARGET_DEG else 'NOT MET'} (largest {tv:.2f} deg)")
    print(f"target: CVODES re-flight within {100 * ALT_TARGET_M:g} cm of the target: "
          f"{'MET' if err < ALT_TARGET_M else 'NOT MET'} (largest {1e3 * err:.2f} mm)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
