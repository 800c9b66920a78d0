"""Stages of the frozen-stream study: the parametric sweep (paper Figs. 5, 6) and the mass properties (Figs. 2, 3)."""

from __future__ import annotations

import math

import numpy as np

from ..analysis.sweep import SweepGrid, run_sweep, select_cruise
from ..core.io import read_json
from ..plotting import plot_mass_properties, plot_phase_curves, plot_sweep_maps
from ..vehicle.dynamics import build_model
from .context import Stage, StageResult, StudyContext

__all__ = ["SWEEP", "MASS", "sweep_grid", "phase_rule_choice", "run_fidelity_sweep"]


def sweep_grid(ctx: StudyContext) -> SweepGrid:
    """The scenario's sweep grid (SI)."""
    s = ctx.scenario.sweep

    def lin(spec):
        lo, hi, n = spec
        return tuple(np.linspace(lo, hi, n))

    return SweepGrid(amplitudes=s.amplitudes, twists=lin(s.twist_range), phases=lin(s.phase_range),
                     speed=s.speed_mps, frequency=s.frequency_hz, axis_angle=s.axis_angle)


def phase_rule_choice(vehicle, *, speed: float, frequency: float, axis_angle: float, samples: int = 64,
                      strips: int = 20) -> dict:
    """The frozen-stream rule ``lift_with_thrust`` on the phase curve at the vehicle's amplitude and twist
    (the calibration's alternative): the twist phase whose mean lift is nearest the weight with thrust >= 0."""
    fl = vehicle.flapping
    grid = SweepGrid(amplitudes=(fl.amplitude,), twists=(fl.twist_amplitude,),
                     phases=tuple(np.radians(np.linspace(180.0, 360.0, 37))), speed=speed, frequency=frequency,
                     axis_angle=axis_angle)
    res = run_sweep(vehicle, grid, fidelity="extended", strips=strips, samples=samples, progress=False)
    return select_cruise(res, rule="lift_with_thrust").to_json()


def run_fidelity_sweep(ctx: StudyContext, fidelity: str = "extended", *, threads: int = 2) -> StageResult:
    """The sweep stage with another strip theory or thread count (``ornithopter-ocp sweep --fidelity``)."""
    return _sweep(ctx, fidelity, threads)


def _sweep(ctx: StudyContext, fidelity: str = "extended", threads: int = 2) -> StageResult:
    s = ctx.scenario.sweep
    grid = sweep_grid(ctx)
    res = run_sweep(ctx.vehicle, grid, fidelity=fidelity, strips=s.strips, samples=s.samples, progress=ctx.progress,
                    threads=threads)
    fl = ctx.vehicle.flapping
    paper = None
    on_grid = (np.min(np.abs(np.asarray(grid.amplitudes) - fl.amplitude)) < 1e-9
               and np.min(np.abs(np.asarray(grid.twists) - fl.twist_amplitude)) < 1e-9)
    if on_grid:
        paper = select_cruise(res, amplitude=fl.amplitude, twist_amplitude=fl.twist_amplitude, rule="lift_with_thrust")
        res.extra["cruise_paper_kinematics"] = paper.to_json()
    ctx.write_json("sweep.json", res.to_json())

    ctx.write_csv("sweep.csv", res.CSV_HEADER, res.csv_rows())
    cruise = {"cruise": res.cruise.to_json(), "cruise_paper_kinematics": paper.to_json() if paper else None,
              "weight_N": res.weight, "speed_mps": grid.speed, "frequency_hz": grid.frequency,
              "axis_angle_deg": math.degrees(grid.axis_angle), "fidelity": res.fidelity}
    ctx.write_json("cruise.json", cruise)
    ctx.save_figure(plot_sweep_maps(res), "sweep_maps.png")
    ctx.save_figure(plot_phase_curves(res, amplitude=fl.amplitude, twist_amplitude=fl.twist_amplitude),
                    "sweep_phase.png")
    c = res.cruise
    lines = [f"sweep ({res.fidelity}): {res.evaluated.size} points -> {ctx.out}",
             f"  cruise (all grid points): amplitude {math.degrees(c.amplitude):g} deg, twist "
             f"{math.degrees(c.twist_amplitude):g} deg, phase {math.degrees(c.twist_phase):g} deg: lift "
             f"{c.mean_lift:.4f} N (weight {res.weight:.4f} N), thrust {c.mean_thrust:.4f} N"]
    if paper:
        lines.append(f"  phase rule at the trim kinematics: phase {math.degrees(paper.twist_phase):g} deg, lift "
                     f"{paper.mean_lift:.4f} N, thrust {paper.mean_thrust:.4f} N")
    ctx.log.add("sweep", {"build_time_s": res.build_time_s, "eval_time_s": res.eval_time_s})
    return StageResult("sweep", "\n".join(lines), ctx.take_files(), cruise, cruise)


def _mass(ctx: StudyContext) -> StageResult:
    model = build_model(ctx.vehicle, aerodynamics=False)
    p = model.default_p
    f = p[model.param_names.index("frequency")]
    amp = p[model.param_names.index("amplitude")]
    samples = 129
    phase = np.linspace(0.0, 1.0, samples)
    t = phase / f
    xc, zc, inertia = (np.array(v).ravel() for v in model.mass.map(samples)(t, p))
    theta1 = np.array([float(model.schedule.angle(tk, f, amp, 0)) for tk in t])
    res = {"phase": phase, "t_s": t, "theta1_rad": theta1, "x_cg_m": xc, "z_cg_m": zc, "pitch_inertia_kgm2": inertia,
           "p": p, "param_names": list(model.param_names),
           "range": {"x_cg_m": [xc.min(), xc.max()], "z_cg_m": [zc.min(), zc.max()],
                     "pitch_inertia_kgm2": [inertia.min(), inertia.max()]}}
    ctx.write_json("mass_properties.json", res)
    ctx.save_figure(plot_mass_properties(res), "mass_properties.png")
    summary = (f"mass properties over a cycle -> {ctx.out}: x_cg {1e3 * xc.min():.2f}..{1e3 * xc.max():.2f} mm, "
               f"z_cg {1e3 * zc.min():.2f}..{1e3 * zc.max():.2f} mm, pitch inertia "
               f"{1e6 * inertia.min():.1f}..{1e6 * inertia.max():.1f} kg mm^2")
    return StageResult("mass", summary, ctx.take_files(), res, res)


def _load_json(name: str):
    def load(ctx: StudyContext):
        return read_json(ctx.out / name)
    return load


SWEEP = Stage("sweep", ("sweep",), ("sweep.json", "sweep.csv", "cruise.json", "sweep_maps.png", "sweep_phase.png"),
              _sweep, _load_json("cruise.json"))
MASS = Stage("mass", (), ("mass_properties.json", "mass_properties.png"), _mass, _load_json("mass_properties.json"))
