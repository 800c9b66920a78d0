"""Tracking a planned heading change: a time-varying LQR at the wingbeat rate, flown against the open-loop plan
on vehicles that are not the one planned for.

The plan's beat maps (:class:`~ornithopter_ocp.control.heading.beats.BeatShooting`, the same RK4 and exact
derivatives the planner used) linearise the flight about the planned boundary states and knots:
``ds_{k+1} = A_k ds_k + G0_k dc_k + G1_k dc_{k+1}``. With the previous knot as a state, ``xi_k = (ds_k, dc_k)``,
the next knot is the input; the Riccati recursion runs backwards from the stationary solution of the straight
trim's beat map (the manoeuvre ends on it, and the same law holds it there). The law, once per beat at its
boundary::

    c_{k+1} = c_plan,k+1 + K_k (s_k - s_plan,k, c_k - c_plan,k, i_k)   (clipped to the servos' travel)

with ``i_k`` the integral of the altitude error, and the commands run linearly to it over the beat through the
servos. Anti-windup: the law sees at most :data:`TRACK_ALTITUDE_ERROR_LIMIT` of altitude error, and ``i`` is
clamped at :data:`TRACK_INTEGRAL_LIMIT`. Bryson weights: the deviations of
:data:`TRACK_MAX_DEVIATIONS` (altitude and heading included: the law brings both back) and the commands of
:data:`~ornithopter_ocp.control.stabilize.full_state.MAX_COMMAND`. Each case (mass scaled, mass centre moved) is
flown by CVODES (:class:`~ornithopter_ocp.control.heading.reflight.BeatFlyer`) open loop (the plan's knots) and
closed loop from the trim's start; the final error is the Bryson-weighted norm of the deviation from the plan's
final state (the flight's states only), 4 s after the manoeuvre by default (and at its end). A flight that
CVODES cannot finish (a diverging open loop) counts as an infinite error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from ...core.interrupts import interruptible
from ...core.record import Check, SolveRecord
from ...core.result import Result
from ..stabilize.full_state import MAX_COMMAND
from .beats import BeatShooting
from .reflight import BeatFlyer

__all__ = ["TRACK_MAX_DEVIATIONS", "TRACK_INTEGRAL_MAX", "HeadingTrackingLaw", "HeadingTracking", "heading_tracking_law",
           "track_heading_plan"]

#: Bryson's largest acceptable deviations of the tracked states (SI, radians)
TRACK_MAX_DEVIATIONS = {"z_E": 1.0, "phi": 0.15, "theta": 0.5, "psi": 0.1, "u": 3.0, "v": 0.5, "w": 3.0,
                        "p": 3.0, "q": 3.0, "r": 1.0}

#: Bryson's largest acceptable integral of the altitude error [m s]
TRACK_INTEGRAL_MAX = 5.0
#: the largest altitude error the law feeds back [m] and the clamp of its integral [m s] (anti-windup)
TRACK_ALTITUDE_ERROR_LIMIT = 0.3
TRACK_INTEGRAL_LIMIT = 2.0


@dataclass(frozen=True)
class HeadingTrackingLaw:
    """Gains ``K`` (beats, n_controls, n_states + n_controls), the stationary gain after the plan, the weights."""

    K: np.ndarray
    K_final: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    states: tuple
    controls: tuple


def _bryson(names, controls):
    q = []
    for s in names:
        q.append(1.0 / (MAX_COMMAND[s[:-len("_servo")]] if s.endswith("_servo") else TRACK_MAX_DEVIATIONS[s]) ** 2)
    return np.diag(q), np.diag([1.0 / MAX_COMMAND[c] ** 2 for c in controls])


def _augmented(A, G0, G1, iz: int, period: float):
    """The beat map of (ds, dc, integral of the altitude error) with the next knot as input."""
    n, m = A.shape[0], G0.shape[1]
    Aa = np.zeros((n + m + 1, n + m + 1))
    Aa[:n, :n], Aa[:n, n:n + m] = A, G0
    Aa[-1, iz], Aa[-1, -1] = period, 1.0
    Ba = np.zeros((n + m + 1, m))
    Ba[:n], Ba[n:n + m] = G1, np.eye(m)
    return Aa, Ba


def heading_tracking_law(model, trim, plan, *, steps_per_beat: int | None = None) -> HeadingTrackingLaw:
    """The wingbeat-rate time-varying LQR along a heading-change plan (see the module docstring).

    Parameters
    ----------
    model : Model6
        The 6-DOF model with servos the plan was made for.
    trim : TrimResult
        Its straight trim (the plan's start and end).
    plan : HeadingPlan
        A verified plan.
    steps_per_beat : int, optional
        RK4 steps per beat of the linearisation (default: the plan's).
    """
    M = steps_per_beat or plan.settings.steps_per_beat
    d = model.description
    st, ci = d.indices("states", plan.state_names), d.indices("controls", plan.controls)
    N, m = plan.beats, len(ci)
    S, C = plan.beat_states.T, plan.commands.T
    _, A, G0, G1 = BeatShooting(model, trim.p, trim.u, st, ci, N, M)(S[:, :-1], C[:, :-1], C[:, 1:])
    Q1, R = _bryson(plan.state_names, plan.controls)
    # the previous knot's deviation costs like a command; the altitude error's integral like TRACK_INTEGRAL_MAX
    Q = sla.block_diag(Q1, R, np.array([[1.0 / TRACK_INTEGRAL_MAX**2]]))
    iz, T = list(plan.state_names).index("z_E"), trim.period_s
    _, As, G0s, G1s = BeatShooting(model, trim.p, trim.u, st, ci, 1, M)(S[:, -1:], C[:, -1:], C[:, -1:])
    Aa, Ba = _augmented(As[0], G0s[0], G1s[0], iz, T)
    P = sla.solve_discrete_are(Aa, Ba, Q, R)
    K_final = -np.linalg.solve(R + Ba.T @ P @ Ba, Ba.T @ P @ Aa)
    K = np.empty((N, m, Aa.shape[0]))
    for k in range(N - 1, -1, -1):
        Aa, Ba = _augmented(A[k], G0[k], G1[k], iz, T)
        K[k] = -np.linalg.solve(R + Ba.T @ P @ Ba, Ba.T @ P @ Aa)
        P = Q + Aa.T @ P @ (Aa + Ba @ K[k])
        P = 0.5 * (P + P.T)
    return HeadingTrackingLaw(K=K, K_final=K_final, Q=Q, R=R, states=tuple(plan.state_names),
                              controls=tuple(plan.controls))


@dataclass(frozen=True, kw_only=True)
class HeadingTracking(Result):
    """Open- against closed-loop flights of a heading-change plan on perturbed vehicles.

    Attributes
    ----------
    cases : list of dict
        Per case: ``name``, ``mass_factor``, ``mass_centre_shift_m``, and for ``open_loop`` and ``closed_loop``
        the ``final_error`` (Bryson-weighted norm of the final deviation from the plan), ``heading_error_deg``,
        ``altitude_error_m``, ``max_commanded_rate_rad_s``; ``improvement`` = open / closed final error.
    record : SolveRecord
        Checks: every perturbed case improves at least ``min_improvement``-fold; no servo asked beyond its rate.
    """

    cases: list
    record: SolveRecord
    info: dict = field(default_factory=dict)

    @property
    def worst_improvement(self) -> float:
        """The smallest open / closed final-error ratio over the perturbed cases (inf without one)."""
        return min((c["improvement"] for c in self.cases if c["mass_factor"] != 1.0 or c["mass_centre_shift_m"]),
                   default=math.inf)

    def json_fields(self, **options) -> dict:
        """``cases``, ``worst_improvement``, ``record``, ``info``."""
        return {"cases": self.cases, "worst_improvement": self.worst_improvement, "record": self.record.to_json(),
                "info": self.info}


def _fly(fly: BeatFlyer, trim, plan, law, st, x_start, closed: bool, hold: int):
    """The plan and ``hold`` beats of straight flight after it, open loop (the knots, then the trim's commands) or
    closed loop (the time-varying law, then the stationary one); the deviations at every beat boundary."""
    S = np.vstack([plan.beat_states, np.repeat(plan.beat_states[-1:], hold, 0)])
    C = np.vstack([plan.commands, np.repeat(plan.commands[-1:], hold, 0)])
    K = np.concatenate([law.K, np.repeat(law.K_final[None], hold, 0)])
    servos = fly_servos(fly, trim)
    lo, hi = np.array([s.lower for s in servos]), np.array([s.upper for s in servos])
    iz = list(plan.state_names).index("z_E")
    x, c, integral = np.asarray(x_start, float), C[0].copy(), 0.0
    xs, cs, devs = [x], [c], []
    for k in range(S.shape[0] - 1):
        dev = np.concatenate([x[st] - S[k], c - C[k], [integral]])
        devs.append(dev)
        fed = dev.copy()  # the altitude error the law sees is limited (beyond it, the climb it asks for is the most)
        fed[iz] = np.clip(fed[iz], -TRACK_ALTITUDE_ERROR_LIMIT, TRACK_ALTITUDE_ERROR_LIMIT)
        c_next = np.clip(C[k + 1] + K[k] @ fed, lo, hi) if closed else C[k + 1]
        X, Cb = fly.beat(x, c, c_next)
        xs.extend(X)
        cs.extend(Cb)
        integral = float(np.clip(integral + fly.period * fed[iz], -TRACK_INTEGRAL_LIMIT, TRACK_INTEGRAL_LIMIT))
        x, c = X[-1], c_next
    devs.append(np.concatenate([x[st] - S[-1], c - C[-1], [integral]]))
    n = S.shape[0] - 1
    t = np.concatenate([[0.0], (np.arange(n)[:, None] + fly.frac[None, :]).ravel() * fly.period])
    return fly.flight(t, xs, cs), np.array(devs)


def fly_servos(fly, trim):
    """The servos of the trim's model, in the flyer's control order."""
    servos = {s.control: s for s in trim.model.options["servos"]}
    return [servos[c] for c in fly.controls]


def _summary(flight, devs, plan, law):
    """Errors at the end of the manoeuvre and at the end of the hold (the final ones)."""
    names = list(plan.state_names)
    ipsi, iz = names.index("psi"), names.index("z_E")
    n = len(law.states)  # the flight's state error (the previous knot and the integral are the law's states)
    norm = lambda dv: float(np.sqrt(dv[:n] @ law.Q[:n, :n] @ dv[:n]))  # noqa: E731
    end, last = devs[plan.beats], devs[-1]
    return {"final_error": norm(last), "heading_error_deg": math.degrees(float(last[ipsi])),
            "altitude_error_m": float(-last[iz]), "manoeuvre_end_error": norm(end),
            "manoeuvre_end_heading_error_deg": math.degrees(float(end[ipsi])),
            "manoeuvre_end_altitude_error_m": float(-end[iz]),
            "max_commanded_rate_rad_s": float(flight.commanded_rate.max()),
            "error_per_beat": [norm(dv) for dv in devs]}


def track_heading_plan(plan, trim, models, *, law: HeadingTrackingLaw, hold: float = 4.0,
                       min_improvement: float = 5.0, rtol: float = 1e-9) -> HeadingTracking:
    """Fly a plan open and closed loop on perturbed vehicles (see the module docstring).

    Parameters
    ----------
    plan : HeadingPlan
        A verified plan.
    trim : TrimResult
        The straight trim of the nominal model with servos (``trim.model``).
    models : sequence of (str, float, float, Model)
        Each case: name, mass factor, mass-centre shift [m] (added to the parameter ``mass_centre_x``), and its
        model with servos (the vehicle with that mass).
    law : HeadingTrackingLaw
    hold : float
        Straight flight on the new heading after the manoeuvre [s], whole wingbeats; the final error is at its
        end (the errors at the manoeuvre's end are reported too).
    min_improvement : float
        The smallest open / closed final-error ratio a perturbed case must show.
    rtol : float
        CVODES tolerance of the flights.
    """
    d = trim.model.description
    st = d.indices("states", plan.state_names)
    hold_beats = int(round(hold / trim.period_s))
    cases = []
    with interruptible() as guard:
        for name, factor, shift, model in models:
            p = np.asarray(trim.p, float).copy()
            p[list(trim.param_names).index("mass_centre_x")] += shift
            fly = BeatFlyer(model, p, trim.u, plan.controls, samples_per_beat=8, rtol=rtol, atol=rtol)
            row = {"name": name, "mass_factor": factor, "mass_centre_shift_m": shift}
            for mode, closed in (("open_loop", False), ("closed_loop", True)):
                try:
                    row[mode] = _summary(*_fly(fly, trim, plan, law, st, trim.x0, closed, hold_beats), plan, law)
                except RuntimeError as exc:  # CVODES could not finish the flight: it diverged
                    guard.check()
                    row[mode] = {"final_error": math.inf, "heading_error_deg": math.nan, "altitude_error_m": math.nan,
                                 "manoeuvre_end_error": math.nan, "max_commanded_rate_rad_s": math.nan,
                                 "failure": str(exc).splitlines()[0][:200]}
                guard.check()
            o, cl = row["open_loop"]["final_error"], row["closed_loop"]["final_error"]
            row["improvement"] = 0.0 if math.isinf(cl) else o / max(cl, 1e-300)
            cases.append(row)
    limit = min(s.rate_limit for s in trim.model.options["servos"])
    perturbed = [c for c in cases if c["mass_factor"] != 1.0 or c["mass_centre_shift_m"]]
    worst = min(c["improvement"] for c in perturbed) if perturbed else math.inf
    rate = max((c["closed_loop"]["max_commanded_rate_rad_s"] for c in cases
                if math.isfinite(c["closed_loop"]["max_commanded_rate_rad_s"])), default=0.0)
    checks = (Check(name="improvement", value=1.0 / worst, tolerance=1.0 / min_improvement,
                    description=f"closed / open final error of the worst perturbed case (at most 1/{min_improvement:g})"),
              Check(name="servo_rate", value=rate / limit, tolerance=1.0,
                    description="largest |command - deflection| / tau of the closed loops over the servo rate limit"))
    record = SolveRecord(converged=True, status="tracked", method="wingbeat-rate time-varying LQR, CVODES flights",
                         iterations=len(cases), checks=checks)
    return HeadingTracking(cases=cases, record=record,
                           info={"law": "c_{k+1} = c_plan + K_k (s_k - s_plan, c_k - c_plan, integral of the altitude "
                                        "error), once per wingbeat", "hold_s": hold_beats * trim.period_s,
                                 "bryson_deviations": dict(TRACK_MAX_DEVIATIONS),
                                 "bryson_commands_rad": dict(MAX_COMMAND), "bryson_integral_m_s": TRACK_INTEGRAL_MAX,
                                 "min_improvement": min_improvement})
