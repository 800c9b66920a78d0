"""Periodic boundary-value problems of any ODE by collocation: the engine under every orbit and trim.

A :class:`PeriodicSystem` is an ODE ``x' = f(t, x, p)`` with optional outputs ``y(t, x, p)`` and a
:class:`~ornithopter_ocp.core.model.ModelDescription` (names, cyclic states, where the period comes from).
A :class:`PeriodicBVP` transcribes one period on a :class:`~ornithopter_ocp.periodic.collocation.Mesh`:

* unknowns: the states at every node, the free parameters (by name), the period if it is free;
* equations, in named groups: ``collocation`` defects, ``continuity``, ``periodicity`` of the
  non-cyclic states, ``start`` values of the cyclic states, one row per ``targets`` entry (the cycle
  mean of a named output, computed by appended quadrature states so that each target is a sparse
  end-point condition), a ``phase`` condition when the period is free (the integral phase condition
  against a reference orbit) and an optional pseudo-arclength ``arclength`` equation.

Square problems (as many free parameters as targets) are solved by Newton's method with the exact
sparse Jacobian (:class:`~ornithopter_ocp.periodic.newton.SparseNewton`); others minimise the cycle mean of a
named output with IPOPT. Nothing here knows about ornithopters.
"""


from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ..core.buffered import BufferedFunction
from ..core.model import ModelDescription
from ..core.solver import NlpSolver
from ..core.system import PeriodicSystem
from .bvp_split import prolongation, split_newton_functions
from .bvp_system import BvpSolution, NodeGuess
from .collocation import Mesh, Transcription, coefficients, interpolate_nodes
from .newton import SparseNewton

__all__ = ["PeriodicSystem", "PeriodicBVP", "BvpSolution", "NodeGuess"]


#: IPOPT's acceptance of an optimum (with an objective): the equations to 1e-10, the scaled KKT error below 1e-5 for
#: 3 iterations; a fine mesh's ill-conditioned multipliers stall the dual infeasibility at 1e-5 with steps of 1e-13
#: (measured: the vehicle's least-power level trim, 100 s of stalled iterations, then a failed restoration)
OPTIMUM_OPTIONS = {"acceptable_tol": 1e-5, "acceptable_constr_viol_tol": 1e-10, "acceptable_iter": 3}

class PeriodicBVP:
    """Collocation of one period of a :class:`PeriodicSystem` with free parameters and targets.

    Parameters
    ----------
    system : PeriodicSystem
    mesh : Mesh
    free : sequence of str
        Parameters solved for.
    targets : sequence of str
        ``"mean_<output>"`` names; each adds one equation ``mean(y) = value``.
    objective : str, optional
        ``"mean_<output>"`` minimised when there are more free parameters than targets.
    arclength : bool
        Add a pseudo-arclength equation (for continuation; makes one more free parameter square).
    ipopt_options : dict, optional
    """

    def __init__(self, system: PeriodicSystem, mesh: Mesh, *, free=(), targets=(), objective: str | None = None,
                 arclength: bool = False, ipopt_options: dict | None = None):
        t_build = time.perf_counter()
        desc = system.description
        self.system, self.mesh = system, mesh
        self.free, self.targets = tuple(free), tuple(targets)
        self.objective = objective
        self.arclength = bool(arclength)
        self._check_names(desc)
        self.free_period = desc.period.kind == "free"
        n_eq_extra = len(self.targets) + (1 if self.arclength else 0)
        self.square = len(self.free) == n_eq_extra
        if len(self.free) < n_eq_extra:
            raise ValueError(f"{len(self.free)} free parameters {list(self.free)} for {len(self.targets)} targets "
                             f"{list(self.targets)}{' and the arclength equation' if self.arclength else ''}; "
                             "expected at least as many free parameters as targets")
        if not self.square and objective is None:
            raise ValueError(f"{len(self.free)} free parameters {list(self.free)} for {n_eq_extra} equations: "
                             "give an objective ('mean_<output>') to choose among the solutions")
        quad = [t[len("mean_"):] for t in self.targets]
        if objective is not None and objective[len("mean_"):] not in quad:
            quad.append(objective[len("mean_"):])
        self.quad_outputs = tuple(quad)
        self._build(ipopt_options)
        self.build_time_s = time.perf_counter() - t_build

    # ------------------------------------------------------------------ construction
    def _check_names(self, desc: ModelDescription) -> None:
        for f in self.free:
            if f not in desc.param_names:
                raise ValueError(f"free = {f!r}; expected names among the parameters {list(desc.param_names)}")
        for g in list(self.targets) + ([self.objective] if self.objective else []):
            if not g.startswith("mean_") or g[len("mean_"):] not in desc.output_names:
                raise ValueError(f"target = {g!r}; expected 'mean_<output>' with an output among "
                                 f"{list(desc.output_names)}")
        if len(set(self.free)) != len(self.free) or len(set(self.targets)) != len(self.targets):
            raise ValueError(f"free = {self.free}, targets = {self.targets}; expected no repeated names")

    def _build(self, ipopt_options) -> None:
        sysm, desc, mesh = self.system, self.system.description, self.mesh
        nx, npar = sysm.nx, len(desc.params)
        nq = len(self.quad_outputs)
        self.nx, self.nq, self.nxa = nx, nq, nx + nq
        sym = ca.SX.sym if sysm.expandable else ca.MX.sym
        self._sym = sym
        q_idx = [desc.index("outputs", n) for n in self.quad_outputs]
        period = desc.period
        n_tr = npar + (1 if self.free_period else 0)  # transcription parameters: p (and T)

        def horizon(ptr):
            if period.kind == "fixed":
                return period.value
            if period.kind == "free":
                return ptr[npar]
            v = ptr[desc.index("params", period.parameter)]
            return period.multiple / v if period.inverse else period.multiple * v

        s_, xa, ptr = sym("s"), sym("x", nx + nq), sym("p", n_tr)
        T_expr = horizon(ptr)
        xdot, y = sysm.evaluate(s_ * T_expr, xa[:nx], ptr[:npar])
        rhs = ca.vertcat(xdot, *[y[i] for i in q_idx]) if nq else xdot
        ode = ca.Function("periodic_ode", [s_, xa, ptr], [rhs], ["s", "x", "p"], ["xdot"])
        self._horizon = horizon

        def transcribe(symbolic, rhs_input=False):
            return Transcription(ode, intervals=mesh.intervals, degree=mesh.degree, scheme=mesh.scheme,
                                 horizon=horizon, symbolic=symbolic, time_input="normalized", rhs_input=rhs_input)

        tr = self.transcription = transcribe("SX" if sysm.expandable else "MX")
        eq = self._equations(tr, sym)
        z, par, g = eq["z"], eq["par"], eq["g"]
        self.groups = eq["groups"]
        self.nz, self.nw, self.ng, self.npar = z.numel(), tr.w.numel(), g.numel(), par.numel()
        self._layout = {"p": npar, "targets": len(self.targets), "start": len(eq["cyc"])}
        self._means = ca.Function("cycle_means", [z, par], [eq["means"], eq["p_eff"], eq["period"]], ["z", "par"],
                                  ["means", "p", "period"])
        self._means_buffered = BufferedFunction(self._means)
        self.residual = ca.Function("bvp_residual", [z, par], [g], ["z", "par"], ["g"])
        self._nlp = {"x": z, "p": par, "g": g}
        self._ipopt_options = dict(ipopt_options or {})
        self._nlp_solver = None
        self.split = None  #: the NewtonFunctions of a compiled ode (point Jacobians apart), else None
        if self.square:
            if sysm.expandable:
                J = ca.vertcat(ca.jacobian(eq["g_sparse"], z), *[r.T for _, _, r in eq["linear"]])
                jac = ca.Function("bvp_jacobian", [z, par], [g, J], ["z", "par"], ["g", "jac_g_z"])
            else:
                # the compiled ode evaluated apart from the equations' algebra (SX): see bvp_split
                self.split = split_newton_functions(ode, tr, self._equations(transcribe("SX", True), ca.SX.sym))
                self.residual, jac = self.split.residual, self.split.jacobian
            self.newton = SparseNewton(self.residual, jac)
            self._nlp["f"] = 0.0 * g[0]
        else:
            self._nlp["f"] = eq["means"][self.quad_outputs.index(self.objective[5:])]
            self.newton = None
        self._cyc, self._per = eq["cyc"], eq["per"]

    def _equations(self, tr: Transcription, sym) -> dict:
        """The unknowns, parameters and equations (named groups) of this problem on a transcription."""
        desc = self.system.description
        nx, npar = self.nx, len(desc.params)
        z_free = sym("z_free", len(self.free))
        z_T = sym("period", 1 if self.free_period else 0)
        par_p = sym("p_fixed", npar)
        par_target = sym("target", len(self.targets))
        cyc = desc.indices("states", desc.cyclic)
        per = desc.indices("states", desc.periodic_states)
        par_start = sym("start", len(cyc))
        p_eff = ca.vertcat(*[z_free[self.free.index(n)] if n in self.free else par_p[i]
                             for i, n in enumerate(desc.param_names)]) if npar else par_p
        ptr_eff = ca.vertcat(p_eff, z_T) if self.free_period else p_eff
        period_expr = self._horizon(ptr_eff)
        means = (tr.x_end[nx:] - tr.x_start[nx:]) / period_expr
        parts = [("collocation", tr.defects), ("continuity", tr.continuity),
                 ("periodicity", tr.x_end[per] - tr.x_start[per]),
                 ("start", ca.vertcat(tr.x_start[cyc] - par_start, tr.x_start[nx:]))]
        if self.targets:
            parts.append(("targets", ca.vertcat(*[means[self.quad_outputs.index(t[5:])] - par_target[i]
                                                  for i, t in enumerate(self.targets)])))
        extra_par = []
        z = ca.vertcat(tr.w, z_free, z_T)
        # the phase and arclength rows are linear in z with dense rows: their Jacobian rows are known
        # (the row parameters themselves) and are appended, not differentiated (a dense row would make
        # the sparse Jacobian's colouring need one direction per unknown)
        linear = []
        if self.free_period:
            c_phase = sym("phase_row", tr.w.numel())
            b_phase = sym("phase_rhs")
            row = ca.vertcat(c_phase, ca.DM.zeros(z.numel() - tr.w.numel(), 1))
            linear.append(("phase", ca.dot(c_phase, tr.w) - b_phase, row))
            extra_par += [c_phase, b_phase]
        if self.arclength:
            tangent = sym("tangent", z.numel())
            z_prev = sym("z_prev", z.numel())
            step = sym("step")
            linear.append(("arclength", ca.dot(tangent, z - z_prev) - step, tangent))
            extra_par += [tangent, z_prev, step]
        groups, off = {}, 0
        for name, expr in parts + [(n, e) for n, e, _ in linear]:
            groups[name] = slice(off, off + expr.numel())
            off += expr.numel()
        g_sparse = ca.vertcat(*[e for _, e in parts])
        par = ca.vertcat(par_p, par_target, par_start, *extra_par)
        g_sparse, means = ca.substitute([g_sparse, means], [tr.p], [ptr_eff])
        g = ca.vertcat(g_sparse, *[e for _, e, _ in linear])
        return {"z": z, "par": par, "g": g, "g_sparse": g_sparse, "linear": linear, "means": means, "p_eff": p_eff,
                "ptr": ptr_eff, "period": period_expr, "groups": groups, "cyc": cyc, "per": per, "tr": tr}

    @property
    def nlp_solver(self) -> NlpSolver:
        """IPOPT on the same equations (built on first use): the solver of problems with an objective, and
        the fallback of square problems whose Newton iteration does not converge from the start."""
        if self._nlp_solver is None:
            opts = {} if self.system.expandable else {"hessian_approximation": "limited-memory"}
            if self.square:
                opts.update({"hessian_approximation": "limited-memory", "max_iter": 150})
            else:
                opts.update(OPTIMUM_OPTIONS)
            opts.update(self._ipopt_options)
            self._nlp_solver = NlpSolver(f"bvp_{self.system.name}", self._nlp, self.groups, opts)
        return self._nlp_solver

    # ------------------------------------------------------------------ layout
    def bounds(self, p=None) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of the unknowns from the description (states at every node, free parameters, period)."""
        desc = self.system.description
        lo = np.full(self.nz, -np.inf)
        hi = np.full(self.nz, np.inf)
        for i, v in enumerate(desc.states):
            lo[i:self.nw:self.nxa], hi[i:self.nw:self.nxa] = v.lower, v.upper
        for j, n in enumerate(self.free):
            v = desc.params[desc.index("params", n)]
            lo[self.nw + j], hi[self.nw + j] = v.lower, v.upper
        if self.free_period:
            lo[-1] = 1e-9
        return lo, hi

    def par_vector(self, p, targets=(), start=None, *, phase=None, arclength=None) -> np.ndarray:
        """The parameter vector of the equations.

        Parameters
        ----------
        p : array_like
            Every parameter (free ones: ignored, their values come from the unknowns).
        targets : sequence of float
            One value per target.
        start : array_like, optional
            Start values of the cyclic states (zeros by default).
        phase : (row, rhs), optional
            The phase condition (free period only); see :meth:`phase_condition`.
        arclength : (tangent, z_prev, step), optional
            The pseudo-arclength equation.
        """
        desc = self.system.description
        p = np.asarray(p, dtype=float).ravel()
        tv = np.asarray(targets, dtype=float).ravel()
        if p.size != len(desc.params):
            raise ValueError(f"p has {p.size} values; expected {len(desc.params)} ({list(desc.param_names)})")
        if tv.size != len(self.targets):
            raise ValueError(f"target values {tv.tolist()}; expected {len(self.targets)} for {list(self.targets)}")
        st = np.zeros(len(self._cyc)) if start is None else np.asarray(start, dtype=float).ravel()
        parts = [p, tv, st]
        if self.free_period:
            if phase is None:
                raise ValueError("a free-period problem needs a phase condition (see phase_condition)")
            parts += [np.asarray(phase[0], float).ravel(), [float(phase[1])]]
        if self.arclength:
            if arclength is None:
                raise ValueError("an arclength problem needs (tangent, z_prev, step)")
            parts += [np.asarray(arclength[0], float).ravel(), np.asarray(arclength[1], float).ravel(),
                      [float(arclength[2])]]
        return np.concatenate(parts)

    def phase_condition(self, w_ref: np.ndarray) -> tuple[np.ndarray, float]:
        """Integral phase condition ``int <x(s), x_ref'(s)> ds = int <x_ref, x_ref'> ds`` against a
        reference on this mesh (its node vector ``w_ref``); returns ``(row, rhs)`` for :meth:`par_vector`."""
        mesh, nxa, nx = self.mesh, self.nxa, self.nx
        Xr = np.asarray(w_ref, float).reshape(mesh.points, nxa).T[:nx]
        cf = coefficients(mesh.degree, mesh.scheme)
        d = mesh.degree
        weights = mesh.quadrature_weights()
        row = np.zeros((mesh.points, nxa))
        for k in range(mesh.intervals):
            base = k * (d + 1)
            Xk = Xr[:, base:base + d + 1]
            deriv = Xk @ cf.C[:, 1:] * mesh.intervals  # d x/ds at the collocation points
            for r in range(d):
                row[base + r + 1, :nx] += weights[k * d + r] * deriv[:, r]
        row = row.ravel()
        return row, float(row @ np.asarray(w_ref, float))

    def guess_vector(self, guess: NodeGuess) -> np.ndarray:
        """Unknowns from a guess: nodes interpolated onto this mesh, quadratures integrated, free values."""
        if guess.z is not None and guess.mesh == self.mesh and guess.z.size == self.nz:
            return np.asarray(guess.z, float).copy()
        s_new = self.mesh.nodes()
        if guess.mesh is not None:
            X = interpolate_nodes(guess.mesh, guess.X, s_new)
        else:
            X = _periodic_interp(np.asarray(guess.s, float), np.asarray(guess.X, float), s_new)
        desc = self.system.description
        W = np.zeros((self.nxa, s_new.size))
        W[:self.nx] = X
        if self.nq:
            W[self.nx:] = self._quadrature_guess(s_new, X, guess)
        zf = [guess.p[desc.index("params", n)] for n in self.free]
        zT = [guess.period] if self.free_period else []
        return np.concatenate([W.T.ravel(), zf, zT])

    def _quadrature_guess(self, s, X, guess: NodeGuess) -> np.ndarray:
        desc = self.system.description
        idx = [desc.index("outputs", n) for n in self.quad_outputs]
        T = guess.period
        out = self.system.mapped_flow(s.size)(s[None, :] * T, X, np.asarray(guess.p, float))
        ys = np.asarray(out[1], float)[idx]
        inc = 0.5 * (ys[:, 1:] + ys[:, :-1]) * np.diff(s) * T
        return np.concatenate([np.zeros((len(idx), 1)), np.cumsum(inc, axis=1)], axis=1)

    # ------------------------------------------------------------------ solving
    def prolonged_start(self, z0: np.ndarray, par: np.ndarray, source: "PeriodicBVP", solution: BvpSolution):
        """``(factorisation, residual)`` at ``z0`` of this problem's Jacobian with the ODE's Jacobians of a
        ``solution`` of ``source`` (the same problem on another mesh) interpolated onto this mesh's collocation
        points (see bvp_split): a Newton start that does not evaluate the ODE's Jacobian on this mesh. None when
        either problem has no compiled ODE apart or the solution no parameter vector."""
        if self.split is None or source.split is None or solution.par is None:
            return None
        values = prolongation(source.mesh, self.mesh) @ source.split.point_values(solution.z, solution.par)
        if values.size != self.split.assembled.sparsity_in(2).nnz():  # another layout of the parameters
            return None
        r, J = self.split.prolonged(z0, par, values)
        try:
            return self.newton.factorize(self.newton.matrix(J)), r
        except RuntimeError:  # singular
            return None

    def solve(self, z0: np.ndarray, par: np.ndarray, *, tol: float = 1e-10, max_iter: int | None = None,
              lam: tuple | None = None, fallback: bool = True, source: tuple | None = None) -> BvpSolution:
        """Solve from ``z0``: Newton for square problems (IPOPT when Newton does not converge and
        ``fallback``), IPOPT otherwise; never raises on failure (the solution says ``converged``). ``source``
        ``(problem, solution)``: ``z0`` comes from that solution on another mesh, and Newton starts from the
        :meth:`prolonged_start` (its steps taken while they contract tenfold, then fresh Jacobians)."""
        lo, hi = self.bounds()
        z0 = np.asarray(z0, float)
        iters, dt, status, lu, lam_out, g = 0, 0.0, "", None, None, None
        ok = False
        if self.square:
            # a warm step from this problem's last converged solution starts from its factorisation (checked
            # by its contraction); only then, so that a result depends on its start alone, not on history
            t0 = time.perf_counter()
            last = getattr(self, "_last", None)
            lu0 = last[1] if last is not None and np.array_equal(last[0], z0[:self.nw]) else None
            r0 = None
            if lu0 is None and source is not None:
                lu0, r0 = self.prolonged_start(z0, par, *source) or (None, None)
            t_start = time.perf_counter() - t0
            res = self.newton.solve(z0, par, tol=tol, max_iter=max_iter or 30, lower=lo, upper=hi, lu0=lu0, r0=r0)
            z, ok, status, iters, dt, lu = (res.z, res.converged, f"newton: {res.status}", res.iterations,
                                            res.solve_time_s + t_start, res.lu)
            g = res.r
            self._last = (z[:self.nw].copy(), lu) if ok and lu is not None else None
            method = "newton"
        if not ok and (fallback or not self.square):
            sol = self.nlp_solver.solve(x0=z0, p=par, lbx=lo, ubx=hi, lbg=0.0, ubg=0.0,
                                        lam_x0=None if lam is None else lam[0], lam_g0=None if lam is None else lam[1])
            if self.square and sol.success:
                # polish with Newton (IPOPT's tolerance is on the scaled problem)
                res = self.newton.solve(sol.x, par, tol=tol, max_iter=10, lower=lo, upper=hi)
                z, ok, lu = (res.z, res.converged, res.lu) if res.converged else (sol.x, sol.success, None)
                iters, dt = iters + sol.iterations + res.iterations, dt + sol.solve_time_s + res.solve_time_s
            else:
                z, ok = sol.x, sol.success
                iters, dt = iters + sol.iterations, dt + sol.solve_time_s
            status = f"{status}; ipopt: {sol.status}" if status else sol.status
            method = "newton+ipopt" if self.square else "ipopt"
            lam_out = (sol.lam_x, sol.lam_g)
            g = res.r if self.square and sol.success and res.converged else None
        if g is None:  # Newton's last residual is at z; otherwise evaluate it
            g = np.asarray(self.residual(z, par), float).ravel()
        residuals = {name: float(np.abs(g[sl]).max()) for name, sl in self.groups.items() if g[sl].size}
        means, p, period = self._means_buffered(z, par)
        W = z[:self.nw].reshape(self.mesh.points, self.nxa).T
        out = BvpSolution(z=z, converged=bool(ok and np.all(np.isfinite(z))), status=status, method=method,
                          iterations=iters, solve_time_s=dt, residuals=residuals, s=self.mesh.nodes(), X=W[:self.nx],
                          p=p, period=float(period[0]), means=dict(zip(self.quad_outputs, means.tolist())), lu=lu,
                          par=np.asarray(par, float))
        out.lam = lam_out
        return out


def _periodic_interp(s_old: np.ndarray, X: np.ndarray, s_new: np.ndarray) -> np.ndarray:
    """Linear interpolation of samples over one period (s in [0, 1]); the samples need not include 1."""
    order = np.argsort(s_old)
    s_old, X = s_old[order], X[:, order]
    if s_old[-1] < 1.0 - 1e-12 or s_old[0] > 1e-12:
        raise ValueError(f"guess samples cover s in [{s_old[0]:.3g}, {s_old[-1]:.3g}]; expected the whole period "
                         "[0, 1] (give samples at both ends)")
    return np.array([np.interp(s_new, s_old, X[i]) for i in range(X.shape[0])])

