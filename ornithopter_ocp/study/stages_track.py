"""``ornithopter-ocp track``: the level-up plan tracked on the model-error and gust cases by one controller (the
time-varying LQR or the predictive controller), written to ``track_<controller>.json`` and ``.png``."""

from __future__ import annotations

import sys

from tqdm.auto import tqdm

from ..control.predictive import ControllerTracking, MpcSettings, predictive_setup, track_controller
from ..control.stabilize.law import Gust
from ..control.stabilize.track import default_cases
from ..plotting import plot_tracking
from .context import StageResult, StudyContext
from .stages_trim import paper_trim

__all__ = ["track_stage", "TRACK_TARGETS"]

#: the predictive controller's targets: update time in wingbeats (the median one, its 95th percentile two)
TRACK_TARGETS = {"median_s": 1.0, "p95_s": 2.0}


def _summary(res: ControllerTracking, plan_source: str) -> list[str]:
    st = res.solve_time_s
    name = {"lqr": "time-varying LQR", "mpc": "predictive control"}[res.controller]
    lines = [f"track ({name}, {plan_source}): {res.record.describe()}",
             f"  update time median {st['median'] * 1e3:.2f} ms, p95 {st['p95'] * 1e3:.2f} ms, max "
             f"{st['max'] * 1e3:.2f} ms over {res.solve_times.size} updates; the tail servo's rate limit "
             f"{res.rate_limit:.2f} rad/s"]
    for r in res.rows():
        lines.append(f"    {r['case']:<22} final altitude error {r['final_altitude_error_m']:+.4f} m, largest deviation "
                     f"{r['max_altitude_deviation_m']:.4f} m, largest tail rate asked {r['max_tail_rate_rad_s']:.2f} "
                     "rad/s")
    return lines


def track_stage(ctx: StudyContext, *, controller: str, settings: MpcSettings | None = None,
                target_altitude: float | None = None, duration: float | None = None) -> StageResult:
    """Plan the scenario's level-up from the paper trim (or ``ctx.start_trim``) and track it by ``controller``.

    Parameters
    ----------
    ctx : StudyContext
        Its scenario's ``[levelup]`` (target, duration) and ``[stabilize]`` (gust, model errors).
    controller : {"lqr", "mpc"}
        The tracking controller.
    settings : MpcSettings, optional
        The predictive controller's settings.
    target_altitude : float, optional
        [m] (default: the trim's altitude plus the scenario's climb).
    duration : float, optional
        [s] (default: the scenario's).
    """
    trim = ctx.start_trim if ctx.start_trim is not None else paper_trim(ctx.model, ctx.scenario, search_others=False)
    lv, s = ctx.scenario.levelup, ctx.scenario.stabilize
    start = float(ctx.model.altitude_of(trim.x0))
    target = lv.target_altitude_m + start - ctx.scenario.trim.altitude_m if target_altitude is None else target_altitude
    setup = predictive_setup(ctx.model, trim, target_altitude=target,
                             duration=lv.duration_s if duration is None else duration, settings=settings,
                             progress=sys.stderr if ctx.progress else None)
    cases = default_cases(s.mass_error, s.mass_centre_error_m, Gust(s.gust_amplitude_mps, s.gust_duration_s,
                                                                     s.gust_start_s))
    bar = tqdm(total=len(cases), desc=f"track ({controller})", unit="case", disable=not ctx.progress, file=sys.stderr)
    try:
        res = track_controller(setup, controller, cases=cases,
                               progress=lambda name: (bar.set_postfix_str(name), bar.update(1)))
    finally:
        bar.close()
    data = res.to_json(histories=True)
    st = res.solve_time_s
    T = setup.trim.period_s
    data["targets"] = {k: {"value": st[k[:-2]], "target": v * T, "met": bool(st[k[:-2]] < v * T)}
                       for k, v in TRACK_TARGETS.items()} if controller == "mpc" else {}
    data["plan"] = {"start_altitude_m": start, "target_altitude_m": target, "duration_s": setup.duration,
                    "source": "planned here" if setup.plan is not None else "given"}
    name = f"track_{controller}"
    ctx.save_figure(plot_tracking(data), f"{name}.png")
    ctx.write_json(f"{name}.json", data)
    lines = [f"{name} -> {ctx.out}"] + _summary(res, f"level-up {start:g} -> {target:g} m in {setup.duration:g} s")
    return StageResult("track", "\n".join(lines), ctx.take_files(), data, res, 0 if res.success else 2)
