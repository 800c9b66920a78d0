"""The stabilisation stage: the periodic LQR of the paper trim, its closed loop, a gust, the tracked level-up.

The stage takes the paper trim and the optimal level-up plan from the earlier stages (computed in this run
or reloaded from their verified files); only when they are absent (``reproduce --only stabilize`` in a
fresh folder, or ``ornithopter-ocp stabilize``) does it solve them itself.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from ..control.planner.planner import PlanError, plan_altitude_change
from ..control.stabilize.law import Gust
from ..control.stabilize.lqr import StabilizationError
from ..control.stabilize.stabilization import stabilize
from ..core.io import read_json
from ..plotting.control import plot_stabilize_gain, plot_stabilize_gust, plot_stabilize_multipliers
from ..vehicle.servo import servo_of
from ..vehicle.tail_schedule import TailSchedule
from .context import Stage, StageResult, StudyContext
from .servo_trims import with_servo_trim
from .stages_trim import paper_trim

__all__ = ["STABILIZE", "stabilize_stage", "report_lines"]

FILES = ("stabilize.json", "stabilize_gain.png", "stabilize_multipliers.png", "stabilize_gust.png")


def _paper_trim(ctx: StudyContext):
    """The trim given to the context (``--trim FILE``), else the paper trim of the trim stage (this run, or its
    files), else solved here."""
    if ctx.start_trim is not None:
        return ctx.start_trim
    trims = ctx.values.get("trim")
    if trims is None and "trim" in ctx.loaders and (ctx.out / "trim_paper.json").exists():
        try:
            trims = ctx.value("trim")
        except (KeyError, ValueError, OSError) as exc:  # an older file format: solve again
            ctx.say(f"  stabilize: cannot reload the paper trim ({exc!r}); solving it")
            trims = None
    if trims is not None and trims["paper"].success:
        return trims["paper"]

    return paper_trim(ctx.model, ctx.scenario, search_others=False)


def _plan(ctx: StudyContext, trim):
    """(schedule, target altitude, source) of the optimal level-up from the same trim, or (None, None, why)."""
    lv = ctx.scenario.levelup
    value = ctx.values.get("levelup")
    if value is None and "levelup" in ctx.loaders and (ctx.out / "levelup.json").exists():
        value = ctx.value("levelup")
    if isinstance(value, dict):
        op = value.get("optimal")
        if hasattr(op, "schedule") and op.success and abs(op.trim_tail_pitch - trim.tail_pitch) < 1e-9:
            return op.schedule(), op.target_altitude, "levelup stage"
        if isinstance(op, dict) and op.get("success") and "tail_pitch_schedule" in op and \
                abs(op.get("trim_tail_pitch_rad", math.nan) - trim.tail_pitch) < 1e-8:  # the file's 8 digits
            s = op["tail_pitch_schedule"]
            return (TailSchedule.linear(np.asarray(s["t_s"], float), np.asarray(s["tail_pitch_rad"], float)),
                    float(op["target_altitude_m"]), "levelup.json")
    try:
        op = plan_altitude_change(*with_servo_trim(ctx, ctx.model, trim), target_altitude=lv.target_altitude_m,
                                  duration=lv.duration_s, progress=ctx.stream if ctx.progress else None)
    except PlanError as exc:
        return None, None, f"no verified level-up plan: {exc}"
    return op.schedule(), op.target_altitude, "planned here"


def _summary(res, source: str, trim_words: str = "the paper trim") -> str:
    d = res.to_json(histories=False)
    chk = {c["name"]: c["value"] for c in d["record"]["checks"]}
    lines = [f"stabilize: periodic LQR on {trim_words} ({'verified' if res.success else 'CHECKS FAILED: '}"
             f"{'' if res.success else res.record.describe()}); largest |multiplier| per wingbeat open loop "
             f"{d['max_abs_open_loop_multiplier']:.4f}, closed loop {d['max_abs_closed_loop_multiplier']:.4f} "
             f"(simulated decay {res.floquet.simulated_decay_per_beat:.4f})",
             f"  Riccati methods: max |P_colloc - P_sampled| / max|P| {chk['method_agreement']:.1e}, closed-loop "
             f"multipliers differ by {chk['multiplier_agreement']:.1e}; CVODES re-integration "
             f"{chk['riccati_reintegration']:.1e}",
             f"  gust {res.gust.amplitude:g} m/s, {res.gust.duration:g} s: tail within "
             f"{math.degrees(d['gust']['max_tail_deviation_rad']):.2f} deg of trim; pitch range "
             f"{math.degrees(d['gust']['open_loop_pitch_range_rad']):.2f} -> "
             f"{math.degrees(d['gust']['closed_loop_pitch_range_rad']):.2f} deg (open -> closed loop)"]
    if res.tracking is not None:
        lines.append(f"  tracking ({source}): worst |open-loop| / |closed-loop| final-altitude error under model "
                     f"error {res.tracking.worst_ratio:.1f}")
        for r in res.tracking.rows():
            lines.append(f"    {r['name']:<22} open {r['open_loop_final_altitude_error_m']:+.3f} m, closed "
                         f"{r['closed_loop_final_altitude_error_m']:+.4f} m")
    else:
        lines.append(f"  tracking not run: {source}")
    lines.append("  targets: " + ", ".join(f"{k} {v['value']:.3g} ({'met' if v['met'] else 'MISSED'})"
                                          for k, v in res.targets.items()))
    return "\n".join(lines)


def _servo_rates(ctx: StudyContext, res) -> dict:
    """The largest rate the law asks of the tail servo in the closed-loop gust flight, ``|command - deflection| /
    tau``, against its rate limit (the servo is in the model: it never moves faster than the limit itself)."""
    fl = res.gust_closed
    servo = servo_of(ctx.vehicle, "tail_pitch")
    if fl is None:
        return {"servo_rate_limit_rad_s": servo.rate_limit}
    pos = np.asarray(fl.x, float)[:, list(fl.state_names).index("tail_pitch_servo")]
    rate = float(np.abs(np.asarray(fl.tail_pitch, float) - pos).max() / servo.time_constant)
    return {"max_commanded_tail_rate_rad_s": rate, "servo_rate_limit_rad_s": servo.rate_limit,
            "within_servo_rate_limit": bool(rate <= servo.rate_limit)}


def stabilize_stage(ctx: StudyContext, *, weights=None) -> StageResult:
    """Run :func:`~ornithopter_ocp.control.stabilize.stabilization.stabilize` on the paper trim (or ``ctx.start_trim``);
    write ``stabilize.json`` (with ``trim_case`` and ``trim_file``, the trim it started from) and the figures
    ``stabilize_gain.png``, ``stabilize_multipliers.png``, ``stabilize_gust.png``.

    Parameters
    ----------
    ctx : StudyContext
        Its scenario's ``[stabilize]`` gives the gust and the model errors; ``ctx.start_trim`` the trim, if set.
    weights : LqrWeights, optional
        Bryson weights of the periodic law (default: :class:`~ornithopter_ocp.periodic.riccati.LqrWeights`).
    """
    s = ctx.scenario.stabilize
    paper = _paper_trim(ctx)
    case, words = ctx.start_trim_words(paper)
    schedule, target, source = _plan(ctx, paper)
    plant, trim = with_servo_trim(ctx, ctx.model, paper)  # the laws command the tail servo
    gust = Gust(s.gust_amplitude_mps, s.gust_duration_s, s.gust_start_s)
    bar = tqdm(total=4 if schedule is not None else 3, desc="stabilize", unit="step", disable=not ctx.progress,
               file=sys.stderr)
    try:
        res = stabilize(plant, trim, weights=weights, gust=gust, schedule=schedule, target_altitude=target,
                        mass_error=s.mass_error, mass_centre_error=s.mass_centre_error_m,
                        progress=lambda name: (bar.set_postfix_str(name), bar.update(1)))
    except StabilizationError as exc:
        res = exc.result
    finally:
        bar.close()
    data = res.to_json()
    data["tracking_source"] = source
    data["trim_case"] = case
    data["trim_file"] = ctx.start_trim_file if ctx.start_trim is not None else None
    data.update(_servo_rates(ctx, res))
    ctx.write_json("stabilize.json", data)
    ctx.save_figure(plot_stabilize_gain(data), "stabilize_gain.png")
    ctx.save_figure(plot_stabilize_multipliers(data), "stabilize_multipliers.png")
    ctx.save_figure(plot_stabilize_gust(data), "stabilize_gust.png")
    ok = res.success and schedule is not None
    summary = f"stabilize -> {ctx.out}\n" + _summary(res, source, words) + (
        f"\n  largest tail rate the law commands in the gust {data['max_commanded_tail_rate_rad_s']:.2f} rad/s, the "
        f"tail servo's limit {data['servo_rate_limit_rad_s']:.2f} rad/s"
        f"{'' if data['within_servo_rate_limit'] else ' (BEYOND it)'}")
    return StageResult("stabilize", summary, ctx.take_files(), data, res, 0 if ok else 2)


def report_lines(out) -> list[str]:
    """REPORT.md section: multipliers, Riccati agreement, gust and the tracking table."""
    p = Path(out) / "stabilize.json"
    if not p.exists():
        return []
    d = read_json(p)
    chk = {c["name"]: c for c in d["record"]["checks"]}
    w = d["weights"]
    dev = ", ".join(f"{k} {v:g}" for k, v in w["max_deviation"].items())
    g = d["gust"]
    tg = d.get("targets", {})

    def target(name, fmt):
        t = tg.get(name)
        return "-" if t is None else f"{fmt(t['target'])} ({'met' if t['met'] else 'missed'})"

    lines = ["## Closed-loop stabilisation (periodic LQR of the tail pitch)", "",
             f"Law `{d['gain']['law']}`, K(t) linear between the {len(d['gain']['t_s'])} interval boundaries of the "
             f"trim mesh (`stabilize_gain.png`); Bryson weights: largest deviations {dev} (SI), tail pitch "
             f"{w['max_tail_pitch_deg']:g} deg; saturation trim +/- {w['max_tail_pitch_deg']:g} deg. "
             f"Checks {'all passed' if d['success'] else 'FAILED'}.", "",
             "| quantity | value | target |", "|---|---|---|",
             f"| largest abs(mu) per wingbeat, open loop | {d['max_abs_open_loop_multiplier']:.4f} | |",
             f"| largest abs(mu) per wingbeat, closed loop (nonlinear, Floquet) | "
             f"{d['max_abs_closed_loop_multiplier']:.4f} | {target('max_abs_closed_loop_multiplier', lambda v: f'< {v:g}')} |",
             f"| decay per beat of the slowest mode in an RK4 flight | {d['closed_loop']['simulated_decay_per_beat']:.4f} | |",
             f"| Riccati: collocation vs sampled, max abs(dP)/max abs(P) | {chk['method_agreement']['value']:.1e} | "
             f"<= {chk['method_agreement']['tolerance']:g} |",
             f"| Riccati: collocation vs CVODES backward re-integration | {chk['riccati_reintegration']['value']:.1e} | "
             f"<= {chk['riccati_reintegration']['tolerance']:g} |",
             f"| gust {g['amplitude_mps']:g} m/s, {g['duration_s']:g} s: largest tail deviation from trim | "
             f"{math.degrees(g['max_tail_deviation_rad']):.2f} deg | "
             f"{target('gust_tail_deviation_rad', lambda v: f'<= {math.degrees(v):g} deg')} |",
             f"| gust: pitch range open / closed loop | {math.degrees(g['open_loop_pitch_range_rad']):.2f} / "
             f"{math.degrees(g['closed_loop_pitch_range_rad']):.2f} deg | |"]
    if "max_commanded_tail_rate_rad_s" in d:
        lines.append(f"| gust: largest tail rate commanded / the tail servo's limit | "
                     f"{d['max_commanded_tail_rate_rad_s']:.2f} / {d['servo_rate_limit_rad_s']:.2f} rad/s | "
                     f"{'within' if d['within_servo_rate_limit'] else 'BEYOND the limit'} |")
    lines.append("")
    tr = d.get("tracking")
    if tr:
        tw = tr.get("weights", {})
        tdev = ", ".join(f"{k} {v:g}" for k, v in tw.get("max_deviation", {}).items())
        lines += [f"Tracking the optimal level-up ({tr.get('duration_s', math.nan):g} s, target "
                  f"{tr['target_altitude_m']:g} m) with `{tr['law']['law']}` (time-varying LQR with the integral of "
                  f"the altitude error; Bryson deviations {tdev} (SI), tail pitch {tw.get('max_tail_pitch_deg', 0):g} "
                  f"deg), re-flown by RK4 on perturbed vehicles; worst improvement {tr['worst_improvement']:.1f}x "
                  f"(target {target('tracking_improvement', lambda v: f'>= {v:g}x')}). The altitude weight is loose "
                  "on purpose: the law must let the airspeed change that a heavier or lighter vehicle needs, and it "
                  "acts over several phugoid periods (a plan of a few seconds leaves it no time):", "",
                  "| case | final-altitude error, open loop [m] | closed loop [m] | ratio | largest tail deviation "
                  "[deg] |", "|---|---|---|---|---|"]
        for r in tr["table"]:
            lines.append(f"| {r['name']} | {r['open_loop_final_altitude_error_m']:+.3g} | "
                         f"{r['closed_loop_final_altitude_error_m']:+.3g} | {r['improvement']:.1f} | "
                         f"{math.degrees(r['closed_loop_max_tail_deviation_rad']):.2f} |")
        lines.append("")
    return lines


def _load(ctx: StudyContext):
    return read_json(ctx.out / "stabilize.json")


STABILIZE = Stage("stabilize", ("trim", "levelup", "stabilize"), FILES, stabilize_stage, _load,
                  needs=("trim", "levelup"))
