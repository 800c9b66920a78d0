"""``ornithopter-ocp track``: a planned level-up tracked by the time-varying LQR or the predictive controller on
the scenario's model-error and gust cases (its parser and its handler)."""

from __future__ import annotations

import sys

from ..control.predictive import CONTROLLERS, MpcSettings
from ..control.predictive.controller import JACOBIANS, MPC_MINIMA
from ..control.predictive.setup import STEPS_PER_PERIOD
from ..study.stages_track import track_stage
from .common import context_of, emit, scenario_default, shipped_value
from .trims import given_trim, note_lines

__all__ = ["add_track_command", "TRACK_HANDLERS"]

_MPC = MpcSettings()
#: the settings' fields and their flags
_FLAGS = {"updates_per_beat": "--updates-per-beat", "horizon_beats": "--horizon-beats", "substeps": "--substeps",
          "iterations": "--sqp-iterations", "max_commanded_rate": "--max-commanded-rate", "jacobians": "--jacobians",
          "disturbance_window": "--disturbance-window", "disturbance_gain": "--disturbance-gain"}


def add_track_command(sub, fmt, common, trim_file) -> None:
    """Add ``track`` to ``sub`` (``common`` and ``trim_file`` add the shared flags)."""
    tr = sub.add_parser("track", help="a planned level-up tracked under model error and a gust: time-varying LQR or "
                        "predictive control", formatter_class=fmt,
                        description="Plan the scenario's level-up from the paper trim (or --trim), then fly it on the "
                        "nominal vehicle, with the total mass and the body mass centre off and through a gust, under "
                        "the time-varying LQR (lqr) or the nonlinear model predictive controller (mpc: a real-time "
                        "iteration per update, structured QP by HPIPM, the servo's travel and rate as constraints). "
                        "Both use the nominal model; the plant is flown independently.")
    common(tr, scenario=True, json_flag=True, guarded_out=True)
    trim_file(tr)
    tr.add_argument("--controller", choices=list(CONTROLLERS), default="mpc",
                    help="lqr: the time-varying LQR about the plan; mpc: receding-horizon predictive control")
    climb = shipped_value("levelup", "target_altitude_m") - shipped_value("trim", "altitude_m")
    tr.add_argument("--target-altitude", type=float, default=None, help="final altitude [m] (default: the trim's "
                    f"altitude plus the scenario's climb, {climb:+.4g} m)")
    tr.add_argument("--duration", type=float, default=None,
                    help=f"[s], whole wingbeats ({scenario_default('levelup', 'duration_s', 's')})")
    divisors = _divisors()
    tr.add_argument("--updates-per-beat", type=int, default=_MPC.updates_per_beat,
                    help=f"mpc: control updates (and horizon intervals) per wingbeat, a divisor of {STEPS_PER_PERIOD} "
                         f"(accepted: {', '.join(map(str, divisors[:-1]))} or {divisors[-1]})")
    tr.add_argument("--horizon-beats", type=int, default=_MPC.horizon_beats,
                    help=f"mpc: wingbeats ahead ({_at_least('horizon_beats')})")
    tr.add_argument("--substeps", type=int, default=_MPC.substeps,
                    help=f"mpc: RK4 steps of its model per interval ({_at_least('substeps')})")
    tr.add_argument("--sqp-iterations", type=int, default=_MPC.iterations,
                    help=f"mpc: SQP steps per update, 1: the real-time iteration ({_at_least('iterations')})")
    tr.add_argument("--jacobians", choices=list(JACOBIANS), default=_MPC.jacobians,
                    help="mpc: the QP's dynamics linearised along the planned flight (computed once; the nonlinear "
                         "map at the iterate) or at each iterate (the full Gauss-Newton step)")
    tr.add_argument("--max-commanded-rate", type=float, default=_MPC.max_commanded_rate,
                    help="mpc: a cost on the rate asked of the tail servo, |u - s| / tau, with this Bryson deviation "
                         "[rad/s] (accepted: a finite rate > 0 rad/s; default: none, the tracking LQR's cost alone; "
                         "the rate limit is a constraint)")
    tr.add_argument("--disturbance-window", type=int, default=_MPC.disturbance_window,
                    help="mpc: wingbeats of the running median of its prediction errors that estimates the model "
                         f"error (offset-free: the estimate in the prediction and the cost-to-go); 0: no estimate "
                         f"(accepted: an integer >= 0; default: {_MPC.disturbance_window} wingbeats)")
    tr.add_argument("--disturbance-gain", type=float, default=_MPC.disturbance_gain,
                    help="mpc: the gain of the filter after the median, in (0, 1] [per wingbeat] (default: "
                         f"{_MPC.disturbance_gain:g} per wingbeat)")


def _divisors() -> list[int]:
    """The accepted updates per wingbeat: the divisors of the reference's steps per wingbeat, from the smallest."""
    return [d for d in range(MPC_MINIMA["updates_per_beat"], STEPS_PER_PERIOD + 1) if STEPS_PER_PERIOD % d == 0]


def _at_least(field: str) -> str:
    """The accepted range of an integer setting of the predictive controller."""
    return f"accepted: an integer >= {MPC_MINIMA[field]}"


def _cmd_track(args) -> int:
    """``ornithopter-ocp track`` (0: every check passed, 2: a check failed)."""
    w = args.disturbance_window
    if w is not None and w < 0:  # the flag's 0 is the settings' None (no estimate)
        raise ValueError(f"--disturbance-window = {w}; expected an integer >= 0 [wingbeats] (0: no estimate)")
    try:  # before the trim; the error names the flag
        settings = MpcSettings(updates_per_beat=args.updates_per_beat, horizon_beats=args.horizon_beats,
                               substeps=args.substeps, iterations=args.sqp_iterations,
                               max_commanded_rate=args.max_commanded_rate, jacobians=args.jacobians,
                               disturbance_window=args.disturbance_window or None,
                               disturbance_gain=args.disturbance_gain)
    except ValueError as exc:
        msg = str(exc)
        for field, flag in _FLAGS.items():
            msg = msg.replace(f"MpcSettings.{field}", flag)
        raise ValueError(msg) from None
    if STEPS_PER_PERIOD % settings.updates_per_beat:
        divisors = _divisors()
        raise ValueError(f"--updates-per-beat {settings.updates_per_beat}; expected a divisor of {STEPS_PER_PERIOD} "
                         f"(the reference's RK4 steps per wingbeat): one of {divisors}")
    ctx = context_of(args)
    given_trim(args, ctx)
    res = track_stage(ctx, controller=args.controller, settings=settings, target_altitude=args.target_altitude,
                      duration=args.duration)
    emit(args, "\n".join([res.summary] + note_lines(getattr(ctx.start_trim, "notes", ()))), res.data)
    if res.exit_code:
        print("ornithopter-ocp track: error: " + res.value.record.describe(), file=sys.stderr)
    return res.exit_code


TRACK_HANDLERS = {"track": _cmd_track}
