"""Stages of the trim study: the calibration, the paper and level-cruise trims with the flights of Fig. 8,
and the level-flight trim curve."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from tqdm.auto import tqdm

from ..analysis.modes import floquet
from ..analysis.simulate import simulate
from ..analysis.trim import TrimProblem, TrimResult, trim
from ..analysis.trim_polish import polish_trim
from ..core.io import read_json
from ..plotting import plot_trajectory, plot_trim_curve
from .context import Stage, StageResult, StudyContext
from .trim_file import stamp_trim_file
from .stages_aero import phase_rule_choice

__all__ = ["CALIBRATION", "TRIM", "TRIM_CURVE", "paper_trim", "level_trim", "calibrate_vehicle", "trim_line"]


def trim_line(name: str, r: TrimResult) -> str:
    """One summary line of a trim."""
    m = r.means
    return (f"{name}: {'trimmed' if r.success else 'NOT trimmed (' + r.record.describe() + ')'}; tail pitch "
            f"{math.degrees(r.tail_pitch):.3f} deg, f {1 / r.period_s:.3f} Hz, mean airspeed {m['airspeed']:.3f} m/s, "
            f"alpha {math.degrees(m['alpha']):.2f} deg, climb {m['climb_rate']:.1e} m/s, power {m['power']:.3f} W; "
            f"periodicity residual {r.periodicity_residual:.1e}, {r.record.iterations} iterations ({r.record.method})")


def paper_trim(model, scenario, *, search_others: bool = True, raise_on_failure: bool = True) -> TrimResult:
    """The paper trim of a scenario: the vehicle's kinematics, free tail pitch, level flight, from the
    scenario's start (its tail pitch, airspeed and angle of attack) at its altitude."""
    t = scenario.trim
    return trim(model, tail_pitch=t.tail_pitch, altitude=t.altitude_m, guess_speed=t.airspeed_mps, guess_alpha=t.alpha,
                search_others=search_others, raise_on_failure=raise_on_failure)


def level_trim(model, scenario, *, speed: float | None = None, guess: TrimResult | None = None,
               problem: TrimProblem | None = None, raise_on_failure: bool = True) -> TrimResult:
    """Level cruise: free tail pitch and flapping frequency; targets the mean airspeed and zero climb."""
    t = scenario.trim
    v = t.level_airspeed_mps if speed is None else float(speed)
    prob = problem or TrimProblem(model, free=("tail_pitch", "frequency"),
                                  targets=("mean_airspeed", "mean_climb_rate"))
    return prob.solve([v, 0.0], p=None if guess is None else guess.p,
                      tail_pitch=t.tail_pitch if guess is None else guess.tail_pitch, altitude=t.altitude_m,
                      guess=guess, guess_speed=v, guess_alpha=t.alpha, raise_on_failure=raise_on_failure)


def calibrate_vehicle(model, scenario) -> dict:
    """Twist phase and body mass-centre x solved together so that the paper trim (the scenario's tail pitch)
    is level at the scenario's mean airspeed, from every start of the scenario.

    Returns
    -------
    dict
        ``solutions`` (distinct verified ones, each with its trim), ``chosen`` (the one whose mean angle of
        attack is nearest the scenario's cruise angle: the cruise the paper describes),
        ``unique`` and ``starts``.
    """
    c, t = scenario.calibration, scenario.trim
    prob = TrimProblem(model, free=("twist_phase", "mass_centre_x"), targets=("mean_airspeed", "mean_climb_rate"))
    sols = []
    for psi in c.start_twist_phase:
        for xb in c.start_mass_centre_x_m:
            r = prob.solve([c.airspeed_mps, 0.0], p=model.p_from(twist_phase=psi, mass_centre_x=xb),
                           tail_pitch=c.tail_pitch, altitude=t.altitude_m, guess_speed=c.airspeed_mps,
                           guess_alpha=t.alpha, raise_on_failure=False)
            if not r.success:
                continue
            pd = model.p_dict(r.p)
            phase = math.degrees(pd["twist_phase"]) % 360.0
            if all(abs(phase - s["twist_phase_deg"]) > 1e-3 or abs(pd["mass_centre_x"] - s["mass_centre_x_m"]) > 1e-6
                   for s in sols):
                sols.append({"twist_phase_deg": phase, "mass_centre_x_m": pd["mass_centre_x"],
                             "mean_alpha_deg": math.degrees(r.means["alpha"]), "trim": r,
                             "start": {"twist_phase_deg": math.degrees(psi), "mass_centre_x_m": xb}})
    if not sols:
        raise ValueError("calibration: no start converged to a verified trim; widen the scenario's starts")
    chosen = min(sols, key=lambda s: abs(math.radians(s["mean_alpha_deg"]) - t.alpha))
    return {"solutions": sols, "chosen": chosen, "unique": len(sols) == 1,
            "starts": len(c.start_twist_phase) * len(c.start_mass_centre_x_m)}


def _phase_rule_alternative(model, scenario) -> dict:
    """The frozen-stream phase rule, then the mass centre that trims the paper case at the paper tail pitch."""
    s, t = scenario.sweep, scenario.trim
    v = model.vehicle
    choice = phase_rule_choice(v, speed=s.speed_mps, frequency=s.frequency_hz, axis_angle=s.axis_angle)
    psi = math.radians(choice["twist_phase_deg"])
    prob = TrimProblem(model, free=("mass_centre_x",), targets=("mean_climb_rate",))
    r = prob.solve([0.0], p=model.p_from(twist_phase=psi), tail_pitch=t.tail_pitch, altitude=t.altitude_m,
                   guess_speed=t.airspeed_mps, guess_alpha=t.alpha, raise_on_failure=False)
    out = {"rule": choice["rule"], "twist_phase_deg": choice["twist_phase_deg"],
           "frozen_stream_lift_N": choice["mean_lift_N"], "frozen_stream_thrust_N": choice["mean_thrust_N"],
           "success": r.success}
    if r.success:
        out.update(mass_centre_x_m=model.p_dict(r.p)["mass_centre_x"], mean_airspeed_mps=r.means["airspeed"],
                   mean_alpha_deg=math.degrees(r.means["alpha"]))
    return out


def _calibration(ctx: StudyContext) -> StageResult:
    model = ctx.model
    cal = calibrate_vehicle(model, ctx.scenario)
    ch = cal["chosen"]
    v = ctx.vehicle
    stored = {"twist_phase_deg": math.degrees(v.flapping.twist_phase), "mass_centre_x_m": v.body.mass_centre_x}
    alt = _phase_rule_alternative(model, ctx.scenario)
    data = {
        "method": ("twist phase and body mass-centre x solved together (Newton, exact Jacobian): the paper trim "
                   "(tail pitch fixed) level at the scenario's mean airspeed; every start of the scenario tried, "
                   "the solution whose mean angle of attack is nearest the cruise angle chosen"),
        "tail_pitch_deg": math.degrees(ctx.scenario.calibration.tail_pitch),
        "airspeed_mps": ctx.scenario.calibration.airspeed_mps,
        "solutions": [{k: s[k] for k in ("twist_phase_deg", "mass_centre_x_m", "mean_alpha_deg", "start")}
                      for s in cal["solutions"]],
        "unique": cal["unique"], "starts": cal["starts"],
        "twist_phase_deg": ch["twist_phase_deg"], "mass_centre_x_m": ch["mass_centre_x_m"],
        "stored": stored,
        "difference": {"twist_phase_deg": ch["twist_phase_deg"] - stored["twist_phase_deg"],
                       "mass_centre_x_m": ch["mass_centre_x_m"] - stored["mass_centre_x_m"]},
        "phase_rule_alternative": alt,
        "trim": ch["trim"].to_json(others=False),
    }
    ctx.write_json("calibration.json", data)
    summary = (f"calibration -> {ctx.out}: twist phase {ch['twist_phase_deg']:.4f} deg, body mass-centre x "
               f"{1e3 * ch['mass_centre_x_m']:.4f} mm (stored {stored['twist_phase_deg']:.4f} deg, "
               f"{1e3 * stored['mass_centre_x_m']:.4f} mm); {len(cal['solutions'])} distinct solution(s) from "
               f"{cal['starts']} starts; phase rule alternative: {alt['twist_phase_deg']:g} deg")
    return StageResult("calibration", summary, ctx.take_files(), data, data)


def _flights(ctx: StudyContext, r: TrimResult) -> tuple[dict, object]:
    t = ctx.scenario.trim
    sims = {}
    for name, delta in (("trimmed", r.tail_pitch), ("untrimmed", t.untrimmed_tail_pitch)):
        sims[name] = simulate(ctx.model, r.x0, t.flight_duration_s, delta, r.p, steps_per_period=128)
    fig, axes = None, None
    for name, sim in sims.items():
        fig = plot_trajectory(sim, axes=axes, label=f"{name}: tail pitch {math.degrees(sim.tail_pitch[0]):.2f} deg")
        axes = fig.axes
    n_per = int(round(r.period_s / (sims["trimmed"].t[1] - sims["trimmed"].t[0])))
    flight = {}
    d = ctx.model.description
    per = d.indices("states", d.periodic_states)
    for name, sim in sims.items():
        xs = sim.x[::n_per]
        drift = np.abs(xs[:, per] - xs[0, per]).max(axis=0)
        alt = sim.outputs["altitude"]
        flight[name] = {"tail_pitch_deg": math.degrees(sim.tail_pitch[0]), "final_altitude_m": float(alt[-1]),
                        "altitude_change_m": float(alt[-1] - alt[0]),
                        "max_reduced_state_drift_per_beat": dict(zip(d.periodic_states, drift.tolist()))}
    flight["untrimmed_5deg"] = flight["untrimmed"]
    flight["untrimmed"]["settles_on"] = _settled_orbit(ctx, r, sims["untrimmed"], n_per)
    return {"duration_s": t.flight_duration_s, "x0": r.x0, "p": r.p, "param_names": list(r.param_names),
            "flights": flight}, fig


def _settled_orbit(ctx: StudyContext, r: TrimResult, sim, n_per: int) -> dict | None:
    """The periodic orbit a fixed-tail flight settles on (its mean climb rate free: a climbing or descending
    orbit, which a level-flight search cannot see), from the flight's last wingbeat; None when it does not settle."""
    delta = float(sim.tail_pitch[0])
    k = n_per
    X = sim.x[-k - 1:].T.copy()
    guess = SimpleNamespace(X=X, t=sim.t[-k - 1:] - sim.t[-k - 1], period_s=r.period_s, mesh=None, free=(), z=None,
                            orbit=SimpleNamespace(p=np.concatenate([r.p, [delta]])), tail_pitch=delta)
    alt = float(ctx.model.altitude_of(X[:, 0]))
    orb = TrimProblem(ctx.model, free=(), targets=()).solve((), p=r.p, tail_pitch=delta, altitude=alt, guess=guess,
                                                          raise_on_failure=False)
    if not orb.success:
        return None
    fq = floquet(ctx.model, orb)
    m = orb.means
    return {"mean_airspeed_mps": m["airspeed"], "mean_climb_rate_mps": m["climb_rate"],
            "mean_alpha_deg": math.degrees(m["alpha"]), "mean_theta_deg": math.degrees(m["theta"]),
            "max_abs_multiplier": fq.max_abs_multiplier, "stable": bool(fq.max_abs_multiplier < 1.0),
            "periodicity_residual": orb.periodicity_residual, "success": bool(orb.success and fq.success)}


def _trim(ctx: StudyContext) -> StageResult:
    model = ctx.model
    paper = paper_trim(model, ctx.scenario, raise_on_failure=False)
    level = level_trim(model, ctx.scenario, raise_on_failure=False)
    out = {}
    for case, r in (("paper", paper), ("level", level)):
        data = r.to_json()
        data["case"] = case
        if case == "paper":
            t = ctx.scenario.trim
            data["paper"] = {"tail_pitch_deg": math.degrees(t.tail_pitch), "mean_airspeed_mps": t.airspeed_mps}
        if r.success:  # a trim file: readable by the commands' --trim FILE
            data = stamp_trim_file(data, ctx.vehicle, case=case, dof=3)
        ctx.write_json(f"trim_{case}.json", data)
        out[case] = data
    # the later stages (and this one's flights) start from the trims as written, read back: the same orbit whether
    # they run now or from the files later, on this machine or another
    paper, level = (_read_back(ctx, case) if r.success else r for case, r in (("paper", paper), ("level", level)))
    lines = [trim_line("trim paper", paper), trim_line("trim level", level)]
    for o in paper.other_trims:
        lines.append(f"  another trim of the paper case: {o.means['airspeed']:.3f} m/s, tail pitch "
                     f"{math.degrees(o.tail_pitch):.3f} deg")
    code = 0 if paper.success and level.success else 2
    if paper.success:
        flight, fig = _flights(ctx, paper)
        ctx.write_json("trim_flight.json", flight)
        ctx.save_figure(fig, "trim_flight.png")
        lines.append(f"flight from the paper trim, {flight['duration_s']:g} s: trimmed altitude change "
                     f"{flight['flights']['trimmed']['altitude_change_m']:.2e} m; untrimmed: "
                     f"{flight['flights']['untrimmed']['altitude_change_m']:.2f} m")
    return StageResult("trim", "\n".join(lines), ctx.take_files(), out, {"paper": paper, "level": level}, code)


def _read_back(ctx: StudyContext, case: str) -> TrimResult:
    """The trim of ``trim_<case>.json``, solved again from its written digits (the orbit it was written from)."""
    return polish_trim(TrimResult.from_json(read_json(ctx.out / f"trim_{case}.json"), ctx.model), ctx.model)


def _load_trim(ctx: StudyContext) -> dict:
    return {case: _read_back(ctx, case) for case in ("paper", "level")}


def _trim_curve(ctx: StudyContext) -> StageResult:
    lo, hi, n = ctx.scenario.trim_curve.speeds_mps
    speeds = np.linspace(lo, hi, n)
    model = ctx.model
    # a continuation step that Newton cannot take from its neighbour (below the slowest trim, measured 5.0 and
    # 5.5 m/s) gets a short IPOPT attempt, not 150 iterations (no point of the curve needs IPOPT)
    prob = TrimProblem(model, free=("tail_pitch", "frequency"), targets=("mean_airspeed", "mean_climb_rate"),
                       ipopt_options={"max_iter": 40})
    start = speeds[int(np.argmin(np.abs(speeds - ctx.scenario.trim.level_airspeed_mps)))]
    up = sorted(v for v in speeds if v >= start)
    down = sorted((v for v in speeds if v < start), reverse=True)
    results = {}
    with tqdm(total=speeds.size, desc="trim curve", unit="pt", disable=not ctx.progress) as bar:
        first = level_trim(model, ctx.scenario, speed=start, problem=prob, raise_on_failure=False)
        results[start] = first
        bar.update(1)
        for branch in (up[1:], down):
            last = first if first.success else None
            for v in branch:
                r = level_trim(model, ctx.scenario, speed=v, problem=prob, guess=last, raise_on_failure=False)
                results[v] = r
                last = r if r.success else last
                bar.update(1)
    rows = [{"target_airspeed_mps": float(v), "success": r.success, "status": r.status,
             "tail_pitch_deg": math.degrees(r.tail_pitch), "frequency_hz": 1.0 / r.period_s,
             "mean_airspeed_mps": r.means["airspeed"], "mean_alpha_deg": math.degrees(r.means["alpha"]),
             "mean_power_W": r.means["power"], "periodicity_residual": r.periodicity_residual,
             "iterations": r.record.iterations} for v, r in sorted(results.items())]
    data = {"points": rows, "complete": len(rows) == speeds.size,
            "failed_speeds_mps": [r["target_airspeed_mps"] for r in rows if not r["success"]]}
    ctx.write_json("trim_curve.json", data)
    ctx.save_figure(plot_trim_curve(data), "trim_curve.png")
    ok = [r for r in rows if r["success"]]
    summary = (f"trim curve -> {ctx.out}: {len(ok)} of {len(rows)} speeds trimmed"
               + (f" (failed: {data['failed_speeds_mps']})" if data["failed_speeds_mps"] else ""))
    return StageResult("trim_curve", summary, ctx.take_files(), data, data)


def _load_json(name: str):
    def load(ctx: StudyContext):
        return read_json(ctx.out / name)
    return load


CALIBRATION = Stage("calibration", ("calibration", "trim", "sweep"), ("calibration.json",), _calibration,
                    _load_json("calibration.json"))
TRIM = Stage("trim", ("trim",), ("trim_paper.json", "trim_level.json", "trim_flight.json", "trim_flight.png"),
             _trim, _load_trim)
TRIM_CURVE = Stage("trim_curve", ("trim", "trim_curve"), ("trim_curve.json", "trim_curve.png"), _trim_curve,
                   _load_json("trim_curve.json"))
