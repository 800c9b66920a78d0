"""The predictive controller against the time-varying LQR tracker, in one run on this machine.

Both track the same plan (the scenario's level-up from the paper trim: 20 s, 10.5 -> 14.7 m, planned on the model
with its tail servo) on the same cases (nominal, total mass +/- 10 %, body mass centre +/- 5 mm, a 1 m/s 1-cosine
gust at 1 s), each with the nominal model: the LQR flown by RK4 with the law at every stage (64 steps per wingbeat),
the predictive controller's commands held over each of its updates and the plant flown by CVODES (rtol 1e-10).

Printed, with MET / MISSED (the issue's targets):

* the predictive controller's update time (linearisation of the horizon, the QP, the shift): median < 0.125 s
  (one wingbeat), 95th percentile < 0.25 s; with the LQR's (a table lookup per update) beside it;
* per case, the final altitude error no worse than the LQR's (to the plan's own re-flight accuracy, 1 mm);
* the largest tail rate commanded, ``|u - s| / tau``, within the servo's rate limit;
* on every case, the predictive controller without its disturbance estimate (``disturbance_window=None``: the
  tracking LQR's cost on the nominal model alone, the controller before it was offset-free);
* on the two hardest cases (mass +10 %, mass centre +5 mm), the variants: three SQP steps per update (what the
  extra iterations buy), and the Jacobians taken at each iterate instead of along the plan (the full Gauss-Newton
  real-time iteration).

Run: ``python benchmarks/bench_mpc.py [--duration 20] [--target 14.7]`` (about 15 min on 2 cores at load 5-7); writes
``benchmarks/results/bench_mpc.json``. While iterating, ``--cases NAME ...`` flies only those cases (and the
variants only on the hard ones among them) and writes ``bench_mpc_cases.json`` instead.
"""

from __future__ import annotations

import argparse
import math
import sys

from _common import header, target_line, timed, write_results

import ornithopter_ocp as oo
from ornithopter_ocp.control.predictive import MpcSettings, predictive_setup, track_controller
from ornithopter_ocp.control.stabilize.law import Gust
from ornithopter_ocp.control.stabilize.track import default_cases
from ornithopter_ocp.analysis.scenario import load_scenario
from ornithopter_ocp.study.stages_trim import paper_trim


def _table(name: str, res) -> list[dict]:
    st = res.solve_time_s
    print(f"{name}: update median {st['median'] * 1e3:.2f} ms, p95 {st['p95'] * 1e3:.2f} ms, max {st['max'] * 1e3:.2f} "
          f"ms over {res.solve_times.size} updates; QP failures {res.qp_failures}; {res.record.describe()}")
    for r in res.rows():
        print(f"  {r['case']:<22} final {r['final_altitude_error_m']:+.4f} m, largest deviation "
              f"{r['max_altitude_deviation_m']:.4f} m, largest tail rate asked {r['max_tail_rate_rad_s']:.2f} rad/s")
    return res.rows()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=20.0, help="plan length [s]")
    ap.add_argument("--target", type=float, default=14.7, help="final altitude [m]")
    names = [c.name for c in default_cases(0.10, 0.005, Gust(1.0, 0.5, 1.0))]
    ap.add_argument("--cases", nargs="+", choices=names, default=None, metavar="NAME",
                    help="fly only these cases (their names as printed, quoted: "
                    f"{', '.join(n.replace('%', '%%') for n in names)}); the results go to bench_mpc_cases.json")
    args = ap.parse_args()
    m = header("bench_mpc")
    scen = load_scenario()
    model = oo.build_model(scen.vehicle())
    trim = paper_trim(model, scen, search_others=False)
    setup, t_setup = timed(lambda: predictive_setup(model, trim, target_altitude=args.target, duration=args.duration))
    print(f"setup (servo trim, plan, periodic LQR, Riccati along the plan): {t_setup:.1f} s; {setup.settings}")
    cases = default_cases(0.10, 0.005, Gust(1.0, 0.5, 1.0))
    hard = (cases[1], cases[3])
    if args.cases is not None:
        cases = tuple(c for c in cases if c.name in args.cases)
        hard = tuple(c for c in hard if c.name in args.cases)
    lqr, t_lqr = timed(lambda: track_controller(setup, "lqr", cases=cases))
    mpc, t_mpc = timed(lambda: track_controller(setup, "mpc", cases=cases))
    rows_l, rows_m = _table("time-varying LQR", lqr), _table("predictive (RTI)", mpc)
    print(f"wall: LQR flights {t_lqr:.1f} s, predictive flights {t_mpc:.1f} s")
    variants = {}
    for key, label, s, on in (
            ("mpc_without_disturbance_estimate", "without the disturbance estimate", MpcSettings(disturbance_window=None),
             cases),
            ("mpc_3_sqp_steps", "3 SQP steps per update", MpcSettings(iterations=3), hard),
            ("mpc_jacobians_at_iterate", "Jacobians at the iterate", MpcSettings(jacobians="iterate"), hard)):
        if not on:
            continue
        vs = predictive_setup(model, trim, target_altitude=args.target, duration=args.duration,
                              schedule=setup.schedule, settings=s)
        variants[key] = track_controller(vs, "mpc", cases=on)
        _table(f"predictive ({label})", variants[key])
    st = mpc.solve_time_s
    targets = [target_line("predictive update time, median", st["median"], 0.125, " s"),
               target_line("predictive update time, 95th percentile", st["p95"], 0.25, " s")]
    for a, b in zip(rows_m, rows_l):
        targets.append(target_line(f"|final error| mpc - lqr + 1 mm, {a['case']}",
                                   abs(a["final_altitude_error_m"]) - abs(b["final_altitude_error_m"]) - 1e-3, 0.0,
                                   " m", rel="<="))
    targets.append(target_line("largest commanded tail rate / servo limit", max(r["max_tail_rate_rad_s"] for r in rows_m)
                               / mpc.rate_limit, 1.0, "", rel="<="))
    write_results("bench_mpc" if args.cases is None else "bench_mpc_cases", {"machine": m, "duration_s": setup.duration, "target_altitude_m": args.target,
                                "setup_s": t_setup, "settings": setup.settings.to_json(),
                                "lqr": {**lqr.to_json(), "wall_s": t_lqr}, "mpc": {**mpc.to_json(), "wall_s": t_mpc},
                                **{k: v.to_json() for k, v in variants.items()}, "targets": targets,
                                "rows": {"lqr": rows_l, "mpc": rows_m, **{k: v.rows() for k, v in variants.items()}}})
    return 0 if all(t["met"] for t in targets) else 1


if __name__ == "__main__":
    sys.exit(main())
