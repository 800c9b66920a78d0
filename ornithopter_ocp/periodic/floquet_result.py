"""The results of a Floquet analysis: :class:`Mode` and :class:`FloquetResult` (with their JSON form).

Computed by :func:`ornithopter_ocp.analysis.modes.floquet`; kept apart from the computation so that a result can
be read back (:meth:`FloquetResult.from_json`) without the solvers.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..core.record import SolveRecord
from ..core.result import Result, result_type

__all__ = ["Mode", "FloquetResult"]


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
    plane : str
        The motion the mode lives in, when the model splits its states into planes (a vehicle's
        ``longitudinal`` / ``lateral``), else empty.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> phugoid = oo.floquet(model, trim).modes[0]
    >>> phugoid.label, round(abs(phugoid.multiplier), 3), round(phugoid.period_s, 2)
    ('phugoid', 0.964, 3.39)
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
    plane: str = ""

    @property
    def shape_vector(self) -> np.ndarray:
        """The shape as an array in the order of its states."""
        return np.array(list(self.shape.values()), complex)

    def to_json(self) -> dict:
        """Public JSON."""
        fin = lambda v: v if v is not None and math.isfinite(v) else None  # noqa: E731
        return {
            "label": self.label, "label_reason": self.label_reason, "plane": self.plane,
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
                   simulated_amplitude=tuple(d["simulated_amplitude"]) if d.get("simulated_amplitude") else None,
                   plane=d.get("plane", ""))


@dataclass(frozen=True, kw_only=True)
class FloquetResult(Result):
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
        Integrated by CVODES on the orbit and its variational equations (``verify``; the name is the
        earlier method's, CVODES sensitivities).
    extras : dict
        Analysis-specific additions (continuation, cycle-averaged model, comparison).
    timings : dict
        Wall time of each stage of the analysis [s].
    notes : tuple of str
        What a user must know (a fold nearby, the trim's own notes: stall, freed file values, inverted flight).

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> modes = oo.floquet(model, trim)
    >>> modes.max_abs_multiplier < 1                        # stable: every mode decays per wingbeat
    True
    >>> [m.label for m in modes.modes]
    ['phugoid', 'short period']
    >>> fig = modes.plot()                                  # the multipliers in the complex plane
    """

    PLOT = "plot_multipliers"

    orbit: Any
    multipliers: np.ndarray
    trivial: int
    monodromy: np.ndarray
    modes: tuple
    record: SolveRecord
    monodromy_sensitivity: np.ndarray | None = None
    extras: Mapping[str, Any] = field(default_factory=dict)
    timings: Mapping[str, float] = field(default_factory=dict)
    notes: tuple = ()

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

    def json_fields(self) -> dict:
        """Public JSON (keys of earlier versions kept)."""
        orb = self.orbit
        trim = orb.to_json() if hasattr(orb, "to_json") else {}
        if "orbit_record" in trim:  # a vehicle trim holds its nodes twice: keep them once
            trim.pop("orbit", None)
        return {
            "record": self.record.to_json(),
            "multipliers": [[m.real, m.imag] for m in self.multipliers],
            "trivial_multipliers": [[m.real, m.imag] for m in self.multipliers[:self.trivial]],
            "max_abs_multiplier": self.max_abs_multiplier,
            "monodromy": self.monodromy, "monodromy_sensitivity": self.monodromy_sensitivity,
            "method_agreement": self.method_agreement, "multiplier_agreement": self.multiplier_agreement,
            "mesh_change": self.mesh_change, "liouville_error": self._check_value("liouville"),
            "trim": trim, "modes": [m.to_json() for m in self.modes],
            "checks": [c.to_json() for c in self.record.checks],
            "averaged_model_eigenvalues": [[complex(v).real, complex(v).imag] for v in self.averaged_eigenvalues],
            "continuation": self.continuation, "timings_s": dict(self.timings), "notes": list(self.notes),
            **{k: v for k, v in self.extras.items() if k not in ("continuation", "averaged_eigenvalues")},
        }


    @classmethod
    def from_json_fields(cls, d: Mapping[str, Any], orbit=None) -> "FloquetResult":
        """The result of :meth:`to_json` (its orbit, when not given, is the stored trim: reloaded as a
        result of the type the JSON names, a vehicle trim in files older than that, else None).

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
            try:  # files written before the JSON named its type hold vehicle trims
                orbit = result_type(d["trim"].get("type", "TrimResult")).from_json(d["trim"])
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
                   timings=dict(d.get("timings_s", {})), notes=tuple(d.get("notes", ())))


#: keys of :meth:`FloquetResult.to_json` that are not extras
_FLOQUET_KEYS = ("type", "schema_version", "status", "message", "success", "record", "checks", "multipliers", "trivial_multipliers", "max_abs_multiplier", "monodromy",
                 "monodromy_sensitivity", "method_agreement", "multiplier_agreement", "mesh_change", "liouville_error",
                 "trim", "modes", "averaged_model_eigenvalues", "continuation", "timings_s", "notes")
