"""The heading-change stage: a planned 90 deg turn from straight trim to straight trim on the new heading, re-flown
by CVODES, and tracked by the wingbeat-rate TV-LQR on vehicles with the scenario's model errors."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..control.heading import plan_heading_change
from ..control.heading.track import heading_tracking_law, track_heading_plan
from ..control.stabilize.track import scaled_mass
from ..core.io import read_json
from ..plotting import plot_heading_change
from ..vehicle.actuated import with_servos
from ..vehicle.dynamics import build_model
from .context import Stage, StageResult, StudyContext
from .stages_lateral import servo_trim

__all__ = ["HEADING", "DEFAULT_HEADING_CHANGE_DEG", "heading_stage", "missed_targets", "report_lines"]

#: the heading change of the study [deg]
DEFAULT_HEADING_CHANGE_DEG = 90.0


def missed_targets(tracking: dict) -> list[str]:
    """The study's targets that a heading change's tracking missed, each named with its measured value and its target
    (empty: every target met).

    Parameters
    ----------
    tracking : dict
        The tracking's JSON (:meth:`HeadingTracking.to_json`, ``heading_change.json``'s ``tracking``).
    """
    out = []
    for c in tracking["record"]["checks"]:
        if c["passed"]:
            continue
        value, tol = c["value"], c["tolerance"]
        if c["name"] == "improvement":  # the check is on its inverse, closed / open
            target = tracking.get("info", {}).get("min_improvement", 1.0 / tol)
            out.append(f"tracking improvement (open- over closed-loop final error of the worst perturbed case) "
                       f"{tracking['worst_improvement']:.3g}x, target at least {target:g}x")
        elif c["name"] == "servo_rate":
            out.append("largest servo rate the closed loops ask "
                       + ("not measured" if value is None else f"{value:.3g} times the servo's rate limit")
                       + f", target at most {tol:g} times")
        else:
            out.append(f"{c['name']} {'not measured' if value is None else f'{value:.3g}'}, target at most {tol:.3g}")
    return out


def heading_stage(ctx: StudyContext, *, heading_change_deg: float = DEFAULT_HEADING_CHANGE_DEG,
                  duration: float | None = None, track: bool = True, name: str = "heading_change") -> StageResult:
    """Plan, verify and (optionally) track a heading change (``<name>.json``, ``<name>.png``).

    Parameters
    ----------
    ctx : StudyContext
    heading_change_deg : float
        [deg], right turn +.
    duration : float, optional
        [s] (default: the planner's, from the change).
    track : bool
        Also fly the TV-LQR tracking against the open loop with the scenario's mass and mass-centre errors.
    name : str
        Base name of the files.
    """
    plant, trim = servo_trim(ctx)
    plan = plan_heading_change(plant, trim, math.radians(heading_change_deg), duration=duration,
                               progress=sys.stderr if ctx.progress else None, raise_on_failure=False)
    data = plan.to_json()
    ok = plan.success
    v = plan.verification
    lines = [f"heading change {heading_change_deg:+g} deg -> {ctx.out}: {plan.record.describe()}"]
    if plan.success:
        lines.append(f"  {plan.beats} wingbeats ({plan.duration:g} s), {plan.record.iterations} SQP iterations, "
                     f"{plan.record.solve_time_s:.1f} s; re-flown: turned {v['heading_change_deg']:.3f} deg, altitude "
                     f"error {v['altitude_error_m'] * 1e3:.1f} mm, largest bank {math.degrees(v['max_bank_rad']):.1f} "
                     f"deg, largest altitude excursion {v['max_altitude_deviation_m']:.3f} m")
    if track and plan.success:
        s = ctx.scenario.stabilize
        e, dc = s.mass_error, s.mass_centre_error_m
        models = [("nominal", 1.0, 0.0, plant)]
        if e > 0:
            for f in (1.0 + e, 1.0 - e):
                models.append((f"mass {'+' if f > 1 else '-'}{abs(f - 1) * 100:g} %", f, 0.0,
                               with_servos(build_model(scaled_mass(ctx.vehicle, f), dof=6))))
        if dc > 0:
            models += [(f"mass centre {'+' if sh > 0 else '-'}{abs(sh) * 1e3:g} mm", 1.0, sh, plant)
                       for sh in (dc, -dc)]
        tracking = track_heading_plan(plan, trim, models, law=heading_tracking_law(plant, trim, plan))
        data["tracking"] = tracking.to_json()
        ok = ok and tracking.success
        missed = missed_targets(data["tracking"])
        if missed:  # the exit code 2 explained on the first line: the plan passed, the study's target did not
            lines[0] = (f"heading change {heading_change_deg:+g} deg -> {ctx.out}: the plan converged and its checks "
                        f"passed ({'; '.join(c.summary() for c in plan.record.checks)}), but the study's target was "
                        f"MISSED: {'; '.join(missed)}")
        lines.append(f"  tracked (wingbeat-rate TV-LQR, {tracking.info['hold_s']:g} s straight after): worst final-error "
                     f"improvement over the open loop {tracking.worst_improvement:.1f}x")
        for c in tracking.cases:
            o, cl = c["open_loop"], c["closed_loop"]
            lines.append(f"    {c['name']}: heading error {o['heading_error_deg']:+.2f} -> {cl['heading_error_deg']:+.2f} "
                         f"deg, altitude error {o['altitude_error_m']:+.3f} -> {cl['altitude_error_m']:+.3f} m "
                         f"(open -> closed)")
    if plan.flight:  # a plan that did not converge has no re-flight to draw
        ctx.save_figure(plot_heading_change(data), f"{name}.png")
    ctx.write_json(f"{name}.json", data)  # last: a complete JSON means the figure is there too
    return StageResult("heading", "\n".join(lines), ctx.take_files(), data, plan, 0 if ok else 2)


#: the heading change of a quick run (the test suite's) [deg]
QUICK_HEADING_CHANGE_DEG = 30.0


def _run(ctx: StudyContext) -> StageResult:
    return heading_stage(ctx, heading_change_deg=QUICK_HEADING_CHANGE_DEG if ctx.scenario.quick
                         else DEFAULT_HEADING_CHANGE_DEG)


def report_lines(out) -> list[str]:
    """REPORT.md section: the heading change, its re-flight and its tracking."""
    p = Path(out) / "heading_change.json"
    if not p.exists():
        return []
    d = read_json(p)
    v, r = d["verification"], d["record"]
    if not d.get("success") or not v:
        return ["## Six degrees of freedom: a heading change", "",
                f"The {d['heading_change_deg']:g} deg heading change is NOT verified: {d['message']}", ""]
    lines = ["## Six degrees of freedom: a heading change", "",
             f"A {d['heading_change_deg']:g} deg heading change from the straight paper trim to the same trim on the "
             f"new heading at the same altitude, with the servos in the model ({d['beats']} wingbeats, "
             f"{d['duration_s']:g} s; the flapping frequency fixed), planned by multiple shooting over wingbeats "
             f"({r['iterations']} SQP iterations; timed in `benchmarks/bench_heading.py`) and re-flown by CVODES: "
             f"turned "
             f"{v['heading_change_deg']:.3f} deg, final altitude error {v['altitude_error_m'] * 1e3:.1f} mm, largest "
             f"bank {math.degrees(v['max_bank_rad']):.1f} deg, largest altitude excursion "
             f"{v['max_altitude_deviation_m']:.3f} m (`heading_change.png`).", ""]
    t = d.get("tracking")
    if t:
        lines += [f"Tracked by a wingbeat-rate time-varying LQR (then the same law holding the new heading for "
                  f"{t['info']['hold_s']:g} s) against the open-loop schedule on vehicles the plan was not made for:",
                  "", "| case | final error, open / closed | heading error, open / closed [deg] | altitude error, "
                  "open / closed [m] | at the manoeuvre's end, open / closed |", "|---|---|---|---|---|"]
        for c in t["cases"]:
            o, cl = c["open_loop"], c["closed_loop"]
            lines.append(f"| {c['name']} | {o['final_error']:.3g} / {cl['final_error']:.3g} | "
                         f"{o['heading_error_deg']:.3g} / {cl['heading_error_deg']:.3g} | {o['altitude_error_m']:.3g} / "
                         f"{cl['altitude_error_m']:.3g} | {o['manoeuvre_end_error']:.3g} / "
                         f"{cl['manoeuvre_end_error']:.3g} |")
        lines += ["", "Errors are Bryson-weighted norms of the deviation from the plan's final state (errors of a flight to "
                      "3 significant digits). The frequency is "
                      "not a command, so a heavier vehicle regains its height slowly: the law holds the heading, the "
                      "altitude only partly.", ""]
    return lines


HEADING = Stage("heading", ("trim", "stabilize"), ("heading_change.json", "heading_change.png"), _run, None)
