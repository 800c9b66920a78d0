"""Direct collocation of ``dx/dt = f(t, x, p)`` on one horizon: transcription only.

This module knows nothing about ornithopters: it turns an ODE Function into collocation
equations on N intervals with Legendre or Radau points of any degree, periodic or free ends and
free parameters, all in expanded SX, plus an ``unpack`` Function from the decision vector to the
time grid and states, and a quadrature rule for integrals over the horizon.

Time is normalised: ``t = t0 + s * T`` with s in [0, 1], so the horizon T may be an expression of
the parameters (a flapping period ``1/f`` with f free).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..core.parallel import MAP_THREADS, map_threads  # noqa: F401  (their home before core/)

__all__ = ["map_threads", "collocation_points", "CollocationCoefficients", "coefficients", "Transcription", "Mesh", "interpolate_nodes",
           "MAX_DEGREE"]

#: the highest collocation degree (CasADi's Legendre and Radau points stop at 9)
MAX_DEGREE = 9

def collocation_points(degree: int, scheme: str) -> np.ndarray:
    """The ``degree`` collocation points in (0, 1] (Radau ends at 1) of ``"legendre"`` or ``"radau"``.

    Parameters
    ----------
    degree : int
        Number of points.
    scheme : {"legendre", "radau"}
        Gauss-Legendre or Radau points.
    """
    if scheme not in ("legendre", "radau"):
        raise ValueError(f"scheme = {scheme!r}; expected 'legendre' or 'radau'")
    if not 1 <= int(degree) <= MAX_DEGREE:
        raise ValueError(f"degree = {degree}; expected an integer in [1, {MAX_DEGREE}] (CasADi's collocation points)")
    return _points(int(degree), scheme).copy()


@lru_cache(maxsize=None)
def _points(degree: int, scheme: str) -> np.ndarray:
    return np.array(ca.collocation_points(degree, scheme))


@dataclass(frozen=True)
class CollocationCoefficients:
    """Lagrange-basis coefficients on one unit interval with nodes ``tau = (0, tau_1..tau_d)``.

    ``C[j, r]``: derivative at node r of basis polynomial j (so ``x'(tau_r) = sum_j C[j, r] x_j``);
    ``D[j]``: basis polynomial j at tau = 1 (the interval's end state);
    ``B[j]``: integral of basis polynomial j over [0, 1] (quadrature weights).
    """

    tau: np.ndarray
    C: np.ndarray
    D: np.ndarray
    B: np.ndarray


def coefficients(degree: int, scheme: str) -> CollocationCoefficients:
    """Collocation coefficients (see :class:`CollocationCoefficients`); computed once per (degree, scheme).

    Parameters
    ----------
    degree : int
        Collocation degree d (points per interval).
    scheme : {"legendre", "radau"}
        Collocation points.
    """
    return _coefficients(int(degree), str(scheme))


@lru_cache(maxsize=None)
def _coefficients(degree: int, scheme: str) -> CollocationCoefficients:
    tau = np.concatenate([[0.0], collocation_points(degree, scheme)])
    d = int(degree)
    C = np.zeros((d + 1, d + 1))
    D = np.zeros(d + 1)
    B = np.zeros(d + 1)
    for j in range(d + 1):
        poly = np.poly1d([1.0])
        for r in range(d + 1):
            if r != j:
                poly *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = poly(1.0)
        dpoly = np.polyder(poly)
        for r in range(d + 1):
            C[j, r] = dpoly(tau[r])
        B[j] = np.polyint(poly)(1.0)
    for a in (tau, C, D, B):
        a.setflags(write=False)
    return CollocationCoefficients(tau=tau, C=C, D=D, B=B)


class Transcription:
    """Collocation equations of ``dx/dt = f(t, x, p)`` over ``[t0, t0 + T(p)]``.

    Decision vector ``w = (X_0, X_01..X_0d, X_1, ..., X_{N-1,d}, X_N)``: the state at every
    interval start, every collocation point and the end. Parameters ``p`` are kept apart (the
    caller decides which are free).

    Parameters
    ----------
    ode : casadi.Function
        ``f(t, x, p) -> xdot`` (three inputs, one output).
    intervals : int
        N >= 1.
    degree : int
        d >= 1.
    scheme : {"legendre", "radau"}
    horizon : callable
        ``horizon(p) -> T`` (an expression of the parameter symbol) [s].
    t0 : float
        Start time [s].
    symbolic : {"SX", "MX"}
        Symbol type: SX (expanded, for an SX ``ode``) or MX (for an ``ode`` that cannot be
        expanded, such as a compiled library).
    controls : int
        Number of piecewise-constant controls per interval (0: none). With controls the ``ode`` is
        ``f(t, x, u, p)`` and the decision vector :attr:`u` holds one column per interval.
    time_input : {"absolute", "normalized"}
        What the ``ode`` (and integrands) receive as their first input: the time t, or the
        normalised time s in [0, 1] (then the ode maps s to t itself; with a horizon that depends
        on free parameters this keeps the nodes' first input constant, which makes derivatives of a
        compiled ode much cheaper).
    rhs_input : bool
        Leave the ode's values at the collocation points as a symbol :attr:`f_col` (nx x N d) instead of
        calling the ode: the equations' algebra alone, for evaluating a compiled ode apart (the ode is
        then used for its sizes only; without controls).

    Attributes
    ----------
    w : casadi.SX
        Decision vector (states only).
    p : casadi.SX
        Parameter symbol.
    defects : casadi.SX
        Collocation equations (N d nx), scaled as ``T f - x'`` in normalised time.
    continuity : casadi.SX
        End of each interval equals the start of the next (N nx).
    x_start, x_end : casadi.SX
        States at the horizon's ends.
    unpack : casadi.Function
        ``unpack(w, p) -> t, X`` with t of length ``N (d + 1) + 1`` and X ``nx x`` that.
    """

    def __init__(self, ode: ca.Function, *, intervals: int, degree: int, scheme: str = "legendre", horizon,
                 t0: float = 0.0, symbolic: str = "SX", time_input: str = "absolute", controls: int = 0,
                 rhs_input: bool = False):
        n_in = 4 if controls else 3
        if ode.n_in() != n_in or ode.n_out() != 1:
            raise ValueError(f"ode {ode.name()!r} has {ode.n_in()} inputs and {ode.n_out()} outputs; "
                             f"expected {'f(t, x, u, p)' if controls else 'f(t, x, p)'} -> xdot")
        if int(intervals) < 1:
            raise ValueError(f"intervals = {intervals}; expected an integer >= 1")
        self.intervals = n = int(intervals)
        self.degree = d = int(degree)
        self.scheme = scheme
        self.coef = cf = coefficients(d, scheme)
        self.nx = nx = ode.size1_in(1)
        self.np = ode.size1_in(n_in - 1)
        self.nu = int(controls)
        if symbolic not in ("SX", "MX"):
            raise ValueError(f"symbolic = {symbolic!r}; expected 'SX' or 'MX'")
        sym = ca.SX.sym if symbolic == "SX" else ca.MX.sym
        self.symbolic = symbolic
        if time_input not in ("absolute", "normalized"):
            raise ValueError(f"time_input = {time_input!r}; expected 'absolute' or 'normalized'")
        self.time_input = time_input
        self.p = sym("p", self.np)
        self.horizon = horizon(self.p)
        self.t0 = float(t0)
        npts = n * (d + 1) + 1
        self.w = sym("w", nx * npts)
        X = ca.reshape(self.w, nx, npts)
        self.X = X
        h = 1.0 / n
        s_nodes = np.concatenate([(k + cf.tau) * h for k in range(n)] + [[1.0]])
        self.s = s_nodes
        t_nodes = self.t0 + ca.DM(s_nodes).T * self.horizon  # 1 x npts
        first = ca.DM(s_nodes).T if time_input == "normalized" else t_nodes  # what the ode receives

        # collocation equations, evaluated by one mapped call of the ODE (inlined into SX; with MX, a call of
        # a compiled ODE, mapped over two threads: its Jacobian map inherits them)
        idx_col = np.array([k * (d + 1) + r for k in range(n) for r in range(1, d + 1)])
        mapped = (lambda m: ode.map(m)) if symbolic == "SX" else (lambda m: ode.map(m, "thread", map_threads()))
        self.f_col = None
        if rhs_input:
            if self.nu:
                raise ValueError("rhs_input = True needs an ode without controls")
            self.u = sym("u", 0)
            f_col = self.f_col = sym("f_col", nx, idx_col.size)
        elif self.nu:
            self.u = sym("u", self.nu * n)
            U = ca.reshape(self.u, self.nu, n)
            u_col = ca.horzcat(*[U[:, k] for k in range(n) for _ in range(d)])
            f_col = mapped(idx_col.size)(first[:, idx_col], X[:, idx_col], u_col, self.p)
        else:
            self.u = sym("u", 0)
            f_col = mapped(idx_col.size)(first[:, idx_col], X[:, idx_col], self.p)
        defects = []
        continuity = []
        for k in range(n):
            base = k * (d + 1)
            Xk = X[:, base:base + d + 1]
            deriv = ca.mtimes(Xk, ca.DM(cf.C[:, 1:]))  # x' at the d collocation points, per unit tau
            defects.append(h * self.horizon * f_col[:, k * d:(k + 1) * d] - deriv)
            continuity.append(ca.mtimes(Xk, ca.DM(cf.D)) - X[:, base + d + 1])
        self.defects = ca.vec(ca.horzcat(*defects))
        self.continuity = ca.vertcat(*continuity)
        self.x_start = X[:, 0]
        self.x_end = X[:, -1]
        self._t_nodes = t_nodes
        self._first = first
        self._idx_col = idx_col
        self.unpack = ca.Function("unpack", [self.w, self.p], [t_nodes.T, X], ["w", "p"], ["t", "X"])

    @property
    def points(self) -> int:
        """Number of state nodes N (d + 1) + 1."""
        return self.intervals * (self.degree + 1) + 1

    def integral(self, integrand: ca.Function):
        """Quadrature of ``integrand(t, x, p) -> scalar(s)`` over the horizon (collocation weights);
        the integrand's first input follows ``time_input`` like the ode's.

        Exact for the collocation polynomial: sum over intervals of (T / N) sum_j B_j g(x_j).
        """
        n, d, cf = self.intervals, self.degree, self.coef
        idx = np.arange(self.points - 1)
        vals = integrand.map(idx.size)(self._first[:, idx], self.X[:, idx], self.p)
        weights = np.concatenate([cf.B for _ in range(n)]) / n
        return ca.mtimes(vals, ca.DM(weights)) * self.horizon

    def initial_guess(self, t_of_s, x_of_t) -> np.ndarray:
        """Decision vector from a state history ``x_of_t(t) -> (nx,)`` at the nodes' times ``t_of_s(s)``."""
        ts = np.array([t_of_s(s) for s in self.s])
        return np.concatenate([np.asarray(x_of_t(t), dtype=float).ravel() for t in ts])


@dataclass(frozen=True)
class Mesh:
    """A collocation mesh over one horizon: ``intervals`` equal intervals of ``degree`` points each.

    Parameters
    ----------
    intervals : int
        N >= 1.
    degree : int
        d >= 1.
    scheme : {"legendre", "radau"}

    Examples
    --------
    >>> import ornithopter_ocp as oo
    >>> mesh = oo.Mesh(intervals=48, degree=6)              # 48 intervals of degree-6 Legendre collocation
    >>> mesh == oo.TRIM_MESH
    True
    """

    intervals: int
    degree: int
    scheme: str = "legendre"

    def __post_init__(self) -> None:
        for name in ("intervals", "degree"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"Mesh.{name} = {v!r}; expected an integer >= 1")
            if name == "degree" and v > MAX_DEGREE:
                raise ValueError(f"Mesh.degree = {v!r}; expected an integer in [1, {MAX_DEGREE}] (CasADi's "
                                 "collocation points)")
            object.__setattr__(self, name, int(v))
        if self.scheme not in ("legendre", "radau"):
            raise ValueError(f"Mesh.scheme = {self.scheme!r}; expected 'legendre' or 'radau'")

    @property
    def points(self) -> int:
        """State nodes N (d + 1) + 1."""
        return self.intervals * (self.degree + 1) + 1

    def nodes(self) -> np.ndarray:
        """Normalised node times s in [0, 1] (interval starts, collocation points, the end)."""
        return _nodes(self).copy()

    def collocation_index(self) -> np.ndarray:
        """Positions of the collocation points among the nodes (interval by interval)."""
        d = self.degree
        return np.array([k * (d + 1) + r for k in range(self.intervals) for r in range(1, d + 1)])

    def quadrature_weights(self) -> np.ndarray:
        """Weights over the collocation points whose sum with y(s) is the integral of y over s in [0, 1]
        (the collocation quadrature: Gauss-Legendre or Radau weights per interval)."""
        tau = collocation_points(self.degree, self.scheme)
        # weights of the interpolant through the collocation points alone
        V = np.vander(tau, increasing=True).T
        w = np.linalg.solve(V, 1.0 / np.arange(1, self.degree + 1))
        return np.tile(w, self.intervals) / self.intervals

    def refined(self, factor: int = 2) -> "Mesh":
        """The same degree and scheme with ``factor`` times the intervals.

        Parameters
        ----------
        factor : int
            Multiple of the number of intervals (default 2).
        """
        return Mesh(self.intervals * int(factor), self.degree, self.scheme)

    def to_json(self) -> dict:
        """``{intervals, degree, scheme}``."""
        return {"intervals": self.intervals, "degree": self.degree, "scheme": self.scheme}

    @classmethod
    def from_json(cls, d) -> "Mesh":
        """Inverse of :meth:`to_json` (``backend`` and other keys ignored).

        Parameters
        ----------
        d : dict
            The mapping written by :meth:`to_json`.
        """
        return cls(int(d["intervals"]), int(d["degree"]), d.get("scheme", "legendre"))


@lru_cache(maxsize=64)
def _nodes(mesh: Mesh) -> np.ndarray:
    tau = np.concatenate([[0.0], collocation_points(mesh.degree, mesh.scheme)])
    return np.concatenate([(k + tau) / mesh.intervals for k in range(mesh.intervals)] + [[1.0]])


def interpolate_nodes(mesh: Mesh, X: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The collocation polynomial of a solution on ``mesh`` (nodes X, nx x points) at normalised times s.

    Within each interval the state is the degree-d Lagrange polynomial through the interval's start
    and collocation points, so a solution moved to a finer mesh keeps its accuracy.

    Parameters
    ----------
    mesh : Mesh
        The mesh of the solution.
    X : ndarray (nx, points)
        The solution at the mesh's nodes.
    s : ndarray
        Normalised times in [0, 1].
    """
    X = np.asarray(X, dtype=float)
    s = np.clip(np.asarray(s, dtype=float).ravel(), 0.0, 1.0)
    n, d = mesh.intervals, mesh.degree
    tau = np.concatenate([[0.0], collocation_points(d, mesh.scheme)])
    k = np.minimum((s * n).astype(int), n - 1)
    loc = s * n - k
    out = np.zeros((X.shape[0], s.size))
    for j in range(d + 1):
        basis = np.ones_like(loc)
        for r in range(d + 1):
            if r != j:
                basis *= (loc - tau[r]) / (tau[j] - tau[r])
        out += X[:, k * (d + 1) + j] * basis
    at_end = s >= 1.0
    out[:, at_end] = X[:, [-1]]
    return out

