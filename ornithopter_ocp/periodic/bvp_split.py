"""Newton's residual and Jacobian of a collocation problem whose ODE is a compiled library, with the
library's calls kept apart from the equations' algebra.

The collocation equations are linear in the ODE's values at the collocation points, ``F_i = f(s_i, x_i,
p)``, apart from the horizon that multiplies them. Written as one MX graph (the ODE's mapped call inside
the algebra), every evaluation runs the algebra -- some 800 MX instructions for a 48 x 6 mesh -- in the MX
virtual machine, and the sparse Jacobian comes from CasADi's colouring of forward directions through the
mapped library call. Here instead:

* the residual is ``g(z, par, F)``: an SX Function of the unknowns, the parameters and ``F``, with ``F``
  from one mapped call of the compiled ODE at the points ``(x_i(z), p(z, par))``;
* the Jacobian is the chain rule ``dg/dz = dg/dz|_F + dg/dF dF/dw dw/dz``, assembled by an SX Function of
  ``(z, par, F, DF)`` with ``DF_i = df/d(x, p)`` at each point from one mapped call of the ODE's
  Jacobian (the library's own): sparse SX products, ``DF`` block diagonal and ``dw/dz`` a selection of
  unknowns, so the exact Jacobian with its exact sparsity.

Both agree with CasADi's derivative of the whole MX graph to rounding (tested). Measured for the reference
vehicle's trim problem on a 48 x 6 mesh (this 2-core machine): residual 1.2-1.4 ms instead of 2.3 ms,
Jacobian 8.5 ms instead of 19.8 ms, problem build 0.15 s instead of 0.17 s.

The mapped calls are serial: CasADi's ``"thread"`` map of the compiled library was measured no faster at best and
slower under load (the 2 cores shared with other work, load average 4-6): for the reference vehicle's 4-state
periodic ODE at 240 collocation points (its compiled flow), the flow 1.5-1.7 ms at best and 4.0-4.8 ms median
on two threads against 2.1 ms serial, its Jacobian 16 ms at best and 23 ms median against 13 ms serial; a
repeated ``periodic_orbit`` call 116 -> 84 ms median (the same orbits to the last bit).

The point Jacobians ``DF`` are also available apart (:class:`NewtonFunctions`): those of a solution on one mesh,
interpolated onto the collocation points of another (:func:`prolongation`),
assemble an approximate Jacobian there (:meth:`NewtonFunctions.prolonged`) without evaluating the library's
Jacobian on the finer mesh. Nothing here knows about ornithopters.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from ..core.buffered import BufferedFunction
from .collocation import Mesh, Transcription, collocation_points

__all__ = ["NewtonFunctions", "split_newton_functions", "prolongation"]


@dataclass
class NewtonFunctions:
    """The Functions Newton's method calls on a collocation problem with a compiled ODE."""

    residual: ca.Function  #: ``(z, par) -> g``
    jacobian: ca.Function  #: ``(z, par) -> (g, dg/dz)``
    point_jacobians: ca.Function  #: ``(z, par) -> df_col``: the ODE's ``df/d(x, p)`` at every collocation point
    assembled: ca.Function  #: ``(z, par, df_col) -> (g, dg/dz)``: the Jacobian from given point Jacobians
    points: int  #: number of collocation points

    def __post_init__(self) -> None:
        self._point_jacobians = BufferedFunction(self.point_jacobians)
        self._assembled = BufferedFunction(self.assembled)

    def point_values(self, z: np.ndarray, par: np.ndarray) -> np.ndarray:
        """The nonzeros of the ODE's Jacobian at each collocation point at ``(z, par)`` (points x nonzeros)."""
        return self._point_jacobians(z, par)[0].reshape(self.points, -1)

    def prolonged(self, z: np.ndarray, par: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(g, nonzeros of dg/dz)`` at ``(z, par)`` with the point Jacobians ``values`` (points x nonzeros,
        as :meth:`point_values`) in place of the ODE's own there."""
        g, J = self._assembled(z, par, values)
        return g, J


def split_newton_functions(ode: ca.Function, tr_mx: Transcription, eq: dict) -> NewtonFunctions:
    """The Newton Functions of a square collocation problem (:class:`NewtonFunctions`).

    Parameters
    ----------
    ode : casadi.Function
        ``f(s, x, p) -> xdot`` in normalised time (an MX Function calling a compiled library).
    tr_mx : Transcription
        The problem's transcription with this ode (for the collocation points' normalised times).
    eq : dict
        The problem's equations (:meth:`PeriodicBVP._equations`) on an SX transcription made with
        ``rhs_input=True``: keys ``z``, ``par``, ``g_sparse``, ``linear``, ``ptr`` and the transcription's
        ``f_col`` reached through ``tr``.
    """
    tr = eq["tr"]
    z, par, F = eq["z"], eq["par"], tr.f_col
    idx = tr._idx_col
    ncol = idx.size
    Xc = tr.X[:, idx]  # the states at the collocation points (entries of z)
    ptr = eq["ptr"]  # the ode's parameters (entries of z and par)
    g_sparse = eq["g_sparse"]
    rows = [r.T for _, _, r in eq["linear"]]
    g = ca.vertcat(g_sparse, *[e for _, e, _ in eq["linear"]])
    points = ca.Function("bvp_points", [z, par], [Xc, ptr], ["z", "par"], ["x_col", "p"])
    algebra = ca.Function("bvp_algebra", [z, par, F], [g], ["z", "par", "f_col"], ["g"])

    # the ode's Jacobian with respect to (x, p) at one point, its sparsity the library's
    s_, x_, p_ = ca.MX.sym("s"), ca.MX.sym("x", ode.size1_in(1)), ca.MX.sym("p", ode.size1_in(2))
    f_ = ode(s_, x_, p_)
    J_ = ca.jacobian(f_, ca.vertcat(x_, p_))
    ode_jac = ca.Function("periodic_ode_jac", [s_, x_, p_], [f_, J_], ["s", "x", "p"], ["xdot", "jac"])
    # the Jacobian alone (the library's Jacobian without its value: 3.4 instead of 4.1 ms at 60 points)
    ode_df = ca.Function("periodic_ode_df", [s_, x_, p_], [J_], ["s", "x", "p"], ["jac"])
    sp = J_.sparsity()
    nwp = sp.size2()

    # the assembly: the chain rule dg/dz|_F + dg/dF DF dw/dz with sparse SX products (DF block diagonal)
    DF = ca.SX.sym("DF", ca.repmat(sp, 1, ncol))
    DF_blocks = ca.diagcat(*[DF[:, i * nwp:(i + 1) * nwp] for i in range(ncol)])
    Wz = ca.vertcat(Xc, ca.repmat(ptr, 1, ncol))
    dW_dz = ca.jacobian(ca.vec(Wz), z)  # a selection of unknowns (constant)
    dg_dF = ca.jacobian(g_sparse, ca.vec(F))
    J = ca.jacobian(g_sparse, z) + ca.mtimes(dg_dF, ca.mtimes(DF_blocks, dW_dz))
    J = ca.vertcat(J, *rows)
    assembly = ca.Function("bvp_jacobian_assembly", [z, par, F, DF], [J], ["z", "par", "f_col", "df_col"],
                           ["jac_g_z"])

    # the MX functions Newton calls: the library mapped over the points (serially), the algebra in SX
    zm, pm = ca.MX.sym("z", z.numel()), ca.MX.sym("par", par.numel())
    s_col = ca.DM(tr_mx._first[:, idx])
    xc, pc = points(zm, pm)
    Fm = ode.map(ncol)(s_col, xc, pc)
    gm = algebra(zm, pm, Fm)
    residual = ca.Function("bvp_residual", [zm, pm], [gm], ["z", "par"], ["g"])
    Fj, DFm = ode_jac.map(ncol)(s_col, xc, pc)
    jacobian = ca.Function("bvp_jacobian", [zm, pm], [algebra(zm, pm, Fj), assembly(zm, pm, Fj, DFm)],
                           ["z", "par"], ["g", "jac_g_z"])
    point_jacobians = ca.Function("bvp_point_jacobians", [zm, pm], [ode_df.map(ncol)(s_col, xc, pc)], ["z", "par"],
                                  ["df_col"])
    dfm = ca.MX.sym("df_col", DFm.sparsity())
    assembled = ca.Function("bvp_jacobian_from_points", [zm, pm, dfm], [gm, assembly(zm, pm, Fm, dfm)],
                            ["z", "par", "df_col"], ["g", "jac_g_z"])
    return NewtonFunctions(residual, jacobian, point_jacobians, assembled, int(ncol))


def prolongation(old: Mesh, new: Mesh) -> np.ndarray:
    """The interpolation of values at the collocation points of ``old`` onto those of ``new``.

    Within each interval of ``old`` the values are the degree d - 1 Lagrange polynomial through its d
    collocation points (slightly extrapolated towards the interval's ends).

    Parameters
    ----------
    old, new : Mesh
        The meshes (any intervals, degrees and schemes).

    Returns
    -------
    ndarray (new collocation points, old collocation points)
        ``P`` with ``values_new = P @ values_old`` (values one row per point); read-only (kept for the next
        call with these meshes).
    """
    return _prolongation(old, new)


@lru_cache(maxsize=64)
def _prolongation(old: Mesh, new: Mesh) -> np.ndarray:
    tau = collocation_points(old.degree, old.scheme)
    s = new.nodes()[new.collocation_index()]
    n, d = old.intervals, old.degree
    k = np.minimum((s * n).astype(int), n - 1)
    loc = s * n - k
    P = np.zeros((s.size, n * d))
    for j in range(d):
        basis = np.ones_like(loc)
        for r in range(d):
            if r != j:
                basis *= (loc - tau[r]) / (tau[j] - tau[r])
        P[np.arange(s.size), k * d + j] = basis
    P.setflags(write=False)
    return P
