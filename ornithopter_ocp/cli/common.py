"""What every subcommand's handler shares: the flags checked before any computation, the scenario and study
context of the flags, and the summary-or-JSON output."""

from __future__ import annotations

import functools
import json
import math
import sys
import tomllib
from dataclasses import replace
from pathlib import Path

from ..analysis.scenario import default_scenario_path, load_scenario
from ..core.io import to_jsonable
from ..study.context import StudyContext
from ..study.reproduce import check_output_folder
from ..vehicle.file import load_vehicle

__all__ = ["LIMITS", "MAX_SWEEP_POINTS", "check_number", "check_args", "scenario_of", "context_of", "emit", "override",
           "shipped_value", "scenario_default", "DEFAULT_OUT", "GUARDED_OUT_COMMANDS", "default_out"]

#: plausibility limits of command-line numbers: flag -> (low, high, unit); ``--samples`` from 16 per cycle (measured
#: on the reference wing: 2 samples miss the mean lift by 7 %, 8 by 2.6 %, 16 by 0.03 %)
LIMITS = {
    "speed": (0.1, 100.0, "m/s"), "frequency": (0.1, 100.0, "Hz"), "duration": (0.01, 3600.0, "s"),
    "altitude": (-1e4, 1e5, "m"), "target_altitude": (-1e4, 1e5, "m"), "steps_per_period": (8, 4096, ""),
    "strips": (1, 200, ""), "samples": (16, 20000, ""), "threads": (1, 64, ""), "intervals": (1, 2000, ""),
    "degree": (1, 9, ""), "intervals_per_beat": (1, 64, ""), "delta_range_deg": (0.1, 60.0, "deg"),
    "rate_limit_deg_s": (0.1, 3600.0, "deg/s"), "continuation_steps": (1, 100, ""),
    "tail_pitch_deg": (-60.0, 60.0, "deg"), "alpha_deg": (-45.0, 45.0, "deg"), "amplitude_deg": (0.0, 89.0, "deg"),
    "twist_deg": (0.0, 89.0, "deg"), "phase_deg": (-720.0, 720.0, "deg"), "axis_angle_deg": (-90.0, 90.0, "deg"),
    "incidence_deg": (-30.0, 30.0, "deg"), "from_deg": (-90.0, 90.0, "deg"), "to_deg": (-90.0, 90.0, "deg"),
    "jobs": (1, 64, ""), "rudder_deg": (-60.0, 60.0, "deg"), "flap_differential_deg": (-45.0, 45.0, "deg"),
    "roll_deg": (-80.0, 80.0, "deg"), "sideslip_deg": (-45.0, 45.0, "deg"),
    "turn_rate_deg_s": (-720.0, 720.0, "deg/s"), "max_turn_rate_deg_s": (0.1, 720.0, "deg/s"),
    "turn_step_deg_s": (0.1, 90.0, "deg/s"), "heading_change_deg": (-180.0, 180.0, "deg"),
    "duration_s": (0.5, 600.0, "s"), "free_duration": (0.01, 3600.0, "s"),
    "amplitudes_deg": (0.0, 89.0, "deg"), "replay_steps_deg": (-60.0, 60.0, "deg"),
    "max_iter": (1, 1000, ""),
    "start_altitude": (-1e4, 1e5, "m"), "gust_amplitude": (0.0, 50.0, "m/s"), "gust_duration": (0.001, 100.0, "s"),
    "gust_start": (0.0, 3600.0, "s"), "max_pitch_deg": (0.01, 90.0, "deg"), "max_u": (1e-3, 100.0, "m/s"),
    "max_w": (1e-3, 100.0, "m/s"), "max_pitch_rate_deg_s": (0.01, 3600.0, "deg/s"),
    "max_tail_pitch_deg": (0.01, 90.0, "deg"),
}
#: the limits of each range flag's START and STOP (the key in LIMITS)
RANGE_LIMITS = {"speeds": "speed", "twist_range_deg": "twist_deg", "phase_range_deg": "phase_deg"}
#: the largest sweep grid (points)
MAX_SWEEP_POINTS = 1_000_000


#: how a help text names the default of ``--speed`` in level flight (followed by its value)
LEVEL_AIRSPEED = "the scenario's level airspeed"


@functools.lru_cache(maxsize=1)
def _shipped_scenario() -> dict:
    """The shipped scenario file's tables, as written (file units)."""
    return tomllib.loads(default_scenario_path().read_text())


def shipped_value(section: str, key: str):
    """A value of the shipped scenario (``problems/paper.toml``) as its file gives it (degrees in ``*_deg`` keys)."""
    return _shipped_scenario()[section][key]


def scenario_default(section: str, key: str, unit: str = "", *, words: str = "scenario") -> str:
    """``"default: scenario, 8 m/s"``: a help text's default that a scenario gives, with the shipped scenario's value
    (a range ``[start, stop, count]`` as ``"0 to 40 deg, 41 values"``, a list as ``"30, 45 deg"``).

    Parameters
    ----------
    section, key : str
        The scenario's table and key (``"trim"``, ``"level_airspeed_mps"``).
    unit : str
        The value's unit as the flag takes it (``"m/s"``; empty for a count or a name).
    words : str
        How the help names the default before its value.
    """
    v = shipped_value(section, key)
    if isinstance(v, list) and (key.endswith("_range_deg") or key == "speeds_mps"):
        text = f"{v[0]:g} to {v[1]:g}{' ' + unit if unit else ''}, {v[2]:g} values"
    else:
        text = ", ".join(f"{x:g}" if isinstance(x, (int, float)) else str(x) for x in (v if isinstance(v, list)
                                                                                      else [v]))
        text += f" {unit}" if unit else ""
    return f"default: {words}, {text}"


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def check_number(name: str, value) -> None:
    """Raise ValueError naming the flag unless ``value`` (or each of a list) is a finite number within
    :data:`LIMITS`.

    Parameters
    ----------
    name : str
        The flag's key in :data:`LIMITS` (``"speed"`` for ``--speed``).
    value : float or list of float or None
        Its value (None: not given).
    """
    lo, hi, unit = LIMITS[name]
    values = value if isinstance(value, (list, tuple)) else [value]
    for v in values:
        if v is None:
            continue
        if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
            raise ValueError(f"{_flag(name)} = {v!r}; expected a number in [{lo:g}, {hi:g}]{' ' + unit if unit else ''}")


def check_args(args) -> None:
    """Reject implausible numbers and unusable output folders before any computation (ValueError naming the
    flag, its value and what was expected)."""
    for name in LIMITS:
        if hasattr(args, name):
            check_number(name, getattr(args, name))
    for rng in ("twist_range_deg", "phase_range_deg", "speeds"):
        v = getattr(args, rng, None)
        if v is not None:
            lo, hi, n = v
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi) or n != int(n) or not 1 <= n <= 10_000:
                raise ValueError(f"{_flag(rng)} {v}; expected START <= STOP and an integer COUNT in [1, 10000]")
            if rng != "speeds" and (n < 2 or lo == hi):  # an axis of the sweep's contour maps
                raise ValueError(f"{_flag(rng)} {lo:g} {hi:g} {n:g}; expected START < STOP and COUNT >= 2 (an axis "
                                 "of the sweep's contour maps)")
            a, b, unit = LIMITS[RANGE_LIMITS[rng]]
            if not (a <= lo and hi <= b):
                raise ValueError(f"{_flag(rng)} {lo:g} {hi:g} {n:g}; expected START and STOP in [{a:g}, {b:g}] {unit}")
    for lo_name, hi_name in (("from_deg", "to_deg"), ("from_value", "to_value")):
        lo, hi = getattr(args, lo_name, None), getattr(args, hi_name, None)
        if lo is not None and hi is not None and not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            flags = ("--from-deg", "--to-deg") if lo_name == "from_deg" else ("--from", "--to")
            raise ValueError(f"{flags[0]} {lo:g} {flags[1]} {hi:g}; expected finite values with {flags[0]} < {flags[1]}")
    _check_trim_file_args(args)
    _check_case_of_trim(args)
    if getattr(args, "case", None) == "paper" and getattr(args, "speed", None) is not None \
            and getattr(args, "command", "") in ("trim", "modes", "levelup"):
        raise ValueError(f"--speed {args.speed:g} with --case paper; the paper case's airspeed is its outcome: "
                         "--speed sets the level cruise, --case level")
    _check_turn_args(args)
    if getattr(args, "command", "") == "turn" and args.heading_change_deg == 0:
        raise ValueError("--heading-change-deg = 0; expected a change with 0 < |H| <= 180 deg (right turn +)")
    if getattr(args, "command", "") in GUARDED_OUT_COMMANDS and args.out is None:
        args.out = default_out()
    if getattr(args, "out", None) is not None:
        check_output_folder(args.out)
    if getattr(args, "write", None) is not None:
        load_vehicle(args.write)


def _check_turn_args(args) -> None:
    """``--case turn`` needs six degrees of freedom and, for a trim, the turn rate; the turn rate needs the case."""
    command, case = getattr(args, "command", ""), getattr(args, "case", None)
    rate = getattr(args, "turn_rate_deg_s", None)
    if case == "turn" and command in ("trim", "modes") and getattr(args, "trim", None) is None:  # else the file's
        if getattr(args, "dof", 3) != 6:
            raise ValueError(f"--case turn needs the six-degree-of-freedom model; expected --dof 6 (got --dof "
                             f"{getattr(args, 'dof', 3)})")
        if rate is None:
            raise ValueError("--case turn needs --turn-rate-deg-s R (the mean heading rate, right turn +)")
    elif rate is not None:
        raise ValueError(f"--turn-rate-deg-s {rate:g} without --case turn; expected --case turn --dof 6")


def _check_trim_file_args(args) -> None:
    """``--trim FILE`` fixes the trim: the flags that would define another one are refused with it."""
    if getattr(args, "trim", None) is None:
        return
    if not Path(args.trim).is_file():
        raise ValueError(f"--trim {args.trim}: no such file; expected the JSON of 'trim --json --out'")
    given = [f for f in ("speed", "start_altitude", "turn_rate_deg_s") if getattr(args, f, None) is not None]
    if given:
        raise ValueError(f"--trim {args.trim} with {', '.join(_flag(f) for f in given)}; the trim file fixes the trim "
                         "(its case, speed and altitude): give one or the other")


#: the output folder of the commands that may be run without ``--out`` (relative to the working folder)
DEFAULT_OUT = "results"
#: the commands whose ``--out`` may be left out (a default kept for the scripts that rely on it)
GUARDED_OUT_COMMANDS = ("track", "turn")


def _study_results(folder: Path) -> str | None:
    """Why ``folder`` is a study's results folder, which a command's files would overwrite (None: it is not)."""
    if (folder / "manifest.json").is_file():
        return "holds a study's results (the manifest.json of 'reproduce')"
    repo = Path(__file__).resolve().parents[2]  # the source checkout this package runs from, if it is one
    if (repo / ".git").exists() and folder.resolve() == (repo / DEFAULT_OUT).resolve():
        return "is the repository's tracked results folder"
    return None


def default_out() -> Path:
    """The output folder of a command without ``--out`` (``track``, ``turn``): ``./results``, unless that folder is a
    study's results (the tracked ``results/`` of the repository, or any folder with the manifest of ``reproduce``),
    which the command's files would overwrite: then ``--out`` is required (ValueError saying so)."""
    out = Path(DEFAULT_OUT)
    why = _study_results(out)
    if why is not None:
        raise ValueError(f"--out not given, and its default {out.absolute()} {why}; expected --out DIR for this "
                         f"command's files (--out {DEFAULT_OUT} to write there anyway)")
    return out


#: commands whose ``--case`` defaults to None: the paper case without ``--trim``, the trim file's case with it
CASE_OF_TRIM_COMMANDS = ("modes", "levelup")


def _trim_file_case(path) -> str | None:
    """The ``case`` a trim file names (None: unreadable or none; reading it as a trim refuses it later, saying why)."""
    try:
        d = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    return d.get("case") if isinstance(d, dict) and isinstance(d.get("case"), str) else None


def _check_case_of_trim(args) -> None:
    """``--case`` of a command that also takes ``--trim FILE``: without the file, the paper case when not given; with
    it, the file's case, and a ``--case`` that disagrees with the file is refused naming both."""
    if getattr(args, "command", "") not in CASE_OF_TRIM_COMMANDS:
        return
    if getattr(args, "trim", None) is None:
        if args.case is None:
            args.case = "paper"
        return
    theirs = None if args.case is None else _trim_file_case(args.trim)
    if theirs is not None and theirs != args.case:
        raise ValueError(f"--trim {args.trim} with --case {args.case}; the trim file is a trim of --case {theirs} and "
                         "fixes the trim (its case, speed and altitude): give one or the other")


def scenario_of(args):
    """The scenario of ``--scenario``, with the vehicle file of ``--config`` when given (both checked)."""
    scen = load_scenario(getattr(args, "scenario", None))
    if getattr(args, "config", None) is not None:
        load_vehicle(args.config)
        scen = replace(scen, vehicle_path=Path(args.config))
    return scen


def context_of(args, scen=None):
    """The study context of the flags: output folder, scenario, progress; the summary goes to stderr with --json."""
    return StudyContext(scen or scenario_of(args), args.out, stream=sys.stderr if getattr(args, "json", False)
                        else sys.stdout, progress=not getattr(args, "no_progress", False),
                        dof=getattr(args, "dof", 3))


def emit(args, summary: str, data) -> None:
    """Print ``data`` as one JSON line with --json, else the summary."""
    if getattr(args, "json", False):
        print(json.dumps(to_jsonable(data)))
    else:
        print(summary)


def override(scen, section: str, **values):
    """A scenario with some fields of one section replaced (skipping None)."""
    return scen.override(section, **values)
