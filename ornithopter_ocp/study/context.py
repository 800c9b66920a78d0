"""What every stage of a study receives and returns.

A stage is a function ``stage(ctx) -> StageResult``: it reads the scenario and the vehicle from the
:class:`StudyContext`, takes upstream results from ``ctx.value(name)`` (computed in this run, or reloaded
from their verified files when the stage was up to date), computes with the library, writes its files
through :meth:`StudyContext.write_json` / :meth:`StudyContext.write_csv` / :meth:`StudyContext.save_figure` and returns the library result
it produced, so that the next stage receives it instead of recomputing it.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from ..analysis.scenario import Scenario
from ..plotting import save_figure
from ..vehicle.dynamics import build_model
from .io import RunLog, file_sha256, write_stable_csv, write_stable_json

__all__ = ["StudyContext", "StageResult", "Stage"]


@dataclass
class StageResult:
    """What a stage produced: a summary line, its files (name -> SHA-256), its data and its library value."""

    name: str
    summary: str
    files: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict)
    value: Any = None
    exit_code: int = 0  #: 2 when the stage's main result failed its checks (the files are still written)


@dataclass(frozen=True)
class Stage:
    """A stage of a study: its name, the scenario sections its inputs hash covers, its files, how to run it
    and how to reload its value from its files."""

    name: str
    sections: tuple
    files: tuple
    run: Callable[["StudyContext"], StageResult]
    load: Callable[["StudyContext"], Any] | None = None
    needs: tuple = ()
    data: Callable[[], str] | None = None  #: more of its inputs (e.g. the digest of the data files it reads)


class StudyContext:
    """The scenario, the vehicle, the model, the output folder and the results handed between stages.

    Parameters
    ----------
    scenario : Scenario
    out : path
        Output folder (checked writable before any computation).
    stream : file
        Where progress lines go.
    progress : bool
        Show progress bars.
    """

    def __init__(self, scenario: Scenario, out: str | Path, *, stream=None, progress: bool = True, dof: int = 3):
        if isinstance(dof, bool) or dof not in (3, 6):
            raise ValueError(f"dof = {dof!r}; expected 3 or 6")
        self.dof = dof
        self.scenario = scenario
        self.out = Path(out)
        self.stream = stream or sys.stdout
        self.progress = progress
        self.vehicle = scenario.vehicle()
        self._model = None
        self._model6 = None
        self.values: dict[str, Any] = {}
        self.log = RunLog(self.out)
        self.loaders: dict[str, Callable] = {}
        self.files: dict[str, str] = {}
        #: a verified trim given by the caller (``--trim FILE``): the stages that start from the paper trim start
        #: from it instead of trimming (None: they trim)
        self.start_trim = None
        #: the case of ``start_trim`` (``"paper"``, ``"level"``, ``"turn"``, as its file names it) and the file it was
        #: read from (None: not given, or not from a file)
        self.start_trim_case: str | None = None
        self.start_trim_file: str | None = None

    @property
    def model(self):
        """The vehicle's model (built once; in six degrees of freedom when the context's ``dof`` is 6)."""
        if self._model is None:
            self._model = build_model(self.vehicle, dof=self.dof)
        return self._model

    @property
    def model6(self):
        """The vehicle's six-degree-of-freedom model (built once)."""
        if self.dof == 6:
            return self.model
        if self._model6 is None:
            self._model6 = build_model(self.vehicle, dof=6)
        return self._model6

    def start_trim_words(self, trim) -> tuple[str | None, str]:
        """The case of the trim a stage starts from and its words for a summary: the trim given to the context
        (``"the level trim at 10 m/s of FILE"``), else the paper trim that the stages solve or reload
        (``"the paper trim at 8 m/s"``).

        Parameters
        ----------
        trim : TrimResult
            The trim the stage starts from (``start_trim``, or the paper trim when none is given).
        """
        given = self.start_trim is not None
        case = self.start_trim_case if given else "paper"
        words = f"the {case} trim" if case else "the trim"
        speed = trim.means.get("airspeed") if getattr(trim, "means", None) else None
        if speed is not None:
            words += f" at {speed:.3g} m/s"
        if given and self.start_trim_file:
            words += f" of {self.start_trim_file}"
        return case, words

    def say(self, msg: str) -> None:
        """A progress line."""
        print(msg, file=self.stream, flush=True)

    def value(self, name: str):
        """The value of an upstream stage (reloaded from its files when it was not run in this process)."""
        if name not in self.values:
            loader = self.loaders.get(name)
            if loader is None:
                raise KeyError(f"stage {name!r} has produced no value in this study")
            self.values[name] = loader(self)
        return self.values[name]

    def load_needs(self, stage: "Stage") -> None:
        """Before ``stage`` runs: drop every value held and load those it needs from their files, so that a
        stage's output does not depend on whether its upstream ran in this process, another or an earlier run.

        Parameters
        ----------
        stage : Stage
            The stage about to run.
        """
        self.values.clear()
        for n in stage.needs:
            self.value(n)

    def write_json(self, name: str, data: dict) -> str:
        """Write ``out/name`` deterministically (wall times to the run log); returns its SHA-256."""
        digest = write_stable_json(self.out / name, data, self.log)
        self.files[name] = digest
        return digest

    def write_csv(self, name: str, header, rows) -> str:
        """Write the table ``out/name`` deterministically (its numbers to their reproducible digits); returns its
        SHA-256.

        Parameters
        ----------
        name : str
            The file's name.
        header : sequence of str
            The column names.
        rows : iterable of sequences
            The rows.
        """
        digest = write_stable_csv(self.out / name, header, rows)
        self.files[name] = digest
        return digest

    def save_figure(self, fig, name: str) -> str:
        """Save a figure to ``out/name``; returns its SHA-256."""
        save_figure(fig, self.out / name)
        digest = file_sha256(self.out / name)
        self.files[name] = digest
        return digest

    def take_files(self) -> dict:
        """The files written since the last call (name -> SHA-256)."""
        out, self.files = self.files, {}
        return out
