"""The pieces of a vehicle trim's Floquet analysis that use the vehicle's compiled Jacobian: ``df/dx`` along the
orbit, the integrated monodromy of the ``method_agreement`` check, and the branch cross-check by continuation
from zero flapping amplitude.

The variational equations are collocated on the trim's mesh with every interval split in
:data:`VARIATIONAL_REFINEMENT` (same degree and scheme), along the trim's own collocation polynomial, with
``df/dx`` from the vehicle's compiled Jacobian (:meth:`~ornithopter_ocp.vehicle.dynamics.Model.compiled_jacobian`,
shared with the planner and the stabilisation). Measured against CVODES sensitivities at rtol 1e-13 on
six trims of two vehicles: on the trim's own 48 x 6 mesh the multipliers are off by 2e-10 to 1.2e-8;
with the intervals halved by 1.6e-11 to 4.0e-10, for twice the Jacobian evaluations (a few ms).

The check (``verify``): the monodromy integrated by CVODES on the orbit and its variational equations
(:class:`~ornithopter_ocp.periodic.variational.VariationalMonodromy`) with the same compiled Jacobian, built once
per model. On the paper trim its multipliers agree with CVODES sensitivities at rtol 1e-13 to 1.3e-11.

The branch cross-check follows the exponents from zero amplitude in :data:`CONTINUATION_STEPS` steps, doubled
while one step moves an exponent's imaginary part by more than :data:`BRANCH_STEP_LIMIT` of the branch spacing
``2 pi / T`` (the nearest branch is the right one while that is below 1/2; measured on the paper trim: 0.05 in a
single step, 0.03 in 4).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import replace

import casadi as ca
import numpy as np

from ..core.buffered import BufferedMap
from ..core.parallel import map_threads
from ..periodic.collocation import interpolate_nodes
from ..periodic.floquet import FloquetError, match_nearest
from ..periodic.monodromy import monodromy_collocation
from ..periodic.variational import VariationalMonodromy, variational_monodromy
from .trim import TrimProblem, problem_cache

__all__ = ["VARIATIONAL_REFINEMENT", "CONTINUATION_STEPS", "BRANCH_STEP_LIMIT", "variational_jacobians",
           "compiled_monodromy", "branch_from", "exponent_continuation", "cross_check_branches"]

#: the variational equations' mesh: the trim's with every interval split in this many
VARIATIONAL_REFINEMENT = 2

#: homotopy steps of the branch cross-check to begin with (doubled while a step is too long)
CONTINUATION_STEPS = 4

#: the largest change of Im(lambda) T / (2 pi) accepted over one homotopy step
BRANCH_STEP_LIMIT = 0.1


def variational_jacobians(model, trim, refinement: int = VARIATIONAL_REFINEMENT):
    """``df/dx`` along a trim orbit at the collocation points of its mesh refined ``refinement`` times.

    Parameters
    ----------
    model : Model
        The vehicle model (its compiled Jacobian ``flow_jac_xu``, mapped on threads).
    trim : TrimResult
        The orbit (its collocation polynomial gives the states between its nodes).
    refinement : int
        Intervals of the variational mesh per interval of the trim's (1: the trim's own collocation points).

    Returns
    -------
    (mesh, A_nodes) : (Mesh, ndarray (nodes - 1, nx, nx))
        The variational mesh and ``df/dx`` at its collocation points (zero at the interval starts, which
        the condensation does not use).
    """
    mkey = ("variational_mesh", trim.mesh, int(refinement))
    if mkey not in model.cache:  # the refined mesh's nodes, built once per trim mesh
        fine = trim.mesh.refined(refinement)
        model.cache[mkey] = (fine, fine.nodes(), fine.collocation_index())
    mesh, s, idx = model.cache[mkey]
    X = interpolate_nodes(trim.mesh, trim.X, s[idx])
    npar = len(model.description.params)
    key = ("flow_jac_xu_buffered", idx.size)
    if key not in model.cache:  # built once per model and size; evaluated into its own arrays
        model.cache[key] = BufferedMap(model.compiled_jacobian().function, idx.size, ["A"], map_threads())
    A = model.cache[key](s[idx] * trim.period_s, X.T, trim.orbit.p[npar:], trim.orbit.p[:npar])["A"]
    nx = model.nx
    out = np.zeros((s.size - 1, nx, nx))
    out[idx] = A.reshape(idx.size, nx, nx).transpose(0, 2, 1)  # column-major per point
    return mesh, out


def compiled_monodromy(model) -> VariationalMonodromy:
    """The integrated monodromy of the model's periodic system on its compiled Jacobian (``flow_jac_xu``): the
    ``method_agreement`` check, built once per model (kept in its trim engine).

    Parameters
    ----------
    model : Model
        The vehicle model.

    Returns
    -------
    VariationalMonodromy
    """
    d = model.description
    npar, nu = len(d.params), len(d.controls)
    engine = problem_cache(model, True)
    key = ("flow_jac_xu", model.compiled_jacobian().flags)
    if ("flow_jac_x", key) not in engine.extras:  # flow_jac_xu on the periodic system's (t, x, [p, u]) inputs
        fn = model.compiled_jacobian().function
        t, x, th = ca.MX.sym("t"), ca.MX.sym("x", model.nx), ca.MX.sym("p", npar + nu)
        xdot, A, _ = fn(t, x, th[npar:], th[:npar])
        engine.extras[("flow_jac_x", key)] = ca.Function("flow_jac_x", [t, x, th], [xdot, A])
    return variational_monodromy(engine, engine.extras[("flow_jac_x", key)], key=key)


def branch_from(mu: complex, T: float, target: complex) -> int:
    """The branch k of ``(ln mu + 2 pi i k) / T`` nearest the exponent ``target``.

    Parameters
    ----------
    mu : complex
        Multiplier.
    T : float
        Period [s].
    target : complex
        Exponent to be nearest [1/s].
    """
    base = cmath.log(complex(mu)) / T
    return int(round((target.imag - base.imag) * T / (2 * math.pi)))


def _orbits_at(model, trim, scales, orbits: dict) -> None:
    """Solve the homotopy's orbits at the scales not in ``orbits`` (keyed by the rounded scale), from the top down,
    each warm from the nearest solved scale above."""
    prob = TrimProblem(model, free=(), targets=(), mesh=trim.mesh)  # built once per model and mesh
    d = model.description
    ia, ib = d.index("params", "amplitude"), d.index("params", "twist_amplitude")
    altitude = float(model.altitude_of(trim.x0))
    for sc in sorted(scales, reverse=True):
        if round(sc, 12) in orbits:
            continue
        guess = orbits[min(k for k in orbits if k > sc)]
        p = trim.p.copy()
        p[ia] *= sc
        p[ib] *= sc
        # an intermediate orbit of the homotopy: converged (Newton's residual), not re-verified, no fresh start
        r = prob.solve((), p=p, tail_pitch=trim.tail_pitch, altitude=altitude, guess=guess, raise_on_failure=False,
                       check=False, cold_starts=False)
        if not r.success:
            raise FloquetError("exponent continuation", r.record.describe(), r.record.iterations,
                               dict(r.record.residuals), r,
                               f"No periodic orbit at amplitude scale {sc:g}; the branch cross-check is unavailable "
                               "(the harmonic branch stands alone)")
        orbits[round(sc, 12)] = r


def _follow(model, T: float, path_orbits) -> tuple[list[np.ndarray], list[int]]:
    """The exponents along the orbits from s = 0 up (each on the branch nearest the one before)."""
    d = model.description
    per = d.indices("states", d.periodic_states)
    path, prev, branches = [], None, None
    for r in path_orbits:
        mesh, A = variational_jacobians(model, r, refinement=1)  # df/dx at the orbit's own collocation points
        phi = monodromy_collocation(A[mesh.collocation_index()], mesh.intervals, mesh.degree, mesh.scheme, T)
        mu = np.linalg.eigvals(phi[np.ix_(per, per)])
        if prev is None:
            a0 = A[mesh.collocation_index()[0]]  # time-invariant: every point has the same Jacobian
            lam = np.linalg.eigvals(a0[np.ix_(per, per)])
            mu = match_nearest(np.exp(lam * T), mu)
            prev = np.array([(cmath.log(m) + 2j * math.pi * branch_from(m, T, l_)) / T for m, l_ in zip(mu, lam)])
            branches = [0] * len(mu)
        else:
            mu = match_nearest(np.exp(prev * T), mu)
            branches = [branch_from(m, T, l_) for m, l_ in zip(mu, prev)]
            prev = np.array([(cmath.log(m) + 2j * math.pi * k) / T for m, k in zip(mu, branches)])
        path.append(prev.copy())
    return path, branches


def exponent_continuation(model, trim, *, steps: int = CONTINUATION_STEPS, step_limit: float = BRANCH_STEP_LIMIT,
                          max_steps: int = 64) -> dict:
    """Continue the reduced multipliers from zero flapping and twist amplitude to the trim's.

    The homotopy scales amplitude and twist amplitude by s in [0, 1] at the trim's tail pitch and other
    parameters, solving the periodic orbit (no targets: the climb rate is free) at each step, warm-started
    from the trim down (s = 1 is the trim; the intermediate orbits are converged by Newton's method and not
    re-verified by re-integration: only their multipliers' logarithms are followed; the problem is built once
    per model and mesh). At s = 0 the system is time-invariant and the exponents are the eigenvalues of its
    Jacobian (branch 0 by definition); each later exponent takes the branch nearest its previous value. The steps
    are doubled (the orbits solved so far kept) while one moves an exponent by more than ``step_limit`` of the
    branch spacing.

    Parameters
    ----------
    model : Model
        The vehicle model.
    trim : TrimResult
        A verified trim.
    steps : int
        Homotopy steps from s = 0 to 1 to begin with.
    step_limit : float
        The largest accepted change of ``Im(lambda) T / (2 pi)`` over one step.
    max_steps : int
        No more doublings beyond this many steps (the last path is returned, its largest step reported).

    Returns
    -------
    dict
        ``scale``, ``exponents`` (per step, [re, im] of each exponent), ``final_exponents``, ``branches``,
        ``steps`` (the steps taken) and ``max_step_branch_fraction`` (the largest step's change of
        ``Im(lambda) T / (2 pi)``).

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.analysis.mode_checks import exponent_continuation
    >>> model = oo.build_model(oo.load_vehicle())
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> exponent_continuation(model, trim)["branches"]       # every exponent on the principal branch
    [0, 0, 0, 0]
    """
    T = trim.period_s
    orbits = {1.0: trim}
    n = max(1, int(steps))
    while True:
        scales = np.linspace(0.0, 1.0, n + 1)
        _orbits_at(model, trim, scales, orbits)
        path, branches = _follow(model, T, [orbits[round(sc, 12)] for sc in scales])
        jump = float(np.abs(np.diff(np.array(path).imag, axis=0)).max()) * T / (2 * math.pi) if n > 0 else 0.0
        if jump <= step_limit or 2 * n > max_steps:
            break
        n *= 2
    return {"scale": scales.tolist(), "exponents": [[[v.real, v.imag] for v in row] for row in path],
            "final_exponents": [[v.real, v.imag] for v in path[-1]], "branches": branches, "steps": n,
            "max_step_branch_fraction": jump}


def cross_check_branches(model, trim, modes, steps: int = CONTINUATION_STEPS):
    """Branches by continuation from zero flapping beside the harmonic ones; disagreement is flagged.

    Parameters
    ----------
    model : Model
        The vehicle model.
    trim : TrimResult
        The trim.
    modes : sequence of Mode
        Its modes (harmonic branches).
    steps : int
        Homotopy steps to begin with (:func:`exponent_continuation`).

    Returns
    -------
    (modes, continuation) : (list of Mode, dict)
        The modes with ``continuation_branch`` (and ``branch_ambiguous`` when the two disagree), and the
        continuation (``{"error": ...}`` when it failed).
    """
    try:
        cont = exponent_continuation(model, trim, steps=steps)
    except FloquetError as exc:
        return modes, {"error": str(exc)}
    T = trim.period_s
    lam_c = [complex(a, b) for a, b in cont["final_exponents"]]
    out = []
    for m in modes:
        # the continued exponent of this multiplier (its conjugate partner for Im < 0)
        j = int(np.argmin([min(abs(np.exp(l_ * T) - m.multiplier), abs(np.exp(l_.conjugate() * T) - m.multiplier))
                           for l_ in lam_c]))
        target = lam_c[j] if abs(np.exp(lam_c[j] * T) - m.multiplier) <= abs(
            np.exp(lam_c[j].conjugate() * T) - m.multiplier) else lam_c[j].conjugate()
        k = branch_from(m.multiplier, T, target)
        out.append(replace(m, continuation_branch=k, branch_ambiguous=m.branch_ambiguous or k != m.branch))
    return out, cont
