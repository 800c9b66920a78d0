"""The design stage: a 1-D design map of the body mass-centre x (level flight at the scenario's level
airspeed), its stability boundary, power and trim tail pitch (REPORT.md section, ``design_map.png``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..core.io import read_json
from ..design.boundary import refine_boundary
from ..design.grid import Axis
from ..design.map import design_map, design_spec
from ..design.model import design_key, plausible_si
from ..plotting.design import plot_design_map
from .context import Stage, StageResult, StudyContext

__all__ = ["DESIGN", "report_lines", "stage_axis", "DESIGN_KEY"]

#: the key the stage varies
DESIGN_KEY = "body.mass_centre_x_m"
#: how far aft of the vehicle's value the map reaches [m]
SPAN_M = 0.04


def stage_axis(vehicle, quick: bool):
    """The stage's axis: from the vehicle's mass-centre x to ``SPAN_M`` aft of it (x is positive forward;
    5 points, quick mode 3), clipped to the key's bounds."""
    k = design_key(DESIGN_KEY)
    c = k.value_of(vehicle)
    lo, hi = plausible_si(k, vehicle)
    start, stop = max(lo, c - SPAN_M), min(hi, c)
    # from the vehicle's own value aft: the first design (cold start) is the calibrated one
    return Axis(DESIGN_KEY, float(np.round(stop, 6)), float(np.round(start, 6)), 3 if quick else 5)


def _design(ctx: StudyContext) -> StageResult:
    scen = ctx.scenario
    spec = design_spec([stage_axis(ctx.vehicle, scen.quick)], vehicle=scen.vehicle_path, scenario=scen,
                       speed_mps=scen.trim.level_airspeed_mps, chunk_size=5)
    res = design_map(spec, progress=ctx.progress)
    data = res.to_json()
    data["boundary_refined"] = refine_boundary(res)  # the grid's linear crossing, bisected to 1e-3 of a step
    ctx.write_json("design_map.json", data)
    header, rows = res.csv_rows()
    ctx.write_csv("design_map.csv", header, rows)
    ctx.save_figure(plot_design_map(data), "design_map.png")  # the bisected boundary marked
    c = data["counts"]
    bound = "; ".join(f"|mu| = 1 at {b['key']} = {b['value']:.5g} m (bisected: {b['status']}; the grid's linear "
                      f"estimate {b['interpolated']:.5g} m)" for b in data["boundary_refined"]) or "no crossing"
    summary = (f"design -> {ctx.out}: {c['designs']} designs of {DESIGN_KEY}, {c['success']} analysed, {c['stable']} "
               f"stable; stability boundary: {bound}")
    return StageResult("design", summary, ctx.take_files(), data, res, exit_code=0 if c["failed"] == 0 else 2)


def _fmt(v, f=".4g"):
    return "-" if v is None else format(v, f)


def report_lines(out) -> list[str]:
    """REPORT.md section: the design map's table and its stability boundary."""
    p = Path(out) / "design_map.json"
    if not p.exists():
        return []
    try:
        d = read_json(p)
    except ValueError:
        return []
    key = d["vary"][0]
    lines = ["## Design map", "",
             f"Each design is the vehicle with `{key}` changed, trimmed in level flight at {d['speed_mps']:g} m/s "
             "(tail pitch and flapping frequency free, continuation along the map) and analysed by Floquet theory "
             "(figure `design_map.png`). Stable: every non-trivial multiplier inside the unit circle.", ""]
    for b in d.get("boundary_refined", d.get("boundary", [])):
        how = (f" by bisection between designs ({b['steps']} trims, bracket [{b['bracket'][0]:.6g}, "
               f"{b['bracket'][1]:.6g}]; the grid's linear interpolation gives {b['interpolated']:.5g})"
               if b.get("bracket") else "")
        lines.append(f"Stability boundary (largest |multiplier| = 1): `{b['key']}` = {b['value']:.5g}{how} "
                     f"({b['direction']} as it grows).")
    if not d.get("boundary"):
        lines.append("The largest |multiplier| does not cross 1 over the map.")
    lines += ["", f"| {key} | trimmed | tail pitch [deg] | frequency [Hz] | power [W] | largest abs(mu) | stable |",
              "|---|---|---|---|---|---|---|"]
    for r in d["designs"]:
        tp = r.get("tail_pitch_rad")
        if not r["success"]:
            lines.append(f"| {r['values'][key]:.5g} | no: {r['reason'][:60]} | | | | | |")
            continue
        lines.append(f"| {r['values'][key]:.5g} | yes | {_fmt(None if tp is None else math.degrees(tp))} | "
                     f"{_fmt(r['frequency_hz'])} | {_fmt(r['power_W'])} | {_fmt(r['max_abs_multiplier'], '.5f')} | "
                     f"{'yes' if r['stable'] else 'no'} |")
    return lines + [""]


DESIGN = Stage("design", ("trim",), ("design_map.json", "design_map.csv", "design_map.png"), _design, None)
