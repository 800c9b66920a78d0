"""The plan of a solved NLP and its independent check: the schedule re-flown by CVODES (rtol 1e-10), linear
between the beat knots, from the trim's start state; the plan succeeds only when the re-flight ends within
:data:`ALTITUDE_TOL` of the target with the periodic states within :data:`ORBIT_TOL` of the trim orbit.
"""

from __future__ import annotations

import math

import numpy as np

from ...analysis.simulate import simulate_cvodes
from ...core.record import Check
from .result import PlanResult

__all__ = ["ALTITUDE_TOL", "ORBIT_TOL", "plan_result", "reflown"]

#: the re-flight must end within this distance of the target [m]
ALTITUDE_TOL = 0.01
#: ... with the periodic states within this of the trim orbit [SI]
ORBIT_TOL = 1e-3


def plan_result(planner, z: np.ndarray, cost: float, record, target: float, h0: float) -> PlanResult:
    """The plan of the NLP's unknowns ``z`` (not yet verified).

    Parameters
    ----------
    planner : Planner
    z : ndarray
        The NLP's unknowns (deviation at the nodes, knots [rad], overshoot slacks [m]).
    cost : float
        The objective [-].
    record : SolveRecord
    target, h0 : float
        Target and start altitudes [m].
    """
    nlp = planner.nlp
    Y = z[:nlp.ny].reshape(nlp.mesh.points, nlp.nx).T
    X = nlp.X_ref.copy()
    X[nlp.states] += Y
    d = planner.model.description
    knots = z[nlp.ny:nlp.ny + nlp.nk]
    t_knots = np.arange(planner.beats + 1) * planner.trim.period_s
    u, w, th = X[d.index("states", "u")], X[d.index("states", "w")], X[d.index("states", "theta")]
    # x_E is not planned (nothing depends on it): integrated from the planned velocities for the path
    vx = u * np.cos(th) + w * np.sin(th)
    x_e = X[d.index("states", "x_E")][0] + np.concatenate([[0.0], np.cumsum(0.5 * (vx[1:] + vx[:-1])
                                                                             * np.diff(nlp.t))])
    return PlanResult(t_s=t_knots, tail_pitch=knots, t_nodes=nlp.t, altitude=-X[d.index("states", "z_E")],
                      airspeed=np.hypot(u, w), theta=th, x_e=x_e,
                      start_altitude=h0, target_altitude=target, trim_tail_pitch=nlp.dtrim, cost=cost,
                      record=record, verification={}, settings=planner.settings, beats=planner.beats, z=z)


def reflown(planner, plan: PlanResult) -> PlanResult:
    """``plan`` with its verification: the CVODES re-flight's final altitude and orbit, and their checks.

    Parameters
    ----------
    planner : Planner
    plan : PlanResult
    """
    trim, model = planner.trim, planner.model
    H = planner.duration
    sim = simulate_cvodes(model, trim.x0, H, plan.schedule(), trim.p, t_out=np.linspace(0.0, H, planner.beats + 1),
                          rtol=1e-10, atol=1e-10)
    per = planner.nlp.per_full
    h_end = float(model.altitude_of(sim.x[-1]))
    orbit = float(np.max(np.abs(sim.x[-1, per] - trim.x0[per])))
    last = plan.t_s >= H - 1.0 - 1e-9
    tv = float(np.sum(np.abs(np.diff(plan.tail_pitch[last]))))
    ver = {"method": "CVODES (rtol 1e-10) with the schedule, linear between the beat knots, from the trim's x0",
           "final_altitude_m": h_end, "final_altitude_error_m": h_end - plan.target_altitude,
           "terminal_periodicity_residual": orbit, "tail_pitch_total_variation_final_second_deg": math.degrees(tv),
           "max_rate_deg_s": math.degrees(float(np.max(np.abs(np.diff(plan.tail_pitch)))) / trim.period_s)}
    checks = (Check(name="final_altitude", value=abs(h_end - plan.target_altitude), tolerance=ALTITUDE_TOL,
                    description="|re-flown final altitude - target| (CVODES, rtol 1e-10)"),
              Check(name="terminal_orbit", value=orbit, tolerance=ORBIT_TOL,
                    description="max |x(H) - x*(0)| of the periodic states after the re-flight"))
    return PlanResult(**{**plan.__dict__, "verification": ver, "record": plan.record.with_checks(*checks)})
