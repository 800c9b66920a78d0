"""Handlers of the trim, stability, manoeuvre, branch, stabilisation and reproduction subcommands."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..analysis.modes import floquet
from ..analysis.trim import TRIM_MESH, TrimProblem, trim, trim_advice
from ..analysis.turn import turn_branch, turn_quantities, turn_trim
from ..control.heading.plan import DurationTooShort
from ..control.maneuver import replay
from ..control.planner.planner import PlanError, PlannerSettings, min_beats, plan_altitude_change
from ..periodic.collocation import Mesh
from ..periodic.riccati import LqrWeights
from ..plotting import plot_lateral_modes, plot_levelup, plot_mode_shapes, plot_multipliers, plot_turn_branch
from ..study.io import check_output_folder
from ..study.reproduce import reproduce
from ..study.stages_branches import branch_stage
from ..study.stages_control import stabilize_stage
from ..study.servo_trims import with_servo_trim
from ..study.stages_heading import heading_stage, missed_targets
from ..study.stages_lateral import stabilize_6dof_stage
from ..study.stages_modes import compare_with_paper
from ..study.stages_trim import CALIBRATION, TRIM_CURVE, level_trim, paper_trim, trim_line
from ..study.trim_file import read_trim_file, stamp_trim_file
from ..vehicle.actuated import with_servos
from ..vehicle.file import write_values
from .common import context_of, emit, override, scenario_of

__all__ = ["TRIM_HANDLERS"]


def _mesh(args):
    return Mesh(args.intervals, args.degree, args.scheme)


def _trim_for(args, ctx):
    """The trim of ``--case`` on the requested mesh."""
    model = ctx.model
    scen = ctx.scenario
    mesh = _mesh(args)
    if args.case == "paper":
        t = scen.trim
        return trim(model, tail_pitch=t.tail_pitch, altitude=t.altitude_m, guess_speed=t.airspeed_mps,
                    guess_alpha=t.alpha, mesh=mesh, backend=args.backend, raise_on_failure=False) \
            if (mesh != _default_mesh() or args.backend != "compiled") else paper_trim(model, scen,
                                                                                       raise_on_failure=False)
    if args.case == "turn":
        speed = scen.trim.level_airspeed_mps if args.speed is None else args.speed
        return turn_trim(model, math.radians(args.turn_rate_deg_s), speed=speed, altitude=scen.trim.altitude_m,
                         mesh=mesh, raise_on_failure=False)
    prob = TrimProblem(model, free=("tail_pitch", "frequency"), targets=("mean_airspeed", "mean_climb_rate"),
                       mesh=mesh, backend=args.backend)
    return level_trim(model, scen, speed=args.speed, problem=prob, raise_on_failure=False)


def given_trim(args, ctx, *, dof: int | None = None):
    """``(trim, its file's object)`` of ``--trim FILE``, checked against the command's vehicle and degrees of freedom
    and set as the context's start trim; None without the flag."""
    if getattr(args, "trim", None) is None:
        return None
    dof = ctx.dof if dof is None else dof
    trim, d = read_trim_file(args.trim, ctx.model if dof == ctx.dof else ctx.model6, ctx.vehicle, dof=dof)
    if d.get("case") == "turn" and args.command != "modes":
        raise ValueError(f"--trim {args.trim} is a turning trim; {args.command} starts from straight flight (a trim "
                         "of --case paper or level)")
    ctx.start_trim, ctx.start_trim_case, ctx.start_trim_file = trim, d.get("case"), str(args.trim)
    return trim, d


def note_lines(notes) -> list[str]:
    """A result's notes, one summary line each."""
    return [f"  note: {n}" for n in notes]


def _turn_json(model, r) -> dict:
    """The ``trim`` object of a turn: the orbit's start, period, parameters and controls, and the turn's means."""
    q = turn_quantities(model, r)
    return {"x0": r.x0, "state_names": list(r.orbit.state_names), "period_s": r.period_s, "p": r.p,
            "param_names": list(r.param_names), "controls": dict(zip(r.control_names, r.u.tolist())),
            "turn_rate_rad_s": q["turn_rate_rad_s"], "bank_rad": q["bank_rad"], "radius_m": q["radius_m"],
            "sideslip_rad": q["sideslip_rad"], "horizontal_speed_mps": q["horizontal_speed_mps"],
            "mean_airspeed_mps": r.means["airspeed"], "periodicity_residual": r.periodicity_residual}


def _dof_suffix(ctx) -> str:
    """File-name suffix of a six-degree-of-freedom result (the longitudinal files keep their names)."""
    return "_6dof" if ctx.dof == 6 else ""


def _default_mesh():
    return TRIM_MESH


def _fail(cmd: str, result) -> int:
    advice = trim_advice(result, start="the scenario's [trim] tail_pitch_deg, airspeed_mps, alpha_deg; --scenario FILE",
                         mesh=("--intervals", "--degree"))  # what the user can set here, not the library's arguments
    print(f"ornithopter-ocp {cmd}: error: {result.record.describe()}. {advice}", file=sys.stderr)
    return 2


def _cmd_trim(args) -> int:
    ctx = context_of(args)
    r = _trim_for(args, ctx)
    data = r.to_json()
    if args.case == "turn" and r.success:
        data["trim"] = _turn_json(ctx.model, r)
    data = stamp_trim_file(data, ctx.vehicle, case=args.case, dof=ctx.dof)  # readable by --trim FILE
    ctx.write_json(f"trim_{args.case}{_dof_suffix(ctx)}.json", data)
    lines = [trim_line(f"trim {args.case}", r)] + [
        f"  another trim: {o.means['airspeed']:.3f} m/s at tail pitch {math.degrees(o.tail_pitch):.3f} deg"
        for o in r.other_trims] + note_lines(r.notes)
    emit(args, "\n".join(lines), data)
    return 0 if r.success else _fail("trim", r)


def _cmd_modes(args) -> int:
    ctx = context_of(args)
    given = given_trim(args, ctx)
    r, case = (given[0], given[1]["case"]) if given else (_trim_for(args, ctx), args.case)
    if not r.success:
        return _fail("modes", r)
    steps = args.continuation_steps or ctx.scenario.modes.continuation_steps
    res = floquet(ctx.model, r, verify=not args.fast, continuation_steps=steps)
    data = res.to_json()
    data["case"] = case
    data["dof"] = ctx.dof
    data["trim_file"] = None if given is None else str(args.trim)
    data["comparison"] = compare_with_paper(res, ctx.scenario, ctx.vehicle.air.gravity)
    sfx = _dof_suffix(ctx)
    ctx.save_figure(plot_multipliers(res), f"modes{sfx}_multipliers.png")
    ctx.save_figure(plot_mode_shapes(res), f"modes{sfx}_shapes.png")
    if ctx.dof == 6:
        ctx.save_figure(plot_lateral_modes(res), "modes_lateral_shapes.png")
    ctx.write_json(f"modes{sfx}.json", data)  # last: a complete JSON means the figures are there too
    lines = [f"modes ({case} trim, {ctx.dof} DOF, {r.means['airspeed']:.3f} m/s): {res.record.describe()}"]
    for m in res.modes:
        lines.append(f"  {m.label}{' (' + m.plane + ')' if m.plane else ''}: |mu| {abs(m.multiplier):.6f}, "
                     + (f"period {m.period_s:.3f} s" if math.isfinite(m.period_s) else "real (no period)")
                     + f" (share of its energy at that frequency {m.branch_energy_share:.2f}"
                     f"{', AMBIGUOUS: candidates ' + str([round(v, 4) for v in m.candidate_periods_s]) if m.branch_ambiguous else ''}), "
                     f"damping ratio {m.damping_ratio:.3f}"
                     + (f", halves in {m.time_to_half_s:.3g} s" if m.time_to_half_s else
                        f", doubles in {m.time_to_double_s:.3g} s" if m.time_to_double_s else ""))
    lines += note_lines(res.notes)
    emit(args, "\n".join(lines), data)
    return 0 if res.success else 2


def _cmd_trim_curve(args) -> int:
    scen = scenario_of(args)
    if args.speeds is not None:
        lo, hi, n = args.speeds
        scen = override(scen, "trim_curve", speeds_mps=(lo, hi, int(n)))
    print(TRIM_CURVE.run(context_of(args, scen)).summary)
    return 0


def _cmd_calibrate(args) -> int:
    ctx = context_of(args)
    res = CALIBRATION.run(ctx)
    summary = res.summary
    if args.write is not None:
        write_values(args.write, {"flapping.twist_phase_deg": round(res.data["twist_phase_deg"], 6),
                                  "body.mass_centre_x_m": round(res.data["mass_centre_x_m"], 8)})
        summary += f"; written to {args.write}"
    emit(args, summary, res.data)
    return 0


def _levelup_trim(args, ctx):
    """The trim the level-up starts from and its case: ``--trim FILE``, else ``--case`` solved here."""
    given = given_trim(args, ctx)
    if given is not None:
        return given[0], given[1].get("case")
    if args.case == "level":
        return level_trim(ctx.model, ctx.scenario, speed=args.speed), "level"
    return paper_trim(ctx.model, ctx.scenario, search_others=False), "paper"


def _cmd_levelup(args) -> int:
    base = scenario_of(args)
    scen = override(base, "trim", altitude_m=args.start_altitude)
    lv = scen.levelup
    ctx = context_of(args, scen)
    trim, case = _levelup_trim(args, ctx)
    start = float(ctx.model.altitude_of(trim.x0))
    # the scenario's climb from wherever the trim flies (the scenario's own target when it flies at its altitude)
    target = lv.target_altitude_m + start - base.trim.altitude_m if args.target_altitude is None \
        else args.target_altitude
    duration = lv.duration_s if args.duration is None else args.duration
    beats = round(duration / trim.period_s)
    fewest = min_beats(with_servos(ctx.model))  # the plan is made on the model with the tail servo
    if beats < 1:  # before the replay flies it
        raise ValueError(f"--duration {duration:g} s is less than one wingbeat ({trim.period_s:g} s); plans span "
                         "whole wingbeats")
    for b in [round(d / trim.period_s) for d in args.free_duration] if args.free_duration else [beats]:
        if b < fewest:
            raise ValueError(f"--duration / --free-duration of {b} wingbeats ({b * trim.period_s:g} s) leaves fewer "
                             f"free tail-pitch knots than end conditions; expected at least {fewest} wingbeats "
                             f"({fewest * trim.period_s:g} s)")
    if abs(beats * trim.period_s - duration) > 1e-9 * max(1.0, duration):  # plans span whole wingbeats
        print(f"ornithopter-ocp levelup: duration {duration:g} s -> {beats} wingbeats ({beats * trim.period_s:g} s) "
              "for the replay and the plan", file=sys.stderr)
        duration = beats * trim.period_s
    steps = [math.degrees(v) for v in lv.replay_steps] if args.replay_steps_deg is None else args.replay_steps_deg
    settings = PlannerSettings(intervals_per_beat=args.intervals_per_beat, degree=args.degree,
                               tail_range=math.radians(args.delta_range_deg),
                               rate_limit=None if args.rate_limit_deg_s is None else math.radians(args.rate_limit_deg_s))
    rp = replay(ctx.model, trim, steps_deg=steps, times=lv.step_times_s, duration=duration, target_altitude=target,
                settings=settings)
    failure = None
    try:
        op = plan_altitude_change(*with_servo_trim(ctx, ctx.model, trim), target_altitude=target, duration=duration,
                                  settings=settings, free_durations=args.free_duration, progress=sys.stderr)
    except PlanError as exc:
        op, failure = exc.result, str(exc)
    data = {"case": case, "trim_file": None if args.trim is None else str(args.trim), "trim_notes": list(trim.notes),
            "x0": trim.x0, "p": trim.p, "param_names": list(trim.param_names), "trim_tail_pitch_rad": trim.tail_pitch,
            "start_altitude_m": start, "target_altitude_m": target,
            "replay": rp.to_json(), "optimal": op.to_json() if op is not None else None, "optimal_failure": failure,
            "optimal_model": "with the tail servo (its deflection a state, the schedule its command)"}
    ctx.write_json("levelup.json", data)
    ctx.save_figure(plot_levelup(rp, op, target_altitude=target, period=trim.period_s), "levelup.png")
    if failure:
        emit(args, "\n".join([f"level-up ({case} trim) -> {args.out}: replay ends at {rp.altitude[-1]:.2f} m; optimal "
                              "NOT verified"] + note_lines(trim.notes)), data)
        print(f"ornithopter-ocp levelup: error: {failure}", file=sys.stderr)
        return 2
    v = op.verification
    chosen = ""
    if args.free_duration:  # which of the candidate durations won
        cands = ", ".join(f"{c['duration_s']:g} s{'' if c['success'] else ' failed'}"
                          for c in op.info.get("free_time_candidates", []))
        chosen = f" in {op.info.get('chosen_duration_s', float(op.t_s[-1])):g} s (of {cands})"
    emit(args, "\n".join([
        f"level-up ({case} trim) -> {args.out}: replay ends at {rp.altitude[-1]:.2f} m (objective {rp.cost:.4g}); "
        f"optimal re-flown to {v['final_altitude_m']:.3f} m{chosen} (objective {op.cost:.4g}, {op.record.iterations} "
        f"IPOPT iterations, {op.record.solve_time_s:.1f} s)"] + note_lines(trim.notes)), data)
    return 0


def _cmd_reproduce(args) -> int:
    return reproduce(args.out, config=args.config, scenario=args.scenario, force=args.force, quick=args.quick,
                     only=args.only, jobs=args.jobs)


def _cmd_branches(args) -> int:
    """``ornithopter-ocp branches``."""
    ctx = context_of(args)
    if args.case == "turn":
        return _turn_branches(args, ctx)
    param = args.parameter or ctx.scenario.branches.parameter
    choices = (*ctx.model.control_names, *ctx.model.param_names)
    if param not in choices:  # before any progress bar or file
        raise ValueError(f"--parameter {param!r}; expected one of {list(choices)}")
    lo, hi = _branch_range(args, param, ctx.model.description.variable(param).unit)
    res = branch_stage(ctx, parameter=param, lower=lo, upper=hi, include_inverted=args.include_inverted,
                       margins=not args.no_margins)
    emit(args, res.summary, res.data)
    if res.exit_code:
        print("ornithopter-ocp branches: error: no verified level trim in the range", file=sys.stderr)
    return res.exit_code


def _branch_range(args, param: str, unit: str) -> tuple:
    """The range of ``branches`` in SI (None: the scenario's): an angle in --from-deg / --to-deg, any other
    parameter in --from / --to (its own unit); the other pair is refused, not read in the wrong unit."""
    given_deg = [f for f, v in (("--from-deg", args.from_deg), ("--to-deg", args.to_deg)) if v is not None]
    given_si = [f for f, v in (("--from", args.from_value), ("--to", args.to_value)) if v is not None]
    if unit == "rad" and given_si:
        raise ValueError(f"{' '.join(given_si)} for --parameter {param} (an angle); expected --from-deg / --to-deg "
                         "[deg]")
    if unit != "rad" and given_deg:
        raise ValueError(f"{' '.join(given_deg)} for --parameter {param} (in {unit}); expected --from / --to [{unit}]")
    if unit == "rad":
        return (None if args.from_deg is None else math.radians(args.from_deg),
                None if args.to_deg is None else math.radians(args.to_deg))
    missing = [f for f, v in (("--from", args.from_value), ("--to", args.to_value)) if v is None]
    if missing:  # the scenario's range is in degrees: not a range of this parameter
        raise ValueError(f"--parameter {param} (in {unit}) without {' and '.join(missing)}; expected --from and --to "
                         f"[{unit}] (the scenario's range, [branches] from_deg and to_deg, is an angle's)")
    return args.from_value, args.to_value


def _cmd_stabilize(args) -> int:
    """``ornithopter-ocp stabilize``: the stage on its own (0: every check passed, 2: a check failed)."""
    check_output_folder(Path(args.out))
    weights = _stabilize_weights(args)
    if weights is not None and args.dof == 6:
        raise ValueError("--max-* weights with --dof 6; they weigh the longitudinal law (--dof 3)")
    scen = override(scenario_of(args), "stabilize", gust_amplitude_mps=args.gust_amplitude,
                    gust_duration_s=args.gust_duration, gust_start_s=args.gust_start)
    ctx = context_of(args, scen)
    given_trim(args, ctx)
    res = stabilize_6dof_stage(ctx) if ctx.dof == 6 else stabilize_stage(ctx, weights=weights)
    emit(args, "\n".join([res.summary] + note_lines(getattr(ctx.start_trim, "notes", ()))), res.data)
    if res.exit_code:
        print("ornithopter-ocp stabilize: error: " + (res.value.record.describe() if not res.value.success
                                                       else res.data.get("tracking_source", "")), file=sys.stderr)
    return res.exit_code


def _stabilize_weights(args) -> LqrWeights | None:
    """The Bryson weights of ``stabilize``'s ``--max-*`` flags (SI, radians; None: none given, the defaults)."""
    rad = math.radians
    given = {"theta": None if args.max_pitch_deg is None else rad(args.max_pitch_deg), "u": args.max_u,
             "w": args.max_w, "q": None if args.max_pitch_rate_deg_s is None else rad(args.max_pitch_rate_deg_s)}
    dev = {k: v for k, v in given.items() if v is not None}
    if not dev and args.max_tail_pitch_deg is None:
        return None
    tail = LqrWeights().max_tail_pitch if args.max_tail_pitch_deg is None else rad(args.max_tail_pitch_deg)
    return LqrWeights(max_deviation=dev, max_tail_pitch=tail)


def _cmd_turn(args) -> int:
    """``ornithopter-ocp turn``: a heading change planned, re-flown and tracked (0: verified, 2: a check failed)."""
    ctx = context_of(args)
    given_trim(args, ctx, dof=6)
    try:
        res = heading_stage(ctx, heading_change_deg=args.heading_change_deg, duration=args.duration_s,
                            track=not args.no_tracking)
    except DurationTooShort as exc:  # the library names its argument; the user typed --duration-s
        raise ValueError(f"--duration-s {args.duration_s:g}; expected at least {exc.fewest} wingbeats "
                         f"({exc.fewest * exc.period_s:g} s: fewer leave fewer command knots than end "
                         "conditions)") from None
    emit(args, "\n".join([res.summary] + note_lines(getattr(ctx.start_trim, "notes", ()))), res.data)
    if res.exit_code:
        if res.value.success:  # the plan is verified: the tracking missed the study's target
            tracking = res.data.get("tracking", {})
            why = "the plan is verified, but the study's target was missed: " + (
                "; ".join(missed_targets(tracking)) if "record" in tracking else tracking.get("message", ""))
        else:
            why = res.value.record.describe() + f". {res.value.info.get('advice', '')}"
        print("ornithopter-ocp turn: error: " + why, file=sys.stderr)
    return res.exit_code


def _turn_branches(args, ctx) -> int:
    """``branches --case turn``: turns at one speed to the tightest one (``branches_turn.json``, ``.png``)."""
    speed = ctx.scenario.trim.level_airspeed_mps if args.speed is None else args.speed
    say = (lambda line: print(line, file=sys.stderr)) if ctx.progress else None
    res = turn_branch(ctx.model6, speed=speed, max_rate=math.radians(args.max_turn_rate_deg_s),
                      step=math.radians(args.turn_step_deg_s), altitude=ctx.scenario.trim.altitude_m, progress=say)
    data = res.to_json()
    ctx.write_json("branches_turn.json", data)
    ctx.save_figure(plot_turn_branch(res), "branches_turn.png")
    t = res.tightest
    tight = [p for p in res.points if abs(p["turn_rate_rad_s"] - t["rate_lo_rad_s"]) < 1e-12]
    at = tight[0] if tight else res.points[-1]
    why = {"fold": "no trim beyond", "bound": f"{t['bound']} at its bound beyond",
           "range": "the end of the requested range"}[t["reason"]]
    stable = [p for p in res.points if p["stable"]]
    lines = [f"turns at {speed:g} m/s -> {ctx.out}: {len(res.points)} turns, the tightest "
             f"{math.degrees(t['rate_lo_rad_s']):.2f} deg/s ({why}): bank {math.degrees(at['bank_rad']):.1f} deg, "
             f"radius {at['radius_m']:.2f} m, frequency {at['frequency_hz']:.2f} Hz, largest |mu| "
             f"{at['max_abs_multiplier']:.4f}",
             f"  stable from {math.degrees(min(p['turn_rate_rad_s'] for p in stable)):.1f} deg/s" if stable else
             "  no stable turn in the range"]
    emit(args, "\n".join(lines), data)
    return 0 if res.success else 2


TRIM_HANDLERS = {"trim": _cmd_trim, "modes": _cmd_modes, "trim-curve": _cmd_trim_curve, "calibrate": _cmd_calibrate,
                 "levelup": _cmd_levelup, "reproduce": _cmd_reproduce, "branches": _cmd_branches,
                 "stabilize": _cmd_stabilize, "turn": _cmd_turn}
