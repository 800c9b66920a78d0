"""Time the altitude-change planner and check its targets on this machine.

Start: the paper trim of the shipped scenario (``ornithopter_ocp.study.stages_trim.paper_trim``: tail pitch
free, level at 8 m/s, 10.5 m). Planner: ``ornithopter_ocp.planner.Planner(model, trim, beats,
PlannerSettings(), progress=None).solve(target)`` with its default settings (adapted per-beat mesh,
piecewise-linear tail pitch per beat, exact Hessian, IPOPT + MUMPS), one NLP built per horizon and solved
from the linearised (LQ) guess; every plan is re-flown by CVODES (rtol 1e-10) inside ``solve``.

Printed, with MET / MISSED:

* the 20 s / 160-wingbeat climb to 14.7 m: solve time (IPOPT wall, excluding the NLP build, the LQ guess
  and the re-flight, which are printed beside) under 10 s and under 40 IPOPT iterations;
* the grid: horizons 10, 20, 30, 40 s x targets 8 m (descent), 12, 14.7, 17 m, converged or not, with the
  planner's advice (``PlanError.advice``) for the ones that fail -- a target may be physically out of reach
  in a horizon: the tail range limits the steady climb rate, and the advice says by how much;
* cost linear in wingbeats: the 40 s solve of the 14.7 m target within 2.5 x the 20 s solve (also the
  per-iteration ratio, which removes the difference in iteration counts);
* the tail-pitch total variation in the final second under 3 deg and the CVODES re-flight within 1 cm of
  the target: for the 20 s / 14.7 m plan and the worst over every converged plan;
* the planner called in a loop: the 20 s planner solving 17, 12, 8 and 14.7 m in turn, each warm-started
  from the previous plan (iterations and time per target);
* the baseline in the same run: the Gauss-Newton Hessian (the objective's only, the earlier formulation's
  choice) on the 20 s / 14.7 m problem, its iterations and time, as a ratio (``--no-baseline`` skips it);
* the plan as a user calls it: ``oo.plan_altitude_change(model, trim, target_altitude=14.7, duration=20.0)``
  (and 40 s) with no planner kept for the trim, its wall time including the NLP build, the guess, IPOPT and
  the CVODES re-flight under 3 s (20 s) and 6 s (40 s), and its IPOPT solve time against the same bounds;
  a second call (the planner kept by ``cached_planner``) is printed beside;
* the first call of the README's Python block (trim, Floquet modes, a 5 s plan) in a fresh interpreter, its
  wall time under 8 s (``--no-readme`` skips it), with the times of its steps.

Run: ``python benchmarks/bench_levelup.py [--quick] [--horizons 10 20 30 40] [--targets 8 12 14.7 17]
[--no-baseline] [--no-readme]``; the full grid takes several minutes, ``--quick`` runs horizons 20 and 40 s to 14.7 m
and 8 m only. Writes ``benchmarks/results/bench_levelup.json`` (``bench_levelup_quick.json`` with
``--quick``).
"""

from __future__ import annotations

import argparse
import math
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
from _common import header, target_line, timed, write_results

import ornithopter_ocp as oo
from ornithopter_ocp.analysis.scenario import load_scenario
from ornithopter_ocp.control.planner.planner import PlanError, Planner, PlannerSettings
from ornithopter_ocp.core.solver import IPOPT_DEFAULTS
from ornithopter_ocp.study.stages_trim import paper_trim

SOLVE_TARGET_S = 10.0
ITER_TARGET = 40
LINEAR_RATIO = 2.5
TV_TARGET_DEG = 3.0
ALT_TARGET_M = 0.01
MAIN = (20.0, 14.7)
LONG = (40.0, 14.7)
#: plan_altitude_change wall time targets (build, guess, IPOPT and re-flight) [s] by horizon [s]
PLAN_WALL_TARGETS_S = {20.0: 3.0, 40.0: 6.0}
README_TARGET_S = 8.0
README = Path(__file__).resolve().parent.parent / "README.md"
#: the README's Python block with the time of each step printed (stderr) after the line that ends it
README_STEPS = (("import ornithopter_ocp", "import"), ("oo.build_model(", "model"), ("oo.trim(", "trim"),
                ("oo.floquet(", "floquet"), ("oo.plan_altitude_change(", "plan"))


def run(model, tr, horizon: float, target: float, settings=PlannerSettings(), ipopt=None) -> dict:
    """One plan: the result (or the failed one), status, advice and the times."""
    beats = int(round(horizon / tr.period_s))
    planner, build = timed(lambda: Planner(model, tr, beats, settings, progress=None, ipopt_options=ipopt))
    t0 = time.perf_counter()
    advice = ""
    try:
        r = planner.solve(target)
        status = "converged, verified"
    except PlanError as exc:
        r, advice = exc.result, exc.advice
        status = f"NOT converged ({exc.status})" if not exc.result.record.converged else \
            f"converged, NOT verified ({exc.result.record.describe()})"
    wall = time.perf_counter() - t0
    return {"result": r, "status": status, "advice": advice, "build_s": build, "wall_s": wall, "beats": beats,
            "horizon_s": horizon, "target_m": target, "planner": planner,
            "solve_times_s": [r.record.solve_time_s] if r is not None else []}


def resolve(row: dict, repeats: int) -> None:
    """Solve a converged row's problem again from the LQ guess (``warm=False``), ``repeats`` more times."""
    r = row["result"]
    if r is None or not r.success:
        return
    for _ in range(repeats):
        again = row["planner"].solve(row["target_m"], warm=False)
        row["solve_times_s"].append(again.record.solve_time_s)


def solve_median(row: dict) -> float:
    """Median IPOPT solve time of a row over its solves [s]."""
    return float(statistics.median(row["solve_times_s"]))


def gauss_newton_baseline(model, tr, horizon: float, target: float) -> dict:
    """The same NLP with the Gauss-Newton Hessian (the objective's only)."""
    beats = int(round(horizon / tr.period_s))
    planner = Planner(model, tr, beats, PlannerSettings(), progress=None, ipopt_options={"max_iter": 300})
    nlp = planner.nlp
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", planner.lbg.size)
    H = ca.Function("hess_gn", [nlp.z, nlp.par, lam_f, lam_g], [ca.triu(lam_f * ca.hessian(nlp.f_scaled, nlp.z)[0])],
                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    ipopt = dict(IPOPT_DEFAULTS, mumps_pivot_order=7, tol=1e-6, constr_viol_tol=1e-8, acceptable_tol=1e-4,
                 max_iter=300, mu_strategy="monotone", mu_init=1e-5)
    planner.solver = ca.nlpsol("planner_gn", "ipopt", {"x": nlp.z, "p": nlp.par, "f": nlp.f_scaled,
                                                       "g": planner.g_fun(nlp.z, nlp.par)},
                               {"ipopt": ipopt, "print_time": False, "error_on_fail": False, "hess_lag": H})
    try:
        r, status = planner.solve(target), "converged, verified"
    except PlanError as exc:
        r, status = exc.result, f"NOT converged ({exc.status})"
    return {"result": r, "status": status}


def warm_loop(planner, targets) -> list[dict]:
    """The planner called in a loop: each target solved from the previous plan (scaled to the new change)."""
    out = []
    print(f"warm-started loop on the {planner.duration:g} s planner:")
    for tgt in targets:
        try:
            r, ok = planner.solve(tgt), True
        except PlanError as exc:
            r, ok = exc.result, False
        v = r.verification
        print(f"  -> {tgt:5.2f} m: {'converged, verified' if ok else 'FAILED'}, {r.record.iterations} iterations, "
              f"{r.record.solve_time_s:.2f} s IPOPT, re-flight error "
              f"{1e3 * v.get('final_altitude_error_m', float('nan')):.2f} mm", flush=True)
        out.append({"target_m": tgt, "success": ok, "iterations": r.record.iterations,
                    "ipopt_solve_s": r.record.solve_time_s, "verification": dict(v)})
    return out


def user_plan(model, tr, horizon: float, target: float) -> dict:
    """``oo.plan_altitude_change`` as a user calls it, with no planner kept for the trim (its wall time includes the
    build), then once more (the kept planner)."""
    model.cache.pop("planners", None)
    out = {"horizon_s": horizon, "target_m": target}
    for name in ("first", "again"):
        t0 = time.perf_counter()
        try:
            r, ok = oo.plan_altitude_change(model, tr, target_altitude=target, duration=horizon, progress=None), True
        except PlanError as exc:
            r, ok = exc.result, False
        out[name] = {"wall_s": time.perf_counter() - t0, "success": ok, "ipopt_solve_s": r.record.solve_time_s,
                     "build_s": r.record.build_time_s, "iterations": r.record.iterations,
                     "final_altitude_m": r.verification.get("final_altitude_m")}
    f, a = out["first"], out["again"]
    print(f"  plan_altitude_change {horizon:g} s -> {target:g} m: {f['wall_s']:.2f} s wall (build {f['build_s']:.2f} s, "
          f"IPOPT {f['ipopt_solve_s']:.2f} s, {f['iterations']} it, {'verified' if f['success'] else 'FAILED'}); "
          f"again (planner kept) {a['wall_s']:.2f} s", flush=True)
    return out


def readme_first_call() -> dict:
    """The README's Python block in a fresh interpreter: wall time of the process and of each step [s]."""
    code = re.search(r"## Python\n+```python\n(.*?)```", README.read_text(), flags=re.S).group(1)
    lines, pending = ["import sys as _s, time as _t", "_t0 = _t.perf_counter()"], []
    for line in code.splitlines() + [""]:
        if line and not line.startswith(" "):  # a new statement: the steps of the one before are done
            lines += [f"print('step {name}', _t.perf_counter() - _t0, file=_s.stderr)" for name in pending]
            pending = [name for key, name in README_STEPS if key in line]
        lines.append(line)
    lines += [f"print('step {name}', _t.perf_counter() - _t0, file=_s.stderr)" for name in pending]
    env = dict(os.environ, MPLBACKEND="Agg")
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", "\n".join(lines)], capture_output=True, text=True, env=env,
                          check=False)
    wall = time.perf_counter() - t0
    marks = [ln.split() for ln in proc.stderr.splitlines() if ln.startswith("step ")]
    steps, prev = {}, 0.0
    for _, name, t in marks:
        steps[name] = float(t) - prev
        prev = float(t)
    print(f"README Python block, first call in a fresh interpreter: {wall:.2f} s wall ("
          + ", ".join(f"{k} {v:.2f} s" for k, v in steps.items()) + f"), exit code {proc.returncode}", flush=True)
    return {"wall_s": wall, "steps_s": steps, "returncode": proc.returncode, "stdout": proc.stdout}


def row_json(row: dict) -> dict:
    r = row["result"]
    v = dict(r.verification) if r is not None else {}
    return {"horizon_s": row["horizon_s"], "target_m": row["target_m"], "beats": row["beats"],
            "status": row["status"], "success": bool(r is not None and r.success), "advice": row["advice"],
            "build_s": row["build_s"], "guess_solve_verify_wall_s": row["wall_s"],
            "ipopt_solve_s": r.record.solve_time_s if r is not None else None,
            "ipopt_solve_times_s": row["solve_times_s"],
            "iterations": r.record.iterations if r is not None else None, "verification": v}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="horizons 20 and 40 s, targets 14.7 and 8 m")
    ap.add_argument("--horizons", type=float, nargs="+", default=None)
    ap.add_argument("--targets", type=float, nargs="+", default=None)
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--no-readme", action="store_true", help="skip the README block's first call")
    ap.add_argument("--repeats", type=int, default=2,
                    help="solves of the 20 s and 40 s / 14.7 m problems (from the LQ guess; median reported)")
    args = ap.parse_args(argv)
    horizons = args.horizons or ([20.0, 40.0] if args.quick else [10.0, 20.0, 30.0, 40.0])
    targets = args.targets or ([14.7, 8.0] if args.quick else [8.0, 12.0, 14.7, 17.0])
    t_script = time.perf_counter()
    mach = header("bench_levelup" + (" --quick" if args.quick else ""))
    readme = None if args.no_readme else readme_first_call()  # first: nothing else of this run competes with it
    scen = load_scenario()
    model = oo.build_model(scen.vehicle())
    tr = paper_trim(model, scen, search_others=False)
    h0 = float(model.altitude_of(tr.x0))
    print(f"paper trim: tail pitch {math.degrees(tr.tail_pitch):.3f} deg, {tr.means['airspeed']:.3f} m/s, "
          f"altitude {h0:g} m, period {tr.period_s:g} s; planner {PlannerSettings()}")
    print(f"{'horizon s':>9} {'target m':>8} {'beats':>5} {'build s':>7} {'solve s':>7} {'iter':>4} {'wall s':>6} "
          f"{'alt err mm':>10} {'TV deg':>6} {'orbit':>8}  status")
    rows: dict[tuple, dict] = {}
    for H in horizons:
        for tgt in targets:
            row = run(model, tr, H, tgt)
            if (H, tgt) not in (MAIN, LONG):
                row.pop("planner")  # only the 20 s and 40 s / 14.7 m problems are solved again
            rows[(H, tgt)] = row
            r = row["result"]
            v = r.verification if r is not None else {}
            print(f"{H:9.1f} {tgt:8.2f} {row['beats']:5d} {row['build_s']:7.2f} {r.record.solve_time_s:7.2f} "
                  f"{r.record.iterations:4d} {row['wall_s']:6.2f} "
                  f"{1e3 * v.get('final_altitude_error_m', float('nan')):10.2f} "
                  f"{v.get('tail_pitch_total_variation_final_second_deg', float('nan')):6.2f} "
                  f"{v.get('terminal_periodicity_residual', float('nan')):8.1e}  {row['status']}", flush=True)
            if row["advice"]:
                print(f"{'':>10}advice: {row['advice']}", flush=True)
    for key in (MAIN, LONG):
        if key in rows:
            resolve(rows[key], max(0, args.repeats - 1))
            ts = rows[key]["solve_times_s"]
            print(f"{key[0]:g} s / {key[1]:g} m: IPOPT solve times " + ", ".join(f"{t:.2f}" for t in ts)
                  + f" s (median {statistics.median(ts):.2f} s)", flush=True)
    loop = warm_loop(rows[MAIN]["planner"], [t for t in (17.0, 12.0, 8.0, 14.7) if t in targets]) \
        if MAIN in rows and rows[MAIN]["result"].success else []
    n_ok = sum(1 for row in rows.values() if row["result"] is not None and row["result"].success)
    print(f"\ngrid: {n_ok} of {len(rows)} plans converged and verified")
    results_targets = []
    print("targets:")
    nan = float("nan")
    main_row = rows.get(MAIN)
    baseline = None
    if main_row is not None:
        r = main_row["result"]
        ok = r.success
        t20 = solve_median(main_row) if ok else nan
        results_targets.append(target_line("20 s / 160 beats to 14.7 m: IPOPT solve time (median)"
                                           + ("" if ok else " (FAILED)"), t20, SOLVE_TARGET_S, " s"))
        results_targets.append(target_line("20 s / 160 beats to 14.7 m: IPOPT iterations",
                                           float(r.record.iterations) if ok else nan, ITER_TARGET, "", fmt=".0f"))
        v = r.verification
        results_targets.append(target_line("20 s / 14.7 m: tail-pitch total variation, final second",
                                           v.get("tail_pitch_total_variation_final_second_deg", nan), TV_TARGET_DEG,
                                           " deg"))
        results_targets.append(target_line("20 s / 14.7 m: |CVODES re-flight final altitude - target|",
                                           100 * abs(v.get("final_altitude_error_m", nan)), 100 * ALT_TARGET_M,
                                           " cm"))
        long_row = rows.get(LONG)
        if long_row is not None:
            r40 = long_row["result"]
            t40 = solve_median(long_row) if r40.success else nan
            ratio = t40 / t20
            per_it = (t40 / max(r40.record.iterations, 1)) / (t20 / max(r.record.iterations, 1))
            results_targets.append(target_line("cost linearity: 40 s solve / 20 s solve (14.7 m)", ratio,
                                               LINEAR_RATIO, "x", rel="<="))
            print(f"    (medians: 40 s {t40:.2f} s, {r40.record.iterations} it; 20 s {t20:.2f} s, "
                  f"{r.record.iterations} it; per-iteration ratio {per_it:.2f}x for 2x the wingbeats)")
        if not args.no_baseline:
            gn, t_gn = timed(lambda: gauss_newton_baseline(model, tr, *MAIN))
            g = gn["result"]
            ratio_gn = g.record.solve_time_s / t20
            bound = "" if g.record.converged else "at least "  # a baseline stopped by the cap is a lower bound
            print(f"  baseline (Gauss-Newton Hessian, same NLP, 20 s / 14.7 m): {g.record.iterations} iterations, "
                  f"{g.record.solve_time_s:.2f} s IPOPT, "
                  f"{'converged' if g.record.converged else 'NOT converged (' + g.record.status + ')'}; "
                  f"exact Hessian {bound}{ratio_gn:.1f}x faster")
            baseline = {"method": "Gauss-Newton Hessian", "status": gn["status"], "iterations": g.record.iterations,
                        "ipopt_solve_s": g.record.solve_time_s, "wall_s": t_gn, "ratio_over_exact": ratio_gn,
                        "ratio_is_lower_bound": not g.record.converged}
    user = [user_plan(model, tr, H, MAIN[1]) for H in PLAN_WALL_TARGETS_S if H in horizons]
    for u in user:
        bound = PLAN_WALL_TARGETS_S[u["horizon_s"]]
        f, fail = u["first"], "" if u["first"]["success"] else " (FAILED)"
        results_targets.append(target_line(f"{u['horizon_s']:g} s plan: plan_altitude_change wall{fail}",
                                           f["wall_s"] if f["success"] else nan, bound, " s"))
        results_targets.append(target_line(f"{u['horizon_s']:g} s plan: its IPOPT solve{fail}",
                                           f["ipopt_solve_s"] if f["success"] else nan, bound, " s"))
    if readme is not None:
        results_targets.append(target_line("README Python block, first call (fresh interpreter)"
                                           + ("" if readme["returncode"] == 0 else " (FAILED)"),
                                           readme["wall_s"] if readme["returncode"] == 0 else nan, README_TARGET_S,
                                           " s"))
    conv = [row["result"] for row in rows.values() if row["result"] is not None and row["result"].success]
    tv = max((c.verification["tail_pitch_total_variation_final_second_deg"] for c in conv), default=nan)
    err = max((abs(c.verification["final_altitude_error_m"]) for c in conv), default=nan)
    results_targets.append(target_line(f"worst tail-pitch TV, final second ({len(conv)} converged plans)", tv,
                                       TV_TARGET_DEG, " deg"))
    results_targets.append(target_line(f"worst re-flight altitude error ({len(conv)} converged plans)", 100 * err,
                                       100 * ALT_TARGET_M, " cm"))
    total = time.perf_counter() - t_script
    print(f"total benchmark time {total:.0f} s")
    write_results("bench_levelup_quick" if args.quick else "bench_levelup", {
        "benchmark": "bench_levelup", "quick": args.quick, "machine": mach, "start_altitude_m": h0,
        "settings": repr(PlannerSettings()), "grid": [row_json(row) for row in rows.values()],
        "converged": n_ok, "plans": len(rows), "baseline": baseline, "warm_loop": loop, "user_plans": user,
        "readme_first_call": readme, "targets": results_targets,
        "total_time_s": total})
    return 0


if __name__ == "__main__":
    sys.exit(main())
