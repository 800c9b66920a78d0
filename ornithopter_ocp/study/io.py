"""Writing a study's results: deterministic tracked files, volatile numbers in an untracked run log.

Result files that the repository tracks must not change when nothing but the machine's speed changed:
every key that holds a wall time or a machine path (:data:`VOLATILE`) is moved out of a JSON result into
the run log (``run_log.json``, not tracked) before the file is written, and every number is written to the digits
that a rerun reproduces (:mod:`~ornithopter_ocp.study.digits`: the last-digit noise of another machine or process
layout does not show). Each written file's SHA-256, of the bytes written, is returned, for the manifest that later
runs check before trusting a file.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from ..core.io import atomic_write_bytes, to_jsonable
from .digits import round_for_file, round_value

__all__ = ["VOLATILE", "stable_json", "write_stable_json", "stable_csv", "write_stable_csv", "file_sha256", "RunLog"]

#: key suffixes and names that hold wall times or machine paths
VOLATILE = ("_time_s", "time_per_iteration_s", "timings_s", "wall_time_s", "compile", "compile_message",
            "vehicle_file", "source", "solve_to_flight_time_ratio", "message_compile", "seconds")


def _volatile(key: str) -> bool:
    return any(key == v or key.endswith(v) for v in VOLATILE)


def split_volatile(data: Any, path: str = "") -> tuple[Any, dict]:
    """(data without volatile keys, {dotted.path: value} of what was removed)."""
    removed: dict = {}
    if isinstance(data, dict):
        out = {}
        for k, v in data.items():
            p = f"{path}.{k}" if path else str(k)
            if _volatile(str(k)):
                removed[p] = v
                continue
            out[k], more = split_volatile(v, p)
            removed.update(more)
        return out, removed
    if isinstance(data, list):
        out = []
        for i, v in enumerate(data):
            o, more = split_volatile(v, f"{path}[{i}]")
            out.append(o)
            removed.update(more)
        return out, removed
    return data, removed


def stable_json(data: dict, *, trim_file: bool = False) -> tuple[bytes, dict]:
    """The file's bytes (volatile keys removed, numbers to their reproducible digits, sorted layout) and the removed
    values (at full precision).

    Parameters
    ----------
    data : dict
        The result.
    trim_file : bool
        A trim file: its trims' inputs as given (:func:`~ornithopter_ocp.study.digits.trim_inputs`).
    """
    clean, removed = split_volatile(to_jsonable(data))
    text = json.dumps(round_for_file(clean, trim_file=trim_file), indent=1, sort_keys=True)
    return (text + "\n").encode("utf-8"), removed


def stable_csv(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> bytes:
    """A CSV table's bytes (header + rows), each number to the digits its column's name gives
    (:func:`~ornithopter_ocp.study.digits.round_value`)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow([repr(round_value(float(x), str(k))) if isinstance(x, (float, np.floating)) else x
                    for k, x in zip(header, row)])
    return buf.getvalue().encode("utf-8")


def write_stable_csv(path: str | Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """Write a result table atomically (:func:`stable_csv`); returns the file's SHA-256."""
    raw = stable_csv(header, rows)
    atomic_write_bytes(path, raw)
    return hashlib.sha256(raw).hexdigest()


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class RunLog:
    """The untracked record of one run: wall times, machine paths, compile messages (``run_log.json``)."""

    def __init__(self, out: Path):
        self.path = Path(out) / "run_log.json"
        self.entries: dict[str, Any] = {}

    def add(self, name: str, values: dict) -> None:
        """Record ``values`` under ``name`` (merged)."""
        self.entries.setdefault(name, {}).update(to_jsonable(values))

    def write(self) -> None:
        """Write it atomically."""
        atomic_write_bytes(self.path, (json.dumps(self.entries, indent=1, sort_keys=True) + "\n").encode())


def write_stable_json(path: str | Path, data: dict, log: RunLog | None = None) -> str:
    """Write a result file without its volatile keys (logged instead); returns the file's SHA-256. A trim file
    (``trim_*.json``) keeps its orbits' solutions at full precision, for the stages and commands that read it back."""
    raw, removed = stable_json(data, trim_file=Path(path).name.startswith("trim_"))
    atomic_write_bytes(path, raw)
    if log is not None and removed:
        log.add(Path(path).name, removed)
    return hashlib.sha256(raw).hexdigest()


def check_output_folder(out: str | Path) -> None:
    """Raise ``ValueError`` naming the folder unless it is, or can be made, a writable folder. Nothing is created:
    a refused command leaves no empty folder behind (the files' atomic writes create it).

    Parameters
    ----------
    out : path
        The output folder.
    """
    if str(out).strip() == "":
        raise ValueError("--out ''; expected an output folder")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: exists and is not a folder; expected an output folder")
    base = out.absolute()
    while not base.exists():  # the nearest existing folder, where the new ones would be made
        base = base.parent
    if not base.is_dir():
        raise ValueError(f"--out {out}: {base} is not a folder; expected an output folder")
    try:  # a real write, removed at once (permission bits do not tell everything: root, mounts)
        probe = base / f".write_probe_{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ValueError(f"--out {out}: cannot write there ({exc.strerror}); expected a writable folder") from exc
