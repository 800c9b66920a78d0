"""Floquet stability of a periodic orbit: multipliers, branch-resolved exponents and modes.

``floquet(orbit)`` works on any :class:`~ornithopter_ocp.orbit.PeriodicOrbit`; given a vehicle trim
(:class:`~ornithopter_ocp.trim.TrimResult`) it adds the vehicle's mode labels (phugoid, short period)
and the cross-checks of :mod:`~ornithopter_ocp.modes`.

The fast default path: the monodromy by condensation of the collocation equations linearised at the
orbit's nodes (no integration), all nx multipliers, each mode's branch from the harmonic content of
its eigenfunction (:mod:`~ornithopter_ocp.harmonics`), and a cheap consistency check (Liouville's
formula ``det Phi = exp(int tr A dt)``; for an autonomous orbit also the trivial multiplier 1).
``verify=True`` adds the independent CVODES-sensitivity monodromy (``method_agreement``) and the
multipliers on the orbit re-solved on a mesh with twice the intervals (``mesh_change``).

Cyclic states (nothing depends on them) make the monodromy block triangular: their multipliers are
exactly 1 and the modes are those of the block of the periodic states.
"""

from __future__ import annotations

import cmath
import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import casadi as ca
import numpy as np

from .collocation import map_threads
from .harmonics import AMBIGUOUS_SHARE, resolve_branch
from .monodromy import interval_condensation, monodromy_sensitivity, product_qr, propagate_nodes
from .record import Check, SolveRecord
from .solver import SolverError

__all__ = ["Mode", "FloquetResult", "FloquetError", "floquet", "jacobian_at_nodes", "analyse_orbit",
           "FLOQUET_TOL"]

#: tolerance of the Floquet checks (Liouville, trivial multiplier, method agreement, mesh change)
FLOQUET_TOL = 1e-6


class FloquetError(SolverError):
    """The Floquet analysis could not be trusted (a failed check, or an unverified orbit)."""


@dataclass(frozen=True, kw_only=True)
class Mode:
    """One Floquet mode (of the periodic states).

    ``multiplier`` mu; exponent ``lambda = (ln mu + 2 pi i branch) / T`` [1/s] with the branch from the
    eigenfunction's harmonic content; ``period_s`` = 2 pi / |Im lambda| (inf for a non-oscillatory
    mode); damping ratio ``-Re lambda / |lambda|``; time to half (Re lambda < 0) or double amplitude;
    ``shape`` the eigenvector by state (normalised to unit largest scaled component).

    Attributes
    ----------
    label : str
        The mode's name (``"phugoid"``, ``"short period"``, ...) or empty.
    multiplier : complex
        Floquet multiplier mu.
    exponent : complex
        Floquet exponent lambda [1/s] on the resolved branch.
    branch : int
        The branch of the logarithm (from the eigenfunction's harmonic content).
    period_s : float
        2 pi / |Im lambda| [s] (inf for a non-oscillatory mode).
    damping_ratio : float
        -Re lambda / |lambda|.
    time_to_half_s, time_to_double_s : float or None
        Time to half or double amplitude [s] (None when
        the mode does not decay / grow).
    shape : dict
        The eigenvector by state (normalised to unit largest scaled component).
    branch_energy_share : float
        Share of the eigenfunction's energy in the chosen harmonic.
    branch_ambiguous : bool
        The share is below the ambiguity threshold.
    candidate_periods_s : tuple of float
        The periods of the two most likely branches [s].
    label_reason : str
        Why the label was given.
    continuation_branch : int or None
        The branch found by the amplitude continuation (``verify``).
    growth_per_period_simulated : float or None
        Growth per period measured in a nonlinear flight (``verify``).
    simulated_amplitude : tuple or None
        The perturbation's amplitude at each period of that flight.
    """

    label: str
    multiplier: complex
    exponent: complex
    branch: int
    period_s: float
    damping_ratio: float
    time_to_half_s: float | None
    time_to_double_s: float | None
    shape: Mapping[str, complex]
    branch_energy_share: float
    branch_ambiguous: bool
    candidate_periods_s: tuple
    label_reason: str = ""
    continuation_branch: int | None = None
    growth_per_period_simulated: float | None = None
    simulated_amplitude: tuple | None = None

    @property
    def shape_vector(self) -> np.ndarray:
        """The shape as an array in the order of its states."""
        return np.array(list(self.shape.values()), complex)

    def to_json(self) -> dict:
        """Public JSON."""
        fin = lambda v: v if v is not None and math.isfinite(v) else None  # noqa: E731
        return {
            "label": self.label, "label_reason": self.label_reason,
            "multiplier": [self.multiplier.real, self.multiplier.imag], "abs_multiplier": abs(self.multiplier),
            "arg_multiplier_rad": cmath.phase(self.multiplier),
            "exponent": [self.exponent.real, self.exponent.imag], "branch": self.branch,
            "period_s": fin(self.period_s), "damping_ratio": self.damping_ratio,
            "time_to_half_s": self.time_to_half_s, "time_to_double_s": self.time_to_double_s,
            "shape": {n: [complex(v).real, complex(v).imag] for n, v in self.shape.items()},
            "branch_energy_share": self.branch_energy_share, "branch_ambiguous": self.branch_ambiguous,
            "candidate_periods_s": [fin(v) for v in self.candidate_periods_s],
            "continuation_branch": self.continuation_branch,
            "growth_per_period_simulated": self.growth_per_period_simulated,
            "growth_error": (abs(self.growth_per_period_simulated - abs(self.multiplier))
                             if self.growth_per_period_simulated is not None else None),
            "simulated_amplitude": list(self.simulated_amplitude) if self.simulated_amplitude else None,
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "Mode":
        """Inverse of :meth:`to_json`.

        Parameters
        ----------
        d : dict
            The mapping written by :meth:`to_json`.
        """
        inf = lambda v: math.inf if v is None else float(v)  # noqa: E731
        return cls(label=d["label"], label_reason=d.get("label_reason", ""), multiplier=complex(*d["multiplier"]),
                   exponent=complex(*d["exponent"]), branch=int(d["branch"]), period_s=inf(d["period_s"]),
                   damping_ratio=float(d["damping_ratio"]), time_to_half_s=d.get("time_to_half_s"),
                   time_to_double_s=d.get("time_to_double_s"),
                   shape={k: complex(*v) for k, v in d["shape"].items()},
                   branch_energy_share=float(d["branch_energy_share"]), branch_ambiguous=bool(d["branch_ambiguous"]),
                   candidate_periods_s=tuple(inf(v) for v in d["candidate_periods_s"]),
                   continuation_branch=d.get("continuation_branch"),
                   growth_per_period_simulated=d.get("growth_per_period_simulated"),
                   simulated_amplitude=tuple(d["simulated_amplitude"]) if d.get("simulated_amplitude") else None)


@dataclass(frozen=True, kw_only=True)
class FloquetResult:
    """Multipliers and modes of a periodic orbit, with their accuracy.

    Attributes
    ----------
    orbit : PeriodicOrbit or TrimResult
        The analysed orbit (``trim`` is the same object, for vehicle trims).
    multipliers : ndarray (nx,) complex
        All multipliers; the trivial ones (cyclic states, the flow direction) first.
    trivial : int
        How many of them are trivial.
    monodromy : ndarray (nx, nx)
        By condensation of the collocation equations.
    modes : tuple of Mode
        One per real multiplier and per complex pair, slowest first.
    record : SolveRecord
        The checks: ``liouville``; ``trivial_multiplier`` (autonomous); with ``verify``:
        ``method_agreement`` and ``mesh_change``.
    monodromy_sensitivity : ndarray or None
        By CVODES sensitivities (``verify``).
    extras : dict
        Analysis-specific additions (continuation, cycle-averaged model, comparison).
    timings : dict
        Wall time of each stage of the analysis [s].
    """

    orbit: Any
    multipliers: np.ndarray
    trivial: int
    monodromy: np.ndarray
    modes: tuple
    record: SolveRecord
    monodromy_sensitivity: np.ndarray | None = None
    extras: Mapping[str, Any] = field(default_factory=dict)
    timings: Mapping[str, float] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """Every check passed."""
        return self.record.success

    @property
    def trim(self):
        """The analysed orbit (vehicle trims: the TrimResult)."""
        return self.orbit

    def _check_value(self, name: str):
        c = self.record.check(name)
        return c.value if c is not None else None

    @property
    def method_agreement(self) -> float | None:
        """max |Phi_collocation - Phi_CVODES| (``verify``)."""
        return self._check_value("method_agreement")

    @property
    def multiplier_agreement(self) -> float | None:
        """max |mu_collocation - mu_CVODES|, matched (``verify``)."""
        return self.record.diagnostics.get("multiplier_agreement")

    @property
    def mesh_change(self) -> float | None:
        """max |mu(N) - mu(2N)| (``verify``)."""
        return self._check_value("mesh_change")

    @property
    def continuation(self) -> dict:
        """The amplitude continuation of the exponents (vehicle trims with ``verify``)."""
        return self.extras.get("continuation", {})

    @property
    def averaged_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the cycle-averaged reduced Jacobian [1/s] (vehicle trims)."""
        return np.asarray(self.extras.get("averaged_eigenvalues", []), complex)

    def mode(self, label: str) -> Mode:
        """The mode with this label.

        Parameters
        ----------
        label : str
            A mode label (for example ``"phugoid"``).
        """
        for m in self.modes:
            if m.label == label:
                return m
        raise KeyError(f"no mode labelled {label!r}; labels: {[m.label for m in self.modes]}")

    @property
    def max_abs_multiplier(self) -> float:
        """Largest |mu| of the non-trivial multipliers."""
        return float(max(abs(m.multiplier) for m in self.modes)) if self.modes else float("nan")

    def to_json(self) -> dict:
        """Public JSON (keys of earlier versions kept)."""
        orb = self.orbit
        trim = orb.to_json() if hasattr(orb, "to_json") else {}
        trim.pop("orbit", None)
        return {
            "success": self.success, "record": self.record.to_json(),
            "multipliers": [[m.real, m.imag] for m in self.multipliers],
            "trivial_multipliers": [[m.real, m.imag] for m in self.multipliers[:self.trivial]],
            "max_abs_multiplier": self.max_abs_multiplier,
            "monodromy": self.monodromy, "monodromy_sensitivity": self.monodromy_sensitivity,
            "method_agreement": self.method_agreement, "multiplier_agreement": self.multiplier_agreement,
            "mesh_change": self.mesh_change, "liouville_error": self._check_value("liouville"),
            "trim": trim, "modes": [m.to_json() for m in self.modes],
            "averaged_model_eigenvalues": [[complex(v).real, complex(v).imag] for v in self.averaged_eigenvalues],
            "continuation": self.continuation, "timings_s": dict(self.timings),
            **{k: v for k, v in self.extras.items() if k not in ("continuation", "averaged_eigenvalues")},
        }


    @classmethod
    def from_json(cls, d: Mapping[str, Any], orbit=None) -> "FloquetResult":
        """The result of :meth:`to_json` (its orbit, when not given, is the stored trim: reloaded as a
        :class:`~ornithopter_ocp.trim_result.TrimResult` when the JSON carries one, else None).

        Parameters
        ----------
        d : mapping
            The JSON object.
        orbit : PeriodicOrbit or TrimResult, optional
            The analysed orbit, if the caller has it.
        """
        c = lambda v: np.array([complex(a, b) for a, b in v], complex)  # noqa: E731
        mults = c(d["multipliers"])
        if orbit is None and d.get("trim"):
            from .trim_result import TrimResult

            try:
                orbit = TrimResult.from_json(d["trim"])
            except (KeyError, TypeError, ValueError):
                orbit = None
        extras = {k: v for k, v in d.items() if k not in _FLOQUET_KEYS}
        if d.get("continuation"):
            extras["continuation"] = d["continuation"]
        if d.get("averaged_model_eigenvalues"):
            extras["averaged_eigenvalues"] = c(d["averaged_model_eigenvalues"])
        sens = d.get("monodromy_sensitivity")
        return cls(orbit=orbit, multipliers=mults, trivial=len(d.get("trivial_multipliers", [])),
                   monodromy=np.asarray(d["monodromy"], float), modes=tuple(Mode.from_json(m) for m in d["modes"]),
                   record=SolveRecord.from_json(d["record"]),
                   monodromy_sensitivity=None if sens is None else np.asarray(sens, float), extras=extras,
                   timings=dict(d.get("timings_s", {})))


#: keys of :meth:`FloquetResult.to_json` that are not extras
_FLOQUET_KEYS = ("success", "record", "multipliers", "trivial_multipliers", "max_abs_multiplier", "monodromy",
                 "monodromy_sensitivity", "method_agreement", "multiplier_agreement", "mesh_change", "liouville_error",
                 "trim", "modes", "averaged_model_eigenvalues", "continuation", "timings_s")


def _jacobian_function(system) -> ca.Function:
    sym = ca.SX.sym if system.expandable else ca.MX.sym
    t, x, p = sym("t"), sym("x", system.nx), sym("p", len(system.description.params))
    xdot, _ = system.evaluate(t, x, p)
    return ca.Function("flow_jac_x", [t, x, p], [ca.jacobian(xdot, x)], ["t", "x", "p"], ["A"])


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
    jac = jac if jac is not None else _jacobian_function(system)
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


def _match(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Reorder b to match a (greedy nearest)."""
    b = list(b)
    out = []
    for v in a:
        j = int(np.argmin([abs(v - w) for w in b]))
        out.append(b.pop(j))
    return np.array(out)


def _xdot_function(system) -> ca.Function:
    sym = ca.SX.sym if system.expandable else ca.MX.sym
    t, x, p = sym("t"), sym("x", system.nx), sym("p", len(system.description.params))
    xdot, _ = system.evaluate(t, x, p)
    return ca.Function("flow_xdot", [t, x, p], [xdot], ["t", "x", "p"], ["xdot"])


def sensitivity_check(system, x0, p, period: float, phi: np.ndarray, mults: np.ndarray, trivial: int,
                      periodic_states) -> tuple[Check, float, np.ndarray]:
    """The CVODES-sensitivity monodromy against the condensation: (check, multiplier agreement, Phi_CVODES).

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
    """
    phi_s, _ = monodromy_sensitivity(_xdot_function(system.differentiable), x0, p, 0.0, period)
    per = system.description.indices("states", periodic_states)
    nontrivial = mults[trivial:]
    mu_s = _match(nontrivial, np.linalg.eigvals(phi_s[np.ix_(per, per)]))
    check = Check(name="method_agreement", value=float(np.abs(phi - phi_s).max()), tolerance=FLOQUET_TOL,
                  description="max |Phi_collocation - Phi_CVODES| (CVODES forward sensitivities, tol 1e-12)")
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
    b = _match(a, refined_mults[trivial:])
    return Check(name="mesh_change", value=float(np.abs(a - b).max()) if a.size else 0.0, tolerance=FLOQUET_TOL,
                 description=f"max |mu(N) - mu(2N)|, the orbit re-solved on {mesh.refined()}")


def floquet(*args, verify: bool = False, **kwargs) -> FloquetResult:
    """Floquet analysis of a periodic orbit.

    ``floquet(orbit)`` for any :class:`~ornithopter_ocp.orbit.PeriodicOrbit`; ``floquet(trim)`` or
    ``floquet(model, trim)`` for a vehicle trim (mode labels and the vehicle's cross-checks, see
    :func:`ornithopter_ocp.modes.vehicle_floquet` for its options).

    Parameters
    ----------
    orbit : PeriodicOrbit or TrimResult
        A verified orbit (``success``); its ``system`` must be attached.
    verify : bool
        Also the CVODES monodromy (``method_agreement``) and the refined-mesh multipliers
        (``mesh_change``); the vehicle path adds the continuation cross-check and the growth check.

    Returns
    -------
    FloquetResult

    Raises
    ------
    ValueError
        If the orbit was not verified (``success`` False) or has no system attached.
    """
    from .trim import TrimResult

    if len(args) == 2:
        model, orbit = args
    elif len(args) == 1:
        model, orbit = None, args[0]
    else:
        raise TypeError("floquet(orbit) or floquet(model, trim)")
    if isinstance(orbit, TrimResult):
        from .modes import vehicle_floquet

        return vehicle_floquet(model or orbit.model, orbit, verify=verify, **kwargs)
    if kwargs:
        raise TypeError(f"floquet(orbit) got unexpected options {sorted(kwargs)}")
    return generic_floquet(orbit, verify=verify)


def generic_floquet(orbit, *, verify: bool = False) -> FloquetResult:
    """Floquet analysis of a :class:`~ornithopter_ocp.orbit.PeriodicOrbit` (see :func:`floquet`).

    Parameters
    ----------
    orbit : PeriodicOrbit
        A verified orbit with its system attached.
    verify : bool
        Also the CVODES monodromy and the refined-mesh multipliers.
    """
    from .orbit import PeriodicOrbit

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
    phi, mults, trivial, modes, checks, _ = analyse_orbit(
        orbit.system, t=orbit.t, X=orbit.X, p=orbit.p, period=orbit.period_s, mesh=orbit.mesh,
        periodic_states=orbit.periodic_states, autonomous=orbit.autonomous)
    timings = {"collocation": time.perf_counter() - t0}
    diagnostics: dict = {}
    phi_s = None
    if verify:
        from .orbit import refine_orbit

        t0 = time.perf_counter()
        check, diagnostics["multiplier_agreement"], phi_s = sensitivity_check(
            orbit.system, orbit.x0, orbit.p, orbit.period_s, phi, mults, trivial, orbit.periodic_states)
        checks.append(check)
        timings["sensitivity"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        fine = refine_orbit(orbit)
        _, mults_f, *_ = analyse_orbit(fine.system, t=fine.t, X=fine.X, p=fine.p, period=fine.period_s,
                                       mesh=fine.mesh, periodic_states=fine.periodic_states,
                                       autonomous=fine.autonomous)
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
