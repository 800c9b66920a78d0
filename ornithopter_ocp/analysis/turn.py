"""Turning flight: turn trims as relative periodic orbits of the 6-DOF model, and the turn branch to the tightest
turn.

A steady turn repeats every state in body axes over one wingbeat while the heading advances by the turn rate times
the period: x_E, y_E and psi are cyclic (nothing depends on them), so the trim's boundary-value problem is the
straight-flight one with one more target, the cycle-mean heading rate ``mean_turn_rate``. Level (zero mean climb)
at a given mean airspeed; coordinated by default (zero mean sideslip). Free: the tail pitch, the rudder (with a
fin), the differential flapping amplitude, and the flapping frequency as throttle. Without a fin there is no
rudder, and the sideslip is what the turn needs (not a target). A turn is reached by continuation in the turn rate
from the level trim at the same speed, each step warm-started from the last, and verified by CVODES like every
trim.

The turn branch continues further, in steps, until no trim exists or a free quantity reaches its bound; the
tightest turn is then bracketed by bisection of the last step, and every turn on the branch gets its Floquet
multipliers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..core.interrupts import interruptible
from ..core.record import Check, SolveRecord
from ..core.result import Result
from .modes import floquet
from .trim import TrimError, TrimProblem
from .trim_result import TrimResult

__all__ = ["turn_free", "turn_targets", "turn_problem", "turn_quantities", "turn_trim", "TurnBranch", "turn_branch",
           "TURN_STEP"]

#: the largest turn-rate step of the continuation to a turn [rad/s]
TURN_STEP = math.radians(15.0)


def turn_free(model) -> tuple[str, ...]:
    """The free quantities of a turn trim: tail pitch, rudder (with a fin), differential amplitude, frequency.

    Parameters
    ----------
    model : Model6
        The 6-DOF model.
    """
    if model.dof != 6:
        raise ValueError(f"a turn needs the six-degree-of-freedom model (dof = 6); got dof = {model.dof}")
    return tuple(n for n in ("tail_pitch", "rudder", "flap_differential") if n in model.control_names) + (
        "frequency",)


def turn_targets(model, coordinated: bool = True) -> tuple[str, ...]:
    """The targets of a turn trim: mean airspeed, zero mean climb, the mean turn rate, and (coordinated, with a
    rudder) zero mean sideslip.

    Parameters
    ----------
    model : Model6
    coordinated : bool
        Target zero mean sideslip (needs a rudder).
    """
    base = ("mean_airspeed", "mean_climb_rate", "mean_turn_rate")
    if coordinated and "rudder" in model.control_names:
        return base + ("mean_sideslip",)
    return base


def turn_problem(model, *, coordinated: bool = True, mesh=None) -> TrimProblem:
    """The turn trim problem (free quantities and targets as :func:`turn_free`, :func:`turn_targets`).

    Parameters
    ----------
    model : Model6
    coordinated : bool
        Zero mean sideslip (with a rudder).
    mesh : Mesh, optional
        Collocation mesh (the trim mesh by default).
    """
    targets = turn_targets(model, coordinated)
    free = turn_free(model)
    if len(free) != len(targets):  # without a rudder: tail pitch, differential and frequency for three targets
        free = tuple(f for f in free if f != "rudder")
    return TrimProblem(model, free=free, targets=targets, mesh=mesh)


def _values(problem: TrimProblem, speed: float, rate: float) -> list[float]:
    out = {"mean_airspeed": speed, "mean_climb_rate": 0.0, "mean_turn_rate": rate, "mean_sideslip": 0.0}
    return [out[t] for t in problem.targets]


def turn_quantities(model, trim: TrimResult) -> dict:
    """Cycle means of a turn: ``turn_rate_rad_s``, ``bank_rad``, ``sideslip_rad``, ``horizontal_speed_mps`` and the
    ground-track ``radius_m`` (horizontal speed / turn rate; infinite when straight).

    Parameters
    ----------
    model : Model6
    trim : TrimResult
        A trim of the model.
    """
    system = model.periodic_system()
    mesh = trim.mesh
    idx = mesh.collocation_index()
    xdot, y = system.mapped_flow(idx.size)(trim.t[idx][None, :], trim.X[:, idx], trim.orbit.p)
    xdot, y = np.asarray(xdot, float), np.asarray(y, float)
    w = mesh.quadrature_weights()
    names = system.description.output_names
    mean = {n: float(y[names.index(n)] @ w) for n in ("turn_rate", "bank", "sideslip")}
    vh = float(np.hypot(xdot[0], xdot[1]) @ w)
    rate = mean["turn_rate"]
    return {"turn_rate_rad_s": rate, "bank_rad": mean["bank"], "sideslip_rad": mean["sideslip"],
            "horizontal_speed_mps": vh, "radius_m": vh / abs(rate) if abs(rate) > 1e-12 else math.inf}


def _level(model, speed: float, altitude: float, problem_mesh=None) -> TrimResult:
    prob = TrimProblem(model, free=("tail_pitch", "frequency"), targets=("mean_airspeed", "mean_climb_rate"),
                       mesh=problem_mesh)
    return prob.solve([speed, 0.0], altitude=altitude, guess_speed=speed)


def turn_trim(model, turn_rate: float, *, speed: float, altitude: float = 0.0, guess: TrimResult | None = None,
              coordinated: bool = True, mesh=None, raise_on_failure: bool = True) -> TrimResult:
    """A verified steady turn: level at the mean airspeed, the heading advancing at the turn rate.

    Parameters
    ----------
    model : Model6
        The 6-DOF model.
    turn_rate : float
        Cycle-mean heading rate [rad/s]; positive turns right.
    speed : float
        Cycle-mean airspeed [m/s].
    altitude : float
        Altitude at t = 0 [m].
    guess : TrimResult, optional
        A trim of the same model to continue from (default: the level trim at the speed).
    coordinated : bool
        Zero mean sideslip (needs a rudder); otherwise the sideslip is free.
    mesh : Mesh, optional
        Collocation mesh.
    raise_on_failure : bool
        Raise :class:`~ornithopter_ocp.analysis.trim.TrimError` when a step fails (default).

    Returns
    -------
    TrimResult
        With a note giving the turn's bank, radius and sideslip.
    """
    for name, v, ok in (("turn_rate", turn_rate, math.isfinite(turn_rate)),
                        ("speed", speed, math.isfinite(speed) and speed > 0)):
        if not ok:
            raise ValueError(f"{name} = {v!r}; expected a finite {'turn rate [rad/s]' if name == 'turn_rate' else 'airspeed > 0 [m/s]'}")
    prob = turn_problem(model, coordinated=coordinated, mesh=mesh)
    with interruptible():
        g = guess if guess is not None else _level(model, speed, altitude, mesh)
        start = _start_rate(model, g)
        n = max(1, int(math.ceil(abs(turn_rate - start) / TURN_STEP)))
        for r in np.linspace(start, turn_rate, n + 1)[1:]:
            res = prob.solve(_values(prob, speed, float(r)), p=g.p, tail_pitch=g.tail_pitch, altitude=altitude,
                             guess=g, raise_on_failure=False, cold_starts=False)
            if not res.success:
                break
            g = res
    if res.success:
        q = turn_quantities(model, res)
        res = res.replace(notes=tuple(res.notes) + (
            f"turn at {math.degrees(q['turn_rate_rad_s']):.3f} deg/s: bank {math.degrees(q['bank_rad']):.2f} deg, "
            f"radius {q['radius_m']:.2f} m, mean sideslip {math.degrees(q['sideslip_rad']):.3g} deg",))
    elif raise_on_failure:
        raise TrimError(f"turn at {math.degrees(turn_rate):g} deg/s and {speed:g} m/s", res.record.describe(),
                        res.record.iterations, dict(res.record.residuals), res,
                        f"No trim at {math.degrees(float(r)):g} deg/s on the way from the level trim: the turn may be "
                        "tighter than the vehicle can fly at this speed (see `branches --case turn` for the tightest "
                        "turn), or a free quantity reached its bound")
    return res


def _start_rate(model, trim: TrimResult) -> float:
    try:
        return turn_quantities(model, trim)["turn_rate_rad_s"]
    except (KeyError, ValueError):
        return 0.0


@dataclass(frozen=True, kw_only=True)
class TurnBranch(Result):
    """Turns at one airspeed from straight flight to the tightest turn, with their stability.

    Attributes
    ----------
    speed_mps : float
        The mean airspeed of every turn [m/s].
    points : tuple of dict
        Per turn: ``turn_rate_rad_s``, ``bank_rad``, ``radius_m``, ``sideslip_rad``, ``frequency_hz``, ``controls``
        (name -> rad), ``multipliers`` ([re, im] of the non-trivial ones), ``max_abs_multiplier``, ``stable``,
        ``periodicity_residual``.
    tightest : dict
        ``rate_lo_rad_s`` (the tightest turn trimmed), ``rate_hi_rad_s`` (the first that was not), ``reason``
        (``"fold"``: no trim beyond; ``"bound"``: a free quantity at its bound; ``"range"``: the requested range
        ended first) and ``bound`` (which quantity, for ``"bound"``).
    record : SolveRecord
        Every turn verified by re-integration (its worst periodicity residual as a check).
    """

    speed_mps: float
    points: tuple
    tightest: dict
    record: SolveRecord
    notes: tuple = field(default=())

    PLOT = "plot_turn_branch"

    def json_fields(self) -> dict:
        """``speed_mps``, ``points``, ``tightest``, ``record``, ``notes``."""
        return {"speed_mps": self.speed_mps, "points": list(self.points), "tightest": dict(self.tightest),
                "record": self.record.to_json(), "notes": list(self.notes)}

    @classmethod
    def from_json_fields(cls, d, *args) -> "TurnBranch":
        """The branch of :meth:`to_json`.

        Parameters
        ----------
        d : dict
            Its JSON.
        """
        return cls(speed_mps=d["speed_mps"], points=tuple(d["points"]), tightest=dict(d["tightest"]),
                   record=SolveRecord.from_json(d["record"]), notes=tuple(d.get("notes", ())))


def _point(model, trim: TrimResult) -> dict:
    q = turn_quantities(model, trim)
    fl = floquet(model, trim)
    mu = [m for m in fl.multipliers[fl.trivial:]]
    return {**q, "frequency_hz": float(trim.p[model.param_names.index("frequency")]),
            "controls": dict(zip(model.control_names, trim.u.tolist())),
            "multipliers": [[complex(m).real, complex(m).imag] for m in mu],
            "max_abs_multiplier": float(max(abs(m) for m in mu)), "stable": bool(max(abs(m) for m in mu) < 1.0),
            "periodicity_residual": trim.periodicity_residual}


def _at_bound(prob: TrimProblem, trim: TrimResult) -> str | None:
    """The free quantity of the trim within 0.1 % of the span of its bounds from one of them, if any."""
    d = prob.cache.system.description  # the model's parameters followed by its controls
    for f in prob.free:
        v = d.params[d.index("params", f)]
        val = trim.orbit.p[d.index("params", f)]
        span = v.upper - v.lower
        if math.isfinite(span) and min(val - v.lower, v.upper - val) < 1e-3 * span:
            return f
    return None


def _extrapolated_bound(prob: TrimProblem, points: list, rate: float) -> str | None:
    """The free quantity that, extrapolated linearly from the last two turns, passes its bound by ``rate``: what
    ends the family there (a trim that would need, say, more than the frequency's upper bound)."""
    pts = sorted(points, key=lambda p: p["turn_rate_rad_s"])[-2:]
    if len(pts) < 2:
        return None
    d = prob.cache.system.description

    def value(p, f):
        return p["frequency_hz"] if f == "frequency" else p["controls"].get(f)

    (a, b), dr = pts, pts[1]["turn_rate_rad_s"] - pts[0]["turn_rate_rad_s"]
    for f in prob.free:
        va, vb = value(a, f), value(b, f)
        if va is None or vb is None or dr <= 0:
            continue
        v = d.params[d.index("params", f)]
        ext = vb + (vb - va) / dr * (rate - b["turn_rate_rad_s"])
        if not v.lower <= ext <= v.upper:
            return f
    return None


def turn_branch(model, *, speed: float, max_rate: float = math.radians(180.0), step: float = math.radians(10.0),
                tol: float = math.radians(0.5), altitude: float = 0.0, progress=None) -> TurnBranch:
    """Turns from straight flight to the tightest one at a mean airspeed, each with its Floquet multipliers.

    Parameters
    ----------
    model : Model6
        The 6-DOF model.
    speed : float
        Mean airspeed [m/s].
    max_rate : float
        Largest turn rate tried [rad/s] (turns right; left turns mirror them).
    step : float
        Turn-rate step [rad/s].
    tol : float
        Width of the bracket of the tightest turn [rad/s].
    altitude : float
        [m].
    progress : callable, optional
        Called with a line per turn.

    Returns
    -------
    TurnBranch
    """
    for name, v in (("max_rate", max_rate), ("step", step), ("tol", tol)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r}; expected a finite turn rate > 0 [rad/s]")
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"speed = {speed!r}; expected a finite airspeed > 0 [m/s]")
    prob = turn_problem(model)
    say = progress or (lambda line: None)
    with interruptible():
        g = _level(model, speed, altitude)
        points = [_point(model, g)]
        rate, lo, hi, reason = 0.0, 0.0, None, "range"
        while rate < max_rate - 1e-12:
            nxt = min(rate + step, max_rate)
            r = _step(prob, g, speed, nxt, altitude)
            if not r.success:
                lo, hi, g = _bisect(prob, g, speed, rate, nxt, altitude, tol, points, model, say)
                reason = "fold"
                break
            g, rate = r, nxt
            points.append(_point(model, g))
            say(f"turn {math.degrees(rate):.1f} deg/s: bank {math.degrees(points[-1]['bank_rad']):.1f} deg, "
                f"max |mu| {points[-1]['max_abs_multiplier']:.4f}")
            lo = rate
            if _at_bound(prob, g) is not None:
                break
        bound = _at_bound(prob, g) or (_extrapolated_bound(prob, points, hi) if hi is not None else None)
        if bound is not None:
            reason = "bound"
    worst = max(p["periodicity_residual"] for p in points)
    record = SolveRecord(converged=True, status=f"tightest turn: {reason}", method="turn-rate continuation",
                         checks=(Check(name="periodicity", value=worst, tolerance=1e-8,
                                       description="worst periodicity residual of the turns (CVODES re-integration)"),))
    tightest = {"rate_lo_rad_s": lo, "rate_hi_rad_s": hi, "reason": reason, "bound": bound}
    return TurnBranch(speed_mps=speed, points=tuple(sorted(points, key=lambda p: p["turn_rate_rad_s"])),
                      tightest=tightest, record=record)


def _step(prob, g, speed, rate, altitude):
    """One continuation step: Newton from the last turn (no IPOPT fallback, no cold starts: a failure from a turn
    this close means the family ends, and the bisection brackets where)."""
    return prob.solve(_values(prob, speed, rate), p=g.p, tail_pitch=g.tail_pitch, altitude=altitude, guess=g,
                      raise_on_failure=False, cold_starts=False, fallback=False)


def _bisect(prob, g, speed, lo, hi, altitude, tol, points, model, say):
    """Halve the failed step until the bracket [lo, hi] of the tightest turn is narrower than ``tol``."""
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        r = _step(prob, g, speed, mid, altitude)
        if r.success:
            g, lo = r, mid
            points.append(_point(model, g))
            say(f"turn {math.degrees(mid):.2f} deg/s (bisection): bank {math.degrees(points[-1]['bank_rad']):.1f} deg")
        else:
            hi = mid
    return lo, hi, g
