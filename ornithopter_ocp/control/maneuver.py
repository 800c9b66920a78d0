"""Level-up manoeuvre: a replay of tail-pitch steps, and (through the planner) the optimal manoeuvre.

``replay`` flies the trim with tail-pitch steps at given times (the paper's Fig. 9 gives the times, not
the sizes). The optimal manoeuvre is :func:`ornithopter_ocp.control.planner.planner.plan_altitude_change`;
``optimal_levelup`` and ``optimal_levelup_free_time`` keep the earlier names working.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from ..analysis.simulate import simulate
from ..core.record import Check, SolveRecord
from ..core.result import Result
from ..vehicle.tail_schedule import TailSchedule
from .planner.nlp import DEFAULT_RATE_SCALE
from .planner.planner import PlanError, PlannerSettings, PlanResult, plan_altitude_change

__all__ = ["ManeuverError", "ManeuverResult", "replay", "plan_cost", "cost_of", "optimal_levelup",
           "optimal_levelup_free_time"]

#: the earlier name of the planner's failure
ManeuverError = PlanError


@dataclass(frozen=True)
class ManeuverResult(Result):
    """A flown manoeuvre's time history (a replay)."""

    name: str
    t: np.ndarray
    tail_pitch: np.ndarray
    interpolation: str
    altitude: np.ndarray
    airspeed: np.ndarray
    theta: np.ndarray
    x_e: np.ndarray
    cost: float | None = None
    info: dict = field(default_factory=dict)

    PLOT = "plot_trajectory"

    @property
    def record(self) -> SolveRecord:
        """The replay's outcome: the altitude finite over the flight."""
        return SolveRecord(converged=True, status="flown", method="replay", checks=(
            Check(name="finite", value=float(np.count_nonzero(~np.isfinite(np.asarray(self.altitude, float)))), tolerance=0.0,
                  description="non-finite altitude samples over the flight"),))

    def json_fields(self) -> dict:
        """Public JSON: ``t_s``, ``tail_pitch_rad`` (+ ``interpolation``), ``altitude_m``, ``final_altitude_m``, ..."""
        return {"name": self.name, "t_s": self.t,
                "tail_pitch_rad": self.tail_pitch, "interpolation": self.interpolation, "altitude_m": self.altitude,
                "airspeed_mps": self.airspeed, "theta_rad": self.theta, "x_E_m": self.x_e,
                "final_altitude_m": float(self.altitude[-1]), "max_altitude_m": float(self.altitude.max()),
                "cost": self.cost, **self.info}


def plan_cost(t: np.ndarray, delta: np.ndarray, altitude: np.ndarray, delta_trim: float, target: float,
              settings: PlannerSettings = PlannerSettings(), period: float = 0.125) -> float:
    """The planner's objective evaluated on a sampled history (mean over the horizon: effort by the
    trapezoidal rule, rate by differences, overshoot of the altitude beyond the target at the wingbeat
    boundaries), so that a replay and a plan compare on the same scale."""
    t = np.asarray(t, float)
    H = t[-1] - t[0]
    trap = lambda y: float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t))) / H  # noqa: E731
    effort = trap((np.asarray(delta) - delta_trim) ** 2) / settings.tail_range**2
    rate = np.diff(delta) / np.diff(t)
    scale = settings.rate_scale if settings.rate_scale is not None else (
        settings.rate_limit if settings.rate_limit is not None else DEFAULT_RATE_SCALE)
    rate_term = float(np.sum(rate**2 * np.diff(t))) / H / scale**2
    beats = np.arange(1, int(round(H / period)) + 1) * period + t[0]
    h_b = np.interp(beats, t, altitude)
    sign = 1.0 if target >= altitude[0] else -1.0
    over = float(np.mean(np.maximum(sign * (h_b - target), 0.0) ** 2)) / settings.altitude_scale**2
    return effort + settings.rate_weight * rate_term + settings.overshoot_weight * over


#: the earlier name of :func:`plan_cost`. Note: the earlier function summed unnormalised terms with
#: ``ManeuverWeights``; this one is the planner's O(1) objective (means over the horizon, scaled by the
#: bounds), so old five-argument calls now return numbers on that scale.
cost_of = plan_cost


def _settings(settings: PlannerSettings, old: dict) -> tuple[PlannerSettings, dict]:
    """The earlier keyword arguments folded into the settings: ``intervals_per_beat``, ``degree``,
    ``delta_range_deg`` and ``rate_limit_deg_s`` map onto :class:`PlannerSettings`; ``ipopt_options`` and
    ``raise_on_failure`` pass through; ``guess``, ``verify``, ``continuation_steps`` and ``proximal_weight`` (of
    the earlier solve strategies) are accepted with a warning and have no effect. Returns ``(settings, passed)``;
    any other keyword is an error, not silently ignored."""
    changes = {k: old.pop(k) for k in ("intervals_per_beat", "degree") if k in old}
    if "delta_range_deg" in old:
        changes["tail_range"] = math.radians(old.pop("delta_range_deg"))
    if "rate_limit_deg_s" in old:
        changes["rate_limit"] = math.radians(old.pop("rate_limit_deg_s"))
    passed = {k: old.pop(k) for k in ("ipopt_options", "raise_on_failure") if k in old}
    dropped = [k for k in ("guess", "verify", "continuation_steps", "proximal_weight") if k in old]
    for k in dropped:
        old.pop(k)
    if dropped:
        warnings.warn(f"{dropped}: options of the earlier level-up solver, ignored by the planner (it makes its own "
                      "initial guess and always verifies its plan)", DeprecationWarning, stacklevel=3)
    if old:
        raise TypeError(f"unexpected keyword arguments {sorted(old)}; the planner takes settings=PlannerSettings(...)")
    return (replace(settings, **changes) if changes else settings), passed


def replay(model, trim, *, steps_deg=(-4.0, 0.0), times=(7.5, 12.5), duration: float = 20.0,
           target_altitude: float | None = None, steps_per_period: int = 64,
           settings: PlannerSettings = PlannerSettings()) -> ManeuverResult:
    """From the trim, tail-pitch steps at ``times`` [s] to ``delta_trim + steps_deg`` [deg].

    Parameters
    ----------
    model : Model
    trim : TrimResult
    steps_deg : sequence of float
        Tail pitch relative to the trim from each time on [deg].
    times : sequence of float
        Step times [s].
    duration : float
        [s].
    target_altitude : float, optional
        For the cost (the planner's objective, :func:`plan_cost`) [m].
    steps_per_period : int
        RK4 steps per wingbeat.
    """
    if not getattr(trim, "success", False):
        raise ValueError("trim is not verified (success=False); expected a verified trim to replay from")
    if len(steps_deg) != len(times):
        raise ValueError(f"steps_deg = {steps_deg} for times = {times}; expected one step per time")
    late = [float(t) for t in times if t >= duration]
    if late:
        warnings.warn(f"replay: tail steps at {late} s lie at or beyond the {duration:g} s duration and are not "
                      "flown (the scenario's step times are the paper's, for its 20 s manoeuvre)", stacklevel=2)
    d = model.description
    d0 = trim.tail_pitch
    sched = TailSchedule.steps(d0, times, [d0 + math.radians(s) for s in steps_deg])
    sim = simulate(model, trim.x0, duration, sched, trim.p, steps_per_period=steps_per_period)
    alt = sim.outputs["altitude"]
    target = float(alt[-1]) if target_altitude is None else float(target_altitude)
    cost = plan_cost(sim.t, sim.tail_pitch, alt, d0, target, settings, trim.period_s)
    return ManeuverResult(name="replay", t=sim.t, tail_pitch=sim.tail_pitch, interpolation="zoh", altitude=alt,
                          airspeed=sim.outputs["airspeed"], theta=sim.x[:, d.index("states", "theta")],
                          x_e=sim.x[:, d.index("states", "x_E")], cost=cost,
                          info={"steps_deg": list(steps_deg), "step_times_s": list(times)})


def optimal_levelup(model, trim, *, target_altitude: float, duration: float = 20.0,
                    settings: PlannerSettings = PlannerSettings(), raise_on_failure: bool = True,
                    **old) -> PlanResult:
    """The optimal manoeuvre (the earlier name of :func:`~ornithopter_ocp.control.planner.planner.plan_altitude_change`)."""
    settings, passed = _settings(settings, dict(old, raise_on_failure=raise_on_failure))
    return plan_altitude_change(model, trim, target_altitude=target_altitude, duration=duration, settings=settings,
                                **passed)


def optimal_levelup_free_time(model, trim, *, durations, target_altitude: float,
                              settings: PlannerSettings = PlannerSettings(), **old) -> PlanResult:
    """The optimal manoeuvre with a free final time over whole-wingbeat ``durations`` [s]."""
    settings, passed = _settings(settings, dict(old))
    return plan_altitude_change(model, trim, target_altitude=target_altitude, duration=float(max(durations)),
                                settings=settings, free_durations=durations, **passed)
