"""The digits a tracked result file keeps: those that a rerun, on this machine or another, reproduces.

A study's numbers carry noise in their last digits: the same computation with another BLAS kernel, another thread
count or another process layout differs by about 1e-13 (relative) in a Newton-converged value, by up to 1e-10 in a
CVODES sensitivity, by 1e-4 in a quantity measured from an adaptive nonlinear flight, and by a factor of a few in
a residual of a converged solve (round-off itself). :func:`round_for_file` writes every float of a result file to
the digits above that noise, so that a rerun leaves the tracked files byte for byte unchanged:

* a number: :data:`DIGITS` significant digits, and no digit below :data:`RESOLUTION` (SI units; a smaller
  magnitude is written 0.0: it is zero to the accuracy of the solves, e.g. the climb rate of a level trim); a zero
  has no sign;
* a measured quantity that a nonlinear flight or a finite difference gives (:data:`COARSE_KEYS`):
  :data:`COARSE_DIGITS` significant digits;
* an accuracy measure (a residual, an error, an agreement, a violation: :data:`BOUND_KEYS`): below :data:`NOISE`
  it is written as its power-of-ten bound (2.9e-10 as 1e-09), and at most :data:`FLOOR` as :data:`FLOOR` ("at
  most 1e-09": below the noise of a rerun); a larger one (a heading error of 140.6 deg) with :data:`ERROR_DIGITS`
  significant digits (141);
* the ``value`` of a check (next to its ``tolerance``): its power-of-ten bound at any size (at least
  :data:`FLOOR`); a message's ``value <= tolerance`` shows the same bound;
* an accuracy measure of a flight or a finite difference (a :data:`BOUND_KEYS` part with a :data:`COARSE_KEYS`
  part, and the growth check's :data:`CHECK_KEYS`): its power-of-ten bound at any size, at least
  :data:`MEASURED_FLOOR` (below it the value is the flight's or the difference quotient's noise);
* a tolerance or another stated constant (:data:`EXACT_KEYS`) is written as given;
* in a trim file (``trim_file``), a trim's inputs are written as given: its targets, and the parameters and
  controls that it did not solve for (the vehicle's and the scenario's values). Its solved values (the orbit's
  nodes, the free quantities, the period, the start position) round as every number does, and a trim read back is
  solved again from them (:func:`~ornithopter_ocp.analysis.trim_polish.polish_trim`: its cross-checks need the
  orbit to about 1e-12, more digits than another machine reproduces), which restores the orbit the file was
  written from.

The rounding is idempotent (a rounded file rounds to itself), so a file read back and written again, or checked
against a checksum of its rounded content, is unchanged. The library's ``to_json()`` in memory keeps full precision;
only the study's writers (:mod:`~ornithopter_ocp.study.io`) round.
"""

from __future__ import annotations

import math
import re
from typing import Any

__all__ = ["DIGITS", "COARSE_DIGITS", "RESOLUTION", "NOISE", "FLOOR", "ERROR_DIGITS",
           "MEASURED_FLOOR", "BOUND_KEYS", "COARSE_KEYS", "EXACT_KEYS",
           "CHECK_KEYS", "round_float", "round_bound", "round_text", "round_value", "round_for_file", "trim_inputs",
           "format_float"]

#: significant digits of a number in a tracked file
DIGITS = 8
#: significant digits of a quantity measured from a nonlinear flight or a finite difference, and of a large error
COARSE_DIGITS = 2
#: the smallest magnitude a number keeps a digit at (SI units); below half of it a number is written 0.0
RESOLUTION = 1e-10
#: an accuracy measure below this is written as its power-of-ten bound
NOISE = 1e-6
#: the smallest bound written: an accuracy measure at most this is written as this
FLOOR = 1e-9
#: significant digits of an accuracy measure above :data:`NOISE` (an error of a flight, a residual of a failed solve)
ERROR_DIGITS = 3
#: the smallest bound written for a finite difference's agreement and for the growth check (:data:`CHECK_KEYS`):
#: their last digits are a flight's or a difference quotient's, so below this they differ between machines by
#: orders of magnitude (measured 1e-9 against 1e-8 with another BLAS kernel)
MEASURED_FLOOR = 1e-6

#: key parts that name an accuracy measure (the key itself, or a dict or list it is in)
BOUND_KEYS = ("residual", "defect", "error", "agreement", "violation", "drift", "difference", "mesh_change",
              "liouville", "periodicity", "continuity", "collocation", "diagnostics")
#: key parts that name a quantity measured from a nonlinear flight (adaptive steps) or a finite difference
COARSE_KEYS = ("simulated", "fd_", "monodromy_sensitivity")
#: key parts that name a measure written as its power-of-ten bound at any size, at least :data:`MEASURED_FLOOR`
#: (as is an accuracy measure of a flight or a finite difference: a :data:`BOUND_KEYS` part with a :data:`COARSE_KEYS`
#: part)
CHECK_KEYS = ("growth_error",)
#: key parts that name a stated constant, written as given
EXACT_KEYS = ("tolerance", "tol", "rtol", "atol", "perturbation")


def format_float(x: float, digits: int) -> float:
    """``x`` to ``digits`` significant digits (through its decimal text, so that the file shows those digits)."""
    return float(f"{x:.{digits - 1}e}")


def round_float(x: float, digits: int = DIGITS, resolution: float = RESOLUTION) -> float:
    """A number to ``digits`` significant digits and no digit below ``resolution`` (0.0 below half of it).

    Parameters
    ----------
    x : float
        The number (finite).
    digits : int
        Significant digits kept.
    resolution : float
        The smallest place a digit is kept at.
    """
    if x == 0.0:
        return 0.0  # no signed zero: -0.0 and 0.0 are the same value, and its sign is noise
    if not math.isfinite(x):
        return x
    if abs(x) < 0.5 * resolution:
        return 0.0
    lead = math.floor(math.log10(abs(x)))
    keep = min(digits, lead - math.floor(math.log10(resolution)) + 1)
    if keep < 1:  # between half the resolution and the resolution: the resolution itself
        return math.copysign(resolution, x)
    return format_float(x, keep)


def round_bound(x: float, noise: float = NOISE, floor: float = FLOOR) -> float:
    """An accuracy measure as written: at most ``floor`` -> ``floor``; below ``noise`` its power-of-ten bound (sign
    kept); else :data:`ERROR_DIGITS` significant digits (a physical error: a heading error of 140.6 deg -> 141).

    Parameters
    ----------
    x : float
        The measure (finite).
    noise : float
        Below this the bound is written (``math.inf``: at any size).
    floor : float
        The smallest bound written (:data:`FLOOR`; :data:`MEASURED_FLOOR` for a measure of a flight or a finite
        difference).
    """
    if not math.isfinite(x):
        return x
    a = abs(x)
    if a <= floor:
        return floor
    if a < noise:
        exp = math.ceil(math.log10(format_float(a, 12)))  # 1e-7 stays 1e-7 (its log10 is not exactly -7)
        return math.copysign(float(f"1e{exp}"), x)
    return round_float(x, ERROR_DIGITS)


#: a number just before `` <= `` in a message: a check's value against its tolerance
_CHECKED = re.compile(r"(?<![\w.+-])(\d+(?:\.\d*)?(?:e[-+]?\d+)?)(?= <= )")


def round_text(text: str) -> str:
    """A message with every check's ``value <= tolerance`` showing the value's bound (``2.9e-10 <= 1e-08`` ->
    ``1e-09 <= 1e-08``), as the check's ``value`` is written.

    Parameters
    ----------
    text : str
        The message.
    """
    if " <= " not in text:
        return text
    return _CHECKED.sub(lambda m: f"{round_bound(float(m.group(1)), math.inf):g}", text)


def _kind(key: str, parent: str) -> str:
    k = key.lower()
    if any(part == k or k.endswith("_" + part) or k.startswith(part + "_") for part in EXACT_KEYS):
        return "exact"
    if any(part in k for part in CHECK_KEYS):
        return "measured"
    if any(part in k for part in BOUND_KEYS):  # an accuracy measure; of a flight or a finite difference: measured
        return "measured" if any(part in k for part in COARSE_KEYS) else "bound"
    if any(part in k for part in COARSE_KEYS):
        return "coarse"
    return parent


def round_value(x: Any, key: str) -> Any:
    """One value of a table's column ``key`` as :func:`round_for_file` writes it under that key (a CSV cell).

    Parameters
    ----------
    x : float, int, str or None
        The value.
    key : str
        The column's name.
    """
    return round_for_file({key: x})[key]


def round_for_file(data: Any, kind: str = "number", *, trim_file: bool = False) -> Any:
    """A JSON-ready object (:func:`~ornithopter_ocp.core.io.to_jsonable`) with every float rounded for a tracked file.

    Parameters
    ----------
    data : dict, list or scalar
        The object (dict keys are strings).
    kind : str
        How the floats of ``data`` are rounded: ``"number"``, ``"coarse"``, ``"bound"``, ``"check"``, ``"measured"``
        or ``"exact"``;
        a dict key naming another kind (:data:`BOUND_KEYS`, :data:`COARSE_KEYS`, :data:`EXACT_KEYS`) sets it for its
        value.
    trim_file : bool
        A trim file: every ``TrimResult`` keeps its inputs as given (:func:`trim_inputs`).
    """
    if isinstance(data, dict):
        check = "tolerance" in data and "value" in data  # a check: its value is an accuracy measure

        def kind_of(k):
            return "check" if check and k == "value" else _kind(str(k), kind)
        out = {k: round_for_file(v, kind_of(k), trim_file=trim_file) for k, v in data.items()}
        return trim_inputs(data, out) if trim_file and data.get("type") == "TrimResult" else out
    if isinstance(data, list):
        return [round_for_file(v, kind, trim_file=trim_file) for v in data]
    if isinstance(data, float) and not isinstance(data, bool):
        if kind == "exact":
            return data
        if kind == "measured":
            return round_bound(data, math.inf, MEASURED_FLOOR)
        if kind in ("bound", "check"):
            return round_bound(data, math.inf if kind == "check" else NOISE)
        return round_float(data, COARSE_DIGITS if kind == "coarse" else DIGITS)
    if isinstance(data, str):
        return round_text(data)
    return data


def _given(data, out, names, keep):
    """``out`` (rounded) with the entries of ``data`` whose names are in ``keep`` as given (a list aligned with
    ``names``, or a dict)."""
    if isinstance(data, dict) and isinstance(out, dict):
        return {k: data[k] if k in keep else v for k, v in out.items()}
    if isinstance(data, list) and isinstance(out, list) and len(data) == len(out) == len(names):
        return [d if n in keep else r for d, r, n in zip(data, out, names)]
    return out


def trim_inputs(data: dict, out: dict) -> dict:
    """A trim's rounded JSON (``out``) with its inputs as ``data`` gives them: the targets and the parameters and
    controls not among its ``free`` quantities, in the trim and in its ``orbit_record``. (The start position, the
    cyclic states of ``x0``, is a solved value too: it rounds, an altitude of 10.5 m to itself.)

    Parameters
    ----------
    data : dict
        The JSON of a ``TrimResult`` (full precision).
    out : dict
        The same JSON rounded.
    """
    free = set(data.get("free", ()))
    record = data.get("orbit_record") if isinstance(data.get("orbit_record"), dict) else {}
    out = dict(out)
    if "targets" in data:
        out["targets"] = data["targets"]
    for key in ("parameters", "controls"):
        if key in data:
            out[key] = _given(data[key], out[key], (), set(data[key]) - free)
    if "p" in data:
        names = data.get("param_names", ())
        out["p"] = _given(data["p"], out["p"], names, set(names) - free)
    if "tail_pitch" not in free:
        out.update({k: data[k] for k in ("u", "tail_pitch_rad", "tail_pitch_deg") if k in data})
    if record:
        rec = dict(out["orbit_record"])
        names = record.get("param_names", ())
        rec["p"] = _given(record["p"], rec["p"], names, set(names) - free)
        out["orbit_record"] = rec
    return out
