"""Floquet stability of a periodic orbit: multipliers, branch-resolved exponents and modes.

``floquet(orbit)`` works on any :class:`~ornithopter_ocp.periodic.orbit.PeriodicOrbit`; given a vehicle trim
(:class:`~ornithopter_ocp.analysis.trim.TrimResult`) it adds the vehicle's mode labels (phugoid, short period)
and the cross-checks of :mod:`~ornithopter_ocp.analysis.modes`.

The fast default path: the monodromy by condensation of the collocation equations linearised at the
orbit's nodes (no integration), all nx multipliers, each mode's branch from the harmonic content of
its eigenfunction (:mod:`~ornithopter_ocp.periodic.harmonics`), and a cheap consistency check (Liouville's
formula ``det Phi = exp(int tr A dt)``; for an autonomous orbit also the trivial multiplier 1).
``verify=True`` adds the independent integrated monodromy (``method_agreement``: CVODES on the orbit and its
variational equations, :mod:`~ornithopter_ocp.periodic.variational`, built once per system) and the multipliers
on the orbit re-solved on a mesh with twice the intervals (``mesh_change``, the refined problem kept in the
system's engine).

Cyclic states (nothing depends on them) make the monodromy block triangular: their multipliers are
exactly 1 and the modes are those of the block of the periodic states.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import casadi as ca
import numpy as np

from ..core.parallel import map_threads
from ..core.record import Check, SolveRecord
from ..core.solver import SolverError
from .floquet_result import FloquetResult, Mode
from .harmonics import AMBIGUOUS_SHARE, resolve_branch
from .monodromy import interval_condensation, product_qr, propagate_nodes
from .orbit import PeriodicOrbit, refine_orbit
from .refine import ProblemCache
from .variational import VariationalMonodromy, variational_monodromy

__all__ = ["Mode", "FloquetResult", "FloquetError", "floquet", "generic_floquet", "jacobian_at_nodes",
           "kept_jacobian_function", "analyse_orbit", "sensitivity_check", "mesh_change_check", "with_modes", "jacobian_function", "match_nearest", "averaged_eigenvalues", "FLOQUET_TOL"]

#: tolerance of the Floquet checks (Liouville, trivial multiplier, method agreement, mesh change)
FLOQUET_TOL = 1e-6


class FloquetError(SolverError):
    """The Floquet analysis could not be trusted (a failed check, or an unverified orbit).

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> try:
    ...     modes = oo.floquet(model, trim, verify=True)
    ... except oo.FloquetError as error:
    ...     print(error.result.record.describe())           # the failed checks and by how much
    """


def jacobian_function(system) -> ca.Function:
    """``df/dx(t, x, p)`` of a system as a Function (build once, pass to :func:`analyse_orbit` as ``jac``).

    Parameters
    ----------
    system : PeriodicSystem
        The system.
    """
    sym = ca.SX.sym if system.expandable else ca.MX.sym
    t, x, p = sym("t"), sym("x", system.nx), sym("p", len(system.description.params))
    xdot, _ = system.evaluate(t, x, p)
    return ca.Function("flow_jac_x", [t, x, p], [ca.jacobian(xdot, x)], ["t", "x", "p"], ["A"])


def kept_jacobian_function(system) -> ca.Function:
    """:func:`jacobian_function` of a system, built once and kept in its engine (``ProblemCache.of(system)``).

    Parameters
    ----------
    system : PeriodicSystem
        The system.
    """
    extras = ProblemCache.of(system).extras
    if "jacobian_function" not in extras:
        extras["jacobian_function"] = jacobian_function(system)
    return extras["jacobian_function"]


def jacobian_at_nodes(system, t: np.ndarray, X: np.ndarray, p, idx: np.ndarray,
                      jac: ca.Function | None = None) -> np.ndarray:
    """``df/dx`` at the nodes ``idx`` of an orbit, shape (len(idx), nx, nx).

    Parameters
    ----------
    system : PeriodicSystem
        The system.
    t : ndarray
        Node times [s].
    X : ndarray (nx, nodes)
        States at the nodes.
    p : array_like
        Parameters.
    idx : ndarray of int
        The nodes at which to evaluate.
    jac : casadi.Function, optional
        ``df/dx(t, x, p)`` (built from the system when omitted).
    """
    jac = jac if jac is not None else jacobian_function(system)
    mapped = jac.map(idx.size) if system.expandable else jac.map(idx.size, "thread", map_threads())
    J = np.asarray(mapped(t[idx], X[:, idx], np.asarray(p, float)), float)
    nx = system.nx
    return J.reshape(nx, idx.size, nx).transpose(1, 0, 2)


def _liouville(A: np.ndarray, mesh, T: float, phi: np.ndarray, mults: np.ndarray) -> Check:
    """Liouville's formula ``det Phi = exp(int tr A dt)``: the error of det Phi, relative to the product of
    the multipliers outside the unit circle (so that strongly contracting directions, whose multipliers
    are tiny and irrelevant to stability, do not dominate it)."""
    tr = np.trace(A, axis1=1, axis2=2)
    exact = math.exp(float(mesh.quadrature_weights() @ tr) * T)
    big = np.abs(mults)[np.abs(mults) > 1.0]
    err = abs(float(np.linalg.det(phi)) - exact) / max(1.0, float(np.prod(big)))
    return Check(name="liouville", value=err, tolerance=FLOQUET_TOL,
                 description="|det Phi - exp(int tr A dt)| / prod(max(|mu|, 1)) (Liouville's formula)")


def _mode(mu, T, mesh, nodes, scale, names, label="") -> Mode:
    if abs(mu) < 1e-280:  # a superstable direction (the multiplier underflows): no frequency to resolve
        v = nodes[0] / scale
        shape = dict(zip(names, (v / v[np.argmax(np.abs(v))] * scale).tolist()))
        return Mode(label=label, multiplier=complex(mu), exponent=complex(-math.inf, 0.0), branch=0,
                    period_s=math.inf, damping_ratio=1.0, time_to_half_s=0.0, time_to_double_s=None, shape=shape,
                    branch_energy_share=1.0, branch_ambiguous=False, candidate_periods_s=(math.inf, math.inf))
    br = resolve_branch(mu, T, mesh, nodes, scale)
    lam = br.exponent
    osc = abs(lam.imag) > 1e-9
    v = nodes[0] / scale
    v = v / v[np.argmax(np.abs(v))] * 1.0
    shape = dict(zip(names, (v * scale).tolist()))
    return Mode(label=label, multiplier=complex(mu), exponent=lam, branch=br.branch,
                period_s=2 * math.pi / abs(lam.imag) if osc else math.inf,
                damping_ratio=-lam.real / abs(lam) if abs(lam) > 0 else float("nan"),
                time_to_half_s=math.log(2) / -lam.real if lam.real < 0 else None,
                time_to_double_s=math.log(2) / lam.real if lam.real > 0 else None, shape=shape,
                branch_energy_share=br.share, branch_ambiguous=br.share < AMBIGUOUS_SHARE,
                candidate_periods_s=br.candidate_periods_s)


def analyse_orbit(system, *, t, X, p, period: float, mesh, periodic_states, autonomous: bool,
                  jac: ca.Function | None = None, A_nodes: np.ndarray | None = None):
    """The condensation path: monodromy, multipliers, modes and the consistency checks.

    Parameters
    ----------
    system : PeriodicSystem
        The system of the orbit.
    t : ndarray
        Node times [s].
    X : ndarray (nx, nodes)
        The orbit at the nodes.
    p : array_like
        Parameters of the orbit.
    period : float
        [s].
    mesh : Mesh
        The orbit's collocation mesh.
    periodic_states : sequence of str
        The states that repeat over a period (the others are cyclic).
    autonomous : bool
        The orbit of an autonomous system (one trivial multiplier along the flow).
    jac : casadi.Function, optional
        ``df/dx`` (built from the system when omitted).
    A_nodes : ndarray (nodes - 1, nx, nx), optional
        ``df/dx`` already evaluated at every node but the last (then ``jac`` is not used).

    Returns
    -------
    (phi, multipliers, trivial, modes, checks, A_collocation)
    """
    desc = system.description
    idx = mesh.collocation_index()
    A = A_nodes[idx] if A_nodes is not None else jacobian_at_nodes(system, t, X, p, idx, jac)
    mats, Ys = interval_condensation(A, mesh.intervals, mesh.degree, mesh.scheme, period)
    phi = product_qr(mats)
    per = desc.indices("states", periodic_states)
    scale = desc.scales("states")[per]
    vals, vecs = np.linalg.eig(phi[np.ix_(per, per)])
    checks = [_liouville(A, mesh, period, phi, vals)]
    trivial = len(desc.state_names) - len(per)
    keep = list(range(vals.size))
    if autonomous:
        j = int(np.argmin(np.abs(vals - 1.0)))
        checks.append(Check(name="trivial_multiplier", value=float(abs(vals[j] - 1.0)), tolerance=FLOQUET_TOL,
                            description="|mu - 1| of the flow-direction multiplier of an autonomous orbit"))
        keep.remove(j)
        trivial += 1
    modes = []
    for j in keep:
        v = np.zeros(system.nx, complex)
        v[per] = vecs[:, j]
        nodes = propagate_nodes(mats, Ys, v)[:, per]
        modes.append(_mode(vals[j], period, mesh, nodes, scale, [desc.state_names[i] for i in per]))
    # one entry per complex pair (the one with Im lambda > 0) and every real mode; slowest first
    kept = [m for m in modes if not (m.exponent.imag < -1e-9 and abs(m.multiplier.imag) > 1e-12)]
    kept.sort(key=lambda m: abs(m.exponent))
    triv = np.ones(trivial, complex)
    if autonomous:
        triv[-1] = vals[int(np.argmin(np.abs(vals - 1.0)))]
    mults = np.concatenate([triv, vals[keep].astype(complex)])
    return phi, mults, trivial, tuple(kept), checks, A


def averaged_eigenvalues(system, mesh, A_nodes: np.ndarray) -> np.ndarray:
    """Eigenvalues of the cycle average of ``df/dx`` (the collocation quadrature) over the periodic states: the
    time-invariant model a cycle-averaged analysis would use, reported beside the Floquet exponents [1/s].

    Parameters
    ----------
    system : PeriodicSystem
        The system (its periodic states).
    mesh : Mesh
        The mesh of ``A_nodes``.
    A_nodes : ndarray (nodes - 1, nx, nx)
        ``df/dx`` at the mesh's nodes (those at its collocation points are used).
    """
    A = A_nodes[mesh.collocation_index()]
    d = system.description
    per = d.indices("states", d.periodic_states)
    return np.linalg.eigvals(np.tensordot(mesh.quadrature_weights(), A, axes=1)[np.ix_(per, per)])


def match_nearest(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Reorder b to match a (greedy nearest): the same multipliers computed two ways, side by side.

    Parameters
    ----------
    a : ndarray (n,) complex
        The reference order.
    b : ndarray (>= n,) complex
        The values to reorder.
    """
    b = list(b)
    out = []
    for v in a:
        j = int(np.argmin([abs(v - w) for w in b]))
        out.append(b.pop(j))
    return np.array(out)


def sensitivity_check(system, x0, p, period: float, phi: np.ndarray, mults: np.ndarray, trivial: int,
                      periodic_states, integrator: VariationalMonodromy | None = None
                      ) -> tuple[Check, float, np.ndarray]:
    """The integrated monodromy against the condensation: (check, multiplier agreement, Phi_CVODES).

    The monodromy is integrated by CVODES from the variational equations
    (:class:`~ornithopter_ocp.periodic.variational.VariationalMonodromy`, rtol = atol = 1e-12): an independent
    method (no collocation equation, the state integrated from ``x0``), built once per system.

    Parameters
    ----------
    system : PeriodicSystem
        The system.
    x0 : array_like
        Start state on the orbit.
    p : array_like
        Parameters.
    period : float
        [s].
    phi : ndarray (nx, nx)
        The condensation monodromy.
    mults : ndarray
        Its multipliers (trivial ones first).
    trivial : int
        Number of trivial multipliers.
    periodic_states : sequence of str
        The periodic states.
    integrator : VariationalMonodromy, optional
        The integrated monodromy (default: the system's own, kept in its engine).
    """
    integ = integrator if integrator is not None else variational_monodromy(ProblemCache.of(system))
    phi_s, _ = integ(x0, p, period)
    per = system.description.indices("states", periodic_states)
    nontrivial = mults[trivial:]
    mu_s = match_nearest(nontrivial, np.linalg.eigvals(phi_s[np.ix_(per, per)]))
    check = Check(name="method_agreement", value=float(np.abs(phi - phi_s).max()), tolerance=FLOQUET_TOL,
                  description=f"max |Phi_collocation - Phi_CVODES| ({integ.describe()})")
    return check, float(np.abs(nontrivial - mu_s).max()) if mu_s.size else 0.0, phi_s


def mesh_change_check(mults: np.ndarray, refined_mults: np.ndarray, trivial: int, mesh) -> Check:
    """Change of the non-trivial multipliers when the orbit is re-solved on a finer mesh.

    Parameters
    ----------
    mults : ndarray
        Multipliers on the orbit's mesh (trivial ones first).
    refined_mults : ndarray
        Multipliers on the refined mesh (same order of trivial ones).
    trivial : int
        Number of trivial multipliers.
    mesh : Mesh
        The orbit's mesh (named in the check's description).
    """
    a = mults[trivial:]
    b = match_nearest(a, refined_mults[trivial:])
    return Check(name="mesh_change", value=float(np.abs(a - b).max()) if a.size else 0.0, tolerance=FLOQUET_TOL,
                 description=f"max |mu(N) - mu(2N)|, the orbit re-solved on {mesh.refined()}")


def floquet(orbit, *, verify: bool = False) -> FloquetResult:
    """Floquet analysis of a :class:`~ornithopter_ocp.periodic.orbit.PeriodicOrbit`: all multipliers, the
    branch-resolved modes and the consistency checks (``oo.floquet`` also takes a vehicle trim).

    Parameters
    ----------
    orbit : PeriodicOrbit
        A verified orbit with its system attached.
    verify : bool
        Also the integrated (CVODES) monodromy and the refined-mesh multipliers.
    """
    if not isinstance(orbit, PeriodicOrbit):
        raise TypeError(f"floquet got a {type(orbit).__name__}; expected a PeriodicOrbit (oo.periodic_orbit) or a "
                        "TrimResult (oo.trim)")
    if not getattr(orbit, "success", False):
        raise ValueError("the orbit was not verified (success=False); expected a converged orbit that passed its "
                         "periodicity check")
    if orbit.system is None:
        raise ValueError("the orbit has no system attached (loaded from JSON?); pass the orbit returned by "
                         "periodic_orbit or attach its system")
    t0 = time.perf_counter()
    jac = kept_jacobian_function(orbit.system)
    phi, mults, trivial, modes, checks, _ = analyse_orbit(
        orbit.system, t=orbit.t, X=orbit.X, p=orbit.p, period=orbit.period_s, mesh=orbit.mesh,
        periodic_states=orbit.periodic_states, autonomous=orbit.autonomous, jac=jac)
    timings = {"collocation": time.perf_counter() - t0}
    diagnostics: dict = {}
    phi_s = None
    if verify:
        t0 = time.perf_counter()
        check, diagnostics["multiplier_agreement"], phi_s = sensitivity_check(
            orbit.system, orbit.x0, orbit.p, orbit.period_s, phi, mults, trivial, orbit.periodic_states)
        checks.append(check)
        timings["sensitivity"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        fine = refine_orbit(orbit)
        _, mults_f, *_ = analyse_orbit(fine.system, t=fine.t, X=fine.X, p=fine.p, period=fine.period_s,
                                       mesh=fine.mesh, periodic_states=fine.periodic_states,
                                       autonomous=fine.autonomous, jac=kept_jacobian_function(fine.system))
        checks.append(mesh_change_check(mults, mults_f, trivial, orbit.mesh))
        timings["refinement"] = time.perf_counter() - t0
    record = SolveRecord(converged=True, status="condensation", method="collocation condensation",
                         checks=tuple(checks), diagnostics=diagnostics, solve_time_s=sum(timings.values()))
    return FloquetResult(orbit=orbit, multipliers=mults, trivial=trivial, monodromy=phi, modes=modes, record=record,
                         monodromy_sensitivity=phi_s, timings=timings)


def with_modes(result: FloquetResult, modes, **changes) -> FloquetResult:
    """A copy with other modes (and other fields).

    Parameters
    ----------
    result : FloquetResult
        The result to copy.
    modes : sequence of Mode
        The new modes.
    """
    return replace(result, modes=tuple(modes), **changes)


#: the name of :func:`floquet` before the vehicle's dispatcher moved to :mod:`ornithopter_ocp.analysis.modes`
generic_floquet = floquet
