"""The ``design-map`` subcommand (a grid of designs trimmed and analysed, serially or on Dask) and the
``optimize-design`` subcommand (least level-flight power with bounded Floquet multipliers)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..core.io import to_jsonable, write_json
from ..design.boundary import refine_boundary
from ..design.executor import check_scheduler
from ..design.grid import LEVEL_FREE_KEYS
from ..design.map import design_map, design_spec
from ..design.model import valid_design_keys
from ..design.optimize import optimize_design
from ..plotting.common import save_figure
from ..plotting.design import plot_design_map
from .common import LEVEL_AIRSPEED, scenario_default

__all__ = ["add_design_commands", "DESIGN_HANDLERS"]


def add_design_commands(sub, fmt, common) -> None:
    """Add ``design-map`` to the subparsers ``sub`` (``common`` adds --config/--scenario/--out/--json)."""
    d = sub.add_parser("design-map", help="stability, power and trim over a grid of vehicle designs",
                       formatter_class=fmt,
                       description="Trim every design of a grid of vehicle-file values in level flight (tail pitch "
                                   "and frequency free; continuation along the grid) and analyse its Floquet "
                                   "stability. Resumable: verified chunk files in OUT/chunks are skipped.")
    common(d, scenario=True, json_flag=True)
    d.add_argument("--vary", action="append", required=True, metavar="KEY=START:STOP:N",
                   help="a vehicle-file key and its values in the file's unit (repeat for a 2-D or 3-D map), "
                        "for example body.mass_centre_x_m=-0.012:-0.008:5; KEY one of "
                        f"{', '.join(k for k in valid_design_keys() if k not in LEVEL_FREE_KEYS)}")
    d.add_argument("--case", choices=["level"], default="level",
                   help="level: free tail pitch and flapping frequency, target mean airspeed --speed, zero climb")
    d.add_argument("--speed", type=float, default=None, help="level-flight mean airspeed [m/s] "
                   f"({scenario_default('trim', 'level_airspeed_mps', 'm/s', words=LEVEL_AIRSPEED)})")
    d.add_argument("--scheduler", default="serial", metavar="serial|local|tcp://HOST:PORT",
                   help="where the chunks run: this process, a dask.distributed LocalCluster, or a running Dask "
                        "scheduler (the non-serial ones need the [distributed] extra)")
    d.add_argument("--workers", type=int, default=None, help="worker processes of --scheduler local (default 2)")
    d.add_argument("--chunk-size", type=int, default=4,
                   help="designs per task (continuation runs within a chunk; part of the result's key)")
    d.add_argument("--bisect-boundary", action="store_true",
                   help="locate each crossing of |mu| = 1 by bisection between its two designs (to a thousandth "
                        "of the grid step; about 10 more trims per crossing), written to OUT/design_boundary.json")
    d.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_optimize(sub, fmt, common)


def _add_optimize(sub, fmt, common) -> None:
    o = sub.add_parser("optimize-design", help="least level-flight power with every |Floquet multiplier| bounded",
                       formatter_class=fmt,
                       description="Minimise the cycle-mean input power of the level trim at --speed (tail pitch and "
                                   "flapping frequency free) over vehicle-file keys, subject to every non-trivial "
                                   "|Floquet multiplier| <= --max-multiplier; SLSQP with exact sensitivities "
                                   "(checked against finite differences); the optimum verified by a fresh trim and "
                                   "Floquet analysis. Writes OUT/design_opt.json.")
    common(o, scenario=True, json_flag=True)
    o.add_argument("--free", action="append", required=True, metavar="KEY",
                   help="a vehicle-file key to optimise (repeat), e.g. flapping.twist_phase_deg; bounds from the "
                        f"file's plausible range and limits; KEY one of {', '.join(valid_design_keys())}")
    o.add_argument("--objective", choices=["power"], default="power", help="the minimised cycle mean")
    o.add_argument("--speed", type=float, default=8.0, help="level-flight mean airspeed [m/s]")
    o.add_argument("--max-multiplier", type=float, default=0.9,
                   help="bound on every non-trivial |Floquet multiplier| [-] (per wingbeat)")
    o.add_argument("--max-iter", type=int, default=80, help="optimiser iterations at most")
    o.add_argument("--no-gradient-check", action="store_true",
                   help="skip the finite-difference check of the exact gradients at the start")
    o.add_argument("--no-progress", action="store_true", help="no per-iteration lines on stderr")


def _summary(res, out: Path, files: dict, bisected=None) -> str:
    c = res.to_json()["counts"]
    lines = [f"design map -> {out}: {c['designs']} designs over {', '.join(res.vary)} at {res.spec.speed_mps:g} m/s; "
             f"{c['success']} trimmed and analysed, {c['stable']} stable, {c['failed']} failed; chunks: "
             f"{res.computed} computed, {res.reused} reused ({res.scheduler})"]
    for b in (bisected if bisected is not None else res.boundary()):
        at = ", ".join(f"{k} = {v:g}" for k, v in b["at"].items())
        if bisected is None:
            how = "; linear between designs, --bisect-boundary to locate it"
        elif b.get("bracket"):
            how = (f"; bisected, {b['status']}, bracket [{b['bracket'][0]:.6g}, {b['bracket'][1]:.6g}], "
                   f"linear estimate {b['interpolated']:.6g}")
        else:
            how = f"; linear between designs ({b['status']})"
        lines.append(f"  stability boundary (|mu| = 1): {b['key']} = {b['value']:.6g}{' at ' + at if at else ''} "
                     f"({b['direction']} with increasing {b['key']}{how})")
    if not res.boundary():
        lines.append(f"  no crossing of |mu| = 1 along any axis ({c['stable']} of {c['success']} analysed designs "
                     "stable)")
    for d in res.designs:
        if not d["success"]:
            vals = ", ".join(f"{k} = {v:g}" for k, v in d["values"].items())
            lines.append(f"  FAILED {vals}: {d['reason'][:200]}")
    lines.append(f"  files: {files['csv']}, {files['json']}, {files['png']}")
    return "\n".join(lines)


def _cmd_design_map(args) -> int:
    spec = design_spec(args.vary, vehicle=args.config, scenario=args.scenario, speed_mps=args.speed,
                       chunk_size=args.chunk_size, case=args.case)
    try:
        check_scheduler(args.scheduler, args.workers)
    except ImportError as exc:
        print(f"ornithopter-ocp design-map: error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    res = design_map(spec, out=out, scheduler=args.scheduler, workers=args.workers,
                     progress=not args.no_progress, say=lambda m: print(m, file=sys.stderr, flush=True))
    png = out / "design_map.png"
    files = {"csv": out / "design_map.csv", "json": out / "design_map.json", "png": png}
    data = res.to_json()
    bisected = None
    bfile = out / "design_boundary.json"
    if args.bisect_boundary:
        say = (lambda m: None) if args.no_progress else (lambda m: print(m, file=sys.stderr, flush=True))
        bisected = data["boundary_refined"] = refine_boundary(res, progress=say)
        write_json(bfile, {"spec_key": res.spec.key(), "boundary": bisected})
        files["json"] = f"{files['json']}, {bfile}"
    elif bfile.exists():  # an earlier map's bisection in this folder: not this map's
        bfile.unlink()
    save_figure(plot_design_map(data), png)
    if args.json:
        print(json.dumps(to_jsonable(data)))
    else:
        print(_summary(res, out, files, bisected))
    failed = len(res.designs) - res.success_count
    if failed:
        print(f"ornithopter-ocp design-map: error: {failed} of {len(res.designs)} designs not trimmed or not "
              "analysed (recorded with their reason in design_map.csv)", file=sys.stderr)
        return 2
    return 0


def _opt_summary(res, path: Path) -> str:
    v = res.verification
    lines = [f"optimize-design -> {path}: {'VERIFIED' if res.success else 'NOT verified'} ({res.reason})",
             f"  power at {res.speed_mps:g} m/s: {res.power_before_W:.5f} W (reference) -> {res.power_after_W:.5f} W "
             f"({abs(100 * res.power_reduction):.2f} % {'lower' if res.power_reduction >= 0 else 'higher'})",
             f"  max |mu|: {max(m['abs'] for m in res.multipliers_before):.5f} -> "
             f"{v.get('max_abs_multiplier', float('nan')):.5f} (bound {res.max_multiplier:g})"]
    for k, val in res.optimum_values.items():
        lines.append(f"  {k}: {res.start_values[k]:.6g} -> {val:.6g} (bounds {res.bounds[k][0]:g} .. {res.bounds[k][1]:g})")
    if res.gradient_check:
        lines.append(f"  gradient check (central differences): max relative error {res.gradient_check['max_rel_error']:.2e}")
    lines.append(f"  {res.optimizer['iterations']} SLSQP iterations, {res.optimizer['trim_evaluations']} trims, "
                 f"{res.runtime_s:.1f} s")
    return "\n".join(lines)


def _cmd_optimize_design(args) -> int:
    say = (lambda m: None) if args.no_progress else (lambda m: print(m, file=sys.stderr, flush=True))
    res = optimize_design(args.free, vehicle=args.config, scenario=args.scenario, speed_mps=args.speed,
                          max_multiplier=args.max_multiplier, objective=args.objective, max_iter=args.max_iter,
                          check_gradients=not args.no_gradient_check, say=say, raise_on_failure=False)
    out = Path(args.out)
    path = write_json(out / "design_opt.json", res.to_json())
    if args.json:
        print(json.dumps(to_jsonable(res.to_json())))
    else:
        print(_opt_summary(res, path))
    if not res.success:
        print(f"ornithopter-ocp optimize-design: error: the optimum was not verified: {res.reason}", file=sys.stderr)
        return 2
    return 0


DESIGN_HANDLERS = {"design-map": _cmd_design_map, "optimize-design": _cmd_optimize_design}
