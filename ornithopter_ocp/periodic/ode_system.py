"""The engine of a plain CasADi ODE: :func:`system_from_ode` wraps ``ode(t, x, p) -> xdot`` as a
:class:`~ornithopter_ocp.core.system.PeriodicSystem` (refusing one without derivatives), and :func:`engine_of`
keeps its built problems, solvers and integrators by the ODE's content, so that a scan pays the build once."""

from __future__ import annotations

import functools

import casadi as ca

from ..core.model import ModelDescription, PeriodSpec, Variable
from ..core.system import PeriodicSystem
from .refine import ProblemCache

__all__ = ["ENGINE_CACHE_SIZE", "engine_of", "clear_engines", "system_from_ode"]


#: how many ODE engines (system, built problems, integrators) are kept, least recently used dropped
ENGINE_CACHE_SIZE = 8


def _fresh_engine(ode: ca.Function, period: float | None, state_names, param_names) -> ProblemCache:
    spec = PeriodSpec.fixed(period) if period is not None else PeriodSpec.free()
    return ProblemCache(system_from_ode(ode, period=spec, state_names=state_names, param_names=param_names))


@functools.lru_cache(maxsize=ENGINE_CACHE_SIZE)
def _engine(serialized: str, period: float | None, state_names, param_names) -> ProblemCache:
    return _fresh_engine(ca.Function.deserialize(serialized), period, state_names, param_names)


def clear_engines() -> None:
    """Drop every kept ODE engine (the next :func:`engine_of` of each ODE builds it afresh)."""
    _engine.cache_clear()


def engine_of(ode: ca.Function, *, period: float | None = None, state_names=None, param_names=None) -> ProblemCache:
    """The built engine of an ODE: its :class:`PeriodicSystem` with the collocation problems, Newton and IPOPT
    solvers and CVODES integrators built for it so far, kept (the last :data:`ENGINE_CACHE_SIZE`) by the ODE's
    content (its serialisation), the forced period and the names, so that a scan over parameters or guesses
    builds them once.

    Parameters
    ----------
    ode : casadi.Function
        ``ode(t, x, p) -> xdot`` (or ``ode(t, x)``).
    period : float, optional
        The forced period [s]; None for an autonomous system (free period).
    state_names, param_names : sequence of str, optional
        Names of the states and parameters.
    """
    if not isinstance(ode, ca.Function):
        raise TypeError(f"ode is a {type(ode).__name__}; expected a casadi.Function (t, x, p) -> xdot")
    period = None if period is None else float(period)
    names = (None if state_names is None else tuple(state_names), None if param_names is None else tuple(param_names))
    try:
        return _engine(ode.serialize(), period, *names)
    except RuntimeError as exc:  # a Function that does not (de)serialise (a callback): built afresh, not kept
        if "serialize" not in str(exc):
            raise
    return _fresh_engine(ode, period, *names)


def system_from_ode(ode: ca.Function, *, period: PeriodSpec, state_names=None, param_names=None) -> PeriodicSystem:
    """Wrap ``ode(t, x, p) -> xdot`` (or ``ode(t, x)``) as a :class:`PeriodicSystem`.

    States and parameters are named from ``state_names``/``param_names`` or ``x0, x1, ...``.

    Parameters
    ----------
    ode : casadi.Function
        ``ode(t, x, p) -> xdot`` or ``ode(t, x) -> xdot``.
    period : PeriodSpec
        Where the period comes from.
    state_names, param_names : sequence of str, optional
        Names of the states and parameters.
    """
    if not isinstance(ode, ca.Function):
        raise TypeError(f"ode is a {type(ode).__name__}; expected a casadi.Function (t, x, p) -> xdot")
    if ode.n_in() not in (2, 3) or ode.n_out() < 1:
        raise ValueError(f"ode {ode.name()!r} has {ode.n_in()} inputs and {ode.n_out()} outputs; expected "
                         "ode(t, x, p) -> xdot (or ode(t, x))")
    nx = ode.size1_in(1)
    npar = ode.size1_in(2) if ode.n_in() == 3 else 0
    if ode.size1_in(0) != 1 or ode.size2_in(1) != 1 or ode.size1_out(0) != nx:
        raise ValueError(f"ode {ode.name()!r}: t must be a scalar, x a column and xdot as long as x "
                         f"(got t {ode.size_in(0)}, x {ode.size_in(1)}, xdot {ode.size_out(0)})")
    sx = ode.is_a("SXFunction")
    sym = ca.SX.sym if sx else ca.MX.sym
    t, x, p = sym("t"), sym("x", nx), sym("p", npar)
    # an MX ode is inlined: the flow calls what it calls (a compiled library) directly, one call level less in
    # every right-hand side of the integrators (the verification of the vehicle's periodic ODE: 13.4 -> 12.8 ms
    # at best, the same end state to the last bit); an SX ode is inlined by every SX expression anyway
    xdot = ode.call([t, x, p] if ode.n_in() == 3 else [t, x], not sx, False)[0]
    _check_derivatives(ode, t, x, p, xdot)
    flow = ca.Function("flow", [t, x, p], [xdot, ca.SX(0, 1) if sx else ca.MX(0, 1)],
                       ["t", "x", "p"], ["xdot", "y"])
    snames = tuple(state_names) if state_names is not None else tuple(f"x{i}" for i in range(nx))
    pnames = tuple(param_names) if param_names is not None else tuple(f"p{i}" for i in range(npar))
    if len(snames) != nx or len(pnames) != npar:
        raise ValueError(f"{len(snames)} state names for {nx} states, {len(pnames)} parameter names for {npar}")
    desc = ModelDescription(states=tuple(Variable(name=n, unit="-", description=f"state {n}") for n in snames),
                            params=tuple(Variable(name=n, unit="-", description=f"parameter {n}") for n in pnames),
                            period=period)
    return PeriodicSystem(flow=flow, description=desc, name=ode.name(), expandable=sx)


def _check_derivatives(ode: ca.Function, t, x, p, xdot) -> None:
    """Refuse, before any solve, a flow whose Jacobian CasADi cannot form (an external or callback without
    derivatives), saying which computation needs it and how to supply it."""
    try:
        ca.Function("jacobian_check", [t, x, p], [ca.jacobian(xdot, ca.vertcat(x, p))])
    except RuntimeError as exc:
        if "erivative" not in str(exc) and "jac" not in str(exc):
            raise
        raise ValueError(
            f"ode {ode.name()!r} has no derivatives: the transient (CVODES), the collocation Newton solve and the "
            "monodromy of Floquet analysis all need d(xdot)/dx and d(xdot)/dp; build the ode from CasADi "
            "expressions (SX or MX), or give the external/callback its Jacobian (a 'jac_<name>' function in the "
            "library for casadi.external, has_jacobian/get_jacobian for a casadi.Callback), or allow finite "
            "differences with the option {'enable_fd': True} when it is created") from None
