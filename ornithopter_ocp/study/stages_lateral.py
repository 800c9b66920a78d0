"""The six-degree-of-freedom stages: the lateral Floquet modes of the paper trim, with every cross-check, and the
same vehicle without its fin (what the fin does to the lateral modes); the coordinated turns to the tightest one."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from ..analysis.modes import floquet
from ..analysis.turn import turn_branch
from ..control.stabilize.six_dof import stabilize_six_dof
from ..core.io import read_json
from ..plotting import plot_lateral_modes, plot_six_dof_gusts, plot_turn_branch
from ..vehicle.actuated import with_servos
from ..vehicle.dynamics import build_model
from .context import Stage, StageResult, StudyContext
from .servo_trims import with_servo_trim
from .stages_trim import paper_trim

__all__ = ["LATERAL", "TURNS", "STABILIZE_6DOF", "servo_trim", "report_lines", "turn_report_lines", "stabilize_report_lines",
           "stabilize_6dof_stage", "mode_rows", "CSV_COLUMNS"]

CSV_COLUMNS = ("case", "label", "plane", "abs_multiplier", "arg_multiplier_deg", "period_s", "damping_ratio",
               "time_to_half_s", "time_to_double_s", "branch_energy_share", "fd_difference",
               "averaged_over_flapping_re", "averaged_over_flapping_im", "floquet_over_flapping_re",
               "floquet_over_flapping_im", "simulated_decay_rate_per_s", "floquet_decay_rate_per_s")


def mode_rows(case: str, data: dict) -> list[tuple]:
    """Rows of :data:`CSV_COLUMNS` for one case's Floquet JSON.

    Parameters
    ----------
    case : str
        Its name in the table.
    data : dict
        The Floquet result's JSON (with the ``lateral`` cross-checks when verified).
    """
    cross = {m["label"]: m for m in data.get("lateral", {}).get("modes", [])}
    rows = []
    for m in data["modes"]:
        c = cross.get(m["label"], {})
        avg = c.get("averaged_over_flapping_frequency", [None, None])
        flo = c.get("exponent_over_flapping_frequency", [None, None])
        rows.append((case, m["label"], m["plane"], m["abs_multiplier"], math.degrees(m["arg_multiplier_rad"]),
                     m["period_s"], m["damping_ratio"], m["time_to_half_s"], m["time_to_double_s"],
                     m["branch_energy_share"], c.get("fd_difference"), avg[0], avg[1], flo[0], flo[1],
                     c.get("simulated_decay_rate_per_s"), c.get("floquet_decay_rate_per_s")))
    return rows


def _lateral(ctx: StudyContext) -> StageResult:
    model = ctx.model6
    trim = paper_trim(model, ctx.scenario, search_others=False)
    # a quick run (the test suite's) leaves out the two slowest checks: the integrated monodromy and the continuation
    quick = ctx.scenario.quick
    res = floquet(model, trim, verify=not quick, refine=True, confirm=True, lateral=True,
                  continuation_steps=ctx.scenario.modes.continuation_steps)
    data = res.to_json()
    data["case"] = "paper"
    # the same vehicle without a fin (the CasADi virtual machine: one short analysis, no compile)
    bare = build_model(replace(ctx.vehicle, fin=None), dof=6, backend="sx")
    bare_trim = paper_trim(bare, ctx.scenario, search_others=False)
    bare_res = floquet(bare, bare_trim)
    data["without_fin"] = {"success": bare_res.success, "trim_tail_pitch_rad": bare_trim.tail_pitch,
                           "mean_airspeed_mps": bare_trim.means["airspeed"],
                           "modes": [m.to_json() for m in bare_res.modes]}
    ctx.write_json("lateral_modes.json", data)
    rows = mode_rows("paper trim", data) + mode_rows("paper trim, no fin", data["without_fin"])
    ctx.write_csv("lateral_modes.csv", CSV_COLUMNS, rows)
    ctx.save_figure(plot_lateral_modes(res), "lateral_modes.png")
    lines = [f"lateral (paper trim, 6 DOF, {trim.means['airspeed']:.3f} m/s) -> {ctx.out}: {res.record.describe()}"]
    for m in res.modes:
        lines.append(f"  {m.label} ({m.plane}): |mu| {abs(m.multiplier):.6f}, period {m.period_s:.3f} s, damping "
                     f"ratio {m.damping_ratio:.3f}")
    return StageResult("lateral", "\n".join(lines), ctx.take_files(), data, res, 0 if res.success else 2)


def _fmt(v, unit: str = "", digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{digits}g}{unit}"


def report_lines(out) -> list[str]:
    """REPORT.md section: the lateral mode table, what is new and how it was verified."""
    p = Path(out) / "lateral_modes.json"
    if not p.exists():
        return turn_report_lines(out) + stabilize_report_lines(out)
    d = read_json(p)
    checks = {c["name"]: c for c in d["checks"]}
    lat = d.get("lateral", {})
    t = d["trim"]
    lines = ["## Six degrees of freedom: lateral modes", "",
             "The same vehicle file in six degrees of freedom (per-side strip wings, vertical fin with rudder, full "
             "time-varying inertia): the symmetric trim is the planar paper trim with the lateral states zero, and "
             "its Floquet modes split exactly into longitudinal and lateral sets. **This is new**: no published "
             "lateral Floquet mode set of a tailed flapping-wing vehicle in forward flight exists to compare with "
             "(published lateral results for flapping flight use cycle-averaged linear models), so the evidence is "
             "internal: independent methods agreeing.", "",
             f"Trim: {t['mean_airspeed_mps']:.3f} m/s, tail pitch {t['tail_pitch_deg']:.3f} deg, period "
             f"{t['period_s']:g} s.", "",
             "| mode | plane | abs(mu) per wingbeat | period [s] | damping ratio | half / double [s] | "
             "cycle-averaged model, lambda / (2 pi f) | Floquet, lambda / (2 pi f) |",
             "|---|---|---|---|---|---|---|---|"]
    cross = {m["label"]: m for m in lat.get("modes", [])}
    for m in d["modes"]:
        c = cross.get(m["label"], {})
        avg, flo = c.get("averaged_over_flapping_frequency"), c.get("exponent_over_flapping_frequency")
        hd = (f"half {_fmt(m['time_to_half_s'])}" if m["time_to_half_s"] else
              f"double {_fmt(m['time_to_double_s'])}" if m["time_to_double_s"] else "-")
        lines.append(f"| {m['label']} | {m['plane']} | {m['abs_multiplier']:.5g} | {_fmt(m['period_s'])} | "
                     f"{_fmt(m['damping_ratio'])} | {hd} | "
                     f"{'-' if not avg else f'{avg[0]:.4f} + {avg[1]:.4f}i'} | "
                     f"{'-' if not flo else f'{flo[0]:.4f} + {flo[1]:.4f}i'} |")
    lines += [""]
    verified = []
    for name, words in (("fd_monodromy", "lateral multipliers against a finite-difference monodromy of independent "
                                         "CVODES re-integrations"),
                        ("method_agreement", "collocation monodromy against CVODES on the variational equations"),
                        ("mesh_change", "multipliers on a twice finer mesh"),
                        ("growth", "growth of a nonlinear perturbed flight per period against abs(mu)"),
                        ("planar_agreement", "longitudinal multipliers against the planar model's")):
        if name in checks:
            c = checks[name]
            verified.append(f"{words}: {c['value']:.1e} (tolerance {c['tolerance']:g}, "
                            f"{'passed' if c['passed'] else 'FAILED'})")
    lines += ["How it was verified: " + "; ".join(verified) + ".", ""]
    wf = d.get("without_fin")
    if wf and wf.get("success"):
        by = {m["label"]: m for m in wf["modes"]}
        own = {m["label"]: m for m in d["modes"]}
        parts = [f"{k} abs(mu) {own[k]['abs_multiplier']:.4g} -> {by[k]['abs_multiplier']:.4g}"
                 + (f" (period {own[k]['period_s']:.3f} -> {by[k]['period_s']:.3f} s)" if own[k]["period_s"]
                    and by[k]["period_s"] else "")
                 for k in ("Dutch roll", "spiral", "roll subsidence") if k in by and k in own]
        lines += ["Without the fin (same trim, the fin removed): " + "; ".join(parts) + ". The fin damps and "
                  "stiffens the Dutch roll; the spiral diverges with or without it: with no wing dihedral (the mean "
                  "flapping angle is zero) the spiral's rate is set mainly by the wings' rolling moment due to yaw "
                  "rate against their roll damping, about (g/U) L_r/abs(L_p); the fin's own rolling moments in "
                  "sideslip and yaw (it stands above the hinge line) barely move it.", ""]
    return lines + turn_report_lines(out) + stabilize_report_lines(out)


def _load(ctx: StudyContext):
    return read_json(ctx.out / "lateral_modes.json")


LATERAL = Stage("lateral", ("trim", "modes"), ("lateral_modes.json", "lateral_modes.csv", "lateral_modes.png"),
                _lateral, _load)


def _turns(ctx: StudyContext) -> StageResult:
    """Coordinated level turns at the scenario's level airspeed, straight to the tightest, with their stability."""
    quick = ctx.scenario.quick
    speed = ctx.scenario.trim.level_airspeed_mps
    res = turn_branch(ctx.model6, speed=speed, step=math.radians(30.0 if quick else 10.0),
                      tol=math.radians(2.0 if quick else 0.5), altitude=ctx.scenario.trim.altitude_m)
    data = res.to_json()
    ctx.write_json("turns.json", data)
    ctx.save_figure(plot_turn_branch(res), "turns.png")
    t = res.tightest
    summary = (f"turns at {speed:g} m/s -> {ctx.out}: {len(res.points)} turns, the tightest "
               f"{math.degrees(t['rate_lo_rad_s']):.2f} deg/s ({t['reason']}{', ' + t['bound'] if t['bound'] else ''})")
    return StageResult("turns", summary, ctx.take_files(), data, res, 0 if res.success else 2)


def turn_report_lines(out) -> list[str]:
    """REPORT.md section: how tight the vehicle turns and where its turns are stable."""
    p = Path(out) / "turns.json"
    if not p.exists():
        return []
    d = read_json(p)
    t, pts = d["tightest"], d["points"]
    at = min(pts, key=lambda q: abs(q["turn_rate_rad_s"] - t["rate_lo_rad_s"]))
    stable = [q for q in pts if q["stable"]]
    why = {"bound": f"the {t['bound']} reaching its bound", "fold": "no trim beyond it (a fold)",
           "range": "the end of the range tried"}[t["reason"]]
    lines = ["## Turning flight", "",
             f"Coordinated level turns at {d['speed_mps']:g} m/s (relative periodic orbits of the 6-DOF model, each "
             "verified by re-integration; `turns.png`): the tightest is "
             f"{math.degrees(t['rate_lo_rad_s']):.1f} deg/s (bank {math.degrees(at['bank_rad']):.1f} deg, radius "
             f"{at['radius_m']:.2f} m, frequency {at['frequency_hz']:.2f} Hz), ended by {why}. "
             + (f"Stable from {math.degrees(min(q['turn_rate_rad_s'] for q in stable)):.0f} deg/s in the steps "
                "computed (the straight flight's spiral divergence fades as the turn tightens)." if stable else
                "No turn of the range is stable."), ""]
    return lines


TURNS = Stage("turns", ("trim",), ("turns.json", "turns.png"), _turns, None)


def servo_trim(ctx: StudyContext):
    """The 6-DOF model with servos and its paper trim (servo deflections at their commands), verified; the trim
    given to the context (``ctx.start_trim``, a 6-DOF trim) instead of the paper trim when there is one.

    Parameters
    ----------
    ctx : StudyContext
    """
    start = ctx.start_trim if ctx.start_trim is not None else paper_trim(ctx.model6, ctx.scenario, search_others=False)
    return with_servo_trim(ctx, ctx.model6, start)


def stabilize_6dof_stage(ctx: StudyContext) -> StageResult:
    """The 6-DOF stabilisation with servos on the paper trim, or ``ctx.start_trim`` (``stabilize_6dof.json``, with
    ``trim_case`` and ``trim_file``, the trim it started from; ``stabilize_6dof.png``)."""
    s = ctx.scenario.stabilize
    plant, trim = servo_trim(ctx)
    case, words = ctx.start_trim_words(trim)
    windy = with_servos(build_model(ctx.vehicle, dof=6, wind=True))
    res = stabilize_six_dof(plant, windy, trim, gust_amplitude=s.gust_amplitude_mps, gust_duration=s.gust_duration_s,
                            gust_start=s.gust_start_s)
    data = res.to_json()
    data["trim_case"] = case
    data["trim_file"] = ctx.start_trim_file if ctx.start_trim is not None else None
    ctx.write_json("stabilize_6dof.json", data)
    ctx.save_figure(plot_six_dof_gusts(data), "stabilize_6dof.png")
    lines = [f"stabilize (6 DOF, servos, on {words}) -> {ctx.out}: {res.record.describe()}",
             f"  largest |mu| per wingbeat: open loop {data['max_abs_open_loop_multiplier']:.4f}, closed loop "
             f"{data['max_abs_closed_loop_multiplier']:.4f} (target < {data['closed_loop_target']:g}); perturbed "
             f"flight decays {res.decay_per_period:.4f} per beat",
             f"  largest rate asked of a servo {res.max_commanded_rate:.2f} rad/s (limit {res.servo_rate_limit:.2f})"]
    for c in data["cases"]:
        o, cl = c["open_loop"]["max_deviation"], c["closed_loop"]["max_deviation"]
        lines.append(f"  {c['gust']} gust: altitude {o['altitude_m']:.3f} -> {cl['altitude_m']:.3f} m, bank "
                     f"{math.degrees(o['bank_rad']):.2f} -> {math.degrees(cl['bank_rad']):.2f} deg, sideslip "
                     f"{math.degrees(o['sideslip_rad']):.2f} -> {math.degrees(cl['sideslip_rad']):.2f} deg (open -> closed)")
    return StageResult("stabilize_6dof", "\n".join(lines), ctx.take_files(), data, res, 0 if res.success else 2)


def stabilize_report_lines(out) -> list[str]:
    """REPORT.md section: the 6-DOF closed loop with servos."""
    p = Path(out) / "stabilize_6dof.json"
    if not p.exists():
        return []
    d = read_json(p)
    servo = d["law"]["servos"][0]
    lines = ["## Six degrees of freedom: stabilised with servos", "",
             "A full-state periodic LQR of the three servo commands (tail pitch, rudder, differential amplitude) on "
             "the 6-DOF paper trim, the servos in the model (first-order lag "
             f"{servo['time_constant_s']:g} s, rate limit {servo['rate_limit_deg_s']:g} deg/s): largest |mu| per "
             f"wingbeat {d['max_abs_open_loop_multiplier']:.4f} open loop, {d['max_abs_closed_loop_multiplier']:.4f} "
             f"closed loop (target below {d['closed_loop_target']:g}); a perturbed nonlinear closed-loop flight "
             f"decays {d['decay_per_period']:.4f} per beat; the largest rate the law asks of a servo in the gust "
             f"flights is {d['max_commanded_tail_rate_rad_s']:.2f} rad/s against {d['servo_rate_limit_rad_s']:.2f} "
             "(`stabilize_6dof.png`).", "",
             "| gust | altitude, open / closed [m] | bank, open / closed [deg] | sideslip, open / closed [deg] |",
             "|---|---|---|---|"]
    for c in d["cases"]:
        o, cl = c["open_loop"]["max_deviation"], c["closed_loop"]["max_deviation"]
        lines.append(f"| {c['gust']} | {o['altitude_m']:.3f} / {cl['altitude_m']:.3f} | "
                     f"{math.degrees(o['bank_rad']):.2f} / {math.degrees(cl['bank_rad']):.2f} | "
                     f"{math.degrees(o['sideslip_rad']):.2f} / {math.degrees(cl['sideslip_rad']):.2f} |")
    return lines + ["", "The altitude and the heading are not fed back (cyclic states): a gust leaves them "
                        "offset, as in the planar law without its altitude states.", ""]


STABILIZE_6DOF = Stage("stabilize_6dof", ("trim", "stabilize"), ("stabilize_6dof.json", "stabilize_6dof.png"),
                       stabilize_6dof_stage, None)
