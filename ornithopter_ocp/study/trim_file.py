"""The trim file: the JSON that ``ornithopter-ocp trim --json --out`` writes, read back by the commands that start
from a trim (``modes``, ``levelup``, ``stabilize``, ``turn`` with ``--trim FILE``) instead of trimming again.

The file names its vehicle (the file it was read from and :meth:`~ornithopter_ocp.vehicle.types.Vehicle.content_hash`
of its values) and carries ``sha256``, a checksum of every other key: a file of another vehicle, an edited or
damaged file, or a trim that did not pass its checks is refused with one line that says which. The trim read back is
solved again from its written digits (:func:`~ornithopter_ocp.analysis.trim_polish.polish_trim`), which restores the
orbit it was written from to the solve's accuracy.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..analysis.trim_polish import TrimPolishError, polish_trim
from ..analysis.trim_result import TrimResult
from ..core.io import to_jsonable
from .digits import round_for_file
from .io import split_volatile

__all__ = ["TRIM_FILE_KEYS", "vehicle_label", "stamp_trim_file", "trim_file_checksum", "read_trim_file"]

#: the keys a trim file adds to the trim's JSON: the vehicle it belongs to and the checksum of the rest
TRIM_FILE_KEYS = ("vehicle", "sha256")


def trim_file_checksum(data: dict) -> str:
    """SHA-256 (hex) of a trim file's keys other than ``sha256``, in their JSON form (sorted keys), without the
    wall times that a written file leaves out (:data:`~ornithopter_ocp.study.io.VOLATILE`), its numbers to the digits a
    written file keeps (:func:`~ornithopter_ocp.study.digits.round_for_file`): the file and the command's stdout (full
    precision) carry the same checksum.

    Parameters
    ----------
    data : dict
        The trim file's object (as written, or as read back).
    """
    body, _ = split_volatile({k: v for k, v in to_jsonable(data).items() if k != "sha256"})
    return hashlib.sha256(json.dumps(round_for_file(body, trim_file=True), sort_keys=True).encode()).hexdigest()


def vehicle_label(source) -> str:
    """The vehicle file as a trim file names it: a file shipped with the package as ``ornithopter_ocp/data/NAME``
    (the same on every machine, so that a tracked trim file does not depend on where the package is installed),
    any other file as given.

    Parameters
    ----------
    source : str or Path
        The file the vehicle was read from.
    """
    path = Path(str(source))
    package = Path(__file__).resolve().parent.parent
    try:
        return (Path(package.name) / path.resolve().relative_to(package)).as_posix()
    except (ValueError, OSError):
        return str(source)


def stamp_trim_file(data: dict, vehicle, *, case: str, dof: int) -> dict:
    """The trim's JSON with what a trim file needs to be read back: ``case``, ``dof``, ``vehicle`` (``path``, the file it
    was read from, and ``sha256`` of its values) and ``sha256`` (the checksum of everything else).

    Parameters
    ----------
    data : dict
        :meth:`TrimResult.to_json` (and any keys the command adds).
    vehicle : Vehicle
        The vehicle trimmed.
    case : str
        The trim case (``"paper"``, ``"level"``, ``"turn"``).
    dof : int
        Degrees of freedom of the model trimmed (3 or 6).
    """
    out = dict(data, case=case, dof=dof, vehicle={"path": vehicle_label(vehicle.source), "sha256": vehicle.content_hash()})
    out.pop("sha256", None)
    out["sha256"] = trim_file_checksum(out)
    return to_jsonable(out)


def _refuse(path, why: str) -> ValueError:
    return ValueError(f"--trim {path}: {why}")


def read_trim_file(path, model, vehicle, *, dof: int) -> tuple[TrimResult, dict]:
    """The verified trim of a trim file, for ``model`` of ``vehicle``; refused unless it is the same vehicle and
    degrees of freedom, intact and verified.

    Parameters
    ----------
    path : str or Path
        The file (``trim --json --out`` writes ``trim_<case>.json``; its stdout is the same object).
    model : Model
        The model the command uses (attached to the trim).
    vehicle : Vehicle
        The command's vehicle (``--config``, else the scenario's).
    dof : int
        The command's degrees of freedom.

    Returns
    -------
    (TrimResult, dict)
        The trim and the file's object (``case``, ``dof``, ``vehicle`` ...).

    Raises
    ------
    ValueError
        One line naming the file and why it is refused: unreadable, not a trim, damaged or edited (its checksum),
        of another vehicle (both named), of other degrees of freedom, or not verified.
    """
    try:
        d = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _refuse(path, f"cannot be read as JSON ({exc}); expected the file of 'trim --json --out'") from None
    if not isinstance(d, dict) or d.get("type") != "TrimResult":
        raise _refuse(path, "is not a trim (expected the JSON of 'trim --json', type TrimResult)")
    if "sha256" not in d or "vehicle" not in d:
        raise _refuse(path, "carries no vehicle checksum (written by an earlier version); run 'trim --json' again")
    if d["sha256"] != trim_file_checksum(d):
        raise _refuse(path, "is damaged or was edited (its sha256 does not match its content); run 'trim' again")
    theirs, ours = d["vehicle"], vehicle.content_hash()
    if theirs.get("sha256") != ours:
        raise _refuse(path, f"is a trim of the vehicle {theirs.get('path')} (sha256 {str(theirs.get('sha256'))[:12]}), "
                            f"not of this command's vehicle {vehicle.source} (sha256 {ours[:12]})")
    if d.get("dof") != dof:
        raise _refuse(path, f"is a {d.get('dof')}-degree-of-freedom trim; this command uses --dof {dof}")
    if not d.get("success"):
        raise _refuse(path, f"is not a verified trim ({d.get('message', 'no message')})")
    try:
        trim = TrimResult.from_json(d, model)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise _refuse(path, f"cannot be read back as a trim ({type(exc).__name__}: {exc})") from None
    if tuple(trim.param_names) != tuple(model.param_names) or tuple(trim.control_names) != tuple(model.control_names):
        raise _refuse(path, f"has parameters {list(trim.param_names)} and controls {list(trim.control_names)}; the "
                            f"model has {list(model.param_names)} and {list(model.control_names)}")
    try:
        trim = polish_trim(trim, model)
    except TrimPolishError as exc:
        raise _refuse(path, f"cannot be read back as a trim: {exc}") from None
    return trim, d
