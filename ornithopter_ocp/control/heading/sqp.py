"""A small SQP for equality-constrained problems with a quadratic objective and costly, exactly differentiated
constraints (the heading-change planner's multiple shooting).

Each iteration solves the KKT system of the quadratic model, ``[[B, J^T], [J, 0]] (dz, lam) = -(g, c)``, with
``B`` a damped BFGS approximation of the Lagrangian's Hessian (Powell's damping keeps it positive definite),
started at the objective's exact Hessian; the step is accepted by an Armijo backtracking on the L1 merit function
``f + rho |c|_1``, ``rho`` kept above the multipliers. Measured on the planner (``benchmarks/bench_heading.py``):
with the objective's Hessian alone (Gauss-Newton; the constraints' curvature, left out, is as large as the
objective's) a 30 deg heading change takes 24 iterations against 11, and 90 deg is not converged after 60 against
19; with the BFGS update the steps are full and the convergence superlinear.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from ...core.interrupts import interruptible

__all__ = ["SqpOutcome", "sqp"]


@dataclass
class SqpOutcome:
    """What the SQP ended with: ``z``, multipliers, objective, worst |c|, last step, iterations, status, history."""

    z: np.ndarray
    lam: np.ndarray
    f: float
    constraint_violation: float
    last_step: float
    iterations: int  # started (the last may have ended in a failed line search)
    status: str
    history: list = field(default_factory=list)

    @property
    def converged(self) -> bool:
        """The status is ``converged``."""
        return self.status == "converged"


def sqp(z0, objective, constraints, hessian0, *, tol: float = 1e-8, step_tol: float = 1e-5, max_iter: int = 60,
        step_scale=None, progress=None, bfgs: bool = True) -> SqpOutcome:
    """Minimise a quadratic objective subject to ``c(z) = 0``.

    Parameters
    ----------
    z0 : ndarray
        Start.
    objective : callable
        ``objective(z) -> (f, grad)``.
    constraints : callable
        ``constraints(z, derivatives) -> (c, J)`` (J a sparse matrix, or None without derivatives); c scaled to
        order one.
    hessian0 : sparse matrix
        The objective's Hessian (the start of the BFGS approximation).
    tol : float
        Largest |c| of a converged point.
    step_tol : float
        Largest |step| (on the entries ``step_scale`` selects) of a converged point.
    max_iter : int
        Iterations.
    step_scale : ndarray of bool, optional
        The entries whose step is judged (all by default).
    progress : callable, optional
        ``progress(iteration, record)`` after every iteration.
    bfgs : bool
        Update the Hessian approximation (False: the objective's Hessian throughout, Gauss-Newton; the
        benchmarks' baseline).
    """
    z = np.asarray(z0, float).copy()
    n = z.size
    sel = np.ones(n, bool) if step_scale is None else np.asarray(step_scale, bool)
    B = np.asarray(sps.csc_matrix(hessian0).todense()) + 1e-8 * np.eye(n)
    c, J = constraints(z, True)
    f, g = objective(z)
    lam = np.zeros(c.size)
    rho, step, history, status, it = 1.0, np.inf, [], "iteration limit", 0
    with interruptible() as guard:
        for it in range(1, max_iter + 1):
            K = sps.bmat([[sps.csc_matrix(B), J.T], [J, None]], format="csc")
            sol = spla.spsolve(K, -np.concatenate([g, c]))
            if not np.all(np.isfinite(sol)):
                status = "singular KKT system"
                break
            dz, lam_new = sol[:n], sol[n:]
            rho = max(rho, 1.2 * float(np.abs(lam_new).max()))
            l1 = float(np.abs(c).sum())
            phi0, slope = f + rho * l1, float(g @ dz) - rho * l1
            a = 1.0
            for _ in range(12):
                zt = z + a * dz
                with np.errstate(over="ignore", invalid="ignore"):  # a wild trial step may overflow: rejected
                    ct, Jt = constraints(zt, a == 1.0)  # a full step is usually taken: its derivatives at once
                ft, gt = objective(zt)
                merit = ft + rho * float(np.abs(ct).sum())
                if np.isfinite(merit) and merit <= phi0 + 1e-4 * a * slope:
                    break
                a *= 0.5
            else:
                status = "line search failed"
                break
            if Jt is None:
                ct, Jt = constraints(zt, True)
            s = zt - z
            y = (gt + Jt.T @ lam_new) - (g + J.T @ lam_new)
            Bs = B @ s
            sBs, sy = float(s @ Bs), float(s @ y)
            if bfgs and sBs > 0:
                if sy < 0.2 * sBs:  # Powell's damping
                    th = 0.8 * sBs / (sBs - sy)
                    y = th * y + (1.0 - th) * Bs
                    sy = float(s @ y)
                B += np.outer(y, y) / sy - np.outer(Bs, Bs) / sBs
            z, c, J, f, g, lam = zt, ct, Jt, ft, gt, lam_new
            step = float(np.abs(dz[sel]).max())  # the full step (a backtracked one says nothing of stationarity)
            rec = {"iteration": it, "constraint_violation": float(np.abs(c).max()), "step": step, "alpha": a,
                   "objective": f}
            history.append(rec)
            if progress is not None:
                progress(it, rec)
            guard.check()
            if rec["constraint_violation"] < tol and step < step_tol and a == 1.0:
                status = "converged"
                break
    return SqpOutcome(z=z, lam=lam, f=float(f), constraint_violation=float(np.abs(c).max()), last_step=step,
                      iterations=it, status=status, history=history)
