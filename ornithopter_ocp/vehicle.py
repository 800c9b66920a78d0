"""Vehicle description: frozen dataclasses in SI units, loaded from a validated TOML file.

The TOML file is the only place where angles appear in degrees (fields named ``*_deg``);
every dataclass field is SI (metres, kilograms, seconds, radians).
"""

from __future__ import annotations

import dataclasses
import math
import os
import stat
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

from .vehicle_schema import (DEFAULT_LIMITS, LIMIT_KEYS, LIMITED_KEYS, SCHEMA, ConfigError, expectation,
                             parse_limits, validate_value)

__all__ = [
    "ConfigError",
    "Wing",
    "Tail",
    "Body",
    "Air",
    "AeroSettings",
    "Flapping",
    "Limits",
    "Vehicle",
    "load_vehicle",
    "default_config_path",
    "vehicle_from_dict",
    "write_values",
    "validate_value",
]

#: the largest vehicle file read [bytes]
MAX_FILE_BYTES = 1 << 20


@dataclass(frozen=True, kw_only=True)
class Wing:
    """One of two identical rectangular wings (SI units)."""

    span: float  #: tip-to-tip span b [m]
    aspect_ratio: float  #: AR = b^2 / S [-]
    root_x: float  #: body x of the leading edge at the root [m]
    mass: float  #: mass of one wing [kg]
    mass_centre_span_fraction: float  #: mass centre at this fraction of the semi-span [-]
    mass_centre_chord_fraction: float  #: mass centre at this fraction of the chord behind the LE [-]
    incidence: float  #: built-in incidence theta_w [rad]

    @property
    def chord(self) -> float:
        """Chord c = b / AR [m]."""
        return self.span / self.aspect_ratio

    @property
    def semispan(self) -> float:
        """Semi-span s_tip = b / 2 [m]."""
        return 0.5 * self.span

    @property
    def area(self) -> float:
        """Planform area of both wings S = b c [m^2]."""
        return self.span * self.chord


@dataclass(frozen=True, kw_only=True)
class Tail:
    """All-moving horizontal tail, a flat plate pitched about its quarter chord (SI units)."""

    span: float  #: [m]
    chord: float  #: [m]
    hinge_x: float  #: body x of the hinge (quarter chord) [m]
    hinge_z: float  #: body z of the hinge [m]
    mass: float  #: [kg], lumped at the hinge
    downwash_gradient: float  #: d(epsilon)/d(alpha) [-]

    @property
    def area(self) -> float:
        """Planform area [m^2]."""
        return self.span * self.chord

    @property
    def aspect_ratio(self) -> float:
        """Aspect ratio [-]."""
        return self.span / self.chord


@dataclass(frozen=True, kw_only=True)
class Body:
    """Fuselage, motor and battery as one rigid mass with a drag area (SI units)."""

    length: float  #: [m]
    mass: float  #: [kg]
    radius_of_gyration: float  #: about its own mass centre [m]
    mass_centre_x: float  #: body x of the mass centre [m] (calibration parameter)
    mass_centre_z: float  #: body z of the mass centre [m] (positive below the hinge)
    drag_area: float  #: reference area of the drag coefficient [m^2]
    drag_coefficient: float  #: [-]


@dataclass(frozen=True, kw_only=True)
class Air:
    """Atmosphere (constant density)."""

    density: float  #: [kg/m^3]
    kinematic_viscosity: float  #: [m^2/s]
    gravity: float  #: [m/s^2]


@dataclass(frozen=True, kw_only=True)
class AeroSettings:
    """Strip-theory settings and section coefficients (SI, radians)."""

    strips: int  #: spanwise strips per wing
    zero_lift_angle: float  #: alpha0 [rad]
    leading_edge_suction_efficiency: float  #: eta_s [-]
    stall_angle: float  #: alpha_stall [rad]
    cross_flow_drag_coefficient: float  #: Cd_cf (delaurier1993 separated flow) [-]
    normal_force_coefficient_90: float  #: C_N at 90 deg (extended model) [-]
    moment_coefficient_ac: float  #: C_mac [-]
    stall_blend_width: float  #: width of the smooth stall blend [rad]
    dynamic_stall_coefficient: float  #: xi of the dynamic-stall delay [-]


@dataclass(frozen=True, kw_only=True)
class Flapping:
    """Default flapping and twist schedule (paper eqs. 1-3), SI and radians."""

    frequency: float  #: f [Hz]
    amplitude: float  #: theta1_max [rad]
    twist_amplitude: float  #: beta0_max [rad]
    twist_phase: float  #: psi [rad]
    axis_angle: float  #: theta_a [rad] (used by the frozen-stream wing evaluations)


@dataclass(frozen=True)
class Limits:
    """Bounds of the model quantities a solver may vary (SI, radians): name -> (low, high)."""

    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    def of(self, name: str) -> tuple[float, float]:
        """Bounds of ``name`` (unbounded when the vehicle gives none)."""
        return tuple(self.bounds.get(name, (-math.inf, math.inf)))

    def to_json(self) -> dict:
        """name -> [low, high]."""
        return {k: list(v) for k, v in self.bounds.items()}


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """The whole vehicle: geometry, masses, air, aerodynamic settings, default kinematics and limits.

    Attributes
    ----------
    wing : Wing
        Wing geometry and mass.
    tail : Tail
        Tail geometry and mass.
    body : Body
        Body mass and inertia.
    air : Air
        The atmosphere (density, kinematic viscosity, gravity).
    aero : AeroSettings
        Aerodynamic settings.
    flapping : Flapping
        Default kinematics.
    limits : Limits
        Bounds of the tail pitch and the parameters.
    source : str
        Where the vehicle was read from.
    """

    wing: Wing
    tail: Tail
    body: Body
    air: Air
    aero: AeroSettings
    flapping: Flapping
    limits: Limits = field(default_factory=Limits)
    source: str = field(default="<memory>", compare=False)

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return self.body.mass + 2.0 * self.wing.mass + self.tail.mass

    @property
    def weight(self) -> float:
        """Weight m g [N]."""
        return self.mass * self.air.gravity

    def replace(self, **sections: Any) -> "Vehicle":
        """Return a copy with whole sections or section fields replaced.

        ``vehicle.replace(body={"mass_centre_x": -0.02})`` replaces one field of a section;
        ``vehicle.replace(body=new_body)`` replaces the section.
        """
        changes = {}
        for name, value in sections.items():
            current = getattr(self, name)
            if isinstance(value, dict):
                changes[name] = dataclasses.replace(current, **value)
            else:
                changes[name] = value
        return dataclasses.replace(self, **changes)


_SECTION_CLASSES = {
    "wing": Wing,
    "tail": Tail,
    "body": Body,
    "air": Air,
    "aero": AeroSettings,
    "flapping": Flapping,
}

# TOML key -> dataclass field name (unit suffix dropped; *_deg converted to radians)
_SUFFIXES = ("_deg", "_m2_s", "_kg_m3", "_m_s2", "_m2", "_kg", "_hz", "_m")


def _field_name(key: str) -> str:
    for suffix in _SUFFIXES:
        if key.endswith(suffix):
            return key[: -len(suffix)]
    return key


def default_config_path() -> Path:
    """Path of the shipped reference vehicle ``cybird_p1.toml``."""
    return Path(str(resources.files("ornithopter_ocp") / "data" / "cybird_p1.toml"))


def _limit_bounds(values: dict, file_bounds: dict) -> dict[str, tuple[float, float]]:
    """Model bounds (SI) from the file's [limits], with defaults for the ones it leaves out."""
    fl = values["flapping"]
    defaults = dict(DEFAULT_LIMITS)
    defaults["frequency_hz"] = (0.25 * fl["frequency"], 4.0 * fl["frequency"])
    length = values["body"]["length"]
    defaults["mass_centre_x_m"] = (-length, length)
    out = {}
    for key, (name, degrees) in LIMIT_KEYS.items():
        lo, hi = file_bounds.get(key, defaults[key])
        out[name] = (math.radians(lo), math.radians(hi)) if degrees else (lo, hi)
    return out


def _read_sections(data: dict[str, Any], source: str, plausible: dict) -> dict[str, dict[str, Any]]:
    values: dict[str, dict[str, Any]] = {}
    for section, keys in SCHEMA.items():
        if section not in data:
            raise ConfigError(f"{source}: missing section [{section}]")
        table = data[section]
        if not isinstance(table, dict):
            raise ConfigError(f"{source}: [{section}] must be a table, got {table!r}")
        for key in table:
            if key not in keys:
                raise ConfigError(
                    f"{source}: unknown key '{section}.{key}' = {table[key]!r}; expected one of {sorted(keys)}"
                )
        out = {}
        for key, (typ, check, plaus) in keys.items():
            if key not in table:
                raise ConfigError(f"{source}: missing key '{section}.{key}'; expected {expectation(check)}")
            name = f"{section}.{key}"
            v = validate_value(f"{source}", name, table[key], typ, check, plausible.get(name, plaus))
            out[key] = v
        values[section] = out
    return values


def vehicle_from_dict(data: dict[str, Any], source: str = "<memory>") -> Vehicle:
    """Validate a nested mapping (as read from TOML) and build a :class:`Vehicle`.

    Parameters
    ----------
    data : dict
        The nested mapping.
    source : str
        Where it came from (named in error messages).

    Raises
    ------
    ConfigError
        On an unknown or missing section or key, a wrong type, a non-finite value, a value outside its
        range or its plausible range, or a stored value outside its [limits] bound; the message names
        the source, the key, the value and the expectation.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: expected a table of sections, got {type(data).__name__}")
    for section in data:
        if section not in SCHEMA and section != "limits":
            raise ConfigError(
                f"{source}: unknown section [{section}]; expected one of {sorted([*SCHEMA, 'limits'])}"
            )
    file_bounds, plausible = parse_limits(source, data.get("limits"))
    raw = _read_sections(data, source, plausible)
    for name, limit_key in LIMITED_KEYS.items():
        section, key = name.split(".")
        lo, hi = file_bounds.get(limit_key, DEFAULT_LIMITS.get(limit_key, (-math.inf, math.inf)))
        v = raw[section][key]
        if not lo <= v <= hi:
            raise ConfigError(f"{source}: key '{name}' = {v!r}; expected a number in [{lo:g}, {hi:g}] "
                              f"(its bound limits.{limit_key})")
    values = {section: {_field_name(k): (math.radians(v) if k.endswith("_deg") else v) for k, v in table.items()}
              for section, table in raw.items()}
    sections = {name: cls(**values[name]) for name, cls in _SECTION_CLASSES.items()}
    vehicle = Vehicle(**sections, limits=Limits(_limit_bounds(values, file_bounds)), source=source)
    total = values["vehicle"]["total_mass"]
    if abs(vehicle.mass - total) > 1e-9 * max(1.0, total):
        raise ConfigError(
            f"{source}: key 'vehicle.total_mass_kg' = {total!r} does not equal the sum of the parts "
            f"(body + 2 wings + tail = {vehicle.mass!r} kg); expected them to agree"
        )
    return vehicle


def _read_config_text(p: Path) -> str:
    """The text of a regular UTF-8 file of at most :data:`MAX_FILE_BYTES` (a FIFO or device is refused
    before it is opened)."""
    try:
        st = os.stat(p)
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the vehicle file ({exc.strerror})") from exc
    if not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise ConfigError(f"{p}: cannot read the vehicle file ({kind}); expected a TOML file")
    if st.st_size > MAX_FILE_BYTES:
        raise ConfigError(f"{p}: {st.st_size} bytes; expected a vehicle file of at most {MAX_FILE_BYTES} bytes")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the vehicle file ({exc.strerror})") from exc
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not UTF-8 text (byte {exc.start}); expected a UTF-8 TOML file") from exc


def load_vehicle(path: str | Path | None = None) -> Vehicle:
    """Load and validate a vehicle TOML file.

    Parameters
    ----------
    path : str or Path, optional
        The file; the shipped ``cybird_p1.toml`` when omitted.

    Returns
    -------
    Vehicle

    Raises
    ------
    ConfigError
        If the file is missing, is not valid TOML, or any value is invalid (see
        :func:`vehicle_from_dict`).
    """
    p = Path(path) if path is not None else default_config_path()
    if str(path) == "":
        raise ConfigError("'': expected the path of a vehicle TOML file")
    text = _read_config_text(p)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML ({exc})") from exc
    return vehicle_from_dict(data, source=str(p))


def write_values(path: str | Path, updates: dict[str, float]) -> Path:
    """Change ``section.key = value`` lines of a vehicle TOML file in place, keeping its comments.

    Parameters
    ----------
    path : path
        The TOML file.
    updates : dict
        ``"section.key" -> value`` (the file's units: ``*_deg`` in degrees).

    The result is validated (loaded) before it replaces the file, atomically.
    """
    import re

    from .results import atomic_write_text

    p = Path(path).resolve()
    lines = p.read_text().splitlines(keepends=True)
    section = None
    done = set()
    for i, line in enumerate(lines):
        m = re.match(r"\s*\[([A-Za-z_]+)\]", line)
        if m:
            section = m.group(1)
            continue
        m = re.match(r"(\s*)([A-Za-z_0-9]+)(\s*=\s*)([^#\n]*?)(\s*)(#.*)?(\n?)$", line)
        if m and f"{section}.{m.group(2)}" in updates:
            key = f"{section}.{m.group(2)}"
            comment = m.group(6) or ""
            lines[i] = f"{m.group(1)}{m.group(2)}{m.group(3)}{updates[key]!r}{m.group(5) or ' '}{comment}{m.group(7)}"
            done.add(key)
    missing = set(updates) - done
    if missing:
        raise ConfigError(f"{p}: keys {sorted(missing)} not found")
    text = "".join(lines)
    vehicle_from_dict(tomllib.loads(text), source=str(p))
    atomic_write_text(p, text)
    return p
