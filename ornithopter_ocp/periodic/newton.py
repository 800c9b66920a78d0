"""Damped Newton's method for square sparse systems ``F(z, par) = 0`` with an exact Jacobian.

The Jacobian comes from CasADi (exact, sparse); its sparsity pattern is fixed, so the column
ordering of the sparse LU factorisation (SuperLU, COLAMD) is computed once per problem and reused by
every later factorisation (``permc_spec="NATURAL"`` on the pre-permuted matrix). Steps are damped by
Deuflhard's natural monotonicity test and kept inside simple bounds (fraction to the boundary). A whole
step that contracted tenfold keeps its factorisation for the next, simplified step (NLEQ's strategy), and
a warm start may begin with an earlier factorisation (``lu0``) on the same condition; a step with an
older factorisation that does not contract tenfold is not taken, and a fresh Jacobian replaces it.

Nothing here knows about the problem it solves.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..core.buffered import BufferedFunction
from ..core.interrupts import interruptible

__all__ = ["NewtonResult", "SparseNewton"]


@dataclass
class NewtonResult:
    """Outcome of a Newton solve."""

    z: np.ndarray
    converged: bool
    status: str
    iterations: int
    residual: float  #: max |F| at z
    solve_time_s: float
    history: list = field(default_factory=list)  #: max |F| per iteration
    lu: object = field(default=None, repr=False)  #: the last factorisation used (possibly of an earlier iterate)
    r: np.ndarray | None = field(default=None, repr=False)  #: F at z (None when not evaluated there)


class SparseNewton:
    """Newton's method on ``F(z, par) = 0`` (as many equations as unknowns).

    Parameters
    ----------
    residual : casadi.Function
        ``F(z, par) -> r`` (one dense output, as long as z).
    jacobian : casadi.Function
        ``J(z, par) -> (r, dr/dz)``; the second output sparse, its pattern fixed.
    """

    def __init__(self, residual: ca.Function, jacobian: ca.Function):
        self.residual = residual
        self.jacobian = jacobian
        # evaluated from and into NumPy arrays (no DM conversions: core.buffered)
        self._residual, self._jacobian = BufferedFunction(residual), BufferedFunction(jacobian)
        pattern = jacobian.sparsity_out(1)
        if pattern.size1() != pattern.size2():
            raise ValueError(f"Jacobian of {residual.name()!r} is {pattern.size1()} x {pattern.size2()}; expected "
                             "a square system (as many equations as unknowns)")
        colind, row = pattern.get_ccs()
        self.n = pattern.size1()
        self._indptr = np.asarray(colind, dtype=np.int32)
        self._indices = np.asarray(row, dtype=np.int32)
        self._perm: np.ndarray | None = None
        self._permuted = None  # (ordering, nonzero order, row indices, column starts) of the permuted pattern

    def matrix(self, values: np.ndarray) -> sp.csc_matrix:
        """The Jacobian as a SciPy CSC matrix from its nonzeros."""
        return sp.csc_matrix((values, self._indices, self._indptr), shape=(self.n, self.n))

    def evaluate(self, z: np.ndarray, par: np.ndarray) -> tuple[np.ndarray, sp.csc_matrix]:
        """Residual and Jacobian at z."""
        r, J = self._jacobian(z, par)
        return r, self.matrix(J)

    def value(self, z: np.ndarray, par: np.ndarray) -> np.ndarray:
        """Residual at z."""
        return self._residual(z, par)[0]

    def factorize(self, J: sp.csc_matrix):
        """LU factorisation reusing the column ordering found the first time."""
        if self._perm is None:
            self._perm = np.asarray(spla.splu(J, permc_spec="COLAMD").perm_c)
        # on the permuted matrix (natural order), so that every factorisation is identical in form
        return spla.splu(self._permute(J), permc_spec="NATURAL")

    def _permute(self, J: sp.csc_matrix) -> sp.csc_matrix:
        """``J[:, perm]``, straight from the nonzeros when J has the Jacobian's own pattern."""
        if self._permuted is None or self._permuted[0] is not self._perm:
            counts = np.diff(self._indptr)[self._perm]
            take = np.concatenate([np.arange(self._indptr[c], self._indptr[c + 1]) for c in self._perm])
            self._permuted = (self._perm, take, self._indices[take],
                              np.concatenate([[0], np.cumsum(counts)]).astype(np.int32))
        _, take, indices, indptr = self._permuted
        if J.nnz == take.size and np.array_equal(J.indptr, self._indptr) and np.array_equal(J.indices, self._indices):
            return sp.csc_matrix((J.data[take], indices, indptr), shape=J.shape)
        return J[:, self._perm]

    def step(self, lu, r: np.ndarray) -> np.ndarray:
        """Newton step ``-J^{-1} r`` from a factorisation of :meth:`factorize`."""
        y = lu.solve(-r)
        dz = np.empty_like(y)
        dz[self._perm] = y
        return dz

    def _simplified(self, z, dz, norm_dz, lu, par, w, lo, hi):
        """A whole simplified-Newton step: ``(accepted, z_try, r_try, dz_bar, norm_bar)``, accepted when it stays
        inside the bounds and the next correction is at most a tenth of this one."""
        if not np.all(np.isfinite(dz)) or _fraction_to_boundary(z, dz, lo, hi) < 1.0:
            return False, None, None, None, None
        z_try = z + dz
        r_try = self.value(z_try, par)
        if not np.all(np.isfinite(r_try)):
            return False, None, None, None, None
        dz_bar = self.step(lu, r_try)
        norm_bar = float(np.linalg.norm(dz_bar / w))
        return norm_bar <= 0.1 * norm_dz or norm_bar <= 1e-12, z_try, r_try, dz_bar, norm_bar

    def _damped(self, z, dz, norm_dz, lam, lu, par, w, min_damping):
        """Deuflhard's damping of the step ``dz``: ``(accepted, lam, z_try, r_try, dz_bar, norm_bar)``."""
        while lam >= min_damping:
            z_try = z + lam * dz
            r_try = self.value(z_try, par)
            if np.all(np.isfinite(r_try)):
                dz_bar = self.step(lu, r_try)
                norm_bar = float(np.linalg.norm(dz_bar / w))
                if norm_bar <= (1.0 - 0.25 * lam) * norm_dz or norm_bar <= 1e-12:
                    return True, lam, z_try, r_try, dz_bar, norm_bar
                # Deuflhard's estimate of the admissible damping from the observed nonlinearity
                kappa = float(np.linalg.norm((dz_bar - (1.0 - lam) * dz) / w))
                mu = 0.5 * norm_dz * lam**2 / kappa if kappa > 0 else 0.5 * lam
                lam = min(max(mu, 0.1 * lam), 0.5 * lam)
            else:
                lam *= 0.25
        return False, lam, None, None, None, None

    def solve(self, z0, par, *, tol: float = 1e-10, max_iter: int = 30, lower=None, upper=None,
              min_damping: float = 1e-4, scale=None, lu0=None, r0=None) -> NewtonResult:
        """Solve from ``z0``.

        The damping follows Deuflhard's natural monotonicity test: a step fraction lambda is accepted
        when the simplified Newton correction at the trial point (the same factorisation applied to its
        residual) is shorter than ``(1 - lambda / 4)`` times the Newton step, both measured in the
        unknowns' scales. Unlike a test on ``|F|^2`` this does not depend on how the equations are
        scaled, which is what makes it work far from the solution of a collocation system.

        Parameters
        ----------
        z0 : array_like
            Start.
        par : array_like
            Fixed parameters of F.
        tol : float
            Converged when max |F| <= tol.
        max_iter : int
            Newton iterations at most.
        lower, upper : array_like, optional
            Bounds the iterates stay strictly within (fraction to the boundary 0.995).
        min_damping : float
            Smallest step fraction before giving up.
        scale : array_like, optional
            Characteristic magnitudes of the unknowns (default: ``max(|z0|, 1)``).
        lu0 : factorisation, optional
            A factorisation of a nearby Jacobian (the previous solve's, for warm starts): the first steps
            are simplified-Newton steps with it while they contract tenfold, then fresh Jacobians.
        r0 : array_like, optional
            ``F(z0, par)`` when already known (with ``lu0``): not evaluated again.
        """
        t0 = time.perf_counter()
        z = np.array(z0, dtype=float).ravel().copy()
        par = np.asarray(par, dtype=float).ravel()
        # infinite bounds are no bounds (no fraction to the boundary to compute at every step)
        lo = None if lower is None or not np.isfinite(lower).any() else np.asarray(lower, float)
        hi = None if upper is None or not np.isfinite(upper).any() else np.asarray(upper, float)
        w = np.maximum(np.abs(z), 1.0) if scale is None else np.maximum(np.asarray(scale, float), 1e-12)
        history: list[float] = []
        lu = None
        status = "max_iter"
        converged = False
        lam = 1.0
        with interruptible() as guard:
            if lu0 is not None:
                r = self.value(z, par) if r0 is None else np.asarray(r0, dtype=float).ravel()
                J = None
                lu = lu0
                dz_next = self.step(lu0, r)  # a simplified-Newton correction to take instead of a new Jacobian
            else:
                r, J = self.evaluate(z, par)
                dz_next = None
            for it in range(max_iter + 1):
                guard.check()
                res = float(np.abs(r).max()) if r.size else 0.0
                history.append(res)
                if not np.isfinite(res):
                    status = "non-finite residual"
                    break
                if res <= tol:
                    converged, status = True, "converged"
                    break
                if it == max_iter:
                    break
                if dz_next is None:
                    if J is None:
                        r, J = self.evaluate(z, par)
                    try:
                        lu = self.factorize(J)
                    except RuntimeError as exc:  # singular Jacobian
                        status = f"singular Jacobian ({exc})"
                        break
                    dz = self.step(lu, r)
                    if not np.all(np.isfinite(dz)):
                        status = "non-finite step"
                        break
                else:
                    dz = dz_next
                norm_dz = float(np.linalg.norm(dz / w))
                if dz_next is not None:
                    # a step with an older factorisation is taken only whole and only if it contracts tenfold;
                    # otherwise z stays where it is and a fresh Jacobian is taken there
                    accepted, z_try, r_try, dz_bar, norm_bar = self._simplified(z, dz, norm_dz, lu, par, w, lo, hi)
                    if not accepted:
                        dz_next, J, lam = None, None, 1.0
                        history.pop()
                        continue
                    lam = 1.0
                else:
                    lam = min(1.0, 2.0 * lam, _fraction_to_boundary(z, dz, lo, hi))
                    accepted, lam, z_try, r_try, dz_bar, norm_bar = self._damped(z, dz, norm_dz, lam, lu, par, w,
                                                                                 min_damping)
                if not accepted:
                    status = "damping failed (the Newton iteration does not contract from this start)"
                    break
                z, r, J = z_try, r_try, None
                # a full step that contracted tenfold: the factorisation is still good (simplified Newton,
                # Deuflhard's NLEQ strategy); its correction at the new point is already computed
                dz_next = dz_bar if lam == 1.0 and norm_bar <= 0.1 * norm_dz else None
        return NewtonResult(z=z, converged=converged, status=status, iterations=len(history) - 1,
                            residual=history[-1] if history else float("nan"),
                            solve_time_s=time.perf_counter() - t0, history=history, lu=lu,
                            r=r if r is not None and r.size == z.size else None)


def _fraction_to_boundary(z, dz, lo, hi, tau: float = 0.995) -> float:
    """Largest alpha <= 1 keeping z + alpha dz strictly within the bounds."""
    alpha = 1.0
    for bound, sign in ((lo, -1.0), (hi, 1.0)):
        if bound is None:
            continue
        gap = sign * (bound - z)  # > 0 inside
        move = sign * dz
        m = (move > 0) & np.isfinite(bound) & (gap > 0)
        if np.any(m):
            alpha = min(alpha, tau * float(np.min(gap[m] / move[m])))
    return max(alpha, 0.0)
