"""The discrete periodic Riccati equation: its periodic solution by backward iteration over periods (the sampled
system of :func:`~ornithopter_ocp.periodic.riccati.sampled_system`, an independent check of the collocation
Riccati solution)."""

from __future__ import annotations

import numpy as np

__all__ = ["periodic_riccati_discrete", "check_stack"]


def check_stack(name: str, M, n: int | None = None) -> np.ndarray:
    """``M`` as a finite stack of matrices (``n`` of them when given); refused naming ``name`` otherwise."""
    M = np.asarray(M, dtype=float)
    if M.ndim != 3 or (n is not None and M.shape[0] != n) or not np.all(np.isfinite(M)):
        raise ValueError(f"{name} has shape {M.shape}; expected a finite stack ({n if n else 'n'}, rows, cols)")
    return M


def periodic_riccati_discrete(Phi, G, W, *, tol: float = 1e-13, max_sweeps: int = 100_000):
    """The periodic solution of the discrete periodic Riccati equation (backward iteration over periods).

    ``P_k = Q_k + Phi_k' P_{k+1} Phi_k - (Phi_k' P_{k+1} G_k + S_k)(R_k + G_k' P_{k+1} G_k)^-1 (...)'``,
    ``P_N = P_0``; the optimal input ``v_k = K_k y_k``.

    Parameters
    ----------
    Phi, G, W : array_like
        As :func:`sampled_system` returns them (N samples per period; N = 1 is time-invariant).
    tol : float
        Relative change of ``P_0`` over one period at which the iteration stops.
    max_sweeps : int
        Periods iterated at most.

    Returns
    -------
    P : ndarray (N + 1, nx, nx)
        At the sample times (``P[N] = P[0]``).
    K : ndarray (N, nu, nx)
    sweeps : int
        Periods iterated.
    converged : bool
    """
    Phi = check_stack("Phi", Phi)
    n, nx = Phi.shape[0], Phi.shape[1]
    G = check_stack("G", G, n)
    W = check_stack("W", W, n)
    nu = G.shape[2]
    if Phi.shape[1:] != (nx, nx) or G.shape[1] != nx or W.shape[1:] != (nx + nu, nx + nu):
        raise ValueError(f"Phi {Phi.shape}, G {G.shape}, W {W.shape}; expected (N, nx, nx), (N, nx, nu), "
                         "(N, nx + nu, nx + nu)")
    P = np.zeros((nx, nx))
    Ps = np.zeros((n + 1, nx, nx))
    K = np.zeros((n, nu, nx))
    converged, sweep = False, 0
    for sweep in range(1, max_sweeps + 1):
        start = P.copy()
        Ps[n] = P
        for k in range(n - 1, -1, -1):
            Qk, Sk, Rk = W[k][:nx, :nx], W[k][:nx, nx:], W[k][nx:, nx:]
            PG = P @ G[k]
            L = np.linalg.solve(Rk + G[k].T @ PG, PG.T @ Phi[k] + Sk.T)
            P = Qk + Phi[k].T @ P @ Phi[k] - (Phi[k].T @ PG + Sk) @ L
            P = 0.5 * (P + P.T)
            Ps[k], K[k] = P, -L
        if np.abs(P - start).max() <= tol * max(1.0, np.abs(P).max()):
            converged = True
            break
        if not np.all(np.isfinite(P)):
            break
    Ps[n] = Ps[0]
    return Ps, K, sweep, converged
