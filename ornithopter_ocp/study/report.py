"""``REPORT.md``: the paper's numbers beside ours, generated from the stage results (never hand-edited)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..core.io import atomic_write_text, read_json
from .report_extra import extra_sections

__all__ = ["render_report", "write_report"]

FIGURES = (
    ("sweep_maps.png", "Cycle-mean lift and thrust over twist and phase (paper Fig. 5)"),
    ("sweep_phase.png", "Lift and thrust against twist phase at the trim kinematics (paper Fig. 6)"),
    ("mass_properties.png", "Mass centre and pitch inertia over a flapping cycle (paper Figs. 2, 3)"),
    ("trim_flight.png", "Flight from the trim orbit: trimmed tail pitch and the untrimmed one (paper Fig. 8)"),
    ("branches.png", "Every trim of the paper case: periodic orbits continued in the tail pitch"),
    ("trim_curve.png", "Level-flight trim curve over airspeed"),
    ("modes_multipliers.png", "Floquet multipliers"),
    ("modes_continuation.png", "Branch cross-check: exponents continued from zero flapping"),
    ("modes_shapes.png", "Mode shapes"),
    ("modes_growth.png", "Growth of perturbed flight against the multipliers"),
    ("lateral_modes.png", "Lateral Floquet modes in six degrees of freedom (roll subsidence, Dutch roll, spiral)"),
    ("turns.png", "Coordinated level turns to the tightest one: bank, flapping frequency, stability"),
    ("stabilize_6dof.png", "Six degrees of freedom with servos: vertical and side gusts, open against closed loop"),
    ("sensitivity.png", "How much each physics choice moves the answers"),
    ("simulation.png", "Flight from level flight at the scenario's tail pitch"),
    ("levelup.png", "Level-up: the tail steps replayed and the optimal manoeuvre (paper Fig. 9)"),
    ("stabilize_gain.png", "Periodic LQR gain over one wingbeat"),
    ("stabilize_multipliers.png", "Open- and closed-loop Floquet multipliers"),
    ("stabilize_gust.png", "A 1-cosine vertical gust from the trim, open against closed loop"),
    ("design_map.png", "Design map: stability boundary, power and trim tail pitch"),
)


def _load(out: Path, name: str):
    p = out / name
    try:
        return read_json(p) if p.exists() else None
    except ValueError:
        return None


def _rows(out: Path) -> list[str]:
    rows = []

    def row(q, paper, ours, note):
        rows.append(f"| {q} | {paper} | {ours} | {note} |")

    cal, tp, fl = _load(out, "calibration.json"), _load(out, "trim_paper.json"), _load(out, "trim_flight.json")
    md, lu = _load(out, "modes.json"), _load(out, "levelup.json")
    if tp:
        pp = tp.get("paper", {})
        row("trim tail pitch", f"{pp.get('tail_pitch_deg', 9.6):g} deg", f"{tp['tail_pitch_deg']:.3f} deg",
            "calibrated target: twist phase and body mass-centre x are chosen so that the paper case trims at "
            "this tail pitch" + (f" (phase {cal['twist_phase_deg']:.2f} deg, x {1e3 * cal['mass_centre_x_m']:.2f} mm)"
                                 if cal else ""))
        row("trim airspeed", f"{pp.get('mean_airspeed_mps', 8):g} m/s", f"{tp['mean_airspeed_mps']:.3f} m/s",
            f"calibrated target; mean angle of attack {tp['mean_alpha_deg']:.1f} deg, input power "
            f"{tp['mean_power_W']:.2f} W, periodicity residual {tp['periodicity_residual']:.1e} (CVODES)")
    if fl:
        f5 = fl["flights"]["untrimmed"]
        so = f5.get("settles_on")
        flown = (f"from the paper trim's state it {'climbs' if f5['altitude_change_m'] > 0 else 'descends'} "
                 f"{abs(f5['altitude_change_m']):.1f} m in {fl['duration_s']:g} s, the attitude drifting by up to "
                 f"{math.degrees(f5['max_reduced_state_drift_per_beat']['theta']):.1f} deg between beats; from the trim "
                 f"orbit with the trim tail pitch the altitude changes by "
                 f"{fl['flights']['trimmed']['altitude_change_m']:.1e} m")
        if so:
            row(f"tail pitch {f5['tail_pitch_deg']:g} deg", "not trimmed",
                f"a {'stable' if so['stable'] else 'unstable'} "
                f"{'climbing' if so['mean_climb_rate_mps'] > 0 else 'descending'} periodic orbit: "
                f"{so['mean_airspeed_mps']:.2f} m/s, climb rate {so['mean_climb_rate_mps']:+.3f} m/s",
                f"not level, so not a trim (largest abs(mu) {so['max_abs_multiplier']:.3f}, periodicity residual "
                f"{so['periodicity_residual']:.1e}); {flown}")
        else:
            row(f"tail pitch {f5['tail_pitch_deg']:g} deg", "not trimmed",
                f"altitude changes {f5['altitude_change_m']:+.1f} m in {fl['duration_s']:g} s",
                f"the flight settles on no periodic orbit; {flown}")
    if md:
        by = {m["label"]: m for m in md["modes"]}
        cmp_ = md["comparison"]
        sp, ph = by.get("short period"), by.get("phugoid")
        if sp:
            amb = " (branch AMBIGUOUS)" if sp["branch_ambiguous"] else ""
            row("short period", f"{cmp_['paper_short_period_s']:g} s",
                f"{sp['period_s']:.3f} s (damping ratio {sp['damping_ratio']:.2f}){amb}",
                f"{cmp_['paper_short_period_s']:g} s is the flapping period itself ({cmp_['flapping_period_s']:.3f} s): "
                f"the forced response, not a mode. Branch evidence: {100 * sp['branch_energy_share']:.0f} % of the "
                f"mode's energy at {sp['period_s']:.3f} s, next {sp['candidate_periods_s'][1]:.3f} s; continuation "
                f"branch {sp['continuation_branch']} (harmonic {sp['branch']})")
        if ph:
            row("long period (phugoid)", f"{cmp_['paper_long_period_s']:g} s",
                f"{ph['period_s']:.2f} s (damping ratio {ph['damping_ratio']:.2f})",
                f"Lanchester pi sqrt(2) U/g = {cmp_['lanchester_phugoid_period_s']:.2f} s at our "
                f"{md['trim']['mean_airspeed_mps']:.2f} m/s; branch evidence {100 * ph['branch_energy_share']:.0f} % "
                f"energy share, continuation branch {ph['continuation_branch']}")
    if lu:
        rp, op = lu["replay"], lu["optimal"]
        if lu.get("optimal_failure"):
            row("level-up altitudes", f"{lu['paper']['start_altitude_m']:g} m -> {lu['paper']['final_altitude_m']:g} m",
                f"replay -> {rp['final_altitude_m']:.2f} m; optimal: not verified", f"{lu['optimal_failure']}")
        else:
            v = op["verification"]
            row("level-up altitudes", f"{lu['paper']['start_altitude_m']:g} m -> {lu['paper']['final_altitude_m']:g} m",
                f"replay -> {rp['final_altitude_m']:.2f} m; optimal -> {v['final_altitude_m']:.3f} m (re-flown)",
                f"the paper gives the step times, not their sizes: our replay steps the tail by {rp['steps_deg']} deg "
                f"relative to the trim; the optimum ends on the trim orbit at the target (CVODES re-flight "
                f"{1e3 * v['final_altitude_error_m']:+.1f} mm), objective {op['cost']:.3g} against the replay's "
                f"{rp['cost']:.3g}")
    return rows


def _sections(out: Path) -> list[str]:
    lines = []
    cruise, cal = _load(out, "cruise.json"), _load(out, "calibration.json")
    tp, tl, curve, md = (_load(out, n) for n in ("trim_paper.json", "trim_level.json", "trim_curve.json",
                                                 "modes.json"))
    if cruise:
        c, cp = cruise["cruise"], cruise.get("cruise_paper_kinematics")
        lines += ["## Parametric study", "",
                  f"Cruise over the whole grid ({c['rule_name']} rule): amplitude {c['amplitude_deg']:g} deg, twist "
                  f"{c['twist_amplitude_deg']:g} deg, phase {c['twist_phase_deg']:g} deg, mean lift {c['mean_lift_N']:.4f} N "
                  f"(weight {cruise['weight_N']:.4f} N), mean thrust {c['mean_thrust_N']:.4f} N.", ""]
        if cp:
            lines += [f"Phase rule at the trim kinematics ({cp['rule_name']}): {cp['twist_phase_deg']:g} deg, mean "
                      f"lift {cp['mean_lift_N']:.4f} N, mean thrust {cp['mean_thrust_N']:.4f} N.", ""]
    if cal:
        alt = cal["phase_rule_alternative"]
        lines += ["## Calibration", "",
                  "| calibration | twist phase | body mass-centre x | trim airspeed | mean angle of attack |",
                  "|---|---|---|---|---|",
                  f"| paper-faithful (phase and x together, level at {cal['airspeed_mps']:g} m/s with "
                  f"{cal['tail_pitch_deg']:g} deg) | {cal['twist_phase_deg']:.3f} deg | {1e3 * cal['mass_centre_x_m']:.3f} mm | "
                  f"{cal['trim']['mean_airspeed_mps']:.3f} m/s | {cal['trim']['mean_alpha_deg']:.2f} deg |"]
        if alt.get("success"):
            lines.append(f"| frozen-stream phase rule, then x for {cal['tail_pitch_deg']:g} deg | {alt['twist_phase_deg']:.1f} deg"
                         f" | {1e3 * alt['mass_centre_x_m']:.3f} mm | {alt['mean_airspeed_mps']:.3f} m/s | "
                         f"{alt['mean_alpha_deg']:.2f} deg |")
        sols = cal["solutions"]
        uniq = ("unique: every one of the " if cal["unique"] else f"not unique: {len(sols)} distinct solutions from the ")
        lines += ["", f"The paper-faithful calibration is {uniq}{cal['starts']} starts"
                  + ("" if cal["unique"] else ": " + "; ".join(
                      f"phase {s['twist_phase_deg']:.2f} deg, x {1e3 * s['mass_centre_x_m']:.2f} mm, alpha "
                      f"{s['mean_alpha_deg']:.1f} deg" for s in sols)
                     + ". The one nearest the cruise angle of attack is stored in the vehicle file.") + "", ""]
    if tp:
        lines += ["## Trims", "",
                  f"Paper trim: periodicity residual {tp['periodicity_residual']:.1e} (one period re-integrated with "
                  f"CVODES from x0), mesh {tp['mesh']['intervals']} x {tp['mesh']['degree']} ({tp['mesh']['scheme']}), "
                  f"{tp['iterations']} iterations ({tp['method']}).", ""]
        others = tp.get("other_trims", [])
        if others:
            lines += ["Other trims of the paper case found from the other cold starts: " + "; ".join(
                f"{o['mean_airspeed_mps']:.3f} m/s at tail pitch {o['tail_pitch_deg']:.3f} deg" for o in others) + ".",
                ""]
    if tl:
        lines += [f"Level cruise at {tl['mean_airspeed_mps']:.2f} m/s: tail pitch {tl['tail_pitch_deg']:.3f} deg, "
                  f"flapping frequency {tl['frequency_hz']:.3f} Hz, mean power {tl['mean_power_W']:.3f} W, "
                  f"periodicity residual {tl['periodicity_residual']:.1e}.", ""]
    if curve:
        ok = [p for p in curve["points"] if p["success"]]
        lines += [f"Trim curve: {len(ok)} of {len(curve['points'])} airspeeds trimmed"
                  + (f"; not trimmed: {curve['failed_speeds_mps']} m/s." if curve["failed_speeds_mps"] else "."), ""]
    if md:
        rec = md["record"]
        lines += ["## Floquet accuracy", "",
                  "Checks: " + "; ".join(f"{c['name']} {c['value']:.1e} (tolerance {c['tolerance']:g}, "
                                         f"{'passed' if c['passed'] else 'FAILED'})" for c in rec["checks"]) + ".", ""]
        lines += [f"- {n}" for n in md["comparison"]["notes"]] + [""]
    return lines


def _manifest_stages(out: Path) -> dict:
    """The stages recorded in the folder's manifest (empty without one)."""
    try:
        stages = json.loads((out / "manifest.json").read_text()).get("stages", {})
    except (OSError, ValueError, AttributeError):
        return {}
    return stages if isinstance(stages, dict) else {}


def _quick_stages(out: Path) -> list[str]:
    """The stages of the folder's manifest that ran with ``--quick``."""
    return sorted(k for k, v in _manifest_stages(out).items() if isinstance(v, dict) and v.get("quick"))


def render_report(out: str | Path, scenario=None) -> str:
    """The report's Markdown text from the JSON files in ``out``."""
    out = Path(out)
    lines = ["# ornithopter-ocp: the source paper's numbers beside ours", "",
             "Generated by `ornithopter-ocp reproduce` from the JSON files in this folder; do not edit by hand.", ""]
    quick = _quick_stages(out)
    if quick:
        which = "every stage" if len(quick) == len(_manifest_stages(out)) else "stages " + ", ".join(quick)
        lines += [f"> **A quick run** (`reproduce --quick`, {which}): the scenario's "
                  "`[quick]` overrides shrink the grids and the manoeuvre to check the pipeline in seconds. These are "
                  "not the paper study's numbers, and the 'paper' column shows the quick scenario's values where "
                  "they come from the scenario.", ""]
    lines += ["| quantity | paper | ours | why they differ |", "|---|---|---|---|", *_rows(out), ""]
    lines += _sections(out)

    lines += extra_sections(out)
    figs = [(f, cap) for f, cap in FIGURES if (out / f).exists()]
    if figs:
        lines += ["## Figures", ""]
        for f, cap in figs:
            lines += [f"### {cap}", "", f"![{cap}]({f})", ""]
    return "\n".join(lines)


def write_report(out: str | Path, scenario=None) -> Path:
    """Write ``REPORT.md`` into ``out`` (atomically)."""
    return atomic_write_text(Path(out) / "REPORT.md", render_report(out, scenario))
