"""Exact design sensitivities of a level trim (of the collocation solution, its mean power and its
Floquet multipliers), their finite-difference check, and the fresh verification of a design.

The trim is the square collocation boundary-value problem ``g(z, par) = 0`` of
:class:`~ornithopter_ocp.periodic.bvp.PeriodicBVP` (node states, the free tail pitch and frequency in ``z``; every
system parameter in ``par``). By the implicit-function theorem its derivative with respect to a design
parameter theta (an entry, or entries, of the system parameters) is

    dz/dtheta = -J_z^{-1} J_theta,

with the sparse Jacobians of CasADi (the compiled ``flow`` supplies first derivatives). The cycle-mean
power is the collocation quadrature of the ``power`` output (as :func:`~ornithopter_ocp.analysis.trim.orbit_means`),
differentiated the same way.

The monodromy is the condensation of the linearised collocation equations
(:func:`~ornithopter_ocp.periodic.monodromy.interval_condensation`): on interval k, ``M_k Y_k = b`` with
``M_k = base - h T blockdiag(A_r)`` and ``Phi_k = D_0 I + D_r Y_k``. Its derivative along a design
direction follows exactly from ``dY_k = M_k^{-1} d(h T blockdiag(A_r)) Y_k``, where ``dA_r`` is the total
derivative of ``df/dx`` at the collocation point (through the node states, the parameters, the period and
the point's time), by a directional derivative of the SX twin of the flow. The product rule gives
``dPhi``, and a simple multiplier mu with right and left eigenvectors w, v has
``dmu = (v^H dPhi w) / (v^H w)``, so ``d|mu| = Re(conj(mu) dmu) / |mu|``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg
import scipy.sparse.linalg

from ..analysis.trim import problem_cache
from ..periodic.collocation import coefficients
from ..periodic.monodromy import condensation_blocks
# the level trim case, and the checks of a design's gradients and of a fresh trim at it (public here too)
from .design_checks import LEVEL_FREE, LEVEL_TARGETS, abs_mults, gradient_check, verify_design  # noqa: F401

__all__ = ["TrimSensitivity", "trim_sensitivity", "bvp_of", "monodromy_derivative", "multiplier_derivatives",
           "gradient_check", "verify_design", "LEVEL_FREE", "LEVEL_TARGETS"]



@dataclass(frozen=True)
class TrimSensitivity:
    """A trim's quantities and their exact derivatives with respect to the design parameters.

    Attributes
    ----------
    names : tuple of str
        The design parameters (system parameter names, SI), one column each.
    power : float
        Cycle-mean input power [W].
    dpower : ndarray (n,)
        d power / d theta [W per SI unit].
    dfree : dict
        Free quantity name -> ndarray (n,): derivatives of the trim's free values (tail pitch [rad],
        frequency [Hz]) per SI unit of each design parameter.
    dz : ndarray (nz, n)
        Derivative of the collocation decision vector.
    multipliers : ndarray (m,) complex
        Multipliers of the periodic states' block (the non-trivial ones), largest |mu| first.
    abs_multipliers, dabs_multipliers : ndarray (m,), ndarray (m, n)
        |mu| and d|mu| / d theta.
    monodromy : ndarray (nx, nx)
        The condensation monodromy (matches :func:`ornithopter_ocp.periodic.floquet.analyse_orbit`).

    Examples
    --------
    >>> from ornithopter_ocp.design.optimize import _load, _reference, design_variables
    >>> from ornithopter_ocp.design.model import build_design_model, design_keys, design_p
    >>> import ornithopter_ocp as oo
    >>> data, vehicle, scenario, _ = _load(None, None)
    >>> keys = design_keys(["body.mass_centre_x_m"])
    >>> model = build_design_model(vehicle, keys)
    >>> ref, _ = _reference(model, design_p(model, vehicle, keys), 8.0, scenario.trim)
    >>> sens = oo.trim_sensitivity(ref, {v.key.key: v.columns for v in design_variables(model, vehicle, keys)})
    >>> sens.names, sens.dpower.shape                       # d(power)/d(key) [W per SI unit]
    """

    names: tuple
    power: float
    dpower: np.ndarray
    dfree: dict
    dz: np.ndarray
    multipliers: np.ndarray
    abs_multipliers: np.ndarray
    dabs_multipliers: np.ndarray
    monodromy: np.ndarray

    def __repr__(self) -> str:
        """One line: the power, its largest derivative and the largest |multiplier| (the arrays stay in the fields)."""
        i = int(np.argmax(np.abs(self.dpower))) if len(self.names) else None
        big = f", largest d(power)/d({self.names[i]}) {float(self.dpower[i]):.4g}" if i is not None else ""
        mu = f", largest |mu| {float(np.max(self.abs_multipliers)):.4f}" if np.size(self.abs_multipliers) else ""
        return f"<TrimSensitivity: power {self.power:.4g} W over {len(self.names)} keys{big}{mu}>"


def bvp_of(trim):
    """The :class:`~ornithopter_ocp.periodic.bvp.PeriodicBVP` a (square) trim was solved on, from its model's
    problem cache.

    Parameters
    ----------
    trim : TrimResult
        A square trim with its model attached.
    """
    cache = problem_cache(trim.model, True)
    return cache.problem(trim.mesh, free=tuple(trim.free), targets=tuple(trim.targets), objective=None,
                         ipopt_options=None)


def _functions(bvp) -> dict:
    """The named CasADi Functions of the sensitivities of one problem (built once, kept on the problem)."""
    fns = getattr(bvp, "_design_sens_functions", None)
    if fns is not None:
        return fns
    system, mesh = bvp.system, bvp.mesh
    desc = system.description
    nx, nxa, npar = bvp.nx, bvp.nxa, len(desc.params)
    z, par = ca.MX.sym("z", bvp.nz), ca.MX.sym("par", bvp.npar)
    g = bvp.residual(z, par)
    jac = ca.Function("trim_residual_jacobians", [z, par], [ca.jacobian(g, z), ca.jacobian(g, par)],
                      ["z", "par"], ["jac_g_z", "jac_g_par"])
    # mean power by the collocation quadrature (as orbit_means)
    W = ca.reshape(z[:bvp.nw], nxa, mesh.points)
    idx = mesh.collocation_index()
    free = list(bvp.free)
    p_eff = ca.vertcat(*[z[bvp.nw + free.index(n)] if n in free else par[i] for i, n in enumerate(desc.param_names)])
    per = desc.period
    v = p_eff[desc.index("params", per.parameter)]
    T = 1.0 / v if per.inverse else v
    s = mesh.nodes()[idx]
    y = system.flow.map(idx.size)(ca.DM(s).T * T, W[:nx, list(idx)], p_eff)[1]
    power = ca.mtimes(y[desc.index("outputs", "power"), :], ca.DM(mesh.quadrature_weights()))
    pw = ca.Function("trim_mean_power", [z, par], [power, ca.jacobian(power, z), ca.jacobian(power, par)],
                     ["z", "par"], ["mean_power", "jac_z", "jac_par"])
    # df/dx and its directional derivative (SX twin: second derivatives of the flow)
    tw = system.differentiable
    ts, xs, ps = ca.SX.sym("t"), ca.SX.sym("x", nx), ca.SX.sym("p", npar)
    dts, dxs, dps = ca.SX.sym("dt"), ca.SX.sym("dx", nx), ca.SX.sym("dp", npar)
    A = ca.jacobian(tw.evaluate(ts, xs, ps)[0], xs)
    dA = ca.jtimes(A, ca.vertcat(ts, xs, ps), ca.vertcat(dts, dxs, dps))
    adir = ca.Function("flow_jacobian_directional", [ts, xs, ps, dts, dxs, dps], [A, dA],
                       ["t", "x", "p", "dt", "dx", "dp"], ["A", "dA"])
    fns = {"jac": jac, "power": pw, "adir": adir.map(idx.size)}
    bvp._design_sens_functions = fns
    return fns


def monodromy_derivative(A, dAs, mesh, period: float, dperiods) -> tuple[np.ndarray, list]:
    """The condensation monodromy and its derivative along each direction.

    Parameters
    ----------
    A : ndarray (intervals * degree, nx, nx)
        ``df/dx`` at the collocation points.
    dAs : sequence of ndarray like A
        Its total derivative along each direction.
    mesh : Mesh
    period : float
        T [s].
    dperiods : sequence of float
        dT along each direction [s].

    Returns
    -------
    (Phi, dPhis) : ndarray (nx, nx), list of ndarray (nx, nx)
    """
    cf = coefficients(mesh.degree, mesh.scheme)
    n, d, nx = mesh.intervals, mesh.degree, A.shape[1]
    eye = np.eye(nx)
    base, b, Dr = condensation_blocks(cf, nx)
    hT = period / n
    phi = np.eye(nx)
    dphis = [np.zeros((nx, nx)) for _ in dAs]
    for k in range(n):
        blk = scipy.linalg.block_diag(*[A[k * d + r] for r in range(d)])
        lu = scipy.linalg.lu_factor(base - hT * blk)
        Y = scipy.linalg.lu_solve(lu, b)
        mat = cf.D[0] * eye + Dr @ Y
        for i, (dA, dT) in enumerate(zip(dAs, dperiods)):
            dblk = scipy.linalg.block_diag(*[dA[k * d + r] for r in range(d)])
            dY = scipy.linalg.lu_solve(lu, (dT / n * blk + hT * dblk) @ Y)
            dphis[i] = Dr @ dY @ phi + mat @ dphis[i]
        phi = mat @ phi
    return phi, dphis


def multiplier_derivatives(phi: np.ndarray, dphis, per) -> tuple[np.ndarray, np.ndarray]:
    """Multipliers of the block ``per`` of ``phi`` (largest |mu| first) and d|mu| along each direction
    (``dmu = v^H dPhi w / v^H w``; simple multipliers assumed).

    Parameters
    ----------
    phi : ndarray (nx, nx)
        The monodromy.
    dphis : sequence of ndarray (nx, nx)
        Its derivatives along each direction.
    per : sequence of int
        Indices of the periodic states.
    """
    P = phi[np.ix_(per, per)]
    mu, vl, vr = scipy.linalg.eig(P, left=True, right=True)
    order = np.argsort(-np.abs(mu), kind="stable")
    mu, vl, vr = mu[order], vl[:, order], vr[:, order]
    dabs = np.zeros((mu.size, len(dphis)))
    for j, dphi in enumerate(dphis):
        dP = dphi[np.ix_(per, per)]
        for i in range(mu.size):
            v, w = vl[:, i], vr[:, i]
            dmu = (v.conj() @ dP @ w) / (v.conj() @ w)
            dabs[i, j] = float(np.real(np.conj(mu[i]) * dmu) / abs(mu[i]))
    return mu, dabs


def _directions(bvp, columns: dict, dz: np.ndarray) -> np.ndarray:
    """Total derivative of every system parameter per design parameter (npar x n): the design column
    (a design key may set several parameters) plus the free parameters' change."""
    desc = bvp.system.description
    npar = len(desc.params)
    D = np.zeros((npar, len(columns)))
    for j, idxs in enumerate(columns.values()):
        for i in idxs:
            D[i, j] += 1.0
        for f, name in enumerate(bvp.free):
            D[desc.index("params", name), j] += dz[bvp.nw + f, j]
    return D


def trim_sensitivity(trim, columns: dict) -> TrimSensitivity:
    """Exact derivatives of a verified (square) trim with respect to design parameters.

    Parameters
    ----------
    trim : TrimResult
        Solved by a square :class:`~ornithopter_ocp.analysis.trim.TrimProblem` (its decision vector attached).
    columns : dict
        Design name -> indices of the system parameters it sets (the model's parameters then the tail
        pitch; a key such as ``wing.incidence_deg`` sets two).

    Returns
    -------
    TrimSensitivity

    Examples
    --------
    >>> from ornithopter_ocp.design.optimize import _load, _reference, design_variables
    >>> from ornithopter_ocp.design.model import build_design_model, design_keys, design_p
    >>> import ornithopter_ocp as oo
    >>> data, vehicle, scenario, _ = _load(None, None)
    >>> keys = design_keys(["body.mass_centre_x_m", "tail.hinge_x_m"])
    >>> model = build_design_model(vehicle, keys)
    >>> ref, _ = _reference(model, design_p(model, vehicle, keys), 8.0, scenario.trim)
    >>> sens = oo.trim_sensitivity(ref, {v.key.key: v.columns for v in design_variables(model, vehicle, keys)})
    >>> sens.dabs_multipliers                               # d|mu|/d(key) of every multiplier
    """
    bvp = bvp_of(trim)
    if trim.z is None or trim.z.size != bvp.nz:
        raise ValueError("trim has no decision vector of its problem; expected a TrimResult of a square TrimProblem")
    fns = _functions(bvp)
    desc = bvp.system.description
    X0 = trim.orbit.X
    start = X0[desc.indices("states", desc.cyclic), 0]
    par = bvp.par_vector(trim.orbit.p, list(trim.targets.values()), start)
    Jz, Jp = fns["jac"](trim.z, par)
    Jz = Jz.sparse().tocsc()
    cols = [i for idxs in columns.values() for i in idxs]
    Jp_d = np.asarray(Jp[:, cols].full(), float)
    B = np.zeros((bvp.ng, len(columns)))
    c = 0
    for j, idxs in enumerate(columns.values()):
        B[:, j] = Jp_d[:, c:c + len(idxs)].sum(axis=1)
        c += len(idxs)
    dz = -scipy.sparse.linalg.splu(Jz).solve(B)
    P, Pz, Pp = fns["power"](trim.z, par)
    Pp = np.asarray(Pp.full(), float).ravel()
    D = _directions(bvp, columns, dz)
    # the free parameters are read from z (their par entries have zero derivative)
    dpower = np.asarray(Pz.full(), float).ravel() @ dz + Pp[:len(desc.params)] @ D
    dfree = {n: dz[bvp.nw + f] for f, n in enumerate(bvp.free)}
    phi, dabs, mu = _multiplier_part(bvp, fns, trim, dz, D)
    return TrimSensitivity(names=tuple(columns), power=float(P), dpower=dpower, dfree=dfree, dz=dz, multipliers=mu,
                           abs_multipliers=np.abs(mu), dabs_multipliers=dabs, monodromy=phi)


def _multiplier_part(bvp, fns, trim, dz, D):
    mesh, desc = bvp.mesh, bvp.system.description
    nx, nxa = bvp.nx, bvp.nxa
    idx = mesh.collocation_index()
    s = mesh.nodes()[idx]
    p = np.asarray(trim.orbit.p, float)
    per_par = desc.period
    k = desc.index("params", per_par.parameter)
    T = float(trim.period_s)
    dT = -T**2 * D[k] if per_par.inverse else D[k]
    X = trim.z[:bvp.nw].reshape(mesh.points, nxa).T[:nx][:, idx]
    A, dAs = None, []
    for j in range(dz.shape[1]):
        dX = dz[:bvp.nw, j].reshape(mesh.points, nxa).T[:nx][:, idx]
        Aj, dAj = fns["adir"](s * T, X, p, s * dT[j], dX, D[:, j])
        A = np.asarray(Aj, float).reshape(nx, idx.size, nx).transpose(1, 0, 2)
        dAs.append(np.asarray(dAj, float).reshape(nx, idx.size, nx).transpose(1, 0, 2))
    if A is None:
        A = np.asarray(fns["adir"](s * T, X, p, 0 * s, 0 * X, 0 * p)[0], float).reshape(nx, idx.size, nx)
        A = A.transpose(1, 0, 2)
    phi, dphis = monodromy_derivative(A, dAs, mesh, T, list(dT))
    mu, dabs = multiplier_derivatives(phi, dphis, desc.indices("states", desc.periodic_states))
    return phi, dabs, mu


# ---------------------------------------------------------------- checks of the sensitivities and of a design
