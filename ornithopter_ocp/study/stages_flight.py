"""Flight stages: a simulation from level flight, and the level-up manoeuvre (paper Fig. 9)."""

from __future__ import annotations

import math

from ..analysis.simulate import simulate, simulate_cvodes
from ..control.maneuver import replay
from ..control.planner.planner import PlanError, plan_altitude_change
from ..core.io import read_json
from ..plotting import plot_levelup, plot_lateral_flight, plot_trajectory
from ..vehicle.tail_schedule import TailSchedule
from .context import Stage, StageResult, StudyContext
from .servo_trims import with_servo_trim

__all__ = ["SIMULATE", "LEVELUP", "simulate_flight"]


def simulate_flight(ctx: StudyContext, *, tail_pitch: float, duration: float, airspeed: float, alpha: float,
                    altitude: float, tail_steps=(), method: str = "rk4", steps_per_period: int = 64, name="simulation",
                    roll: float = 0.0, sideslip: float = 0.0, controls: dict | None = None):
    """Fly from level flight (SI inputs); writes ``<name>.json``, ``.csv``, ``.png``; returns (summary, data).

    In six degrees of freedom (``ctx.dof == 6``) the start may be banked by ``roll`` and sideslipping by
    ``sideslip`` [rad], and ``controls`` holds the lateral controls (``rudder``, ``flap_differential`` [rad]).
    """
    lateral = {"--roll-deg": roll, "--sideslip-deg": sideslip, **{f"--{k.replace('_', '-')}-deg": v
                                                                   for k, v in (controls or {}).items()}}
    if ctx.dof != 6 and any(v != 0.0 for v in lateral.values()):
        bad = [f"{k} {math.degrees(v):g}" for k, v in lateral.items() if v != 0.0]
        raise ValueError(f"{', '.join(bad)}: {'these need' if len(bad) > 1 else 'this needs'} the "
                         "six-degree-of-freedom model; expected --dof 6")
    if ctx.dof == 6 and "rudder" in (controls or {}) and ctx.vehicle.fin is None and controls["rudder"] != 0.0:
        raise ValueError(f"--rudder-deg {math.degrees(controls['rudder']):g} for a vehicle without a [fin] section "
                         f"({ctx.vehicle.source}); expected 0 or a vehicle file with a fin")
    controls = {k: v for k, v in (controls or {}).items() if v != 0.0}
    model = ctx.model
    x0 = model.start_state(airspeed=airspeed, alpha=alpha, altitude=altitude)
    if ctx.dof == 6:
        d = model.description
        x0[d.index("states", "phi")] = roll
        for n in ("u", "w"):
            x0[d.index("states", n)] *= math.cos(sideslip)
        x0[d.index("states", "v")] = airspeed * math.sin(sideslip)
    if tail_steps:
        times, vals = zip(*tail_steps)
        sched = TailSchedule.steps(tail_pitch, times, vals)
        label = (f"tail pitch {math.degrees(tail_pitch):g} deg, then "
                 + ", ".join(f"{math.degrees(v):g} deg from {tt:g} s" for tt, v in tail_steps))
    else:
        sched = TailSchedule.constant(tail_pitch)
        label = f"tail pitch {math.degrees(tail_pitch):g} deg"
    if method == "rk4":
        res = simulate(model, x0, duration, sched, None, steps_per_period=steps_per_period, controls=controls)
    else:
        res = simulate_cvodes(model, x0, duration, sched, None, controls=controls)
    data = res.to_json()
    ctx.write_json(f"{name}.json", data)
    ctx.write_csv(f"{name}.csv", res.CSV_COLUMNS, res.csv_rows())
    ctx.save_figure(plot_trajectory(res, label=label), f"{name}.png")
    if ctx.dof == 6:
        ctx.save_figure(plot_lateral_flight(res), f"{name}_lateral.png")
    alt = res.outputs["altitude"]
    summary = (f"{name} ({res.method}, {duration:g} s) -> {ctx.out}: altitude {alt[0]:.2f} -> {alt[-1]:.2f} m "
               f"(min {alt.min():.2f}, max {alt.max():.2f}), airspeed {res.outputs['airspeed'][-1]:.2f} m/s, pitch "
               f"{math.degrees(res.x[-1, model.state_names.index('theta')]):.1f} deg at the end")
    if ctx.dof == 6:
        ix = model.state_names.index
        summary += (f"; bank {math.degrees(res.x[-1, ix('phi')]):.1f} deg, heading {math.degrees(res.x[-1, ix('psi')]):.1f} "
                    f"deg, sideslip {math.degrees(res.outputs['sideslip'][-1]):.2f} deg")
    ctx.log.add(name, {"wall_time_s": res.wall_time_s})
    return summary, data


def _simulate(ctx: StudyContext) -> StageResult:
    s, t = ctx.scenario.simulate, ctx.scenario.trim
    summary, data = simulate_flight(ctx, tail_pitch=s.tail_pitch, duration=s.duration_s, airspeed=s.airspeed_mps,
                                    alpha=s.alpha, altitude=t.altitude_m)
    return StageResult("simulate", summary, ctx.take_files(), data, data)


def _levelup(ctx: StudyContext) -> StageResult:
    lv = ctx.scenario.levelup
    trim = ctx.value("trim")["paper"]
    model = ctx.model
    rp = replay(model, trim, steps_deg=[math.degrees(v) for v in lv.replay_steps], times=lv.step_times_s,
                duration=lv.duration_s, target_altitude=lv.target_altitude_m)
    plant, trim_s = with_servo_trim(ctx, model, trim)  # the plan commands the tail servo (lag and rate limit)
    try:
        op = plan_altitude_change(plant, trim_s, target_altitude=lv.target_altitude_m, duration=lv.duration_s,
                                  progress=ctx.stream if ctx.progress else None)
        failure = None
    except PlanError as exc:  # reported in the JSON, the summary and the report, and the exit code
        op, failure = exc.result, str(exc)
    h0 = float(model.altitude_of(trim.x0))
    data = {"x0": trim.x0, "p": trim.p, "param_names": list(trim.param_names), "trim_tail_pitch_rad": trim.tail_pitch,
            "start_altitude_m": h0, "target_altitude_m": lv.target_altitude_m,
            "paper": {"start_altitude_m": ctx.scenario.trim.altitude_m, "final_altitude_m": lv.target_altitude_m,
                      "step_times_s": list(lv.step_times_s)},
            "replay": rp.to_json(), "optimal": op.to_json(), "optimal_failure": failure,
            "optimal_model": "with the tail servo (its deflection a state, the schedule its command)"}
    ctx.write_json("levelup.json", data)
    ctx.save_figure(plot_levelup(rp, op, target_altitude=lv.target_altitude_m, period=trim.period_s), "levelup.png")
    if failure:
        return StageResult("levelup", f"level-up -> {ctx.out}: optimal manoeuvre NOT verified: {failure}",
                           ctx.take_files(), data, {"replay": rp, "optimal": op}, 2)
    v = op.verification
    summary = (f"level-up -> {ctx.out}: replay ends at {rp.altitude[-1]:.2f} m (max {rp.altitude.max():.2f}), cost "
               f"{rp.cost:.4g}; optimal ends at {op.altitude[-1]:.3f} m, cost {op.cost:.4g}, {op.record.iterations} "
               f"IPOPT iterations; CVODES re-flight: final altitude {v['final_altitude_m']:.3f} m, terminal orbit "
               f"{v['terminal_periodicity_residual']:.1e}, tail-pitch variation in the final second "
               f"{v['tail_pitch_total_variation_final_second_deg']:.2f} deg")
    ctx.log.add("levelup", {"solve_time_s": op.record.solve_time_s, "build_time_s": op.record.build_time_s})
    return StageResult("levelup", summary, ctx.take_files(), data, {"replay": rp, "optimal": op})


def _load_json(name: str):
    def load(ctx: StudyContext):
        return read_json(ctx.out / name)
    return load


SIMULATE = Stage("simulate", ("simulate", "trim"), ("simulation.json", "simulation.csv", "simulation.png"),
                 _simulate, _load_json("simulation.json"))
LEVELUP = Stage("levelup", ("trim", "levelup"), ("levelup.json", "levelup.png"), _levelup, _load_json("levelup.json"),
                needs=("trim",))
