"""The planner's initial guess: the tail-pitch knots of the linearised (LQ) problem and the deviation from the
trim orbit that satisfies the mesh's collocation equations for those knots.

The knots solve the equality-constrained LQ problem on the wingbeat map of the trim orbit
(:mod:`~ornithopter_ocp.periodic.linearize`), clipped to the bounds. The states are found by Newton's method on
the collocation, continuity and start equations with the knots fixed (a square system in the deviation), from
no deviation at all: the first step is the linear response, the next ones the nonlinearity (measured: the same
states to 1e-13 as from a CVODES flight of the knots, in half the time for 160 wingbeats). Should Newton not
converge from there, it starts again from a CVODES flight of the knots (rtol 1e-8).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from ...analysis.simulate import simulate_cvodes
from ...core.interrupts import interruptible
from ...vehicle.tail_schedule import TailSchedule

__all__ = ["lq_knots", "collocated_deviation", "NEWTON_TOL"]

#: largest residual of the collocation, continuity and start equations of a converged guess [SI]
NEWTON_TOL = 1e-10


def lq_knots(model, trim, nlp, beat_map, target_altitude: float, lbx: np.ndarray, ubx: np.ndarray) -> np.ndarray:
    """The tail-pitch knots [rad] of the LQ problem on the wingbeat map, clipped to the range and the rate limit.

    Parameters
    ----------
    model : Model
    trim : TrimResult
    nlp : PlannerNlp
        The planner's NLP (its settings, sizes and the trim's tail pitch).
    beat_map : tuple of ndarray
        ``(Phi, Ga, Gb)``: one wingbeat of the linearised flight (:func:`~ornithopter_ocp.periodic.linearize.beat_map`).
    target_altitude : float
        [m].
    lbx, ubx : ndarray
        The NLP's bounds (the tail range at the knots).
    """
    s = nlp.settings
    Phi, Ga, Gb = (m_.reshape(m_.shape[0], -1) for m_ in beat_map)
    B = nlp.beats
    nx = nlp.nx_full
    # terminal deviation as a linear function of the knots v_0..v_B: S v
    S = np.zeros((nx, B + 1))
    P = np.eye(nx)
    for k in range(B - 1, -1, -1):
        S[:, k] += (P @ Ga).ravel()
        S[:, k + 1] += (P @ Gb).ravel()
        P = P @ Phi
    h0 = float(model.altitude_of(trim.x0))
    rows = list(nlp.per_full) + [nlp.iz_full]
    C = S[rows][:, 1:B]
    rhs = np.zeros(len(rows))
    rhs[-1] = -(target_altitude - h0)
    # effort (trapezoid of the squares) and rate of the free knots, with the objective's weights
    H = np.eye(B - 1) * (2.0 / 3.0) / s.tail_range**2 / B
    Dm = (np.eye(B + 1, k=1) - np.eye(B + 1))[:B, :][:, 1:B] / trim.period_s
    H = H + s.rate_weight * (Dm.T @ Dm) / s.rate_scale**2 / B
    K = np.block([[H, C.T], [C, np.zeros((len(rows), len(rows)))]])
    v = np.linalg.lstsq(K, np.concatenate([np.zeros(B - 1), rhs]), rcond=None)[0][:B - 1]
    knots = nlp.dtrim + np.concatenate([[0.0], v, [0.0]])
    lim = s.rate_limit * trim.period_s
    lo, hi = lbx[nlp.ny], ubx[nlp.ny]
    for k in range(1, B + 1):  # clip to the range and the rate limit, forwards
        knots[k] = np.clip(knots[k], max(lo, knots[k - 1] - lim), min(hi, knots[k - 1] + lim))
    knots[-1] = nlp.dtrim
    return knots


def collocated_deviation(planner, knots: np.ndarray, target: float, max_iter: int = 12) -> np.ndarray:
    """The deviation (planned states x nodes) that satisfies the mesh's collocation equations for the fixed
    ``knots``: Newton from no deviation, else from a CVODES flight of the knots.

    Parameters
    ----------
    planner : Planner
        Its NLP, constraints and their Jacobian.
    knots : ndarray
        Tail pitch at the beat boundaries [rad].
    target : float
        Target altitude [m] (enters only the rows not solved here).
    max_iter : int
        Newton iterations from each start.
    """
    nlp = planner.nlp
    Y, ok = _newton(planner, np.zeros((nlp.nx, nlp.mesh.points)), knots, target, max_iter)
    if ok:
        return Y
    trim = planner.trim
    sim = simulate_cvodes(planner.model, trim.x0, planner.duration, TailSchedule.linear(
        np.arange(planner.beats + 1) * trim.period_s, knots), trim.p, t_out=nlp.t, rtol=1e-8, atol=1e-8)
    return _newton(planner, (sim.x.T - nlp.X_ref)[nlp.states], knots, target, max_iter)[0]


def _newton(planner, Y0: np.ndarray, knots: np.ndarray, target: float, max_iter: int) -> tuple[np.ndarray, bool]:
    """Newton on the collocation, continuity and start rows in the deviation; (deviation, converged)."""
    nlp, groups = planner.nlp, planner.groups
    rows = np.concatenate([np.arange(groups[k].start, groups[k].stop) for k in ("collocation", "continuity", "start")])
    par = [target, 1.0, 1.0]
    z = np.concatenate([Y0.T.ravel(), knots, np.zeros(planner.beats)])
    ok = False
    with interruptible() as guard:
        for _ in range(max_iter):
            g = np.asarray(planner.g_fun(z, par), float).ravel()[rows]
            if not np.all(np.isfinite(g)):
                break
            if np.abs(g).max() < NEWTON_TOL:
                ok = True
                break
            J = planner.jacobian(z, par, np.zeros(planner.lbg.size))[0]
            colind, row = (np.asarray(v) for v in J.sparsity().get_ccs())
            Jm = sps.csc_matrix((np.asarray(J.nonzeros(), float), row, colind), shape=J.shape)[rows][:, :nlp.ny]
            z[:nlp.ny] -= spla.spsolve(Jm.tocsc(), g)
            guard.check()
    return z[:nlp.ny].reshape(nlp.mesh.points, nlp.nx).T, ok
