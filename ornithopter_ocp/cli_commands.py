"""The subcommands' handlers: validate the flags (before any computation), build a study context, run the
library or a study stage, print a summary or JSON."""

from __future__ import annotations

import json
import math
import sys
from dataclasses import replace
from pathlib import Path

__all__ = ["HANDLERS", "check_args"]

#: plausibility limits of command-line numbers: flag -> (low, high, unit)
LIMITS = {
    "speed": (0.1, 100.0, "m/s"), "frequency": (0.1, 100.0, "Hz"), "duration": (0.01, 3600.0, "s"),
    "altitude": (-1e4, 1e5, "m"), "target_altitude": (-1e4, 1e5, "m"), "steps_per_period": (8, 4096, ""),
    "strips": (1, 200, ""), "samples": (2, 20000, ""), "threads": (1, 64, ""), "intervals": (1, 2000, ""),
    "degree": (1, 12, ""), "intervals_per_beat": (1, 64, ""), "delta_range_deg": (0.1, 60.0, "deg"),
    "rate_limit_deg_s": (0.1, 3600.0, "deg/s"), "continuation_steps": (1, 100, ""),
    "tail_pitch_deg": (-60.0, 60.0, "deg"), "alpha_deg": (-45.0, 45.0, "deg"), "amplitude_deg": (0.0, 89.0, "deg"),
    "twist_deg": (0.0, 89.0, "deg"), "phase_deg": (-720.0, 720.0, "deg"), "axis_angle_deg": (-90.0, 90.0, "deg"),
    "incidence_deg": (-30.0, 30.0, "deg"), "from_deg": (-90.0, 90.0, "deg"), "to_deg": (-90.0, 90.0, "deg"),
    "jobs": (1, 64, ""),
}
#: the largest sweep grid (points)
MAX_SWEEP_POINTS = 1_000_000


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def _check_number(name: str, value) -> None:
    lo, hi, unit = LIMITS[name]
    values = value if isinstance(value, (list, tuple)) else [value]
    for v in values:
        if v is None:
            continue
        if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
            raise ValueError(f"{_flag(name)} = {v!r}; expected a number in [{lo:g}, {hi:g}]{' ' + unit if unit else ''}")


def check_args(args) -> None:
    """Reject implausible numbers and unusable output folders before any computation (ValueError naming the
    flag, its value and what was expected)."""
    for name in LIMITS:
        if hasattr(args, name):
            _check_number(name, getattr(args, name))
    for rng in ("twist_range_deg", "phase_range_deg", "speeds"):
        v = getattr(args, rng, None)
        if v is not None:
            lo, hi, n = v
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi) or n != int(n) or not 1 <= n <= 10_000:
                raise ValueError(f"{_flag(rng)} {v}; expected START <= STOP and an integer COUNT in [1, 10000]")
    for lo_name, hi_name in (("from_deg", "to_deg"), ("from_value", "to_value")):
        lo, hi = getattr(args, lo_name, None), getattr(args, hi_name, None)
        if lo is not None and hi is not None and not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            flags = ("--from-deg", "--to-deg") if lo_name == "from_deg" else ("--from", "--to")
            raise ValueError(f"{flags[0]} {lo:g} {flags[1]} {hi:g}; expected finite values with {flags[0]} < {flags[1]}")
    if getattr(args, "case", None) == "paper" and getattr(args, "speed", None) is not None \
            and getattr(args, "command", "") in ("trim", "modes"):
        raise ValueError(f"--speed {args.speed:g} with --case paper; the paper case's airspeed is its outcome: "
                         "--speed sets the level cruise, --case level")
    if getattr(args, "out", None) is not None:
        from .study.reproduce import check_output_folder

        check_output_folder(args.out)
    if getattr(args, "write", None) is not None:
        from .vehicle import load_vehicle

        load_vehicle(args.write)


def _scenario(args):
    from .study.scenario import load_scenario

    scen = load_scenario(getattr(args, "scenario", None))
    if getattr(args, "config", None) is not None:
        from .vehicle import load_vehicle

        load_vehicle(args.config)
        scen = replace(scen, vehicle_path=Path(args.config))
    return scen


def _context(args, scen=None):
    from .study.context import StudyContext

    return StudyContext(scen or _scenario(args), args.out, stream=sys.stderr if getattr(args, "json", False)
                        else sys.stdout, progress=not getattr(args, "no_progress", False))


def _emit(args, summary: str, data) -> None:
    from .results import to_jsonable

    if getattr(args, "json", False):
        print(json.dumps(to_jsonable(data)))
    else:
        print(summary)


def _override(scen, section: str, **values):
    """A scenario with some fields of one section replaced (skipping None)."""
    from .study.scenario import _Section

    sec = dict(scen.sections[section])
    sec.update({k: v for k, v in values.items() if v is not None})
    sections = dict(scen.sections)
    sections[section] = _Section(sec)
    raw = dict(scen.raw)
    raw[section] = {**raw.get(section, {}), **{k: v for k, v in values.items() if v is not None}}
    return replace(scen, sections=sections, raw=raw)


def _cmd_wing(args) -> int:
    from .vehicle import load_vehicle
    from .wing import wing_cycle

    v = load_vehicle(args.config)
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
    _emit(args, summary, d)
    return 0


def _cmd_sweep(args) -> int:
    from .study.stages_aero import SWEEP

    scen = _scenario(args)
    s = scen.sweep
    deg = lambda v: None if v is None else math.radians(v)  # noqa: E731
    rng = lambda v: None if v is None else (math.radians(v[0]), math.radians(v[1]), int(v[2]))  # noqa: E731
    scen = _override(scen, "sweep", speed_mps=args.speed, frequency_hz=args.frequency, axis_angle=deg(args.axis_angle_deg),
                     amplitudes=None if args.amplitudes_deg is None else tuple(map(math.radians, args.amplitudes_deg)),
                     twist_range=rng(args.twist_range_deg), phase_range=rng(args.phase_range_deg),
                     strips=args.strips, samples=args.samples)
    s = scen.sweep
    n = len(s.amplitudes) * s.twist_range[2] * s.phase_range[2]
    if n > MAX_SWEEP_POINTS:
        raise ValueError(f"the sweep grid has {n} points; expected at most {MAX_SWEEP_POINTS}")
    ctx = _context(args, scen)
    if args.fidelity != "extended":
        from .study.stages_aero import run_fidelity_sweep

        res = run_fidelity_sweep(ctx, args.fidelity, threads=args.threads)
    else:
        res = SWEEP.run(ctx)
    print(res.summary)
    return 0


def _cmd_mass(args) -> int:
    from .study.stages_aero import MASS

    print(MASS.run(_context(args)).summary)
    return 0


def _parse_steps(items: list[str]) -> tuple[tuple[float, float], ...]:
    steps = []
    for item in items:
        try:
            t_str, v_str = item.split(":")
            steps.append((float(t_str), math.radians(float(v_str))))
        except ValueError:
            raise ValueError(f"--tail-step {item!r}; expected TIME:DEG, for example 7.5:12") from None
        _check_number("duration", steps[-1][0] if steps[-1][0] > 0 else 0.01)
        _check_number("tail_pitch_deg", float(v_str))
    return tuple(steps)


def _cmd_simulate(args) -> int:
    from .study.stages_flight import simulate_flight

    ctx = _context(args)
    summary, data = simulate_flight(ctx, tail_pitch=math.radians(args.tail_pitch_deg), duration=args.duration,
                                    airspeed=args.speed, alpha=math.radians(args.alpha_deg), altitude=args.altitude,
                                    tail_steps=_parse_steps(args.tail_step), method=args.method,
                                    steps_per_period=args.steps_per_period)
    _emit(args, summary, data)
    alt = data["altitude_m"]
    if not all(math.isfinite(a) for a in (alt[-1], alt[0])):
        print("ornithopter-ocp simulate: error: the flight diverged (non-finite state)", file=sys.stderr)
        return 2
    return 0


HANDLERS: dict = {}


def _register() -> None:
    from .cli_trims import TRIM_HANDLERS

    HANDLERS.update({"wing": _cmd_wing, "sweep": _cmd_sweep, "mass": _cmd_mass, "simulate": _cmd_simulate})
    HANDLERS.update(TRIM_HANDLERS)
    try:
        from .cli_design import DESIGN_HANDLERS
    except ImportError:
        return
    HANDLERS.update(DESIGN_HANDLERS)


_register()
