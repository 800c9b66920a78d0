"""The subcommands' handlers (here: ``wing``, ``sweep``, ``mass``, ``simulate``; the others in :mod:`.trims` and
:mod:`.design`) and the table of all of them: validate the flags (before any computation), build a study
context, run the library or a study stage, print a summary or JSON."""

from __future__ import annotations

import math
import os
import sys
import time

from ..analysis.wing import wing_cycle
from ..study.stages_aero import MASS, SWEEP, run_fidelity_sweep
from ..study.stages_flight import simulate_flight
from ..vehicle.actuated import with_servos
from ..vehicle.aero.polar import export_analytic_polar
from ..vehicle.dynamics import build_model
from ..vehicle.file import load_vehicle
from .common import LIMITS, MAX_SWEEP_POINTS, check_args, context_of, emit, override, scenario_of
from .bifurcation import BOUNDARY_HANDLERS
from .design import DESIGN_HANDLERS
from .track import TRACK_HANDLERS
from .trims import TRIM_HANDLERS

__all__ = ["HANDLERS", "check_args"]


def _cmd_wing(args) -> int:
    v = load_vehicle(args.config)
    if args.export_polar is not None:
        out = export_analytic_polar(v, args.export_polar, speed=args.speed, surface=args.export_surface)
        emit(args, f"wrote the analytic {out['surface']} section law to {out['path']}: {out['rows']} rows, "
                   f"Re {out['reynolds']:.4g} (U = {args.speed:g} m/s)", out)
        return 0
    fl = v.flapping
    rad = math.radians
    r = wing_cycle(v, fidelity=args.fidelity, speed=args.speed,
                   frequency=fl.frequency if args.frequency is None else args.frequency,
                   amplitude=fl.amplitude if args.amplitude_deg is None else rad(args.amplitude_deg),
                   twist_amplitude=fl.twist_amplitude if args.twist_deg is None else rad(args.twist_deg),
                   twist_phase=fl.twist_phase if args.phase_deg is None else rad(args.phase_deg),
                   axis_angle=fl.axis_angle if args.axis_angle_deg is None else rad(args.axis_angle_deg),
                   incidence=None if args.incidence_deg is None else rad(args.incidence_deg),
                   strips=args.strips, samples=args.samples)
    d = r.to_json()
    summary = "\n".join([
        f"wing loads ({r.fidelity}), U = {r.speed:g} m/s, f = {r.frequency:g} Hz, amplitude {d['amplitude_deg']:g} deg, "
        f"twist {d['twist_amplitude_deg']:g} deg, phase {d['twist_phase_deg']:g} deg, axis {d['axis_angle_deg']:g} deg, "
        f"incidence {d['incidence_deg']:g} deg; {r.strips} strips x {r.samples} samples",
        f"  mean lift    {r.mean_lift:9.4f} N   ({r.mean_lift / r.weight:6.3f} x weight {r.weight:.4f} N)",
        f"  mean thrust  {r.mean_thrust:9.4f} N",
        f"  mean power   {r.mean_power:9.4f} W   (input)",
        f"  mean moment  {r.mean_moment:9.4f} N m (about the hinge, nose-up +)",
        f"  separated    {100 * r.separated_fraction:8.2f} % of strip-time samples"])
    emit(args, summary, d)
    return 0


def _cmd_sweep(args) -> int:
    scen = scenario_of(args)
    s = scen.sweep
    deg = lambda v: None if v is None else math.radians(v)  # noqa: E731
    rng = lambda v: None if v is None else (math.radians(v[0]), math.radians(v[1]), int(v[2]))  # noqa: E731
    scen = override(scen, "sweep", speed_mps=args.speed, frequency_hz=args.frequency, axis_angle=deg(args.axis_angle_deg),
                     amplitudes=None if args.amplitudes_deg is None else tuple(map(math.radians, args.amplitudes_deg)),
                     twist_range=rng(args.twist_range_deg), phase_range=rng(args.phase_range_deg),
                     strips=args.strips, samples=args.samples)
    s = scen.sweep
    n = len(s.amplitudes) * s.twist_range[2] * s.phase_range[2]
    if n > MAX_SWEEP_POINTS:
        raise ValueError(f"the sweep grid has {n} points; expected at most {MAX_SWEEP_POINTS}")
    ctx = context_of(args, scen)
    if args.fidelity != "extended":
        res = run_fidelity_sweep(ctx, args.fidelity, threads=args.threads)
    else:
        res = SWEEP.run(ctx)
    print(res.summary)
    return 0


def _cmd_mass(args) -> int:
    print(MASS.run(context_of(args)).summary)
    return 0


def _parse_steps(items: list[str], duration: float | None = None) -> tuple[tuple[float, float], ...]:
    """``--tail-step TIME:DEG`` items as (time [s], tail pitch [rad]); a step at or after the flight's end is refused
    (it would never be flown)."""
    steps = []
    for item in items:
        try:
            t_str, v_str = item.split(":")
            steps.append((float(t_str), math.radians(float(v_str))))
        except ValueError:
            raise ValueError(f"--tail-step {item!r}; expected TIME:DEG, for example 7.5:12") from None
        if not (math.isfinite(steps[-1][0]) and steps[-1][0] >= 0):
            raise ValueError(f"--tail-step {item!r}: expected a step time >= 0 s")
        lo, hi, unit = LIMITS["tail_pitch_deg"]  # the flag the user typed, in degrees (not --tail-pitch-deg)
        if not (math.isfinite(float(v_str)) and lo <= float(v_str) <= hi):
            raise ValueError(f"--tail-step {item!r}: tail pitch {float(v_str):g} {unit}; expected a number in "
                             f"[{lo:g}, {hi:g}] {unit}")
        if duration is not None and steps[-1][0] >= duration:
            raise ValueError(f"--tail-step {item!r}: the step at {steps[-1][0]:g} s is at or after the end of the "
                             f"flight (--duration {duration:g} s); expected a time before it")
    return tuple(steps)


def _lateral_controls(args) -> dict:
    """The lateral controls of ``simulate`` [rad] (the rudder only when set: a vehicle without a fin has none)."""
    out = {"flap_differential": math.radians(args.flap_differential_deg)}
    if args.rudder_deg:
        out["rudder"] = math.radians(args.rudder_deg)
    return out


def _cmd_simulate(args) -> int:
    steps = _parse_steps(args.tail_step, args.duration)  # before anything is built or written
    ctx = context_of(args)
    summary, data = simulate_flight(ctx, tail_pitch=math.radians(args.tail_pitch_deg), duration=args.duration,
                                    airspeed=args.speed, alpha=math.radians(args.alpha_deg), altitude=args.altitude,
                                    tail_steps=steps, method=args.method,
                                    steps_per_period=args.steps_per_period, roll=math.radians(args.roll_deg),
                                    sideslip=math.radians(args.sideslip_deg),
                                    controls=_lateral_controls(args))
    emit(args, summary, data)
    alt = data["altitude_m"]
    if not all(math.isfinite(a) for a in (alt[-1], alt[0])):
        print("ornithopter-ocp simulate: error: the flight diverged (non-finite state)", file=sys.stderr)
        return 2
    return 0


def _cmd_compile(args) -> int:
    """``ornithopter-ocp compile``: the optimised (-O1) libraries of a vehicle's models, built in the foreground
    (the models the study uses: each degree-of-freedom count, with and without wind inputs and servos)."""
    os.environ["ORNITHOPTER_OCP_COMPILE"] = "optimised"  # this process builds at -O1 at once, nothing in background
    vehicle = scenario_of(args).vehicle()
    t0, built = time.perf_counter(), []
    for dof in sorted(set(args.dof)):
        for wind in (False, True):
            for servos in (False, True):
                m = build_model(vehicle, dof=dof, wind=wind)
                m = with_servos(m) if servos else m
                done = [m.compiled_flow()] + ([] if wind else [m.compiled_jacobian(), m.compiled_hessian()])
                built += [c.message for c in done]
    bad = [b for b in built if "VM" in b]
    print(f"compile: {len(built)} libraries for {len(set(args.dof))} model families in {time.perf_counter() - t0:.0f} s "
          f"({sum('loaded' in b for b in built)} already built)" + (f"; {len(bad)} fell back to the CasADi VM: "
                                                                      f"{bad[0]}" if bad else ""))
    return 2 if bad else 0


#: subcommand -> handler(args) -> exit code
HANDLERS: dict = {"wing": _cmd_wing, "sweep": _cmd_sweep, "mass": _cmd_mass, "simulate": _cmd_simulate,
                  "compile": _cmd_compile,
                  **TRIM_HANDLERS, **DESIGN_HANDLERS, **BOUNDARY_HANDLERS, **TRACK_HANDLERS}
