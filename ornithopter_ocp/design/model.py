"""Design keys and the design model: the vehicle-file keys a design study varies, and a vehicle model in
which the chosen geometry keys are CasADi parameters.

Every design key is a key of the vehicle file (``body.mass_centre_x_m``, ``tail.hinge_x_m``,
``flapping.frequency_hz``, ...; degrees where the key says ``_deg``). It is of one of three kinds:

* ``parameter``: already a parameter of the model (``flapping.*`` kinematics, ``wing.incidence_deg``,
  ``body.mass_centre_x_m``): a design only changes the parameter vector;
* ``geometry``: a number the physics code uses only in arithmetic (tail size, arm and mass, body
  masses, inertia, drag, air density, ...). :func:`build_design_model` builds the vehicle's equations
  with these fields as CasADi symbols and appends them to the parameters, so one model (one compiled
  library) serves every design of a map and its derivatives with respect to them are exact;
* ``rebuild``: a number the model is built from (wing span and aspect ratio set the strips, the wing
  root enters an inner Function of the cycle-mean angle; the
  stall table; the body length sets default bounds): each design builds its own model.

The equations are those of :func:`ornithopter_ocp.vehicle.dynamics.build_model`; the glue that assembles
them is repeated here with the extra parameters (``tests/test_design.py`` checks that the design model
equals ``build_model`` of the vehicle with the changed value, at random states, to rounding).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..core.codegen import function_key
from ..core.model import ModelDescription, Variable
from ..vehicle.aero.common import strips_of
from ..vehicle.dynamics import PARAM_NAMES, PARAM_UNITS, Model, build_model, describe
from ..vehicle.equations import flight_functions
from ..vehicle.file import Vehicle, vehicle_from_dict
from ..vehicle.kinematics import SINUSOID
from ..vehicle.schema import LIMIT_KEYS, LIMITED_KEYS, OPTIONAL_KEYS, OPTIONAL_SECTIONS, SCHEMA, ConfigError

__all__ = ["DesignKey", "design_key", "design_keys", "valid_design_keys", "build_design_model", "design_p",
           "design_vehicle", "check_key_value", "PARAMETER_KEYS", "GEOMETRY_KEYS"]

#: vehicle-file keys that are parameters of the model -> the parameter
PARAMETER_KEYS = {"flapping.frequency_hz": "frequency", "flapping.amplitude_deg": "amplitude",
                  "flapping.twist_amplitude_deg": "twist_amplitude", "flapping.twist_phase_deg": "twist_phase",
                  "wing.incidence_deg": "incidence", "body.mass_centre_x_m": "mass_centre_x"}
#: vehicle-file keys used by the physics only in arithmetic: parameters of the design model.
#: ``wing.incidence_deg`` is both: the wing's incidence is the parameter ``incidence`` and the tail's
#: downwash reads the vehicle's incidence.
GEOMETRY_KEYS = ("tail.span_m", "tail.chord_m", "tail.hinge_x_m", "tail.hinge_z_m", "tail.mass_kg",
                 "tail.downwash_gradient", "body.mass_kg", "body.radius_of_gyration_m", "body.mass_centre_z_m",
                 "body.drag_area_m2", "body.drag_coefficient", "wing.mass_kg",
                 "wing.mass_centre_span_fraction", "wing.mass_centre_chord_fraction", "wing.incidence_deg",
                 "air.density_kg_m3", "air.gravity_m_s2")
_UNITS = (("_kg_m3", "kg/m^3"), ("_m_s2", "m/s^2"), ("_m2_s", "m^2/s"), ("_m2", "m^2"), ("_deg", "rad"),
          ("_kg", "kg"), ("_hz", "Hz"), ("_m", "m"))


@dataclass(frozen=True)
class DesignKey:
    """One vehicle-file key a design study varies.

    Attributes
    ----------
    key : str
        ``section.name`` as in the vehicle file (``tail.hinge_x_m``).
    section, field : str
        The :class:`~ornithopter_ocp.vehicle.file.Vehicle` section and its SI field (``tail``, ``hinge_x``).
    degrees : bool
        The file's value is in degrees (the field in radians).
    unit : str
        SI unit of the field.
    param : str or None
        The model parameter it sets (kind ``parameter``).
    symbol : str or None
        Its parameter name in the design model (kind ``geometry``).
    """

    key: str
    section: str
    field: str
    degrees: bool
    unit: str
    param: str | None = None
    symbol: str | None = None

    @property
    def kind(self) -> str:
        """``"parameter"``, ``"geometry"`` or ``"rebuild"`` (see the module docstring)."""
        if self.param is not None:
            return "parameter"
        return "geometry" if self.symbol is not None else "rebuild"

    @property
    def differentiable(self) -> bool:
        """Whether the model's equations have exact derivatives with respect to it."""
        return self.kind != "rebuild"

    def to_si(self, value: float) -> float:
        """The file's value (degrees for ``*_deg``) in SI [unit]."""
        return math.radians(value) if self.degrees else float(value)

    def from_si(self, value: float) -> float:
        """An SI value in the file's unit."""
        return math.degrees(value) if self.degrees else float(value)

    def value_of(self, vehicle: Vehicle) -> float:
        """The vehicle's value [SI]."""
        return float(getattr(getattr(vehicle, self.section), self.field))


def valid_design_keys() -> list[str]:
    """Every vehicle-file key a design study may vary (the file's number keys but the total mass and the
    six-degree-of-freedom keys, which the longitudinal model does not read)."""
    return [f"{s}.{k}" for s, keys in SCHEMA.items() for k, (typ, _c, _p) in keys.items()
            if typ is float and s not in ("vehicle", *OPTIONAL_SECTIONS) and k not in OPTIONAL_KEYS.get(s, ())]


def design_key(key: str) -> DesignKey:
    """The :class:`DesignKey` of a vehicle-file key.

    Raises
    ------
    ConfigError
        On a key that is not a number key of the vehicle file (the message lists the valid keys).
    """
    valid = valid_design_keys()
    if not isinstance(key, str) or key not in valid:
        hint = ""
        if isinstance(key, str) and "." in key and key.split(".", 1)[0] == "vehicle":
            hint = " (the total mass follows from the parts: vary body.mass_kg, wing.mass_kg or tail.mass_kg)"
        raise ConfigError(f"design key {key!r} is not a number key of the vehicle file{hint}; expected one of "
                          f"{valid}")
    section, name = key.split(".", 1)
    unit = next((u for suffix, u in _UNITS if name.endswith(suffix)), "-")
    field = name
    for suffix, _u in _UNITS:
        if name.endswith(suffix):
            field = name[: -len(suffix)]
            break
    symbol = f"{section}_{field}" if key in GEOMETRY_KEYS else None
    return DesignKey(key=key, section=section, field=field, degrees=name.endswith("_deg"), unit=unit,
                     param=PARAMETER_KEYS.get(key), symbol=symbol)


def design_keys(keys) -> tuple[DesignKey, ...]:
    """:func:`design_key` of each, rejecting repeated keys."""
    out = tuple(design_key(k) for k in keys)
    if len({k.key for k in out}) != len(out):
        raise ConfigError(f"design keys {[k.key for k in out]}; expected each key once")
    return out


def design_vehicle(data: dict, values: dict, source: str = "<design>") -> Vehicle:
    """The vehicle of a design: the vehicle file's table ``data`` with ``values`` (key -> value in the
    file's units) replaced and the total mass updated to the sum of the parts, validated like a file.

    Raises
    ------
    ConfigError
        Naming the key, its value and the plausible range or bound it violates.
    """
    d = copy.deepcopy(data)
    for key, value in values.items():
        section, name = key.split(".", 1)
        d[section][name] = float(value)
    if any(k in values for k in ("body.mass_kg", "wing.mass_kg", "tail.mass_kg")):
        d["vehicle"]["total_mass_kg"] = d["body"]["mass_kg"] + 2.0 * d["wing"]["mass_kg"] + d["tail"]["mass_kg"]
    return vehicle_from_dict(d, source=source)


def design_p(model: Model, vehicle: Vehicle, keys=()) -> np.ndarray:
    """The parameter vector of ``model`` for a design's vehicle: the kinematics, incidence and body
    mass-centre x of ``vehicle``, then the design model's geometry parameters (``keys`` with a symbol)."""
    fl = vehicle.flapping
    base = [fl.frequency, fl.amplitude, fl.twist_amplitude, fl.twist_phase, vehicle.wing.incidence,
            vehicle.body.mass_centre_x]
    extra = {k.symbol: k.value_of(vehicle) for k in keys if k.symbol is not None}
    names = model.param_names[len(PARAM_NAMES):]
    missing = [n for n in names if n not in extra]
    if missing:
        raise ValueError(f"the design model has parameters {missing} that no design key sets")
    return np.array(base + [extra[n] for n in names], float)


def plausible_si(k: DesignKey, vehicle: Vehicle) -> tuple[float, float]:
    section, name = k.key.split(".", 1)
    _typ, check, plaus = SCHEMA[section][name]
    lo, hi = plaus if plaus is not None else (check[1], check[2]) if isinstance(check, tuple) else (-math.inf, math.inf)
    if k.key in LIMITED_KEYS:
        return vehicle.limits.of(LIMIT_KEYS[LIMITED_KEYS[k.key]][0])
    return k.to_si(lo), k.to_si(hi)


def _extended_description(vehicle: Vehicle, keys) -> ModelDescription:
    d = describe(vehicle)
    extra = []
    for k in keys:
        v = k.value_of(vehicle)
        lo, hi = plausible_si(k, vehicle)
        extra.append(Variable(name=k.symbol, unit=k.unit, description=f"vehicle key {k.key} (design parameter, SI)",
                              scale=max(abs(v), 1e-3), lower=lo, upper=hi))
    return ModelDescription(states=d.states, controls=d.controls, params=d.params + tuple(extra), outputs=d.outputs,
                            cyclic=d.cyclic, period=d.period)


def build_design_model(vehicle: Vehicle, keys=()) -> Model:
    """The vehicle's model with the ``geometry`` design keys among ``keys`` as extra parameters.

    Parameters
    ----------
    vehicle : Vehicle
        The reference vehicle (its values are the extra parameters' defaults).
    keys : sequence of DesignKey or str
        Design keys; those of kind ``geometry`` become parameters (after :data:`~ornithopter_ocp.vehicle.dynamics.PARAM_NAMES`,
        named ``<section>_<field>``, SI). Without any, this is :func:`~ornithopter_ocp.vehicle.dynamics.build_model`.

    Returns
    -------
    Model
        Named Functions ``rhs, flow, aero, outputs, mass, momentum`` of the extended parameter vector.
    """
    keys = tuple(k if isinstance(k, DesignKey) else design_key(k) for k in keys)
    geo = tuple(k for k in keys if k.symbol is not None)
    if not geo:
        return build_model(vehicle)

    schedule = SINUSOID
    extra = ca.SX.sym("design", len(geo))
    changes: dict = {}
    for i, k in enumerate(geo):
        changes.setdefault(k.section, {})[k.field] = extra[i]
    sv = vehicle.replace(**changes)  # the vehicle with symbolic fields: the same derivation as build_model
    fns = flight_functions(vehicle, symbolic=sv, extra=extra, schedule=schedule)
    rhs, aero, outputs, mass_fn, momentum, flow = (fns[k] for k in ("rhs", "aero", "outputs", "mass", "momentum",
                                                                     "flow"))
    fl = vehicle.flapping
    default_p = np.array([fl.frequency, fl.amplitude, fl.twist_amplitude, fl.twist_phase, vehicle.wing.incidence,
                          vehicle.body.mass_centre_x] + [k.value_of(vehicle) for k in geo], float)
    return Model(vehicle=vehicle, rhs=rhs, aero=aero, outputs=outputs, mass=mass_fn, momentum=momentum,
                 default_p=default_p, schedule=schedule, param_names=PARAM_NAMES + tuple(k.symbol for k in geo),
                 param_units=PARAM_UNITS + tuple(k.unit for k in geo),
                 options={"strips": strips_of(vehicle).count, "aerodynamics": True, "gravity": True,
                          "lumping": "strips", "wind": False, "design_keys": [k.key for k in geo]},
                 flow=flow, description=_extended_description(vehicle, geo), default_u=np.zeros(1),
                 cache={"keys": {"flow": function_key(flow)}})



def check_key_value(data: dict, key: DesignKey, value: float, source: str) -> None:
    """Validate one value (the file's unit) of a design key as the vehicle file would (ConfigError)."""
    design_vehicle(data, {key.key: value}, source)

