"""Monodromy matrices of periodic linear(ised) systems, two independent ways; knows no ornithopter.

* :func:`monodromy_sensitivity`: CVODES forward sensitivities of ``dx/dt = f(t, x, p)`` over one
  period (an integration).
* :func:`monodromy_collocation`: condensation of the collocation equations, linearised at the
  nodes of a collocation solution, interval by interval (no integration): on interval k the
  collocation states are eliminated from ``h T A_r X_r - sum_j C_jr X_j = 0`` to give the interval
  transition matrix ``Phi_k``; the monodromy is their product.

The product of interval matrices is accumulated as ``Q R`` factors (``Phi_k Q_{k-1} = Q_k R_k``),
so that no intermediate product is formed from badly scaled columns; the monodromy is then
``Q_N (R_N ... R_1)`` with the triangular product kept apart. For the modest spread of multipliers
of flight dynamics (|mu| from ~1e-4 to ~10) this matches the plain product to rounding; the
factored form is what keeps it accurate when the spread is large.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..core.interrupts import interruptible, native_output_held
from .collocation import coefficients

__all__ = ["monodromy_sensitivity", "interval_condensation", "interval_transition_matrices", "propagate_nodes",
           "monodromy_collocation", "product_qr"]


def monodromy_sensitivity(ode: ca.Function, x0, p, t0: float, period: float, *, rtol: float = 1e-12,
                          atol: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """``Phi = dx(t0 + T)/dx(t0)`` by CVODES forward sensitivities.

    Parameters
    ----------
    ode : casadi.Function
        ``f(t, x, p) -> xdot`` (SX).
    x0 : array_like
        State at t0 (on the periodic orbit).
    p : array_like
        Parameters.
    t0, period : float
        Start time and period [s].

    Returns
    -------
    (Phi, x_end) : ndarray (nx, nx), ndarray (nx,)
    """
    nx = ode.size1_in(1)
    sym = ca.SX.sym if ode.is_a("SXFunction") else ca.MX.sym
    t = sym("t")
    x = sym("x", nx)
    pp = sym("p", ode.size1_in(2))
    out = ode(t, x, pp)
    dae = {"x": x, "t": t, "p": pp, "ode": out[0] if isinstance(out, (list, tuple)) else out}
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 1_000_000, "fsens_err_con": True}
    integ = ca.integrator("monodromy_cvodes", "cvodes", dae, float(t0), [float(t0 + period)], opts)
    xs = ca.MX.sym("x0", nx)
    ps = ca.MX.sym("p", ode.size1_in(2))
    xf = integ(x0=xs, p=ps)["xf"]
    fn = ca.Function("monodromy_sens", [xs, ps], [ca.jacobian(xf, xs), xf])
    with interruptible() as guard, native_output_held(guard):  # a Ctrl-C: no CVODES dump, just the interrupt
        phi, xe = fn(np.asarray(x0, float), np.asarray(p, float))
    return np.array(phi), np.array(xe).ravel()


def condensation_blocks(cf, nx: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The constant parts of one interval's linear collocation system in the node states X_1..X_d:
    ``base`` (sum_j C_jr X_j, (d nx) x (d nx)), ``b`` (the start's column, -C_0r) and ``Dr`` (the end
    value's row, sum_j D_j X_j), for the coefficients ``cf`` of :func:`~ornithopter_ocp.periodic.collocation.coefficients`.

    Parameters
    ----------
    cf : CollocationCoefficients
        Coefficients of the scheme and degree.
    nx : int
        States.
    """
    d = cf.C.shape[0] - 1
    eye = np.eye(nx)
    base = np.zeros((d * nx, d * nx))
    b = np.zeros((d * nx, nx))
    for r in range(1, d + 1):
        rows = slice((r - 1) * nx, r * nx)
        b[rows] = -cf.C[0, r] * eye
        for j in range(1, d + 1):
            base[rows, (j - 1) * nx:j * nx] = cf.C[j, r] * eye
    return base, b, np.hstack([cf.D[j] * eye for j in range(1, d + 1)])


def interval_condensation(A_nodes: np.ndarray, intervals: int, degree: int, scheme: str,
                          period: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Interval transition matrices of the linearised collocation equations, and each interval's
    collocation states per unit start state.

    Parameters
    ----------
    A_nodes : ndarray (intervals * degree, nx, nx)
        ``df/dx`` at the collocation points, interval by interval.
    intervals, degree, scheme :
        The mesh (as in :class:`ornithopter_ocp.periodic.collocation.Transcription`).
    period : float
        Horizon T [s].

    Returns
    -------
    (mats, Ys) : lists of ndarray
        ``mats[k]`` (nx x nx) maps the state at the start of interval k to its end; ``Ys[k]``
        (degree nx x nx) maps it to the states at the interval's collocation points (stacked).
    """
    cf = coefficients(degree, scheme)
    n, d = intervals, degree
    nx = A_nodes.shape[1]
    base, b, Dr = condensation_blocks(cf, nx)
    # every interval's system at once (one batched LAPACK solve instead of a Python loop of solves)
    M = np.broadcast_to(base, (n, *base.shape)).copy()
    hA = np.asarray(A_nodes, float).reshape(n, d, nx, nx) * (period / n)
    for r in range(d):
        M[:, r * nx:(r + 1) * nx, r * nx:(r + 1) * nx] -= hA[:, r]
    Y = np.linalg.solve(M, np.broadcast_to(b, (n, *b.shape)))  # collocation states per unit start state
    mats = cf.D[0] * np.eye(nx) + Dr @ Y
    return list(mats), list(Y)


def interval_transition_matrices(A_nodes: np.ndarray, intervals: int, degree: int, scheme: str,
                                 period: float) -> list[np.ndarray]:
    """Interval transition matrices of the linearised collocation equations (see
    :func:`interval_condensation`)."""
    return interval_condensation(A_nodes, intervals, degree, scheme, period)[0]


def propagate_nodes(mats: list[np.ndarray], Ys: list[np.ndarray], v: np.ndarray) -> np.ndarray:
    """The linearised solution from ``v`` at every node of the mesh (nodes x nx): interval starts,
    collocation points and the end, in the order of the collocation decision vector."""
    nx = v.size
    out = []
    vk = np.asarray(v)
    for M, Y in zip(mats, Ys):
        out.append(vk[None, :])
        out.append((Y @ vk).reshape(-1, nx))
        vk = M @ vk
    out.append(vk[None, :])
    return np.vstack(out)


#: interval matrices multiplied plainly between two QR factorisations of the product
QR_BLOCK = 8


def product_qr(mats: list[np.ndarray], block: int = QR_BLOCK) -> np.ndarray:
    """``mats[-1] @ ... @ mats[0]`` accumulated in QR-factored form (see the module docstring).

    Parameters
    ----------
    mats : list of ndarray (nx, nx)
        The factors, first applied first.
    block : int
        Factors multiplied plainly between two re-orthogonalisations. Each interval matrix of a
        collocation mesh is close to the identity (it spans a small fraction of the period), so a block
        of a few changes the conditioning by little; one QR per block instead of per factor.
    """
    nx = mats[0].shape[0]
    Q = np.eye(nx)
    R = np.eye(nx)
    for k in range(0, len(mats), max(1, int(block))):
        m = Q
        for f in mats[k:k + block]:
            m = f @ m
        Q, Rk = np.linalg.qr(m)
        R = Rk @ R
    return Q @ R


def monodromy_collocation(A_nodes: np.ndarray, intervals: int, degree: int, scheme: str, period: float) -> np.ndarray:
    """Monodromy matrix from the collocation equations linearised at a collocation solution."""
    return product_qr(interval_transition_matrices(A_nodes, intervals, degree, scheme, period))
