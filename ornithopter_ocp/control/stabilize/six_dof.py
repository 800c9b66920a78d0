"""Stabilising all six degrees of freedom with the servos the vehicle has: the study behind ``stabilize --dof 6``.

On the 6-DOF paper trim with a servo on every control (:func:`~ornithopter_ocp.vehicle.actuated.with_servos`):

1. the trim re-solved on the model with servos (servo deflections at their commands), verified by re-integration;
2. the full-state periodic LQR (:func:`~ornithopter_ocp.control.stabilize.full_state.full_state_lqr`), its
   closed-loop multipliers against the open loop's;
3. a perturbed closed-loop flight: the decay of a lateral and longitudinal disturbance per wingbeat against the
   largest closed-loop multiplier (the nonlinear confirmation);
4. a vertical and a side 1-cosine gust, open loop (the trim's commands held) against closed loop, each with the
   largest rate the law asks of any servo against the servo's rate limit.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ...core.record import Check, SolveRecord
from ...core.result import Result
from ...periodic.collocation import interpolate_nodes
from .full_state import FullStateLqr, full_state_lqr
from .full_state_flight import SideGust, VerticalGust, fly_full_state

__all__ = ["SixDofStabilization", "stabilize_six_dof", "CLOSED_LOOP_TARGET"]

#: the largest acceptable |multiplier| per wingbeat of the closed loop
CLOSED_LOOP_TARGET = 0.85


@dataclass(frozen=True, kw_only=True)
class SixDofStabilization(Result):
    """The 6-DOF law, its closed loop and its gust flights.

    Attributes
    ----------
    law : FullStateLqr
        The full-state periodic LQR.
    flights : dict
        ``"<gust>_<open|closed>"`` -> :class:`~ornithopter_ocp.control.stabilize.full_state_flight.FullStateFlight`
        (gusts ``vertical``, ``side``) and ``"perturbed_closed"``.
    decay_per_period : float
        The perturbed closed-loop flight's deviation norm, per wingbeat, over its last periods.
    servo_rate_limit : float
        The smallest servo rate limit [rad/s].
    record : SolveRecord
        The law's checks, the closed loop inside the target, the decay against the multiplier, the commanded rates
        within the servos' limit.
    """

    law: FullStateLqr
    flights: dict
    decay_per_period: float
    servo_rate_limit: float
    record: SolveRecord
    trim: Any = field(default=None, compare=False, repr=False)

    @property
    def max_commanded_rate(self) -> float:
        """The largest rate the law asked of any servo over the gust flights [rad/s]."""
        return max(max(self.flights[f"{g}_closed"].max_commanded_rate.values()) for g in ("vertical", "side"))

    def json_fields(self) -> dict:
        """``closed_loop_multipliers``, ``open_loop_multipliers`` ([re, im]), ``max_commanded_tail_rate_rad_s``,
        ``servo_rate_limit_rad_s``, the gust ``cases`` and the law."""
        c = lambda z: [[complex(v).real, complex(v).imag] for v in z]  # noqa: E731
        cases = []
        for gust in ("vertical", "side"):
            o, cl = self.flights[f"{gust}_open"], self.flights[f"{gust}_closed"]
            cases.append({"gust": gust, "gust_shape": o.info.get("gust"),
                          "open_loop": {"max_deviation": o.deviations, "final_deviation": o.final},
                          "closed_loop": {"max_deviation": cl.deviations, "final_deviation": cl.final,
                                          "max_commanded_rate_rad_s": cl.max_commanded_rate,
                                          "max_servo_rate_rad_s": cl.max_servo_rate}})
        return {"dof": 6, "state_names": list(self.trim.orbit.state_names) if self.trim is not None else None,
                "closed_loop_multipliers": c(self.law.closed_loop_multipliers),
                "open_loop_multipliers": c(self.law.open_loop_multipliers),
                "max_abs_closed_loop_multiplier": self.law.max_abs_closed_loop,
                "max_abs_open_loop_multiplier": float(np.abs(self.law.open_loop_multipliers).max()),
                "closed_loop_target": CLOSED_LOOP_TARGET,
                "max_commanded_tail_rate_rad_s": self.max_commanded_rate,  # the name: any control's
                "max_commanded_servo_rate_rad_s": self.max_commanded_rate,
                "servo_rate_limit_rad_s": self.servo_rate_limit, "decay_per_period": self.decay_per_period,
                "cases": cases, "law": self.law.to_json(), "record": self.record.to_json(),
                "flights": {k: f.to_json() for k, f in self.flights.items()}}


def _decay(flight, period: float, periods: int = 4) -> float:
    """Deviation norm per wingbeat over the last ``periods`` wingbeats of a flight (sampled once per beat)."""
    per_beat = int(round(period / (flight.t[1] - flight.t[0])))
    dev = flight.info["deviation_norm"]
    k = np.arange(0, dev.size, per_beat)
    a, b = dev[k[-periods - 1]], dev[k[-1]]
    return float((b / a) ** (1.0 / periods)) if a > 0 else 0.0


def stabilize_six_dof(model_servo, model_servo_wind, trim, *, gust_amplitude: float = 1.0,
                      gust_duration: float = 0.5, gust_start: float = 0.5, duration: float = 4.0,
                      max_deviation=None, max_command=None) -> SixDofStabilization:
    """The 6-DOF stabilisation study (see the module docstring).

    Parameters
    ----------
    model_servo : Model
        The 6-DOF model with servos (the law's plant).
    model_servo_wind : Model
        The same with wind controls (the gust flights).
    trim : TrimResult
        A verified trim of ``model_servo``.
    gust_amplitude, gust_duration, gust_start : float
        The 1-cosine gusts' peak [m/s], length [s] and start [s] (vertical: up +; side: towards +y_E).
    duration : float
        Length of each flight [s].
    max_deviation, max_command : mapping, optional
        Bryson weights (see :func:`~ornithopter_ocp.control.stabilize.full_state.full_state_lqr`).
    """
    law = full_state_lqr(model_servo, trim, max_deviation=max_deviation, max_command=max_command)
    flights = {}
    for gname, gust in (("vertical", VerticalGust(gust_amplitude, gust_duration, gust_start)),
                        ("side", SideGust(gust_amplitude, gust_duration, gust_start))):
        for mode, lw in (("open", None), ("closed", law)):
            flights[f"{gname}_{mode}"] = fly_full_state(model_servo_wind, trim, lw, duration, wind=gust,
                                                        name=f"{gname} gust, {mode} loop")
    # a disturbance of every fed-back state, flown closed loop without wind: its decay per beat
    d = model_servo.description
    x0 = np.asarray(trim.x0, float).copy()
    for name, dv in (("phi", 0.05), ("v", 0.2), ("r", 0.2), ("theta", 0.03), ("w", 0.2), ("p", 0.3)):
        x0[d.index("states", name)] += dv
    pert = fly_full_state(model_servo_wind, trim, law, 12 * trim.period_s, x0=x0, name="perturbed, closed loop")
    scale = np.array([d.states[i].scale for i in d.indices("states", law.states)])
    ref_rows = [list(trim.orbit.state_names).index(s) for s in law.states]
    from_ref = _deviation_norm(pert, trim, law.states, ref_rows, scale, model_servo_wind)
    pert = _with_norm(pert, from_ref)
    flights["perturbed_closed"] = pert
    decay = _decay(pert, trim.period_s)
    rate_limit = min(s.rate_limit for s in law.servos)
    max_rate = max(max(flights[f"{g}_closed"].max_commanded_rate.values()) for g in ("vertical", "side"))
    checks = law.record.checks + (
        Check(name="closed_loop_multipliers", value=law.max_abs_closed_loop, tolerance=CLOSED_LOOP_TARGET,
              description="largest |multiplier| per wingbeat of the closed loop (linearisation)"),
        Check(name="closed_loop_decay", value=max(0.0, decay - law.max_abs_closed_loop), tolerance=0.05,
              description="deviation norm per wingbeat of a perturbed nonlinear closed-loop flight over its last 4 "
                          f"beats ({decay:.4f}) minus the largest closed-loop |multiplier|"),
        Check(name="servo_rate", value=max_rate, tolerance=rate_limit,
              description="largest rate the law asks of any servo, |command - deflection| / tau, over the gust "
                          "flights, against the smallest servo rate limit [rad/s]"))
    record = SolveRecord(converged=law.record.converged, status=law.record.status, method="6-DOF stabilisation",
                         iterations=law.record.iterations, solve_time_s=law.record.solve_time_s, checks=checks)
    return SixDofStabilization(law=law, flights=flights, decay_per_period=decay, servo_rate_limit=rate_limit,
                               record=record, trim=trim)


def _deviation_norm(flight, trim, states, ref_rows, scale, model) -> np.ndarray:
    """Norm of the fed-back states' deviation from the trim orbit at the same phase, in characteristic scales."""
    d = model.description
    idx = d.indices("states", states)
    ref = interpolate_nodes(trim.mesh, trim.X[ref_rows], np.mod(flight.t, trim.period_s) / trim.period_s)
    return np.linalg.norm((flight.x[:, idx] - ref.T) / scale, axis=1)


def _with_norm(flight, norm):
    return replace(flight, info=dict(flight.info, deviation_norm=norm))
