"""Periodic Riccati equations of a linear periodic system, two ways (pure numpy; nothing vehicle-specific).

Continuous time: the periodic solution ``P(t) = P(t + T)`` of the Riccati differential equation

    -P' = A' P + P A - P B R^-1 B' P + Q,      K(t) = -R^-1 B(t)' P(t)

solved as a periodic boundary-value problem by collocation (the orbit's own mesh: Legendre or Radau
points, continuity and periodicity) and Newton's method with the exact sparse Jacobian
(:func:`periodic_riccati_collocation`).

Discrete time: the sampled system of the same mesh, ``y_{k+1} = Phi_k y_k + G_k v_k`` with the input held
over each interval and the stage cost the integral of ``x'Qx + v'Rv`` over the interval (collocation
quadrature), whose periodic Riccati difference equation is iterated backwards to its periodic fixed
point (:func:`sampled_system`, :func:`periodic_riccati_discrete`). The two agree to the sampling's
O(h) (the discrete input is held, the continuous one is not).

Bryson's rule sets the weights (:class:`LqrWeights`): ``Q_ii = 1 / (largest acceptable deviation of
state i)^2``, ``R = 1 / (largest acceptable tail-pitch deviation)^2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from .collocation import coefficients
from .riccati_discrete import check_stack as _check_stack
from .riccati_discrete import periodic_riccati_discrete  # noqa: F401  (public here too)

__all__ = ["LqrWeights", "RiccatiSolution", "periodic_riccati_collocation", "sampled_system",
           "periodic_riccati_discrete", "condensed_monodromy", "DEFAULT_MAX_DEVIATIONS"]

#: Bryson's rule defaults: the largest acceptable deviation of each state from its reference (SI)
DEFAULT_MAX_DEVIATIONS = {"theta": 0.15, "u": 0.5, "w": 1.0, "q": 3.0, "z_E": 0.5, "x_E": 10.0, "int_z_E": 1.0}


@dataclass(frozen=True, kw_only=True)
class LqrWeights:
    """LQR weights by Bryson's rule, from the largest acceptable deviations (SI units, radians).

    Parameters
    ----------
    max_deviation : mapping of str to float
        Largest acceptable deviation of each state from its reference (:data:`DEFAULT_MAX_DEVIATIONS`;
        the given entries replace those). Defaults: pitch ``theta`` 0.15 rad (8.6 deg, the size of the
        within-beat pitch oscillation), forward body velocity ``u`` 0.5 m/s (1/16 of the cruise speed),
        normal body velocity ``w`` 1 m/s, pitch rate ``q`` 3 rad/s (the within-beat pitch rate is of this
        order), altitude ``z_E`` 0.5 m, ``x_E`` 10 m (unused by default), the time integral of the altitude
        error ``int_z_E`` 1 m s. The tracking law uses looser ones
        (:data:`~ornithopter_ocp.control.stabilize.stabilization.TRACKING_MAX_DEVIATIONS`).
    max_tail_pitch : float
        Largest acceptable tail-pitch deviation from its reference [rad] (default 10 deg, the travel kept
        in reserve around the trim); ``R = 1 / max_tail_pitch^2``.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> weights = oo.LqrWeights(max_deviation={"theta": 0.1, "u": 0.5, "w": 1.0, "q": 3.0},
    ...                         max_tail_pitch=math.radians(8.0))
    >>> lqr = oo.periodic_lqr(model, trim, weights=weights)
    """

    max_deviation: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_MAX_DEVIATIONS))
    max_tail_pitch: float = math.radians(10.0)

    def __post_init__(self) -> None:
        md = dict(DEFAULT_MAX_DEVIATIONS, **dict(self.max_deviation))
        for name, v in md.items():
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"LqrWeights.max_deviation[{name!r}] = {v!r}; expected a finite deviation > 0 (SI)")
        v = self.max_tail_pitch
        if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= math.pi / 2):
            raise ValueError(f"LqrWeights.max_tail_pitch = {v!r}; expected an angle in (0, pi/2] [rad]")
        object.__setattr__(self, "max_deviation", md)

    def Q(self, states) -> np.ndarray:
        """The state weight ``diag(1 / max_i^2)`` of these states.

        Parameters
        ----------
        states : sequence of str
            The weighted states.
        """
        missing = [s for s in states if s not in self.max_deviation]
        if missing:
            raise ValueError(f"LqrWeights has no max_deviation for {missing}; known: {sorted(self.max_deviation)}")
        return np.diag([1.0 / self.max_deviation[s] ** 2 for s in states])

    def R(self) -> np.ndarray:
        """The input weight ``1 / max_tail_pitch^2`` (1 x 1)."""
        return np.array([[1.0 / self.max_tail_pitch ** 2]])

    def to_json(self, states=None) -> dict:
        """``max_deviation`` (SI), ``max_tail_pitch_rad``/``_deg``, the ``Q`` diagonal and ``R``, the rule.

        Parameters
        ----------
        states : sequence of str, optional
            The states included (all of ``max_deviation`` when omitted).
        """
        states = tuple(states) if states is not None else tuple(self.max_deviation)
        return {"rule": "Bryson: Q_ii = 1/max_i^2, R = 1/max_tail_pitch^2 (SI units, radians)",
                "states": list(states), "max_deviation": {s: self.max_deviation[s] for s in states},
                "units": {"theta": "rad", "u": "m/s", "w": "m/s", "q": "rad/s", "z_E": "m", "x_E": "m", "int_z_E": "m s"},
                "max_tail_pitch_rad": self.max_tail_pitch, "max_tail_pitch_deg": math.degrees(self.max_tail_pitch),
                "Q_diagonal": np.diag(self.Q(states)).tolist(), "R": float(self.R()[0, 0])}


@dataclass(frozen=True)
class RiccatiSolution:
    """The periodic solution of the Riccati differential equation at every mesh node.

    Attributes
    ----------
    P : ndarray (nodes, nx, nx)
        At the mesh's nodes (interval starts and collocation points, then the end = the start).
    residual : float
        Largest collocation/continuity/periodicity residual at the solution.
    iterations : int
        Newton iterations.
    converged : bool
    """

    P: np.ndarray
    residual: float
    iterations: int
    converged: bool


def _check_weights(Q, R, nx: int, nu: int) -> tuple[np.ndarray, np.ndarray]:
    Q, R = np.atleast_2d(np.asarray(Q, float)), np.atleast_2d(np.asarray(R, float))
    if Q.shape != (nx, nx) or np.abs(Q - Q.T).max() > 1e-12 * max(1.0, np.abs(Q).max()) or \
            np.linalg.eigvalsh(Q).min() < -1e-12:
        raise ValueError(f"Q of shape {Q.shape}; expected a symmetric positive semi-definite {nx} x {nx} matrix")
    if R.shape != (nu, nu) or np.abs(R - R.T).max() > 1e-12 * max(1.0, np.abs(R).max()) or \
            np.linalg.eigvalsh(R).min() <= 0:
        raise ValueError(f"R of shape {R.shape}; expected a symmetric positive definite {nu} x {nu} matrix")
    return Q, R


def _layout(mesh):
    n, d = mesh.intervals, mesh.degree
    npts = n * (d + 1)  # distinct nodes (the end node is the start node: periodicity)
    k, j = np.meshgrid(np.arange(n), np.arange(d + 2), indexing="ij")
    return n, d, npts, (k * (d + 1) + j) % npts  # (n, d + 2): start, collocation points, next start


def periodic_riccati_collocation(A, B, Q, R, *, mesh, period: float, P_guess=None, tol: float = 1e-10,
                                 max_iter: int = 30) -> RiccatiSolution:
    """The periodic solution of ``-P' = A'P + PA - P B R^-1 B'P + Q`` by collocation on ``mesh``.

    Parameters
    ----------
    A, B : array_like (nodes, nx, nx), (nodes, nx, nu)
        The system at every node of the mesh (``mesh.intervals * (degree + 1) + 1`` nodes over one period;
        only the collocation points enter the equations).
    Q, R : array_like
        Weights (symmetric; Q positive semi-definite, R positive definite).
    mesh : Mesh
    period : float
        T [s].
    P_guess : array_like (nx, nx) or (nodes, nx, nx), optional
        Start of Newton's method (default: the algebraic Riccati solution of the period-averaged system).
    tol : float
        Largest residual accepted.
    max_iter : int

    Returns
    -------
    RiccatiSolution
    """
    n, d, npts, idx = _layout(mesh)
    A = _check_stack("A", A, npts + 1)
    B = _check_stack("B", B, npts + 1)
    nx, nu = A.shape[1], B.shape[2]
    Q, R = _check_weights(Q, R, nx, nu)
    if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
        raise ValueError(f"period = {period!r}; expected a finite time > 0 [s]")
    cf = coefficients(d, mesh.scheme)
    h = period / n
    col = (np.arange(n)[:, None] * (d + 1) + np.arange(1, d + 1)[None, :])  # (n, d) node numbers
    Ac, Bc = A[col], B[col]
    S = Bc @ np.linalg.solve(R, np.swapaxes(Bc, -1, -2))  # B R^-1 B'
    if P_guess is None:
        P0 = sl.solve_continuous_are(A[:-1].mean(0), B[:-1].mean(0), Q, R)
        P = np.repeat(P0[None], npts, axis=0)
    else:
        Pg = np.asarray(P_guess, float)
        P = np.repeat(Pg[None], npts, axis=0) if Pg.ndim == 2 else Pg[:npts].copy()
    m = nx * nx
    # Newton's method; fixed sparsity: per interval, d collocation block-rows and one continuity block-row
    res_norm, it = np.inf, 0
    for it in range(max_iter + 1):
        Pk = P[idx]  # (n, d + 2, nx, nx)
        Pr = Pk[:, 1:d + 1]
        At = np.swapaxes(Ac, -1, -2)
        F = -(At @ Pr + Pr @ Ac - Pr @ S @ Pr + Q)  # dP/dt
        colres = np.einsum("jr,kjab->krab", cf.C[:, 1:], Pk[:, :d + 1]) - h * F
        contres = np.einsum("j,kjab->kab", cf.D, Pk[:, :d + 1]) - Pk[:, d + 1]
        res = np.concatenate([colres.reshape(n, d * m), contres.reshape(n, m)], axis=1).ravel()
        res_norm = float(np.abs(res).max())
        if res_norm <= tol or it == max_iter:
            break
        J = _newton_jacobian(Ac - S @ Pr, cf, idx, h, n, d, npts, nx)
        P = P - spla.spsolve(J, res).reshape(npts, nx, nx)
        P = 0.5 * (P + np.swapaxes(P, -1, -2))
    P = np.concatenate([P, P[:1]])
    return RiccatiSolution(P=P, residual=res_norm, iterations=it, converged=res_norm <= tol)


def _newton_jacobian(Acl, cf, idx, h: float, n: int, d: int, npts: int, nx: int):
    """The sparse Jacobian of the collocation/continuity residuals with respect to P at every node, for the
    closed loop ``Acl = A - B R^-1 B' P`` at the collocation points."""
    m = nx * nx
    eye = np.eye(nx)
    AclT = np.swapaxes(Acl, -1, -2)
    # d vec(F) / d vec(P) (row-major vec): -(A_cl' (x) I + I (x) A_cl')... written for row-major
    dF = -(np.einsum("krac,bd->krabcd", AclT, eye) + np.einsum("ac,krdb->krabcd", eye, Acl)).reshape(n, d, m, m)
    rows, cols, vals = [], [], []
    base = np.arange(n) * (d + 1) * m
    for r in range(d):
        r0 = base + r * m
        for j in range(d + 1):
            blk = np.broadcast_to(cf.C[j, r + 1] * np.eye(m), (n, m, m)).copy()
            if j == r + 1:
                blk = blk - h * dF[:, r]
            _blocks(rows, cols, vals, r0, idx[:, j] * m, blk)
    r0 = base + d * m
    for j in range(d + 2):
        coef = cf.D[j] if j <= d else -1.0
        _blocks(rows, cols, vals, r0, idx[:, j] * m, np.broadcast_to(coef * np.eye(m), (n, m, m)))
    return sps.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(npts * m, npts * m))


def _blocks(rows, cols, vals, r0, c0, blk) -> None:
    """Append dense blocks ``blk[i]`` (m x m) at block positions (r0[i], c0[i]) to COO lists."""
    m = blk.shape[-1]
    ii, jj = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    rows.append((r0[:, None, None] + ii).ravel())
    cols.append((c0[:, None, None] + jj).ravel())
    vals.append(np.asarray(blk).ravel())


def _interval_solution(Ak, Bk, cf, h):
    """Condensed collocation equations of one interval: the states at the collocation points and the end as
    linear maps of (y_start, v) with the input held over the interval."""
    d = cf.C.shape[0] - 1
    nx, nu = Ak.shape[1], Bk.shape[2]
    M = np.zeros((d * nx, d * nx))
    rhs = np.zeros((d * nx, nx + nu))
    for r in range(1, d + 1):
        rows = slice((r - 1) * nx, r * nx)
        rhs[rows, :nx] = -cf.C[0, r] * np.eye(nx)
        rhs[rows, nx:] = h * Bk[r - 1]
        for j in range(1, d + 1):
            M[rows, (j - 1) * nx:j * nx] = cf.C[j, r] * np.eye(nx)
        M[rows, rows] -= h * Ak[r - 1]
    Y = np.linalg.solve(M, rhs)  # collocation-point states = Y [y; v]
    end = np.hstack([np.eye(nx), np.zeros((nx, nu))]) * cf.D[0] + \
        sum(cf.D[j] * Y[(j - 1) * nx:j * nx] for j in range(1, d + 1))
    return Y, end


def sampled_system(A, B, Q, R, *, mesh, period: float):
    """The sampled system of the mesh with the input held over each interval, and its stage costs.

    Parameters
    ----------
    A : ndarray (nodes, nx, nx)
        The system matrix at every node of the mesh.
    B : ndarray (nodes, nx, nu)
        The input matrix at every node.
    Q : ndarray (nx, nx)
        State weight.
    R : ndarray (nu, nu)
        Input weight.
    mesh : Mesh
        The collocation mesh.
    period : float
        [s].

    Returns
    -------
    Phi : ndarray (N, nx, nx)
    G : ndarray (N, nx, nu)
        ``y_{k+1} = Phi_k y_k + G_k v_k``.
    W : ndarray (N, nx + nu, nx + nu)
        ``[[Q_k, S_k], [S_k', R_k]]``: the integral of ``x'Qx + v'Rv`` over interval k as a quadratic form
        of ``(y_k, v_k)`` (the collocation quadrature of the interval's polynomial).
    """
    n, d, npts, _ = _layout(mesh)
    A = _check_stack("A", A, npts + 1)
    B = _check_stack("B", B, npts + 1)
    nx, nu = A.shape[1], B.shape[2]
    Q, R = _check_weights(Q, R, nx, nu)
    cf = coefficients(d, mesh.scheme)
    h = period / n
    Phi, G, W = np.zeros((n, nx, nx)), np.zeros((n, nx, nu)), np.zeros((n, nx + nu, nx + nu))
    first = np.hstack([np.eye(nx), np.zeros((nx, nu))])
    for k in range(n):
        sl_ = slice(k * (d + 1) + 1, (k + 1) * (d + 1))
        Y, end = _interval_solution(A[sl_], B[sl_], cf, h)
        Phi[k], G[k] = end[:, :nx], end[:, nx:]
        nodes = [first] + [Y[(r - 1) * nx:r * nx] for r in range(1, d + 1)]
        Wk = sum(h * cf.B[j] * nodes[j].T @ Q @ nodes[j] for j in range(d + 1))
        Wk[nx:, nx:] += h * R
        W[k] = 0.5 * (Wk + Wk.T)
    return Phi, G, W


def condensed_monodromy(A, *, mesh, period: float) -> np.ndarray:
    """The monodromy of ``y' = A(t) y`` over one period on ``mesh`` (A at every node), by condensation.

    Parameters
    ----------
    A : ndarray (nodes, nx, nx)
        The system matrix at every node of the mesh.
    mesh : Mesh
        The collocation mesh.
    period : float
        [s].
    """
    n, d, npts, _ = _layout(mesh)
    A = _check_stack("A", A, npts + 1)
    nx = A.shape[1]
    cf = coefficients(d, mesh.scheme)
    h = period / n
    Phi = np.eye(nx)
    zero = np.zeros((A.shape[0], nx, 0))
    for k in range(n):
        sl_ = slice(k * (d + 1) + 1, (k + 1) * (d + 1))
        _, end = _interval_solution(A[sl_], zero[sl_], cf, h)
        Phi = end @ Phi
    return Phi
