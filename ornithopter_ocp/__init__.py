"""ornithopter-ocp: flapping-wing flight by modified strip theory, multi-body dynamics, collocation and IPOPT.

The public surface, ``import ornithopter_ocp as oo``::

    vehicle = oo.load_vehicle()                  # the shipped Cybird-P1 file, or a path
    model = oo.build_model(vehicle)              # named CasADi Functions + a description by name
    trim = oo.trim(model, targets={"mean_climb_rate": 0.0})
    modes = oo.floquet(trim)                     # multipliers, branch-resolved modes, labels
    orbit = oo.periodic_orbit(ode, x_guess, period_guess=6.0)   # any CasADi ODE
    plan = oo.plan_altitude_change(model, trim, target_altitude=trim_altitude + 4.2, duration=20.0)

SI units and radians throughout; degrees only in vehicle/scenario files and CLI flags named ``*_deg``.
"""

from importlib.metadata import PackageNotFoundError, version

from .bvp import PeriodicSystem
from .collocation import Mesh
from .design import DesignMap, DesignSpec, design_map, design_spec
from .design_boundary import refine_boundary
from .design_opt import DesignOptError, DesignOptResult, optimize_design
from .design_sens import TrimSensitivity, trim_sensitivity
from .dynamics import Model, build_model
from .floquet import FloquetError, FloquetResult, Mode, floquet
from .model import ModelDescription, PeriodSpec, Variable
from .orbit import OrbitError, PeriodicOrbit, periodic_orbit
from .planner import Planner, PlanError, PlannerSettings, PlanResult, plan_altitude_change
from .record import Check, SolveRecord
from .simulate import SimulationResult, simulate, simulate_cvodes
from .solver import SolverError, VerificationError
from .stabilize import PeriodicLqr, StabilizationError, periodic_lqr
from .stabilize_floquet import ClosedLoopFloquet, closed_loop_floquet
from .stabilize_law import FeedbackLaw, Flight, Gust, fly
from .stabilize_riccati import LqrWeights
from .stabilize_study import StabilizationResult, stabilize
from .stabilize_track import TrackingResult, track_plan, tracking_law
from .tail_schedule import TailSchedule
from .trim import TRIM_MESH, TrimError, TrimProblem, TrimResult, TrimWarning, trim
from .vehicle import ConfigError, Vehicle, load_vehicle

try:
    __version__ = version("ornithopter-ocp")
except PackageNotFoundError:  # pragma: no cover - running from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "__version__",
    "Check",
    "ConfigError",
    "FloquetError",
    "FloquetResult",
    "Mesh",
    "Mode",
    "Model",
    "ModelDescription",
    "OrbitError",
    "PeriodSpec",
    "PeriodicOrbit",
    "PeriodicSystem",
    "SimulationResult",
    "SolveRecord",
    "SolverError",
    "TRIM_MESH",
    "TailSchedule",
    "TrimError",
    "TrimProblem",
    "TrimResult",
    "TrimWarning",
    "Variable",
    "Vehicle",
    "VerificationError",
    "build_model",
    "floquet",
    "load_vehicle",
    "periodic_orbit",
    "simulate",
    "simulate_cvodes",
    "trim",
    "PlanError",
    "PlanResult",
    "Planner",
    "PlannerSettings",
    "plan_altitude_change",
    "DesignMap",
    "DesignSpec",
    "design_map",
    "design_spec",
    "refine_boundary",
    "ClosedLoopFloquet",
    "FeedbackLaw",
    "Flight",
    "Gust",
    "LqrWeights",
    "PeriodicLqr",
    "StabilizationError",
    "StabilizationResult",
    "TrackingResult",
    "closed_loop_floquet",
    "fly",
    "periodic_lqr",
    "stabilize",
    "track_plan",
    "tracking_law",
    "DesignOptError",
    "DesignOptResult",
    "optimize_design",
    "TrimSensitivity",
    "trim_sensitivity",
]
