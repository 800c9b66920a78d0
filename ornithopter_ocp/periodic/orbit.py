"""Periodic orbits of any CasADi ODE: :func:`periodic_orbit` and its result :class:`PeriodicOrbit`.

``periodic_orbit(ode, x_guess, period=T)`` finds the T-periodic response of a forced system;
``periodic_orbit(ode, x_guess, period_guess=T0)`` the limit cycle (or unstable periodic orbit) of an
autonomous one, its period solved with an integral phase condition. From a state guess the ODE is
first integrated forward (the transient) and one period of the flight (forced) or the closest return
near ``period_guess`` (autonomous) becomes the starting orbit; samples ``(t, X)`` are used as given.
The orbit is solved by collocation and Newton's method, verified by CVODES re-integration, and the
mesh is refined until the periodicity residual is at most ``tol`` (1e-8 by default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import casadi as ca
import numpy as np

from ..core.interrupts import interruptible
from ..core.record import SolveRecord
from ..core.result import Result
from ..core.solver import SolverError
from ..core.system import PeriodicSystem
from .bvp import NodeGuess
from .collocation import Mesh
from .ode_system import ENGINE_CACHE_SIZE, clear_engines, engine_of, system_from_ode  # noqa: F401 (re-exported)
from .refine import PERIODICITY_TOL, ProblemCache, solve_verified

__all__ = ["PeriodicOrbit", "OrbitError", "periodic_orbit", "refine_orbit", "DEFAULT_ORBIT_MESH", "system_from_ode"]

#: the starting mesh of :func:`periodic_orbit` (refined automatically until verified)
DEFAULT_ORBIT_MESH = Mesh(40, 6)
#: CVODES tolerance (rtol = atol) of the flight from a state guess: it only makes Newton's starting orbit (the
#: orbit is then solved and verified at ``tol``), and it is most of a repeated call's time (half the steps of 1e-8)
TRANSIENT_TOL = 1e-6


class OrbitError(SolverError):
    """No verified periodic orbit was found (solver status, residuals, the failed result, advice).

    Examples
    --------
    >>> import math
    >>> import casadi as ca
    >>> import ornithopter_ocp as oo
    >>> t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    >>> ode = ca.Function("vdp", [t, x, p], [ca.vertcat(x[1], 0.2 * (1 - x[0] ** 2) * x[1] - x[0]
    ...                                                 + p[0] * ca.cos(1.15 * t))], ["t", "x", "p"], ["xdot"])
    >>> try:
    ...     orbit = oo.periodic_orbit(ode, [1.0, 0.0], period=2 * math.pi / 1.15, p=[0.6], max_refinements=0)
    ... except oo.OrbitError as error:
    ...     print(error)                                    # the status, the worst residuals and advice
    """


@dataclass(frozen=True, kw_only=True)
class PeriodicOrbit(Result):
    """A periodic orbit and how it was verified.

    Attributes
    ----------
    x0 : ndarray (nx,)
        State at t = 0.
    period_s : float
        Period T [s].
    p : ndarray
        Every parameter at the orbit.
    t, X : ndarray
        Collocation node times [s] and the states there (nx x nodes).
    mesh : Mesh
    autonomous : bool
        The period was solved for (phase condition).
    state_names, param_names : tuple of str
    periodic_states : tuple of str
        The states that repeat (all but the cyclic ones).
    means : dict
        Cycle means of the outputs that entered the problem (name -> value).
    record : SolveRecord
        Solver status and the checks (``periodicity`` always; ``mesh_change`` when refined).
    system : PeriodicSystem or None
        The system it belongs to (not saved; needed by :func:`~ornithopter_ocp.analysis.modes.floquet`).

    Examples
    --------
    >>> import math
    >>> import casadi as ca
    >>> import ornithopter_ocp as oo
    >>> t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    >>> ode = ca.Function("vdp", [t, x, p], [ca.vertcat(x[1], 0.2 * (1 - x[0] ** 2) * x[1] - x[0]
    ...                                                 + p[0] * ca.cos(1.15 * t))], ["t", "x", "p"], ["xdot"])
    >>> orbit = oo.periodic_orbit(ode, [1.0, 0.0], period=2 * math.pi / 1.15, p=[0.6], param_names=["F"])
    >>> orbit.success, round(orbit.period_s, 4)
    (True, 5.4636)
    >>> orbit.X.shape[0]                                    # the states at the collocation nodes
    2
    >>> back = oo.PeriodicOrbit.from_json(orbit.to_json(), orbit.system)
    """

    x0: np.ndarray
    period_s: float
    p: np.ndarray
    t: np.ndarray
    X: np.ndarray
    mesh: Mesh
    autonomous: bool
    state_names: tuple
    param_names: tuple
    periodic_states: tuple
    means: Mapping[str, float]
    record: SolveRecord
    system: Any = field(default=None, compare=False, repr=False)

    @property
    def periodicity_residual(self) -> float:
        """max |x(T) - x(0)| [SI] of the periodic states after CVODES re-integration (NaN if not run)."""
        c = self.record.check("periodicity")
        return c.value if c is not None else float("nan")

    def json_fields(self) -> dict:
        """Public JSON."""
        return {"x0": self.x0, "period_s": self.period_s, "p": self.p,
                "state_names": list(self.state_names), "param_names": list(self.param_names),
                "periodic_states": list(self.periodic_states), "autonomous": self.autonomous,
                "mesh": self.mesh.to_json(), "means": dict(self.means),
                "periodicity_residual": self.periodicity_residual, "record": self.record.to_json(),
                "orbit": {"t_s": self.t, "X": self.X}}

    @classmethod
    def from_json_fields(cls, d: Mapping[str, Any], system: PeriodicSystem | None = None) -> "PeriodicOrbit":
        """The orbit of :meth:`to_json` (read through :meth:`from_json`, which checks the type and schema).

        Parameters
        ----------
        d : dict
            An orbit's JSON (``x0``, ``period_s``, ``p``, the nodes under ``orbit``, ``mesh``, ``record``, ...).
        system : PeriodicSystem, optional
            Attached so that the orbit can be analysed further (Floquet, refinement).
        """
        return cls(x0=np.asarray(d["x0"], float), period_s=float(d["period_s"]), p=np.asarray(d["p"], float),
                   t=np.asarray(d["orbit"]["t_s"], float), X=np.asarray(d["orbit"]["X"], float),
                   mesh=Mesh.from_json(d["mesh"]), autonomous=bool(d["autonomous"]),
                   state_names=tuple(d["state_names"]), param_names=tuple(d["param_names"]),
                   periodic_states=tuple(d["periodic_states"]), means=dict(d.get("means", {})),
                   record=SolveRecord.from_json(d["record"]), system=system)


def _vector(name: str, value, n: int | None = None) -> np.ndarray:
    v = np.asarray(value, dtype=float).ravel()
    if n is not None and v.size != n:
        raise ValueError(f"{name} has {v.size} entries; expected {n}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} = {v.tolist()}; expected finite numbers")
    return v


def _transient_integrator(system: PeriodicSystem, grid: np.ndarray) -> ca.Function:
    sym = ca.SX.sym if system.expandable else ca.MX.sym
    t, x, pp = sym("t"), sym("x", system.nx), sym("p", len(system.description.params))
    xdot, _ = system.evaluate(t, x, pp)
    # a NaN or Inf in the right-hand side stops the flight at once (CVODES would otherwise retry ever smaller
    # steps, for minutes, each with a warning); Adams with functional iteration, as the verification
    # (Reintegrator): no Jacobian evaluations (BDF's Newton iteration took 30 of the compiled vehicle ODE's
    # Jacobians per period: 5.4 -> 2.6 ms per period at best)
    return ca.integrator("transient", "cvodes", {"x": x, "t": t, "p": pp, "ode": xdot}, 0.0, grid[1:].tolist(),
                         {"abstol": TRANSIENT_TOL, "reltol": TRANSIENT_TOL, "max_num_steps": 10_000_000,
                          "linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional",
                          "regularity_check": True, "show_eval_warnings": False})


def _trajectory(system: PeriodicSystem, x0, p, t_end: float, n_out: int, cache=None, t_from: float = 0.0):
    """CVODES flight of the system from x0 over [0, t_end]: (t, X) at 0 and at n_out - 1 samples from ``t_from``
    to t_end (the transient before ``t_from`` unsampled); the integrator is kept in ``cache`` (a
    :class:`ProblemCache`'s ``extras``) when given."""
    grid = np.linspace(float(t_from), t_end, n_out) if t_from > 0 else np.linspace(0.0, t_end, n_out)
    if t_from > 0:
        grid = np.concatenate([[0.0], grid])
    key = ("transient", float(t_from), float(t_end), int(n_out))
    integ = None if cache is None else cache.extras.get(key)
    if integ is None:
        integ = _transient_integrator(system, grid)
        if cache is not None:
            cache.extras[key] = integ
    with interruptible() as guard:
        try:
            X = np.asarray(integ(x0=x0, p=p)["xf"], float)
        except RuntimeError as exc:
            guard.check()  # an interrupt inside CVODES is an interrupt, not a failed flight
            reason = str(exc).strip().splitlines()[-1][:200]
            raise OrbitError("periodic_orbit", "the flight from x_guess failed", 0, {}, None,
                             f"CVODES could not integrate the ODE from x_guess over {t_end:g} s ({reason}): the ODE "
                             "may return NaN or Inf there or blow up in finite time; check it at x_guess, or give "
                             "samples (t, X) of one period") from None
    if not np.all(np.isfinite(X)):
        raise OrbitError("periodic_orbit", "the flight from x_guess is not finite", 0, {}, None,
                         "The ODE's solution from x_guess leaves the finite numbers; check the ODE and x_guess")
    return grid, np.hstack([np.asarray(x0, float)[:, None], X])


def _close_return(t: np.ndarray, X: np.ndarray, period_guess: float) -> tuple[int, int]:
    """The segment of a trajectory that best returns to its start after about ``period_guess``:
    Poincare crossings of the mean of the most varying state, scored by the scaled return distance."""
    i = int(np.argmax(X.std(axis=1)))
    level = X[i].mean()
    up = np.nonzero((X[i, :-1] < level) & (X[i, 1:] >= level))[0]
    scale = np.maximum(X.std(axis=1), 1e-12)
    best, pair = math.inf, None
    for a in range(up.size):
        for b in range(a + 1, up.size):
            dt = t[up[b]] - t[up[a]]
            if dt > 1.5 * period_guess:
                break
            if dt < 0.6 * period_guess:
                continue
            dist = float(np.max(np.abs(X[:, up[b]] - X[:, up[a]]) / scale)) + 0.1 * abs(dt / period_guess - 1.0)
            if dist < best:
                best, pair = dist, (int(up[a]), int(up[b]))
    if pair is None:
        raise OrbitError("periodic_orbit", "no close return", 0, {}, None,
                         f"The flight from x_guess never returned near its start within 0.6-1.5 x period_guess "
                         f"= {period_guess:g}; give samples (t, X) of one period or another period_guess")
    return pair


def _guess_from_state(system, x0, p, period: float | None, period_guess: float | None, transient: float,
                      samples: int, cache=None) -> NodeGuess:
    if period is not None:
        t_end = (transient + 1.0) * period
        t, X = _trajectory(system, x0, p, t_end, int(samples) + 1, cache, t_from=transient * period)
        keep = t >= transient * period - 1e-12
        s = (t[keep] - t[keep][0]) / period
        return NodeGuess(s=np.clip(s, 0.0, 1.0), X=X[:, keep], p=p, period=period)
    window = max(transient, 10.0) + 10.0
    n = int(samples * (window - transient)) + 1
    t, X = _trajectory(system, x0, p, window * period_guess, n, cache, t_from=transient * period_guess)
    keep = t >= transient * period_guess
    a, b = _close_return(t[keep], X[:, keep], period_guess)
    tk, Xk = t[keep][a:b + 1], X[:, keep][:, a:b + 1]
    T = float(tk[-1] - tk[0])
    return NodeGuess(s=(tk - tk[0]) / T, X=Xk, p=p, period=T)


def periodic_orbit(ode: ca.Function, x_guess, *, period: float | None = None, period_guess: float | None = None,
                   p=(), mesh: Mesh = DEFAULT_ORBIT_MESH, tol: float = PERIODICITY_TOL, transient: float = 20.0,
                   samples_per_period: int = 200, max_refinements: int = 4, raise_on_failure: bool = True,
                   state_names=None, param_names=None) -> PeriodicOrbit:
    """Periodic orbit of ``ode(t, x, p) -> xdot``, verified by re-integration.

    Parameters
    ----------
    ode : casadi.Function
        ``(t, x, p) -> xdot`` or ``(t, x) -> xdot``.
    x_guess : array_like or (t, X)
        A state (integrated forward first: ``transient`` periods, then one period, or the closest return
        near ``period_guess``) or samples of one period: times [s] from 0 to T and states (nx x n or n x nx).
    period : float, optional
        The period of a forced system [s] (prescribed).
    period_guess : float, optional
        A guess of an autonomous system's period [s] (solved for, with a phase condition).
    p : array_like
        Parameters of the ODE.
    mesh : Mesh
        Starting collocation mesh (refined until verified).
    tol : float
        Largest acceptable periodicity residual under CVODES re-integration.
    transient : float
        Periods integrated before the guess is taken (state guesses only).
    samples_per_period : int
        Resolution of the integrated guess.
    max_refinements : int
        Mesh doublings at most.
    raise_on_failure : bool
        Raise :class:`OrbitError` (default) or return the failed result.
    state_names, param_names : sequence of str, optional
        Names for the result.

    Returns
    -------
    PeriodicOrbit

    Raises
    ------
    OrbitError
        If no orbit is found or it fails its check (with ``raise_on_failure``).

    Examples
    --------
    >>> import math
    >>> import casadi as ca
    >>> import ornithopter_ocp as oo
    >>> t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    >>> ode = ca.Function("vdp", [t, x, p], [ca.vertcat(x[1], 0.2 * (1 - x[0] ** 2) * x[1] - x[0]
    ...                                                 + p[0] * ca.cos(1.15 * t))], ["t", "x", "p"], ["xdot"])
    >>> orbit = oo.periodic_orbit(ode, [1.0, 0.0], period=2 * math.pi / 1.15, p=[0.6], param_names=["F"])
    >>> orbit.success                                       # verified by re-integration
    True
    >>> multipliers = oo.floquet(orbit).multipliers
    """
    if (period is None) == (period_guess is None):
        raise ValueError("give exactly one of period (a forced system) or period_guess (an autonomous one); "
                         f"got period={period!r}, period_guess={period_guess!r}")
    for name, v in (("period", period), ("period_guess", period_guess)):
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r}; expected a finite time > 0 [s]")
    cache = engine_of(ode, period=period, state_names=state_names, param_names=param_names)
    system = cache.system
    pv = _vector("p", p, len(system.description.params))
    if isinstance(x_guess, tuple) and len(x_guess) == 2:
        guess = _guess_from_samples(system, x_guess, pv, period)
    else:
        x0 = _vector("x_guess", x_guess, system.nx)
        guess = _guess_from_state(system, x0, pv, period, period_guess, float(transient), int(samples_per_period),
                                  cache)
    res = solve_verified(cache, guess, mesh=mesh, p=pv, tol=tol, coarse=Mesh(max(4, mesh.intervals // 4), mesh.degree,
                                                                           mesh.scheme),
                         max_refinements=max_refinements)
    orbit = orbit_from(res, system, period is None)
    if not orbit.success and raise_on_failure:
        raise OrbitError(f"periodic orbit of {ode.name()!r}", res.record.describe(), res.record.iterations,
                         dict(res.record.residuals), orbit,
                         "Try another guess (x_guess, period_guess), a longer transient or a finer mesh")
    return orbit


def _guess_from_samples(system, samples, p, period) -> NodeGuess:
    t, X = (np.asarray(v, dtype=float) for v in samples)
    t = t.ravel()
    if X.ndim != 2 or system.nx not in X.shape:
        raise ValueError(f"x_guess samples X of shape {X.shape}; expected ({system.nx}, {t.size}) or "
                         f"({t.size}, {system.nx})")
    if X.shape[0] != system.nx or (X.shape[1] != t.size and X.shape[0] == t.size):
        X = X.T
    if X.shape[1] != t.size or t.size < 3 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(X)):
        raise ValueError(f"x_guess samples: {t.size} strictly increasing times and finite states of matching "
                         "length expected")
    T = float(t[-1] - t[0]) if period is None else float(period)
    return NodeGuess(s=(t - t[0]) / T, X=X, p=p, period=T)


def orbit_from(res, system, autonomous: bool) -> PeriodicOrbit:
    """The :class:`PeriodicOrbit` of a verified solve.

    Parameters
    ----------
    res : RefinedSolution
        The outcome of ``solve_verified`` (its last solution, mesh and record).
    system : PeriodicSystem
        The system solved.
    autonomous : bool
        Whether the period was free (a phase condition).
    """
    sol, desc = res.solution, system.description
    return PeriodicOrbit(x0=sol.X[:, 0].copy(), period_s=sol.period, p=sol.p, t=sol.s * sol.period, X=sol.X,
                         mesh=res.mesh, autonomous=autonomous, state_names=desc.state_names,
                         param_names=desc.param_names, periodic_states=desc.periodic_states, means=sol.means,
                         record=res.record, system=system)


def refine_orbit(orbit: PeriodicOrbit, factor: int = 2) -> PeriodicOrbit:
    """The same orbit re-solved (warm) on a mesh with ``factor`` times the intervals, verified again.

    Parameters
    ----------
    orbit : PeriodicOrbit
        A verified orbit with its system attached.
    factor : int
        Multiple of the number of intervals.
    """
    system = orbit.system
    if system is None:
        raise ValueError("the orbit has no system attached; expected the result of periodic_orbit")
    desc = system.description
    start = orbit.x0[desc.indices("states", desc.cyclic)]
    guess = NodeGuess(s=orbit.t / orbit.period_s, X=orbit.X, p=orbit.p, period=orbit.period_s, mesh=orbit.mesh)
    res = solve_verified(ProblemCache.of(system), guess, mesh=orbit.mesh.refined(factor), p=orbit.p, start=start,
                         max_refinements=0)
    return orbit_from(res, system, orbit.autonomous)
