"""The study's scenario file (``problems/paper.toml``): the paper's numbers in one place, validated.

A scenario names its vehicle file and gives, section by section, the conditions of each stage of the
study. Fields ending in ``_deg`` are degrees in the file and radians in the loaded :class:`Scenario`
(their names lose the suffix; ``*_range_deg`` triples keep their count). ``[quick]`` holds overrides
(``section.key = value``) for the reduced run of the test suite.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from ..vehicle.file import ConfigError, load_vehicle
from ..vehicle.file import read_config_text as read_text

__all__ = ["Scenario", "load_scenario", "default_scenario_path"]

_NUM = (float, (int, float))
# section -> key -> (kind, low, high); kinds: "num", "int", "str", ("list", n or None), "range"
SCHEMA: dict[str, dict[str, tuple]] = {
    "study": {"vehicle": ("str",)},
    "sweep": {"speed_mps": ("num", 0.1, 100), "frequency_hz": ("num", 0.1, 100), "axis_angle_deg": ("num", -90, 90),
              "amplitudes_deg": (("list", None), 0, 89), "twist_range_deg": ("range", 0, 89),
              "phase_range_deg": ("range", -720, 720), "strips": ("int", 1, 200), "samples": ("int", 16, 4096)},
    "trim": {"tail_pitch_deg": ("num", -60, 60), "untrimmed_tail_pitch_deg": ("num", -60, 60),
             "airspeed_mps": ("num", 0.1, 100), "alpha_deg": ("num", -45, 45), "altitude_m": ("num", -1e4, 1e5),
             "flight_duration_s": ("num", 0.0, 3600), "level_airspeed_mps": ("num", 0.1, 100)},
    "calibration": {"tail_pitch_deg": ("num", -60, 60), "airspeed_mps": ("num", 0.1, 100),
                    "start_twist_phase_deg": (("list", None), 0, 720),
                    "start_mass_centre_x_m": (("list", None), -5, 5)},
    "trim_curve": {"speeds_mps": ("range", 0.1, 100)},
    "branches": {"parameter": ("str",), "from_deg": ("num", -90, 90), "to_deg": ("num", -90, 90)},
    "modes": {"paper_short_period_s": ("num", 0, 1e3), "paper_long_period_s": ("num", 0, 1e3),
              "continuation_steps": ("int", 1, 100)},
    "levelup": {"target_altitude_m": ("num", -1e4, 1e5), "duration_s": ("num", 0.01, 3600),
                "step_times_s": (("list", 2), 0, 3600), "replay_steps_deg": (("list", 2), -60, 60)},
    "simulate": {"tail_pitch_deg": ("num", -60, 60), "airspeed_mps": ("num", 0.1, 100), "alpha_deg": ("num", -45, 45),
                 "duration_s": ("num", 0.01, 3600)},
    "stabilize": {"gust_amplitude_mps": ("num", 0, 50), "gust_duration_s": ("num", 0.001, 100),
                  "gust_start_s": ("num", 0, 3600), "mass_error": ("num", 0, 0.9),
                  "mass_centre_error_m": ("num", 0, 1)},
}


def default_scenario_path() -> Path:
    """The shipped scenario of the source paper (``problems/paper.toml``)."""
    return Path(str(resources.files("ornithopter_ocp") / "data" / "paper.toml"))


class _Section(dict):
    """A scenario section: a read-only mapping with attribute access (SI, radians)."""

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(f"scenario section has no field {name!r}; it has {sorted(self)}") from None

    def __setitem__(self, key, value):  # pragma: no cover - immutability guard
        raise TypeError("scenario sections are read-only")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: sections of SI values (``*_deg`` converted to radians, suffix dropped)."""

    sections: Mapping[str, _Section]
    source: str
    vehicle_path: Path
    quick: bool = False
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def __getattr__(self, name: str) -> _Section:
        sections = object.__getattribute__(self, "sections")
        if name in sections:
            return sections[name]
        raise AttributeError(f"scenario has no section {name!r}; it has {sorted(sections)}")

    def vehicle(self):
        """The scenario's vehicle, loaded and validated."""
        return load_vehicle(self.vehicle_path)

    def override(self, section: str, **values) -> "Scenario":
        """A copy with some fields of one section replaced (None values are skipped).

        Parameters
        ----------
        section : str
            The section's name.
        **values
            Its fields, in the section's SI units.
        """
        given = {k: v for k, v in values.items() if v is not None}
        sections = dict(self.sections)
        sections[section] = _Section({**self.sections[section], **given})
        raw = dict(self.raw)
        raw[section] = {**raw.get(section, {}), **given}
        return replace(self, sections=sections, raw=raw)

    def stage_inputs(self, *names: str) -> dict:
        """The raw (file-unit) values of some sections, for a stage's input hash."""
        return {n: self.raw.get(n, {}) for n in names}


def _check(source: str, section: str, key: str, value: Any, spec: tuple) -> Any:
    kind = spec[0]
    where = f"{source}: key '{section}.{key}' = {value!r}"

    def num(v, lo, hi, integer=False):
        ok = isinstance(v, int) if integer else isinstance(v, (int, float))
        if isinstance(v, bool) or not ok or not math.isfinite(v) or not lo <= v <= hi:
            raise ConfigError(f"{where}; expected {'an integer' if integer else 'a number'} in [{lo:g}, {hi:g}]")
        return int(v) if integer else float(v)

    if kind == "str":
        if not isinstance(value, str) or not value:
            raise ConfigError(f"{where}; expected a non-empty string")
        return value
    if kind in ("num", "int"):
        return num(value, spec[1], spec[2], kind == "int")
    if kind == "range":
        if not isinstance(value, list) or len(value) != 3:
            raise ConfigError(f"{where}; expected [start, stop, count]")
        lo, hi = num(value[0], spec[1], spec[2]), num(value[1], spec[1], spec[2])
        count = num(value[2], 1, 100_000, integer=True)
        if hi < lo:
            raise ConfigError(f"{where}; expected start <= stop")
        return (lo, hi, count)
    n = kind[1]
    if not isinstance(value, list) or not value or (n is not None and len(value) != n):
        raise ConfigError(f"{where}; expected a list of {n if n else 'one or more'} numbers")
    return tuple(num(v, spec[1], spec[2]) for v in value)


def _convert(key: str, value: Any) -> tuple[str, Any]:
    if key.endswith("_range_deg"):
        return key[: -len("_deg")], (math.radians(value[0]), math.radians(value[1]), value[2])
    if key.endswith("_deg"):
        name = key[: -len("_deg")]
        return name, tuple(math.radians(v) for v in value) if isinstance(value, tuple) else math.radians(value)
    return key, value


def _apply_quick(source: str, data: dict) -> dict:
    quick = data.get("quick", {})
    if not isinstance(quick, dict):
        raise ConfigError(f"{source}: [quick] must be a table of section.key overrides")
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items() if k != "quick"}
    for section, table in quick.items():
        if section not in SCHEMA or not isinstance(table, dict):
            raise ConfigError(f"{source}: unknown [quick] override '{section}'; expected section.key entries")
        out.setdefault(section, {}).update(table)
    return out


def load_scenario(path: str | Path | None = None, *, quick: bool = False) -> Scenario:
    """Load and validate a scenario file.

    Parameters
    ----------
    path : path, optional
        The scenario file (the shipped ``paper.toml`` by default).
    quick : bool
        Apply the file's ``[quick]`` overrides.

    Raises
    ------
    ConfigError
        Naming the file, the key, the value and what was expected; also when the vehicle file it names
        is invalid.
    """
    p = Path(path) if path is not None else default_scenario_path()
    text = read_text(p, "scenario")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML ({exc})") from exc
    for section in data:
        if section not in SCHEMA and section != "quick":
            raise ConfigError(f"{p}: unknown section [{section}]; expected one of {sorted([*SCHEMA, 'quick'])}")
    if quick:
        data = _apply_quick(str(p), data)
    sections = {}
    raw = {}
    for section, keys in SCHEMA.items():
        table = data.get(section)
        if not isinstance(table, dict):
            raise ConfigError(f"{p}: missing section [{section}]" if table is None
                              else f"{p}: [{section}] must be a table")
        for key in table:
            if key not in keys:
                raise ConfigError(f"{p}: unknown key '{section}.{key}'; expected one of {sorted(keys)}")
        values = {}
        for key, spec in keys.items():
            if key not in table:
                raise ConfigError(f"{p}: missing key '{section}.{key}'")
            name, v = _convert(key, _check(str(p), section, key, table[key], spec))
            values[name] = v
        sections[section] = _Section(values)
        raw[section] = dict(table)
    vpath = Path(sections["study"].vehicle)
    if not vpath.is_absolute():
        vpath = (p.resolve().parent / vpath) if (p.resolve().parent / vpath).exists() else (p.parent / vpath)
    scen = Scenario(sections=sections, source=str(p), vehicle_path=vpath, quick=quick, raw=raw)
    scen.vehicle()  # validate the vehicle file now, before any computation
    return scen
