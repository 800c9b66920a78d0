"""The monodromy by CVODES integration of the variational equations: the independent check of the collocation
monodromy; knows no ornithopter.

Over one period, in normalised time ``s = t / T``, CVODES (Adams, functional iteration, rtol = atol = 1e-12 by
default) integrates the orbit and its variational equations together::

    x' = T f(sT, x, p),    Phi' = T A(sT, x, p) Phi,    x(0) = x0,  Phi(0) = I,

with ``f`` and ``A = df/dx`` from one Function ``jac(t, x, p) -> (xdot, A)``: for a compiled model its compiled
Jacobian (one library call per right-hand side, no derivative of it is ever evaluated), else the system's own
``df/dx``. It shares nothing with the collocation monodromy but the orbit's start state: the state is integrated
from ``x0`` (not read off the collocation polynomial), the steps are chosen by CVODES' error control on x and
Phi alike, and no collocation equation is used. Compared with CVODES forward sensitivities of an SX copy of the
flow (the earlier check), measured on the reference vehicle's paper trim against those sensitivities at rtol
1e-13: the multipliers agree to 1.3e-11 (the sensitivities at rtol 1e-12: 4.5e-11), in 0.15 s against 4-5 s.

The integrator is built once per system and tolerances (:func:`variational_monodromy`, kept in the system's
:class:`~ornithopter_ocp.periodic.refine.ProblemCache` ``extras``) and re-run for every orbit and parameter.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..core.interrupts import interruptible, native_output_held
from .refine import ProblemCache

__all__ = ["VariationalMonodromy", "variational_monodromy", "flow_and_jacobian", "VARIATIONAL_TOL"]

#: CVODES tolerances (relative and absolute) of the variational monodromy
VARIATIONAL_TOL = 1e-12


def flow_and_jacobian(system) -> ca.Function:
    """``jac(t, x, p) -> (xdot, A)`` of a :class:`~ornithopter_ocp.core.system.PeriodicSystem`, ``A = df/dx``.

    Parameters
    ----------
    system : PeriodicSystem
        The system (an SX flow is differentiated symbolically, a compiled one through its library's Jacobian).

    Returns
    -------
    casadi.Function

    Examples
    --------
    >>> import casadi as ca
    >>> from ornithopter_ocp.periodic.ode_system import engine_of
    >>> from ornithopter_ocp.periodic.variational import flow_and_jacobian
    >>> t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    >>> ode = ca.Function("osc", [t, x, p], [ca.vertcat(x[1], -p[0] * x[0])])
    >>> jac = flow_and_jacobian(engine_of(ode, period=1.0).system)
    >>> jac(0.0, [1.0, 0.0], [4.0])[1]
    DM(
    [[0, 1], 
     [-4, 0]])
    """
    sym = ca.SX.sym if system.expandable else ca.MX.sym
    t, x, p = sym("t"), sym("x", system.nx), sym("p", len(system.description.params))
    xdot, _ = system.evaluate(t, x, p)
    return ca.Function("flow_and_jacobian", [t, x, p], [xdot, ca.densify(ca.jacobian(xdot, x))], ["t", "x", "p"],
                       ["xdot", "A"])


class VariationalMonodromy:
    """CVODES over one period of an orbit and its variational equations (see the module docstring).

    Parameters
    ----------
    jac : casadi.Function
        ``jac(t, x, p) -> (xdot, A, ...)``: the flow and its Jacobian with respect to the states (further outputs
        ignored).
    rtol, atol : float
        CVODES tolerances.

    Examples
    --------
    >>> import math
    >>> import casadi as ca
    >>> import numpy as np
    >>> from ornithopter_ocp.periodic.variational import VariationalMonodromy
    >>> t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 0)
    >>> A = ca.vertcat(ca.horzcat(-0.5, 1.0), ca.horzcat(-1.0, -0.5))
    >>> jac = ca.Function("lin", [t, x, p], [ca.mtimes(A, x), A])
    >>> phi, _ = VariationalMonodromy(jac)([0.0, 0.0], [], math.pi)
    >>> np.round(np.linalg.eigvals(phi), 6)                  # exp((-0.5 +- i) pi)
    array([-0.20788+0.j, -0.20788-0.j])
    """

    def __init__(self, jac: ca.Function, *, rtol: float = VARIATIONAL_TOL, atol: float = VARIATIONAL_TOL):
        nx, npar = jac.size1_in(1), jac.size1_in(2)
        t, x, p = ca.MX.sym("t"), ca.MX.sym("x", nx), ca.MX.sym("p", npar)
        out = jac(t, x, p)
        # CVODES asks for the Jacobian of its right-hand side when it is built; with functional iteration it never
        # evaluates it, so the right-hand side is wrapped without derivatives of its own (finite differences
        # stand in, unused): a compiled Jacobian needs no second derivatives
        rhs = ca.Function("variational_rhs", [t, x, p], [out[0], out[1]],
                          {"enable_fd": True, "enable_forward": False, "enable_reverse": False,
                           "enable_jacobian": False})
        s, xs, P = ca.MX.sym("s"), ca.MX.sym("x", nx), ca.MX.sym("Phi", nx, nx)
        pp = ca.MX.sym("p", npar + 1)  # parameters and the period
        T = pp[npar]
        xdot, A = rhs(s * T, xs, pp[:npar])
        dae = {"x": ca.vertcat(xs, ca.vec(P)), "t": s, "p": pp, "ode": T * ca.vertcat(xdot, ca.vec(ca.mtimes(A, P)))}
        opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 2_000_000, "linear_multistep_method": "adams",
                "nonlinear_solver_iteration": "functional"}
        self.integrator = ca.integrator("variational_monodromy", "cvodes", dae, 0.0, [1.0], opts)
        self.nx, self.rtol, self.atol = nx, rtol, atol

    def __call__(self, x0, p, period: float) -> tuple[np.ndarray, np.ndarray]:
        """``Phi = dx(T)/dx(0)`` and ``x(T)`` from ``x0``.

        Parameters
        ----------
        x0 : array_like
            Start state on the orbit.
        p : array_like
            Parameters.
        period : float
            [s].

        Returns
        -------
        (Phi, x_end) : ndarray (nx, nx), ndarray (nx,)
        """
        nx = self.nx
        z0 = np.concatenate([np.asarray(x0, float).ravel(), np.eye(nx).ravel(order="F")])
        pa = np.concatenate([np.asarray(p, float).ravel(), [float(period)]])
        with interruptible() as guard, native_output_held(guard):  # a Ctrl-C: no CVODES dump, just the interrupt
            zf = np.asarray(self.integrator(x0=z0, p=pa)["xf"], float).ravel()
        return zf[nx:].reshape(nx, nx, order="F"), zf[:nx]

    def describe(self) -> str:
        """How the monodromy is integrated, for result files."""
        return (f"CVODES (Adams, functional iteration, rtol {self.rtol:g}, atol {self.atol:g}) of x and the variational "
                "equations Phi' = A Phi over one period from x0")


def variational_monodromy(engine: ProblemCache, jac: ca.Function | None = None, *, key=None,
                          rtol: float = VARIATIONAL_TOL, atol: float = VARIATIONAL_TOL) -> VariationalMonodromy:
    """The variational monodromy of an engine's system, built on first use and kept in ``engine.extras``.

    Parameters
    ----------
    engine : ProblemCache
        The system's engine (:func:`~ornithopter_ocp.periodic.ode_system.engine_of`, ``ProblemCache.of``).
    jac : casadi.Function, optional
        ``jac(t, x, p) -> (xdot, A, ...)`` (default: :func:`flow_and_jacobian` of the system).
    key : hashable, optional
        What distinguishes ``jac`` from the default among the kept integrators (required with ``jac``).
    rtol, atol : float
        CVODES tolerances.

    Examples
    --------
    >>> import math
    >>> import casadi as ca
    >>> from ornithopter_ocp.periodic.ode_system import engine_of
    >>> from ornithopter_ocp.periodic.variational import variational_monodromy
    >>> t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    >>> ode = ca.Function("osc", [t, x, p], [ca.vertcat(x[1], -p[0] * x[0] - 0.1 * x[1] + ca.cos(2 * t))])
    >>> engine = engine_of(ode, period=math.pi)
    >>> variational_monodromy(engine) is variational_monodromy(engine)   # built once
    True
    """
    if jac is not None and key is None:
        raise ValueError("a jac of one's own needs a key naming it (it is kept beside the default)")
    k = ("variational_monodromy", key, float(rtol), float(atol))
    if k not in engine.extras:
        engine.extras[k] = VariationalMonodromy(jac if jac is not None else flow_and_jacobian(engine.system),
                                                rtol=rtol, atol=atol)
    return engine.extras[k]
