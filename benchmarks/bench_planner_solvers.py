"""Fatrop against IPOPT + MUMPS on the altitude-change planner's NLP, and the library planner as the baseline.

The library planner (``ornithopter_ocp.planner.Planner``) hands IPOPT its Jacobian and Hessian through Python
callbacks, so fatrop's structure detection cannot see the NLP's stage structure. This benchmark rewrites
the *same* NLP (the mesh, reference orbit, states, bounds, weights and objective scale are taken from the
planner's ``PlannerNlp``) in a pure-CasADi, stage-ordered form that fatrop can exploit, and solves it with
fatrop and with IPOPT + MUMPS from the planner's own initial guess (``Planner.linear_guess``).

Formulation: one stage per collocation interval (N = 10 x beats stages, 1600 for 20 s).

* stage state ``x_k`` (7): the deviation y (5 planned states) at the interval start, the tail pitch at the
  interval start, the tail rate (knot increment per beat) of the current beat;
* stage control ``u_k`` (22): the d = 4 collocation-point deviations (20), the new rate (equal to the old
  one inside a beat, free within the rate limit at a beat start), the overshoot slack (free at the first
  interval of a beat, where the previous beat ends; fixed to 0 elsewhere);
* dynamics ``x_{k+1} = F(x_k, u_k)`` (linear): the collocation polynomial's end value, the tail pitch
  advanced by the rate times the interval's share of the beat, the rate carried over;
* stage constraints: the collocation defects ``h (f(x*+y, delta) - f(x*, delta_trim)) - y'`` (the model's
  SX ``flow``), ``r_new - r = 0`` inside a beat / ``|r_new| <= rate_limit T`` at a beat start, the
  overshoot ``sign (h - target) - s <= 0`` at beat boundaries; stage 0 adds y(0) = 0, the trim's tail
  pitch and r = 0; the final stage (x_N and the last beat's slack) the terminal conditions;
* objective: the planner's effort + rate + overshoot terms, divided by the planner's objective at the guess.

Derivatives are CasADi's own (SX AD of the stage functions, mapped over the stages, assembled block by
block in MX): exact Jacobian, exact Hessian of the Lagrangian (block diagonal per stage). CasADi's fatrop
interface takes no ``jac_g``/``hess_lag`` options and its own AD of the mapped MX graph costs about 30
directional derivatives per Jacobian (measured: 0.44 s per Jacobian for 20 beats), so the functions are
generated as C (``nlp``, ``nlp_jac_g``, ``nlp_hess_l``, ... with each plugin's signatures), compiled with
gcc -O1 (the library's flags) and given to ``nlpsol`` as a library, which looks them up by name; the same
code serves both solvers. fatrop gets ``structure_detection='manual'`` with the stage sizes.
The stage loops run on one core (this CasADi build has no OpenMP: an ``"openmp"`` map falls back to serial),
while the library planner evaluates its per-point functions on both cores.

Printed: solver, NLP build time (stage build + C generation; the planner's own build for the library),
``nlpsol`` construction time (fatrop's interface checks the block structure at construction), solve time, iterations, time per iteration, final altitude, largest
tail-knot difference to the library planner, and the ratios to the library planner; the time inside
the derivative evaluations is printed beside (the same functions serve both solvers).

Run: ``python benchmarks/bench_planner_solvers.py [--beats 160] [--target 14.7] [--repeats 2]``;
``--beats 20`` (target 10.7 m) is a quick case; the C compile takes about a minute (printed apart from the
build times). Writes ``benchmarks/results/bench_planner_solvers.json`` (with ``--beats`` other than 160:
``bench_planner_solvers_<beats>.json``).
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time

import casadi as ca
import numpy as np
import scipy.sparse as sps
from _common import header, timed, write_results

import ornithopter_ocp as oo
from ornithopter_ocp.analysis.scenario import load_scenario
from ornithopter_ocp.control.planner.planner import PlanError, Planner, PlannerSettings
from ornithopter_ocp.core.solver import IPOPT_DEFAULTS
from ornithopter_ocp.periodic.collocation import coefficients
from ornithopter_ocp.study.stages_trim import paper_trim

NXS = 7  # stage state: y (5), tail pitch at the interval start, rate of the current beat
NTERM = 7  # terminal rows: overshoot of the last beat, periodic states (4), altitude, tail pitch
#: the library planner's IPOPT options (``Planner.__init__``), used for the stage-ordered IPOPT solve too
IPOPT_PLANNER = dict(IPOPT_DEFAULTS, mumps_pivot_order=7, tol=1e-6, constr_viol_tol=1e-8, acceptable_tol=1e-4,
                     max_iter=50, mu_strategy="monotone", mu_init=1e-5)
#: fatrop's options: the same tolerance, barrier start and cap as IPOPT's
FATROP_OPTIONS = {"tol": 1e-6, "mu_init": 1e-5, "max_iter": 50, "print_level": 0}


def _sx_fn(name, ins, outs, names_in, names_out) -> ca.Function:
    return ca.Function(name, ins, outs, names_in, names_out, {"cse": True})


class StageOcp:
    """The planner's NLP in stage order (see the module docstring), with CasADi's exact derivatives.

    Parameters
    ----------
    nlp : PlannerNlp
        The library planner's NLP (mesh, reference orbit, settings).
    """

    def __init__(self, nlp):
        t0 = time.perf_counter()
        self.nlp, s = nlp, nlp.settings
        self.d, self.ipb, self.B = s.degree, s.intervals_per_beat, nlp.beats
        self.N = self.B * self.ipb
        self.ny = nlp.nx
        self.nu = self.ny * self.d + 2
        self.nw = NXS + self.nu
        self.npath = self.ny * self.d + 2
        self._data()
        self._stage_functions()
        self._assemble()
        self._bounds()
        self.build_s = time.perf_counter() - t0

    # ---------------------------------------------------------------- data of every interval
    def _data(self) -> None:
        nlp, d, N, ipb = self.nlp, self.d, self.N, self.ipb
        col, T, k = nlp.col, nlp.T, np.arange(N)
        starts = k * (d + 1)
        beat = k // ipb
        tc = nlp.t[col].reshape(N, d)
        frac_s = nlp.t[starts] / T - beat  # phase of the interval start within its beat
        frac_s[k % ipb == 0] = 0.0
        frac_e = np.append(frac_s[1:], 0.0)
        frac_e[ipb - 1::ipb] = 1.0
        Xr = nlp.X_ref[:, col].reshape(nlp.nx_full, N, d).transpose(1, 2, 0).reshape(N, -1)
        f_ref = np.asarray(nlp.model.flow.map(col.size)(nlp.t[col][None, :], nlp.X_ref[:, col], nlp.dtrim,
                                                        nlp.trim.p)[0], float)
        fr = f_ref[nlp.states].reshape(nlp.nx, N, d).transpose(1, 2, 0).reshape(N, -1)
        h = nlp.h_col.reshape(N, d)[:, 0]
        self.inner = (k % ipb != 0).astype(float)
        self.over = ((k % ipb == 0) & (k > 0)).astype(float)
        zref = nlp.X_ref[nlp.iz_full, starts]
        self.frac_s = frac_s
        self.data = np.column_stack([tc, Xr, fr, h, frac_e - frac_s, tc / T - beat[:, None] - frac_s[:, None],
                                     self.inner, self.over, zref]).T
        self.zref_end = float(nlp.X_ref[nlp.iz_full, -1])

    # ---------------------------------------------------------------- one stage, symbolically (SX)
    def _stage_expressions(self):
        nlp, d, ny = self.nlp, self.d, self.ny
        cf = coefficients(d, "legendre")
        x, u = ca.SX.sym("x", NXS), ca.SX.sym("u", self.nu)
        par = ca.SX.sym("p", 3)  # target altitude, direction (+1 climb, -1 descent), objective scale
        dat = ca.SX.sym("data", self.data.shape[0])
        nxf = nlp.nx_full
        split = np.cumsum([0, d, nxf * d, ny * d, 1, 1, d, 1, 1, 1])
        tc, Xr, fr, h, w, dfc, inner, over, zref = (dat[a:b] for a, b in zip(split[:-1], split[1:]))
        Xr, fr = ca.reshape(Xr, nxf, d), ca.reshape(fr, ny, d)
        y0, delta, rate = x[:ny], x[ny], x[ny + 1]
        nodes = ca.horzcat(y0, ca.reshape(u[:ny * d], ny, d))
        r_new, slack = u[ny * d], u[ny * d + 1]
        embed = np.zeros((nxf, ny))
        embed[nlp.states, np.arange(ny)] = 1.0
        states = nlp.states.tolist()
        defects = []
        for r in range(d):
            xdot = nlp.model.flow(tc[r], Xr[:, r] + ca.mtimes(ca.DM(embed), nodes[:, r + 1]),
                                  delta + r_new * dfc[r], ca.DM(nlp.trim.p))[0]
            defects.append(h * (xdot[states] - fr[:, r]) - ca.mtimes(nodes, ca.DM(cf.C[:, r + 1])))
        F = ca.vertcat(ca.mtimes(nodes, ca.DM(cf.D)), delta + r_new * w, r_new)
        h_node = -(zref + y0[nlp.iz])
        path = ca.vertcat(*defects, r_new - inner * rate, over * (par[1] * (h_node - par[0])) - slack)
        sg = nlp.settings
        dk = delta - nlp.dtrim
        obj = ((1 - inner) * ((dk ** 2 + dk * (dk + r_new) + (dk + r_new) ** 2) / 3 / sg.tail_range ** 2
                              + sg.rate_weight * (r_new / nlp.T) ** 2 / sg.rate_scale ** 2)
               + over * sg.overshoot_weight * slack ** 2 / sg.altitude_scale ** 2) / self.B
        return x, u, par, dat, F, path, obj

    def _stage_functions(self) -> None:
        x, u, par, dat, F, path, obj = self._stage_expressions()
        xu = ca.vertcat(x, u)
        lam = ca.SX.sym("lam", NXS + self.npath)
        sigma = ca.SX.sym("sigma")
        lag = sigma * par[2] * obj + ca.dot(lam, ca.vertcat(-F, path))
        H, grad = ca.hessian(lag, xu)
        io = ["x", "u", "p", "data"]
        self.f_g = _sx_fn("stage_g", [x, u, par, dat], [F, path], io, ["F", "path"])
        self.f_jac = _sx_fn("stage_jac", [x, u, par, dat], [F, path, ca.jacobian(ca.vertcat(-F, path), xu)], io,
                            ["F", "path", "J"])
        self.f_hess = _sx_fn("stage_hess", [x, u, par, dat, lam, sigma], [grad, H, ca.triu(H)],
                             io + ["lam", "sigma"], ["grad", "H", "triu_H"])
        self.f_obj = ca.Function("stage_obj", [x, u, par, dat], [par[2] * obj, par[2] * ca.gradient(obj, xu)],
                                 io, ["obj", "grad"], {"cse": True})
        # the final stage: x_N and the last beat's slack
        xs, p = ca.SX.sym("x_N", NXS + 1), ca.SX.sym("p", 3)
        nlp, sg = self.nlp, self.nlp.settings
        hN = -(self.zref_end + xs[nlp.iz])
        term = ca.vertcat(p[1] * (hN - p[0]) - xs[-1], xs[nlp.per], hN - p[0], xs[self.ny] - nlp.dtrim)
        objN = p[2] * sg.overshoot_weight * xs[-1] ** 2 / sg.altitude_scale ** 2 / self.B
        sN = ca.SX.sym("sigma")
        HN = ca.hessian(sN * objN, xs)[0]
        self.f_term = ca.Function("terminal", [xs, p, sN], [term, ca.jacobian(term, xs), objN, ca.gradient(objN, xs),
                                                          HN, ca.triu(HN)])

    def _map(self, fn: ca.Function) -> ca.Function:
        return fn.map(self.N)

    # ---------------------------------------------------------------- the whole NLP (MX), stage ordered
    def _split(self, w, lam_g=None):
        N, nw = self.N, self.nw
        W = ca.reshape(w[:N * nw], nw, N)
        out = [W[:NXS, :], W[NXS:, :], w[N * nw:]]
        if lam_g is not None:
            m = NXS + self.npath
            lam = ca.horzcat(lam_g[:m], ca.reshape(lam_g[m + 7:m + 7 + m * (N - 1)], m, N - 1))
            out += [lam, lam_g[m:m + 7], lam_g[-NTERM:]]
        return out

    def _blocks_diag(self, mapped, first_extra, last):
        """diagcat of the N stage blocks (stage 0 with the start rows below) and the final stage's block."""
        cols = self.nw
        blocks = ca.horzsplit(mapped, list(range(0, self.N * cols + 1, cols)))
        if first_extra is not None:
            blocks[0] = ca.vertcat(blocks[0], first_extra)
        return ca.diagcat(*blocks, last)

    def _assemble(self) -> None:
        nlp, N, ny = self.nlp, self.N, self.ny
        self.nvar = N * self.nw + NXS + 1
        w, p = ca.MX.sym("w", self.nvar), ca.MX.sym("p", 3)
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", (NXS + self.npath) * N + 7 + NTERM)
        Xk, Uk, xs = self._split(w)
        D = ca.DM(self.data)
        start = ca.vertcat(Xk[:ny, 0], Xk[ny, 0] - nlp.dtrim, Xk[ny + 1, 0])
        term, JN, objN, gN = self.f_term(xs, p, 1.0)[:4]
        HN, tHN = self.f_term(xs, p, lam_f)[4:]

        def constraints(F, P):
            G = ca.vertcat(ca.horzcat(Xk[:, 1:], xs[:NXS]) - F, P)
            return ca.vertcat(G[:, 0], start, ca.vec(G[:, 1:]), term)

        F, P = self._map(self.f_g)(Xk, Uk, p, D)
        g = constraints(F, P)
        obj, gobj = self.f_obj.map(N)(Xk, Uk, p, D)
        f = ca.sum2(obj) + objN
        F, P, Jm = self._map(self.f_jac)(Xk, Uk, p, D)
        J = self._blocks_diag(Jm, ca.DM(np.eye(NXS, self.nw)), JN) + self._identity_part()
        Xk2, Uk2, xs2, LAM, lstart, lterm = self._split(w, lam_g)
        grad, H, tH = self._map(self.f_hess)(Xk, Uk, p, D, LAM, lam_f)
        grad = grad + ca.vertcat(ca.horzcat(lstart, LAM[:NXS, :-1]), ca.MX(self.npath, N))
        gradN = lam_f * gN + ca.mtimes(JN.T, lterm) + ca.vertcat(LAM[:NXS, -1], 0)
        grad_gamma = ca.vertcat(ca.vec(grad), gradN)
        self.w, self.p, self.f, self.g = w, p, f, g
        xp, xpl = ["x", "p"], ["x", "p", "lam_f", "lam_g"]
        self.fn = {
            "g": ca.Function("g", [w, p], [g], xp, ["g"]),
            "jac_g": ca.Function("jac_g", [w, p], [constraints(F, P), J], xp, ["g", "jac_g_x"]),
            "grad_f_ipopt": ca.Function("grad_f", [w, p], [f, ca.vertcat(ca.vec(gobj), gN)], xp, ["f", "grad_f_x"]),
            "grad_f_fatrop": ca.Function("grad_f", [w, p], [ca.vertcat(ca.vec(gobj), gN)], xp, ["grad_f_x"]),
            "hess_ipopt": ca.Function("hess_lag", [w, p, lam_f, lam_g], [self._blocks_diag(tH, None, tHN)], xpl,
                                      ["triu_hess_gamma_x_x"]),
            "hess_fatrop": ca.Function("hess_lag", [w, p, lam_f, lam_g], [grad_gamma, self._blocks_diag(H, None, HN)],
                                       xpl, ["grad_gamma_x", "hess_gamma_x_x"]),
        }
        self.nxs = [NXS] * (N + 1)
        self.nus = [self.nu] * N + [1]
        self.ngs = [self.npath + 7] + [self.npath] * (N - 1) + [NTERM]

    def _identity_part(self) -> ca.DM:
        """The +I of ``x_{k+1}`` in the dynamics rows ``x_{k+1} - F(x_k, u_k)``."""
        m = NXS + self.npath
        k = np.repeat(np.arange(self.N), NXS)
        i = np.tile(np.arange(NXS), self.N)
        rows = np.where(k == 0, 0, m * k + 7) + i
        cols = self.nw * (k + 1) + i
        ng = m * self.N + 7 + NTERM
        I = sps.csc_matrix((np.ones(rows.size), (rows, cols)), shape=(ng, self.nvar))
        return ca.DM(ca.Sparsity(ng, self.nvar, I.indptr.tolist(), I.indices.tolist()), I.data.tolist())

    # ---------------------------------------------------------------- bounds and the planner's vectors
    def _bounds(self) -> None:
        nlp, N, ny, d, nw = self.nlp, self.N, self.ny, self.d, self.nw
        lo_z, hi_z = nlp.bounds()
        Ylo, Yhi = lo_z[:nlp.ny].reshape(-1, ny), hi_z[:nlp.ny].reshape(-1, ny)
        tail = (lo_z[nlp.ny], hi_z[nlp.ny])
        starts = np.arange(N) * (d + 1)
        colpts = starts[:, None] + 1 + np.arange(d)[None, :]
        lo, hi = np.full((N, nw), -np.inf), np.full((N, nw), np.inf)
        lo[:, :ny], hi[:, :ny] = Ylo[starts], Yhi[starts]  # envelope states at every node, as the planner
        lo[:, NXS:NXS + ny * d], hi[:, NXS:NXS + ny * d] = Ylo[colpts].reshape(N, -1), Yhi[colpts].reshape(N, -1)
        knot = np.arange(N) % self.ipb == 0  # the tail range on the knots only, as the planner
        lo[knot, ny], hi[knot, ny] = tail
        lo[self.over > 0, -1] = 0.0
        last_lo = np.concatenate([Ylo[-1], [tail[0], -np.inf, 0.0]])
        last_hi = np.concatenate([Yhi[-1], [tail[1], np.inf, np.inf]])
        self.lbx, self.ubx = np.concatenate([lo.ravel(), last_lo]), np.concatenate([hi.ravel(), last_hi])
        lim = nlp.settings.rate_limit * nlp.T
        pl, pu = np.zeros((N, NXS + self.npath)), np.zeros((N, NXS + self.npath))
        pl[self.inner == 0, -2], pu[self.inner == 0, -2] = -lim, lim
        pl[self.over > 0, -1] = -np.inf
        tl = np.zeros(NTERM)
        tl[0] = -np.inf
        self.lbg = np.concatenate([pl[0], np.zeros(7), pl[1:].ravel(), tl])
        self.ubg = np.concatenate([pu[0], np.zeros(7), pu[1:].ravel(), np.zeros(NTERM)])

    def from_planner(self, z: np.ndarray) -> np.ndarray:
        """The stage vector of the planner's decision vector ``z`` (deviations, knots, slacks)."""
        nlp, N, ny, d, ipb = self.nlp, self.N, self.ny, self.d, self.ipb
        Y = z[:nlp.ny].reshape(-1, ny)
        knots, slack = z[nlp.ny:nlp.ny + nlp.nk], z[nlp.ny + nlp.nk:]
        starts = np.arange(N) * (d + 1)
        b = np.arange(N) // ipb
        r = knots[b + 1] - knots[b]
        W = np.zeros((N, self.nw))
        W[:, :ny] = Y[starts]
        W[:, ny] = knots[b] + r * self.frac_s
        W[:, ny + 1] = np.concatenate([[0.0], r[:-1]])
        W[:, NXS:NXS + ny * d] = Y[starts[:, None] + 1 + np.arange(d)[None, :]].reshape(N, -1)
        W[:, NXS + ny * d] = r
        W[self.over > 0, -1] = slack[:-1]
        return np.concatenate([W.ravel(), Y[-1], [knots[-1], r[-1], slack[-1]]])

    def knots(self, w: np.ndarray) -> np.ndarray:
        """The tail pitch at the beat boundaries [rad]."""
        W = np.asarray(w[:self.N * self.nw]).reshape(self.N, self.nw)
        return np.append(W[::self.ipb, self.ny], w[self.N * self.nw + self.ny])

    def final_altitude(self, w: np.ndarray) -> float:
        """The planned altitude at the end [m]."""
        return -(self.zref_end + float(w[self.N * self.nw + self.nlp.iz]))

    # ---------------------------------------------------------------- a compiled library per solver
    def nlp_functions(self, plugin: str) -> list[ca.Function]:
        """The functions ``nlpsol`` looks up by name in a library (``nlp``, ``nlp_f``, ..., ``nlp_hess_l``),
        with the signatures the plugin asks for."""
        fn, w, p = self.fn, self.w, self.p
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.lbg.size)
        xp, xpl = ["x", "p"], ["x", "p", "lam_f", "lam_g"]
        f_grad = fn["grad_f_ipopt"](w, p)[1]
        g = fn["g"](w, p)
        grad_gamma = lam_f * f_grad + ca.mtimes(fn["jac_g"](w, p)[1].T, lam_g)
        out = [ca.Function("nlp", [w, p], [self.f, g], xp, ["f", "g"]),
               ca.Function("nlp_f", [w, p], [self.f], xp, ["f"]),
               ca.Function("nlp_g", [w, p], [g], xp, ["g"]),
               ca.Function("nlp_jac_g", [w, p], fn["jac_g"](w, p), xp, ["g", "jac_g_x"]),
               ca.Function("nlp_grad", [w, p, lam_f, lam_g], [self.f, g, grad_gamma, ca.MX(3, 1)], xpl,
                           ["f", "g", "grad_gamma_x", "grad_gamma_p"])]
        if plugin == "fatrop":
            out += [ca.Function("nlp_grad_f", [w, p], [f_grad], xp, ["grad_f_x"]),
                    ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], fn["hess_fatrop"](w, p, lam_f, lam_g), xpl,
                                ["grad_gamma_x", "hess_gamma_x_x"])]
        else:
            out += [ca.Function("nlp_grad_f", [w, p], fn["grad_f_ipopt"](w, p), xp, ["f", "grad_f_x"]),
                    ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [fn["hess_ipopt"](w, p, lam_f, lam_g)], xpl,
                                ["triu_hess_gamma_x_x"])]
        return out


def compile_libraries(ocp: StageOcp, plugins, flags=("-O1",)) -> tuple[dict, float, float]:
    """Generate C for each plugin's functions and compile them (in parallel, one gcc per plugin).

    ``nlpsol(name, plugin, "lib.so", opts)`` looks the functions up by name in the library, which is how
    fatrop gets derivatives it does not generate itself (its interface takes no ``hess_lag`` option).
    Returns the library paths, the code-generation time and the compile wall time [s].
    """
    tmp = tempfile.mkdtemp(prefix="bench_planner_solvers_")
    t0 = time.perf_counter()
    paths = {}
    for plugin in plugins:
        cg = ca.CodeGenerator(f"nlp_{plugin}.c", {"with_header": False})
        for fn in ocp.nlp_functions(plugin):
            cg.add(fn)
        cg.generate(tmp + os.sep)
        paths[plugin] = os.path.join(tmp, f"nlp_{plugin}")
    t_gen = time.perf_counter() - t0
    procs = [subprocess.Popen(["gcc", *flags, "-fPIC", "-shared", p + ".c", "-o", p + ".so"]) for p in paths.values()]
    if any(proc.wait() != 0 for proc in procs):
        raise RuntimeError(f"gcc failed in {tmp}")
    return {k: v + ".so" for k, v in paths.items()}, t_gen, time.perf_counter() - t0 - t_gen


def stage_solver(ocp: StageOcp, plugin: str, library: str, options: dict) -> ca.Function:
    """``nlpsol`` of the stage-ordered NLP from its compiled library."""
    opts = {"print_time": False, "error_on_fail": False}
    if plugin == "fatrop":
        opts.update(structure_detection="manual", N=ocp.N, nx=ocp.nxs, nu=ocp.nus, ng=ocp.ngs, fatrop=dict(options))
    else:
        opts["ipopt"] = dict(options)
    return ca.nlpsol(f"stage_{plugin}", plugin, library, opts)


def eval_times(stats: dict) -> float:
    """Time inside the NLP function evaluations of one solve [s] (CasADi's per-function counters)."""
    return float(sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_")))


def solve_stage(ocp: StageOcp, solver: ca.Function, plugin: str, w0, par, reference) -> dict:
    """One solve from ``w0``: status, iterations, times and the agreement with the library plan."""
    t0 = time.perf_counter()
    sol = solver(x0=w0, p=par, lbx=ocp.lbx, ubx=ocp.ubx, lbg=ocp.lbg, ubg=ocp.ubg)
    wall = time.perf_counter() - t0
    st = solver.stats()
    w = np.asarray(sol["x"], float).ravel()
    g = np.asarray(sol["g"], float).ravel()
    viol = float(np.max(np.maximum(np.maximum(ocp.lbg - g, g - ocp.ubg), 0.0)))
    status = str(st.get("return_status", "unknown"))
    ok = bool(st.get("success", False))
    out = {"solver": plugin, "status": status, "success": ok, "iterations": int(st.get("iter_count", -1)),
           "solve_s": wall, "eval_s": eval_times(st), "final_altitude_m": ocp.final_altitude(w),
           "max_constraint_violation": viol, "knots": ocp.knots(w)}
    if reference is not None:
        out["max_knot_diff_rad"] = float(np.max(np.abs(out["knots"] - reference)))
    if plugin == "fatrop" and "fatrop" in st:
        out["fatrop_stats"] = {k: float(v) for k, v in st["fatrop"].items()}
    return out


def solve_library(planner: Planner, target: float) -> dict:
    """The library planner from its LQ guess (``warm=False``): IPOPT wall time, iterations, knots."""
    try:
        r, status = planner.solve(target, warm=False), "converged, verified"
    except PlanError as exc:
        r, status = exc.result, f"FAILED ({exc.result.record.describe()})"
    st = planner.solver.stats()
    return {"solver": "library planner (IPOPT + MUMPS, callbacks)", "status": status, "success": bool(r.success),
            "iterations": r.record.iterations, "solve_s": r.record.solve_time_s, "eval_s": eval_times(st),
            "final_altitude_m": float(r.altitude[-1]), "knots": np.asarray(r.tail_pitch, float),
            "reflown_altitude_error_m": r.verification.get("final_altitude_error_m"), "max_knot_diff_rad": 0.0}


def print_table(rows: list[dict], base: dict) -> None:
    print(f"\n{'solver':<44} {'build s':>8} {'nlpsol s':>8} {'solve s':>8} {'iter':>4} {'s/iter':>7} {'eval s':>7} "
          f"{'other s':>7} {'final alt m':>11} {'knot diff rad':>13} {'solve ratio':>11} {'per-it ratio':>12}  status")
    b_it = base["solve_s"] / max(base["iterations"], 1)
    for r in rows:
        it = max(r["iterations"], 1)
        r["per_iteration_s"] = r["solve_s"] / it
        r["solve_ratio_vs_library"] = r["solve_s"] / base["solve_s"]
        r["per_iteration_ratio_vs_library"] = r["per_iteration_s"] / b_it
        print(f"{r['solver']:<44} {r['build_s']:8.2f} {r.get('nlpsol_s', 0.0):8.2f} {r['solve_s']:8.2f} {r['iterations']:4d} "
              f"{r['per_iteration_s']:7.3f} {r['eval_s']:7.2f} {r['solve_s'] - r['eval_s']:7.2f} "
              f"{r['final_altitude_m']:11.6f} {r['max_knot_diff_rad']:13.2e} {r['solve_ratio_vs_library']:11.2f} "
              f"{r['per_iteration_ratio_vs_library']:12.2f}  {r['status']}")


def report(rows: list[dict], base: dict, target: float) -> None:
    """The comparison in words: fatrop against IPOPT on the same NLP and against the library planner."""
    by = {("fatrop" if "fatrop" in r["solver"] else "ipopt" if "IPOPT + MUMPS" in r["solver"] and r is not base
           else "library"): r for r in rows}
    print("\nagreement: final altitude - target [mm], largest |knot - library knot| [rad]:")
    for r in rows:
        print(f"  {r['solver']:<44} {1e3 * (r['final_altitude_m'] - target):+9.4f}  {r['max_knot_diff_rad']:.2e}")
    fat, ipo = by.get("fatrop"), by.get("ipopt")
    if fat is not None and "fatrop_stats" in fat:
        fs = fat["fatrop_stats"]
        print(f"fatrop's own split: search directions {fs['compute_sd_time']:.3f} s, function evaluations "
              f"{fs['eval_hess_time'] + fs['eval_jac_time'] + fs['eval_cv_time'] + fs['eval_grad_time'] + fs['eval_obj_time']:.3f} s"
              f" (Hessian {fs['eval_hess_time']:.3f}, Jacobian {fs['eval_jac_time']:.3f}), total {fs['time_total']:.3f} s")
    for name, r in (("IPOPT + MUMPS (stage-ordered)", ipo), ("library planner", base)):
        if fat is not None and r is not None and fat["success"] and r["success"]:
            faster = "faster" if fat["solve_s"] < r["solve_s"] else "slower"
            print(f"fatrop vs {name}: solve {fat['solve_s']:.2f} s vs {r['solve_s']:.2f} s "
                  f"({r['solve_s'] / fat['solve_s']:.2f}x, fatrop {faster}); outside the function evaluations "
                  f"{fat['solve_s'] - fat['eval_s']:.2f} s vs {r['solve_s'] - r['eval_s']:.2f} s")


def median_solve(fn, repeats: int) -> dict:
    """``fn()`` ``repeats`` times; the result of the last, with the median solve time and all times."""
    runs = [fn() for _ in range(max(1, repeats))]
    out = dict(runs[-1])
    out["solve_times_s"] = [r["solve_s"] for r in runs]
    out["solve_s"] = float(np.median(out["solve_times_s"]))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--beats", type=int, default=160, help="wingbeats (160: the 20 s case)")
    ap.add_argument("--target", type=float, default=None, help="target altitude [m] (14.7 for 160 beats, "
                                                                  "else 10.7)")
    ap.add_argument("--repeats", type=int, default=2, help="solves per solver (median reported)")
    ap.add_argument("--solvers", nargs="+", default=["fatrop", "ipopt"], choices=["fatrop", "ipopt"])
    args = ap.parse_args(argv)
    target = args.target if args.target is not None else (14.7 if args.beats == 160 else 10.7)
    t_script = time.perf_counter()
    mach = header(f"bench_planner_solvers --beats {args.beats}")
    scen = load_scenario()
    model = oo.build_model(scen.vehicle())
    tr = paper_trim(model, scen, search_others=False)
    h0 = float(model.altitude_of(tr.x0))
    print(f"paper trim: tail pitch {math.degrees(tr.tail_pitch):.3f} deg, period {tr.period_s:g} s, altitude {h0:g} m;"
          f" {args.beats} wingbeats ({args.beats * tr.period_s:g} s) to {target:g} m; {PlannerSettings()}")
    planner, t_build = timed(lambda: Planner(model, tr, args.beats, PlannerSettings(), progress=None))
    base = median_solve(lambda: solve_library(planner, target), args.repeats)
    base["build_s"] = t_build
    z0 = planner.linear_guess(target)
    par = [target, 1.0 if target >= h0 else -1.0, 1.0 / max(float(planner.nlp.f_fun(z0)), 1e-4)]
    ocp = StageOcp(planner.nlp)
    w0 = ocp.from_planner(z0)
    libs, t_gen, t_cc = compile_libraries(ocp, args.solvers)
    print(f"stage-ordered NLP: N = {ocp.N} stages, nx {NXS}, nu {ocp.nu} (final stage 1), {ocp.nvar} unknowns, "
          f"{ocp.lbg.size} constraints; stage functions (SX instructions): g {ocp.f_g.n_instructions()}, "
          f"jacobian {ocp.f_jac.n_instructions()}, hessian {ocp.f_hess.n_instructions()}")
    print(f"  build {ocp.build_s:.2f} s (CasADi SX/MX), C code generation {t_gen:.2f} s, gcc -O1 {t_cc:.1f} s "
          f"(both libraries in parallel)")
    rows = [base]
    for plugin in args.solvers:
        opts = FATROP_OPTIONS if plugin == "fatrop" else IPOPT_PLANNER
        solver, t_nlpsol = timed(lambda: stage_solver(ocp, plugin, libs[plugin], opts))
        row = median_solve(lambda: solve_stage(ocp, solver, plugin, w0, par, base["knots"]), args.repeats)
        row["solver"] = f"stage-ordered NLP, {'fatrop' if plugin == 'fatrop' else 'IPOPT + MUMPS'}"
        row["build_s"] = ocp.build_s + t_gen  # gcc and nlpsol construction printed and stored apart
        row["nlpsol_s"], row["compile_s"] = t_nlpsol, t_cc
        rows.append(row)
    print_table(rows, base)
    report(rows, base, target)
    total = time.perf_counter() - t_script
    print(f"total benchmark time {total:.0f} s")
    name = "bench_planner_solvers" + ("" if args.beats == 160 else f"_{args.beats}")
    write_results(name, {
        "benchmark": "bench_planner_solvers", "machine": mach, "beats": args.beats, "target_m": target,
        "start_altitude_m": h0, "settings": repr(PlannerSettings()), "stages": ocp.N, "unknowns": ocp.nvar,
        "constraints": int(ocp.lbg.size), "stage_build_s": ocp.build_s, "codegen_s": t_gen, "compile_s": t_cc,
        "fatrop_options": FATROP_OPTIONS, "ipopt_options": IPOPT_PLANNER,
        "results": [{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items()} for r in rows],
        "total_time_s": total})
    return 0


if __name__ == "__main__":
    sys.exit(main())
