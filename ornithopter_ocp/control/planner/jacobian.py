"""The planner's constraint Jacobian, assembled from compiled per-point Jacobians.

Every constraint of the planner is linear except the collocation defects
``h_c (f(x*_c + y_c, delta_c) - f*_c) - (Y D)_c``, whose derivatives are ``h_c A_c`` with respect to the
point's own node, ``h_c B_c (1 - a_c)`` and ``h_c B_c a_c`` with respect to its wingbeat's two knots, and
constants otherwise. The constant part is CasADi's Jacobian of the same constraints with the flow at the
collocation points a free symbol (linear, so built in a fraction of the time of the full graph's Jacobian:
0.08 s against 0.24 s plus an evaluation for 20 wingbeats), its pattern extended by the flow's own
dependencies at each point; each evaluation adds the nonlinear blocks from one mapped call of the compiled
``flow_jac_xu`` (:meth:`~ornithopter_ocp.vehicle.dynamics.Model.compiled_jacobian`), which is cheaper than
differentiating the expression graph each time (measured in ``benchmarks/bench_levelup.py``). The constraints
themselves (:class:`PlannerConstraints`) come from the same call (its ``xdot``), kept for the point: IPOPT asks
for the Jacobian where it last evaluated the constraints, so each iterate costs one mapped call, not two.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ...core.parallel import SplitMap

__all__ = ["PlannerJacobian", "PlannerConstraints", "constraints_with_jacobian"]


class PlannerJacobian(ca.Callback):
    """``jac(z, p, g) -> (dg/dz, dg/dp)`` of the planner's constraints (a Callback with fixed patterns)."""

    def __init__(self, nlp, jac_xu: ca.Function, ng: int):
        ca.Callback.__init__(self)
        self.nlp = nlp
        nz, npar = nlp.z.numel(), nlp.par.numel()
        self.ng = int(ng)
        nx, col = nlp.nx, nlp.col
        ncol = col.size
        # the linear part: the same constraints with the deviation's right-hand side a free symbol
        F = ca.MX.sym("f", nx, ncol)
        g_lin = ca.vertcat(*[e for _, e in nlp.constraint_parts(F)])
        p0 = np.array([0.0, 1.0, 1.0])
        lin = ca.Function("jac_linear", [nlp.z, nlp.par], [ca.jacobian(g_lin, nlp.z)])
        J_lin = ca.DM(lin(np.zeros(nz), p0))
        lin_ind, lin_row = (np.asarray(v) for v in J_lin.sparsity().get_ccs())
        lin_col = np.repeat(np.arange(nz), np.diff(lin_ind))
        # the nonlinear entries: collocation rows (point c, state i) against the point's own node (state j, where
        # the flow depends on it) and its wingbeat's two knots
        sp_y, sp_d = (np.asarray(ca.DM(nlp.dev.sparsity_jac(k, 0), 1)) != 0 for k in (1, 2))
        ii, jj = np.nonzero(sp_y)
        ki = np.nonzero(sp_d[:, 0])[0]
        c = np.arange(ncol)
        nl_row = np.concatenate([(c[:, None] * nx + ii[None, :]).ravel(), np.repeat(c[:, None] * nx + ki, 2, 1).ravel()])
        kb = nlp.ny + nlp.beat_of
        nl_col = np.concatenate([(col[:, None] * nx + jj[None, :]).ravel(),
                                 np.stack([np.repeat(kb[:, None], ki.size, 1), np.repeat(kb[:, None] + 1, ki.size, 1)],
                                          axis=2).ravel()])
        # the union of both patterns in CCS order (column-major keys), the linear values at their slots
        keys, slot = np.unique(np.concatenate([lin_col * self.ng + lin_row, nl_col * self.ng + nl_row]),
                               return_inverse=True)
        row, col_of_nz = keys % self.ng, keys // self.ng
        colind = np.searchsorted(col_of_nz, np.arange(nz + 1))
        self.sp_z = ca.Sparsity(self.ng, nz, colind.tolist(), row.tolist())
        self.base = np.zeros(keys.size)
        self.base[slot[:lin_row.size]] = np.asarray(J_lin.nonzeros(), float)
        in_coll = row < ncol * nx
        c_of = np.minimum(row // nx, ncol - 1)
        i_of = row % nx
        node_cols = col[c_of] * nx  # first unknown of the point's own node
        own = in_coll & (col_of_nz >= node_cols) & (col_of_nz < node_cols + nx)
        kb = nlp.ny + nlp.beat_of[c_of]
        knot0 = in_coll & (col_of_nz == kb)
        knot1 = in_coll & (col_of_nz == kb + 1)
        self.own_idx = np.nonzero(own)[0]
        self.own_c, self.own_i, self.own_j = c_of[own], i_of[own], (col_of_nz - node_cols)[own]
        self.k0_idx, self.k0_c, self.k0_i = np.nonzero(knot0)[0], c_of[knot0], i_of[knot0]
        self.k1_idx, self.k1_c, self.k1_i = np.nonzero(knot1)[0], c_of[knot1], i_of[knot1]
        self.jmap = SplitMap(jac_xu, ncol)
        self.tc = nlp.t[col]
        self.hc = nlp.h_col
        # the overshoot rows' altitude entries carry the direction (par[1]): the base is taken at +1
        ov = nlp.groups["overshoot"]
        self.sign_idx = np.nonzero((row >= ov.start) & (row < ov.stop) & (col_of_nz < nlp.ny))[0]
        # d g / d p: only the terminal altitude and the overshoot rows, affine in z
        self.jp_fun = ca.Function("jac_p", [nlp.z, nlp.par], [ca.jacobian(g_lin, nlp.par)])
        self.sp_p = self.jp_fun.sparsity_out(0)
        # the constraints from the flow at the collocation points (its linear part a Function of it)
        self.g_of_f = ca.Function("planner_g_of_f", [nlp.z, nlp.par, F], [g_lin])
        self.nz, self.npar = nz, npar
        self._last: tuple | None = None
        self.construct("jac_planner_g", {})

    def points(self, z: np.ndarray):
        """The deviation's right-hand side and its Jacobians at the collocation points, ``(F, A, B)`` (planned
        states), for the unknowns ``z``; kept for the last ``z``, at which IPOPT asks for the constraints and then
        their Jacobian."""
        if self._last is not None and np.array_equal(self._last[0], z):
            return self._last[1]
        out = self._blocks(z)
        self._last = (z.copy(), out)
        return out

    def _blocks(self, z):
        nlp = self.nlp
        Y = z[:nlp.ny].reshape(nlp.mesh.points, nlp.nx).T
        knots = z[nlp.ny:nlp.ny + nlp.nk]
        Xc = nlp.X_ref[:, nlp.col].copy()
        Xc[nlp.states] += Y[:, nlp.col]
        delta = knots[nlp.beat_of] * (1 - nlp.frac) + knots[nlp.beat_of + 1] * nlp.frac
        xdot, A, B = self.jmap(self.tc[None, :], Xc, delta[None, :], nlp.trim.p)
        nf, n, st = nlp.nx_full, nlp.col.size, nlp.states
        A = np.asarray(A, float).reshape(nf, n, nf).transpose(1, 0, 2)[:, st][:, :, st]
        B = np.asarray(B, float).reshape(nf, n, 1)[:, :, 0].T[:, st]
        return np.asarray(xdot, float)[st] - nlp.f_ref, A, B

    def get_n_in(self):
        return 3

    def get_n_out(self):
        return 2

    def get_name_in(self, i):
        return ["z", "par", "g"][i]

    def get_name_out(self, i):
        return ["jac_g_z", "jac_g_par"][i]

    def get_sparsity_in(self, i):
        return [ca.Sparsity.dense(self.nz), ca.Sparsity.dense(self.npar), ca.Sparsity.dense(self.ng)][i]

    def get_sparsity_out(self, i):
        return [self.sp_z, self.sp_p][i]

    def eval(self, arg):
        nlp = self.nlp
        z = np.asarray(arg[0], float).ravel()
        _, A, B = self.points(z)
        vals = self.base.copy()
        vals[self.own_idx] += self.hc[self.own_c] * A[self.own_c, self.own_i, self.own_j]
        vals[self.k0_idx] += self.hc[self.k0_c] * B[self.k0_c, self.k0_i] * (1 - nlp.frac[self.k0_c])
        vals[self.k1_idx] += self.hc[self.k1_c] * B[self.k1_c, self.k1_i] * nlp.frac[self.k1_c]
        vals[self.sign_idx] *= float(np.asarray(arg[1], float).ravel()[1])
        return [ca.DM(self.sp_z, vals), ca.DM(self.jp_fun(arg[0], arg[1]))]


class PlannerConstraints(ca.Callback):
    """``g(z, p)`` of the planner from one mapped call of the compiled ``flow_jac_xu`` (the flow and its Jacobians
    at the collocation points), whose Jacobian is :class:`PlannerJacobian`: IPOPT asks for the Jacobian at the
    point where it last evaluated the constraints, so the Jacobian costs no evaluation of the flow."""

    def __init__(self, nlp, jac: PlannerJacobian):
        ca.Callback.__init__(self)
        self.jac = jac
        self.construct("planner_g", {})

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ["z", "par"][i]

    def get_name_out(self, i):
        return "g"

    def get_sparsity_in(self, i):
        return [ca.Sparsity.dense(self.jac.nz), ca.Sparsity.dense(self.jac.npar)][i]

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.jac.ng)

    def has_jacobian(self):
        return True

    def has_jac_sparsity(self, oind, iind):
        return True

    def get_jac_sparsity(self, oind, iind, symmetric):
        return [self.jac.sp_z, self.jac.sp_p][iind]

    def get_jacobian(self, name, inames, onames, opts):
        return self.jac

    def eval(self, arg):
        z = np.asarray(arg[0], float).ravel()
        F = self.jac.points(z)[0]
        return [self.jac.g_of_f(z, arg[1], F)]


def constraints_with_jacobian(nlp, jac_xu: ca.Function):
    """The constraints ``g(z, p)`` (:class:`PlannerConstraints`) and their Jacobian (:class:`PlannerJacobian`,
    also kept alive on the constraints)."""
    jac = PlannerJacobian(nlp, jac_xu, nlp.g.numel())
    return PlannerConstraints(nlp, jac), jac
