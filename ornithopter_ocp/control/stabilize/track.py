"""Tracking a planned manoeuvre: a time-varying LQR around the planned flight, re-flown with model error.

The reference is the plan's tail-pitch schedule flown by CVODES on the nominal model from the trim's start
(the planned flight itself, at every RK4 stage time). Along it, the Riccati differential equation of the
linearisation (states ``z_E, theta, u, w, q`` by default: the altitude is fed back too) is integrated
backwards with RK4 from the periodic LQR solution of the trim orbit at the end (the manoeuvre ends back on
the orbit, at the start's flapping phase). The law ``delta = delta_ref(t) + K(t)(x - x_ref(t))`` is then
flown against the open-loop schedule on perturbed vehicles: the total mass scaled (every part), the body
mass centre moved, a gust.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...core.record import Check, SolveRecord
from ...core.result import Result
from ...vehicle.actuated import wind_twin
from .law import FeedbackLaw, Flight, Gust, fly
from .tracking_riccati import tracking_riccati

__all__ = ["TRACKING_STATES", "TrackingCase", "TrackingResult", "tracking_law", "track_plan", "scaled_mass",
           "default_cases", "TRACKING_INTEGRAL"]

#: the fed-back states of the tracking law (the altitude included)
TRACKING_STATES = ("z_E", "theta", "u", "w", "q")
#: the state whose error the tracking law also integrates
TRACKING_INTEGRAL = "z_E"


@dataclass(frozen=True)
class TrackingCase:
    """One perturbed re-flight: total mass factor, body mass-centre shift [m], an optional gust."""

    name: str
    mass_factor: float = 1.0
    mass_centre_shift_m: float = 0.0
    gust: Gust | None = None

    def to_json(self) -> dict:
        """``name``, ``mass_factor``, ``mass_centre_shift_m``, ``gust``."""
        return {"name": self.name, "mass_factor": self.mass_factor, "mass_centre_shift_m": self.mass_centre_shift_m,
                "gust": self.gust.to_json() if self.gust else None}


def default_cases(mass_error: float, mass_centre_error: float, gust: Gust) -> tuple[TrackingCase, ...]:
    """Nominal, mass +/- ``mass_error`` (fraction), mass centre +/- ``mass_centre_error`` [m], the gust.

    Parameters
    ----------
    mass_error : float
        Relative mass error (fraction).
    mass_centre_error : float
        Mass-centre error [m].
    gust : Gust
        The gust case.
    """
    pct, mm = 100 * mass_error, 1e3 * mass_centre_error
    return (TrackingCase("nominal"), TrackingCase(f"mass +{pct:g} %", 1 + mass_error),
            TrackingCase(f"mass -{pct:g} %", 1 - mass_error),
            TrackingCase(f"mass centre +{mm:g} mm", mass_centre_shift_m=mass_centre_error),
            TrackingCase(f"mass centre -{mm:g} mm", mass_centre_shift_m=-mass_centre_error),
            TrackingCase(f"gust {gust.amplitude:g} m/s at {gust.start:g} s", gust=gust))


def scaled_mass(vehicle, factor: float):
    """The vehicle with every part's mass scaled by ``factor`` (the mass centres and radii of gyration kept).

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle.
    factor : float
        Mass scale factor.
    """
    if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
        raise ValueError(f"mass factor = {factor!r}; expected a finite number > 0")
    return vehicle.replace(body={"mass": vehicle.body.mass * factor}, wing={"mass": vehicle.wing.mass * factor},
                           tail={"mass": vehicle.tail.mass * factor})


def tracking_law(model, trim, schedule, terminal, *, weights, steps_per_period: int = 64,
                 states=TRACKING_STATES, integral: str | None = TRACKING_INTEGRAL) -> FeedbackLaw:
    """The time-varying LQR around the flight of ``schedule`` from ``trim.x0`` (nominal model).

    Parameters
    ----------
    model : Model
    trim : TrimResult
        The start (and end) orbit.
    schedule : TailSchedule
        The planned tail pitch over whole wingbeats.
    terminal : PeriodicLqr
        The periodic LQR of the trim with the same ``states``: its P at phase 0 ends the Riccati equation.
    weights : LqrWeights
    steps_per_period : int
        RK4 steps per wingbeat (the law's table is at every RK4 stage time).
    states : sequence of str
        The fed-back states.
    integral : str or None
        A state whose error is integrated too (default the altitude ``z_E``: no steady altitude error under
        a constant model error); ``terminal`` must have the same integral action.

    Returns
    -------
    FeedbackLaw
        The time-varying tail feedback about the planned flight.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> from ornithopter_ocp.control.stabilize.stabilization import (TRACKING_INTEGRAL, TRACKING_STATES,
    ...                                                              default_cases, tracking_weights)
    >>> plan = oo.plan_altitude_change(model, trim, target_altitude=11.0, duration=5.0, progress=None)
    >>> weights = tracking_weights()
    >>> terminal = oo.periodic_lqr(model, trim, weights=weights, states=TRACKING_STATES, integral=TRACKING_INTEGRAL)
    >>> law = oo.tracking_law(model, trim, oo.TailSchedule.linear(plan.t_s, plan.tail_pitch), terminal,
    ...                       weights=weights, states=TRACKING_STATES)
    >>> flight = oo.fly(model, law, trim.x0, 5.0, p=trim.p)
    """
    ric = tracking_riccati(model, trim, schedule, terminal, weights=weights, steps_per_period=steps_per_period,
                           states=tuple(states), integral=integral)
    K, th = ric.K, ric.t
    ni = 0 if integral is None else 1
    return FeedbackLaw(states=tuple(states), state_index=ric.rows, t_gain=th, K=K[:, ni:], t_ref=th,
                       x_ref=ric.X[:, list(ric.rows)].T, delta_ref=ric.tail_pitch, period=None,
                       tail_lower=terminal.tail_lower, tail_upper=terminal.tail_upper, integral_of=integral, K_integral=K[:, 0] if ni else None,
                       name="time-varying LQR")


@dataclass(frozen=True, kw_only=True)
class TrackingResult(Result):
    """Open- and closed-loop re-flights of a plan under model error.

    Attributes
    ----------
    target_altitude : float
        [m].
    cases : tuple of TrackingCase
    open_loop, closed_loop : tuple of Flight
        One per case.
    law : FeedbackLaw
        The time-varying LQR.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> plan = oo.plan_altitude_change(model, trim, target_altitude=11.0, duration=5.0, progress=None)
    >>> result = oo.stabilize(model, trim, schedule=oo.TailSchedule.linear(plan.t_s, plan.tail_pitch),
    ...                       target_altitude=11.0)
    >>> tracking = result.tracking                          # the plan flown under mass and mass-centre errors
    """

    target_altitude: float
    cases: tuple
    open_loop: tuple
    closed_loop: tuple
    law: FeedbackLaw

    def rows(self) -> list[dict]:
        """Per case: final-altitude errors open/closed [m], their ratio, the largest tail deviation."""
        out = []
        for c, fo, fc in zip(self.cases, self.open_loop, self.closed_loop):
            eo, ec = fo.altitude[-1] - self.target_altitude, fc.altitude[-1] - self.target_altitude
            out.append({**c.to_json(), "open_loop_final_altitude_error_m": float(eo),
                        "closed_loop_final_altitude_error_m": float(ec),
                        "improvement": float(abs(eo) / abs(ec)) if ec != 0 else math.inf,
                        "closed_loop_max_tail_deviation_rad": float(np.abs(fc.tail_pitch - self.law.delta_ref[::2]
                                                                           [:fc.t.size]).max()),
                        "closed_loop_limit_violation_rad": fc.limit_violation,
                        "closed_loop_saturated_fraction": fc.saturated_fraction})
        return out

    @property
    def worst_ratio(self) -> float:
        """Smallest |open-loop error| / |closed-loop error| over the model-error cases (not the nominal one)."""
        r = [row["improvement"] for row in self.rows() if row["name"] != "nominal"]
        return float(min(r)) if r else math.nan

    @property
    def record(self) -> SolveRecord:
        """Every flight of every case flown to its end with a finite altitude."""
        bad = sum(int(np.count_nonzero(~np.isfinite(np.asarray(f.altitude, float))))
                  for f in self.open_loop + self.closed_loop)
        return SolveRecord(converged=True, status="tracked", method="time-varying LQR re-flights", checks=(
            Check(name="finite", value=float(bad), tolerance=0.0,
                  description="non-finite altitude samples over the open- and closed-loop flights"),))

    def json_fields(self, *, histories: bool = False) -> dict:
        """The table (and, with ``histories``, every flight's altitude and tail pitch every wingbeat).

        Parameters
        ----------
        histories : bool
            Include every flight's history.
        """
        d = {"target_altitude_m": self.target_altitude, "table": self.rows(), "worst_improvement": self.worst_ratio,
             "law": {"states": list(self.law.states), "interpolation": "linear", "samples": int(self.law.t_gain.size),
                     "law": "delta = delta_plan(t) + K(t) (x - x_plan(t)), x = (" + ", ".join(self.law.states) + ")"}}
        if histories:
            d["flights"] = [{"case": c.name, "open_loop": _thin(fo), "closed_loop": _thin(fc)}
                            for c, fo, fc in zip(self.cases, self.open_loop, self.closed_loop)]
        return d


def _thin(f: Flight) -> dict:
    k = f.steps_per_period
    return {"t_s": f.t[::k], "altitude_m": f.altitude[::k], "tail_pitch_rad": f.tail_pitch[::k]}


def track_plan(model, trim, schedule, *, target_altitude: float, terminal, weights, cases,
               steps_per_period: int = 64, models=None, states=TRACKING_STATES) -> TrackingResult:
    """Re-fly ``schedule`` open loop and under its time-varying LQR on each perturbed vehicle.

    Parameters
    ----------
    model : Model
        The nominal model (no wind inputs).
    trim : TrimResult
    schedule : TailSchedule
        The plan (linear, whole wingbeats).
    target_altitude : float
        [m].
    terminal : PeriodicLqr
        The trim's periodic LQR with :data:`TRACKING_STATES`.
    weights : LqrWeights
    cases : sequence of TrackingCase
    steps_per_period : int
    models : dict, optional
        Cache of wind models by mass factor (reused between calls).
    states : sequence of str
        The fed-back states (``terminal``'s; with servos in the model, their deflections too).

    Returns
    -------
    TrackingResult
        Each case flown open loop and with the tracking law.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> from ornithopter_ocp.control.stabilize.stabilization import (TRACKING_INTEGRAL, TRACKING_STATES,
    ...                                                              default_cases, tracking_weights)
    >>> plan = oo.plan_altitude_change(model, trim, target_altitude=11.0, duration=5.0, progress=None)
    >>> weights = tracking_weights()
    >>> terminal = oo.periodic_lqr(model, trim, weights=weights, states=TRACKING_STATES, integral=TRACKING_INTEGRAL)
    >>> tracked = oo.track_plan(model, trim, oo.TailSchedule.linear(plan.t_s, plan.tail_pitch), target_altitude=11.0,
    ...                         terminal=terminal, weights=weights, cases=default_cases(0.1, 0.005, oo.Gust(1.0, 0.5, 1.0)),
    ...                         states=TRACKING_STATES)
    """
    if not (isinstance(target_altitude, (int, float)) and math.isfinite(target_altitude)):
        raise ValueError(f"target_altitude = {target_altitude!r}; expected a finite altitude [m]")
    law = tracking_law(model, trim, schedule, terminal, weights=weights, steps_per_period=steps_per_period,
                       states=tuple(states), integral=terminal.integral)
    H = float(law.t_gain[-1])
    models = {} if models is None else models
    ip = model.description.index("params", "mass_centre_x")
    opened, closed = [], []
    for c in cases:
        if c.mass_factor not in models:
            models[c.mass_factor] = wind_twin(model, scaled_mass(model.vehicle, c.mass_factor))
        m = models[c.mass_factor]
        p = np.array(trim.p, float)
        p[ip] += c.mass_centre_shift_m
        for lw, acc in ((law.open_loop(), opened), (law, closed)):
            acc.append(fly(m, lw, trim.x0, H, p=p, wind=c.gust, steps_per_period=steps_per_period,
                           name=f"{c.name}, {lw.name}"))
    return TrackingResult(target_altitude=float(target_altitude), cases=tuple(cases), open_loop=tuple(opened),
                          closed_loop=tuple(closed), law=law)
