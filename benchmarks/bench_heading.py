"""Heading changes (6 DOF, servos): plan time for 30 and 90 deg, against the same SQP without its BFGS update
(Gauss-Newton: the objective's Hessian only), and the tracking flights.

Measured in one run on this machine:

* ``plan_heading_change`` from the straight paper trim with servos (default duration, 48 RK4 steps per beat),
  warm compile cache, each repeated: wall time (SQP and CVODES re-flight), SQP iterations, the re-flight's heading
  and altitude errors;
* the baseline: the same problems by the SQP with the objective's Hessian only, at most 60 iterations;
* the wingbeat-rate TV-LQR tracking of the 90 deg plan on a vehicle 10 % heavier and one with the mass centre 5 mm
  aft: final error against the open-loop schedule's.

Run as ``python benchmarks/bench_heading.py [--repeat 3]`` (about 3 min on 2 cores).
"""

from __future__ import annotations

import argparse
import math
import sys

from _common import header, stats, target_line, timed, write_results

import ornithopter_ocp as oo
from ornithopter_ocp.analysis.scenario import load_scenario
from ornithopter_ocp.control.heading import HeadingSettings, default_beats, plan_heading_change
from ornithopter_ocp.control.heading.problem import HeadingProblem
from ornithopter_ocp.control.heading.sqp import sqp
from ornithopter_ocp.control.heading.track import heading_tracking_law, track_heading_plan
from ornithopter_ocp.control.stabilize.track import scaled_mass
from ornithopter_ocp.study.context import StudyContext
from ornithopter_ocp.study.stages_lateral import servo_trim
from ornithopter_ocp.vehicle.actuated import with_servos


def _plans(plant, trim, deg: float, repeat: int) -> dict:
    times, res = [], None
    for _ in range(repeat):
        res, dt = timed(lambda: plan_heading_change(plant, trim, math.radians(deg), progress=None))
        assert res.success, res.message
        times.append(dt)
    v = res.verification
    print(f"  {deg:g} deg: median {stats(times)['median_s']:.1f} s, {res.record.iterations} SQP iterations, "
          f"{res.beats} beats; re-flight heading error {v['heading_error_deg']:.3f} deg, altitude error "
          f"{v['altitude_error_m'] * 1e3:.2f} mm")
    return {"plan": res, **stats(times), "iterations": res.record.iterations, "beats": res.beats,
            "heading_error_deg": v["heading_error_deg"], "altitude_error_m": v["altitude_error_m"],
            "max_bank_deg": math.degrees(v["max_bank_rad"])}


def _gauss_newton(plant, trim, deg: float) -> dict:
    s = HeadingSettings()
    prob = HeadingProblem(plant, trim, math.radians(deg), default_beats(math.radians(deg), trim.period_s, s), s)
    out, dt = timed(lambda: sqp(prob.guess(), prob.objective, prob.constraints, prob.hessian, tol=s.tol,
                                step_tol=s.step_tol, max_iter=s.max_iter, step_scale=prob.knot_mask(), bfgs=False))
    print(f"  baseline (Gauss-Newton SQP), {deg:g} deg: {out.status} after {out.iterations} iterations, {dt:.1f} s, "
          f"worst defect {out.constraint_violation:.2e}")
    return {"status": out.status, "iterations": out.iterations, "wall_s": dt,
            "constraint_violation": out.constraint_violation}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    m = header("bench_heading")
    ctx = StudyContext(load_scenario(), "/tmp", progress=False, dof=6)
    plant, trim = servo_trim(ctx)
    plan_heading_change(plant, trim, math.radians(10.0), progress=None)  # compiled Functions loaded
    out = {"machine": m}
    for deg in (30.0, 90.0):
        out[f"plan_{deg:g}"] = _plans(plant, trim, deg, args.repeat)
    out["gauss_newton_30"] = _gauss_newton(plant, trim, 30.0)
    out["gauss_newton_90"] = _gauss_newton(plant, trim, 90.0)
    plan90 = out["plan_90"].pop("plan")
    out["plan_30"].pop("plan")
    heavy = with_servos(oo.build_model(scaled_mass(plant.vehicle, 1.1), dof=6))
    law, t_law = timed(lambda: heading_tracking_law(plant, trim, plan90))
    tr, t_track = timed(lambda: track_heading_plan(plan90, trim, [("mass +10 %", 1.1, 0.0, heavy),
                                                                  ("mass centre +5 mm", 1.0, 0.005, plant)], law=law))
    out["tracking_90"] = {"law_s": t_law, "flights_s": t_track, "worst_improvement": tr.worst_improvement,
                          "cases": [{k: c[k] for k in ("name", "improvement")} | {
                              "open_final_error": c["open_loop"]["final_error"],
                              "closed_final_error": c["closed_loop"]["final_error"]} for c in tr.cases]}
    print(f"  tracking the 90 deg plan: law {t_law:.2f} s, four CVODES flights {t_track:.1f} s, worst improvement "
          f"{tr.worst_improvement:.1f}x")
    for deg in (30, 90):
        gn = out[f"gauss_newton_{deg}"]
        out[f"ratio_gauss_newton_over_bfgs_{deg}"] = {
            "iterations": gn["iterations"] / out[f"plan_{deg}"]["iterations"], "baseline_converged":
            gn["status"] == "converged"}
        print(f"  {deg} deg: Gauss-Newton / BFGS iterations {gn['iterations'] / out[f'plan_{deg}']['iterations']:.1f}x "
              f"(baseline {gn['status']})")
    out["targets"] = [
        target_line("90 deg heading-change plan (median, with its re-flight)", out["plan_90"]["median_s"], 30.0, " s"),
        target_line("tracking: worst final-error improvement over the open loop (90 deg)", tr.worst_improvement, 5.0,
                    "x", rel=">="),
    ]
    write_results("bench_heading", out)
    return 0 if all(t["met"] for t in out["targets"]) else 1


if __name__ == "__main__":
    sys.exit(main())
