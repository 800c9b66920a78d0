"""Solve a periodic boundary-value problem until it is verified: mesh continuation from a crude guess,
Newton (or IPOPT) on the requested mesh, CVODES re-integration, and mesh refinement until the
periodicity residual is within tolerance.

:class:`ProblemCache` keeps the built problems (and their integrators) of one system, so that warm
starts and continuation steps reuse them. Nothing here knows about ornithopters.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np

from ..core.record import Check, SolveRecord
from ..core.system import PeriodicSystem
from .bvp import BvpSolution, NodeGuess, PeriodicBVP
from .collocation import Mesh
from .reintegrate import Reintegrator

__all__ = ["ProblemCache", "RefinedSolution", "solve_verified", "solve_once", "PERIODICITY_TOL"]

#: default tolerance of the periodicity residual under independent re-integration
PERIODICITY_TOL = 1e-8
#: residual tolerance of the coarse solve of mesh continuation: it only starts the requested mesh's solve, whose
#: first residual is the coarse mesh's discretisation error (6e-3 for the vehicle's periodic ODE on 10 -> 40
#: intervals), so converging it further is wasted (1e-10 -> 1e-6: 2-3 fewer coarse Newton steps, the same orbit
#: to 1e-13)
COARSE_TOL = 1e-6


#: the engine of each system alive (by the system's id; an engine nobody keeps is dropped)
_ENGINES: "weakref.WeakValueDictionary[int, ProblemCache]" = weakref.WeakValueDictionary()


class ProblemCache:
    """Built problems and integrators of one :class:`PeriodicSystem`, keyed by their definition."""

    def __init__(self, system: PeriodicSystem):
        self.system = system
        _ENGINES[id(system)] = self
        self._problems: dict = {}
        self._integrators: dict = {}
        self.extras: dict = {}  #: other Functions built for the system (transient integrators, monodromies)
        self._billed: set = set()  # problems whose build time a solve has reported

    @classmethod
    def of(cls, system: PeriodicSystem) -> "ProblemCache":
        """The engine already kept for ``system`` (by :func:`~ornithopter_ocp.periodic.ode_system.engine_of` or a
        model), else a new one: what a later computation on an orbit of the system reuses.

        Parameters
        ----------
        system : PeriodicSystem
            The system (the same object, not an equal one).
        """
        engine = _ENGINES.get(id(system))
        return engine if engine is not None and engine.system is system else cls(system)

    def build_time(self, problem: PeriodicBVP) -> float:
        """The problem's build time [s] the first time a solve asks, 0 after (it was built once, then reused)."""
        if id(problem) in self._billed:
            return 0.0
        self._billed.add(id(problem))
        return problem.build_time_s

    def problem(self, mesh: Mesh, *, free=(), targets=(), objective=None, arclength=False,
                ipopt_options=None) -> PeriodicBVP:
        """The problem of this definition (built on first use)."""
        key = (mesh, tuple(free), tuple(targets), objective, bool(arclength),
               tuple(sorted((ipopt_options or {}).items())))
        if key not in self._problems:
            self._problems[key] = PeriodicBVP(self.system, mesh, free=free, targets=targets, objective=objective,
                                              arclength=arclength, ipopt_options=ipopt_options)
        return self._problems[key]

    def reintegrator(self, outputs=()) -> Reintegrator:
        """The CVODES check integrating these outputs' means."""
        key = tuple(outputs)
        if key not in self._integrators:
            self._integrators[key] = Reintegrator(self.system, key)
        return self._integrators[key]


@dataclass
class RefinedSolution:
    """The last solve, the problem it was solved on, and its record with the checks."""

    solution: BvpSolution
    problem: PeriodicBVP
    record: SolveRecord
    x_end: np.ndarray | None = None  #: the re-integrated end state
    meshes: list = field(default_factory=list)  #: every mesh tried, in order

    @property
    def mesh(self) -> Mesh:
        """The mesh of the final solution."""
        return self.problem.mesh


def _phase(problem: PeriodicBVP, z_ref: np.ndarray):
    return problem.phase_condition(z_ref[:problem.nw]) if problem.free_period else None


def solve_once(problem: PeriodicBVP, guess: NodeGuess, p, targets, start, tol: float,
               fallback: bool = True, source: tuple | None = None) -> BvpSolution:
    """One solve of ``problem`` from ``guess`` (no verification, no refinement).

    Parameters
    ----------
    problem : PeriodicBVP
        The built problem (its mesh, free quantities, targets).
    guess : NodeGuess
        The start (interpolated onto the problem's mesh unless its decision vector matches).
    p : array_like
        Every parameter (the free ones: starting values).
    targets : sequence of float
        One value per target of the problem (SI).
    start : array_like or None
        Start values of the cyclic states.
    tol : float
        Residual tolerance of Newton's method.
    fallback : bool
        Let a square problem fall back to IPOPT when Newton's method does not converge.
    source : (PeriodicBVP, BvpSolution), optional
        The solve on another mesh that ``guess`` comes from: Newton starts from its ODE Jacobians, interpolated
        (:meth:`PeriodicBVP.prolonged_start`).
    """
    z0 = problem.guess_vector(guess)
    par = problem.par_vector(p, targets, start, phase=_phase(problem, z0))
    return problem.solve(z0, par, tol=tol, fallback=fallback, source=source)


def _as_guess(sol: BvpSolution, mesh: Mesh) -> NodeGuess:
    return NodeGuess(s=sol.s, X=sol.X, p=sol.p, period=sol.period, mesh=mesh, z=sol.z)


def _check_periodicity(cache: ProblemCache, problem: PeriodicBVP, sol: BvpSolution, tvals, tol: float):
    desc = cache.system.description
    integ = cache.reintegrator(problem.quad_outputs)
    x_end, means = integ(sol.X[:, 0], sol.p, sol.period)
    per = desc.indices("states", desc.periodic_states)
    resid = float(np.max(np.abs(x_end[per] - sol.X[per, 0]))) if per else 0.0
    checks = [Check(name="periodicity", value=resid, tolerance=tol,
                    description=f"max |x(T) - x(0)| of the periodic states (SI units), {integ.describe()}")]
    for t, target in zip(problem.targets, tvals):
        err = abs(means[t[5:]] - target)
        checks.append(Check(name=f"target {t}", value=err, tolerance=max(100 * tol, 1e-7),
                            description=f"|re-integrated {t} - target| ({integ.describe()})"))
    return checks, x_end


def solve_verified(cache: ProblemCache, guess: NodeGuess, *, mesh: Mesh, p, free=(), targets=None, start=None,
                   objective=None, tol: float = PERIODICITY_TOL, newton_tol: float = 1e-10, coarse: Mesh | None = None,
                   max_refinements: int = 3, verify: bool = True, ipopt_options=None,
                   fallback: bool = True) -> RefinedSolution:
    """Solve, verify by re-integration, refine the mesh until the periodicity residual is at most ``tol``.

    Parameters
    ----------
    cache : ProblemCache
    guess : NodeGuess
        A crude guess (``mesh`` None: solved first on ``coarse``) or an earlier solution.
    mesh : Mesh
        The requested mesh; refined (intervals doubled) while the check fails.
    p : array_like
        Every parameter (the free ones: starting values).
    free : sequence of str
    targets : dict, optional
        ``"mean_<output>" -> value``.
    start : array_like, optional
        Start values of the cyclic states.
    objective : str, optional
        For problems with more free parameters than targets.
    tol : float
        Periodicity tolerance.
    newton_tol : float
        Residual tolerance of the solves (the coarse solve: the looser of this and :data:`COARSE_TOL`).
    coarse : Mesh, optional
        The mesh of the first solve from a crude guess (mesh continuation); none when omitted.
    max_refinements : int
        Refinements at most.
    verify : bool
        Run the re-integration (False: the record has no checks).
    fallback : bool
        Let square problems fall back to IPOPT when Newton's method does not converge from the guess.
    """
    targets = dict(targets or {})
    tnames, tvals = tuple(targets), list(targets.values())
    kw = dict(free=free, targets=tnames, objective=objective, ipopt_options=ipopt_options)
    sols, meshes = [], []
    iters, t_solve, t_build = 0, 0.0, 0.0
    current, source = guess, None
    if coarse is not None and guess.mesh is None and coarse != mesh:
        prob = cache.problem(coarse, **kw)
        t_build += cache.build_time(prob)
        sol = solve_once(prob, current, p, tvals, start, max(newton_tol, COARSE_TOL), fallback)
        iters, t_solve = iters + sol.iterations, t_solve + sol.solve_time_s
        meshes.append(coarse)
        if sol.converged:
            current, source = _as_guess(sol, coarse), (prob, sol)
    m = mesh
    while True:
        prob = cache.problem(m, **kw)
        t_build += cache.build_time(prob)
        sol = solve_once(prob, current, p, tvals, start, newton_tol, fallback, source)
        iters, t_solve = iters + sol.iterations, t_solve + sol.solve_time_s
        meshes.append(m)
        sols.append(sol)
        checks, x_end = ([], None)
        if sol.converged and verify:
            checks, x_end = _check_periodicity(cache, prob, sol, tvals, tol)
        passed = all(c.passed for c in checks)
        if not sol.converged or passed or not verify or len(sols) > max_refinements:
            break
        current, source = _as_guess(sol, m), (prob, sol)
        m = m.refined()
    diagnostics = {"intervals": float(meshes[-1].intervals), "refinements": float(len(sols) - 1)}
    if len(sols) > 1 and sols[-1].converged and sols[-2].converged:
        # the change from the rejected coarser mesh: an upper bound of that mesh's error, reported only
        diagnostics["mesh_change"] = _solution_change(sols[-2], sols[-1], cache.system)
    record = SolveRecord(converged=sol.converged, status=sol.status, method=sol.method, iterations=iters,
                         solve_time_s=t_solve, build_time_s=t_build, residuals=sol.residuals, checks=tuple(checks),
                         message="", diagnostics=diagnostics)
    return RefinedSolution(solution=sol, problem=prob, record=record, x_end=x_end, meshes=meshes)


def _solution_change(a: BvpSolution, b: BvpSolution, system: PeriodicSystem) -> float:
    scale = system.description.scales("states")
    dx = float(np.max(np.abs(a.X[:, 0] - b.X[:, 0]) / scale))
    dp = float(np.max(np.abs(a.p - b.p) / np.maximum(1.0, np.abs(b.p)))) if a.p.size else 0.0
    dT = abs(a.period - b.period) / b.period
    return max(dx, dp, dT)
