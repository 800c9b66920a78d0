"""ornithopter-ocp: flapping-wing flight by modified strip theory, multi-body dynamics, collocation and IPOPT.

The public surface, ``import ornithopter_ocp as oo``::

    vehicle = oo.load_vehicle()                  # the shipped Cybird-P1 file, or a path
    model = oo.build_model(vehicle)              # named CasADi Functions + a description by name
    trim = oo.trim(model, targets={"mean_climb_rate": 0.0})
    modes = oo.floquet(trim)                     # multipliers, branch-resolved modes, labels
    model6 = oo.build_model(vehicle, dof=6)      # per-side wings, fin and rudder: lateral modes too
    orbit = oo.periodic_orbit(ode, x_guess, period_guess=6.0)   # any CasADi ODE
    branch = oo.continue_orbit(orbit, "c", 4.0)                 # its branch, folds and doublings located
    plan = oo.plan_altitude_change(model, trim, target_altitude=trim_altitude + 4.2, duration=20.0)

SI units and radians throughout; degrees only in vehicle/scenario files and CLI flags named ``*_deg``.
"""

import os as _os
import signal as _signal
import sys as _sys
import threading as _threading


def _quiet_interrupt_while_starting():
    """A Ctrl-C while the tool (the ``ornithopter-ocp`` script, or ``python -m ornithopter_ocp``: argv[0] is "-m"
    while the package imports) is still importing, about a second, ends it in one line with exit 130 instead of an
    import traceback. Installed only then, and only over the default handler; returns the function that restores
    the previous handler at the end of this import (a library import is untouched)."""
    name = _os.path.basename(_sys.argv[0]) if _sys.argv else ""
    if name not in ("ornithopter-ocp", "-m") or _threading.current_thread() is not _threading.main_thread() or \
            _signal.getsignal(_signal.SIGINT) is not _signal.default_int_handler:
        return lambda: None

    def interrupted(signum, frame):  # pragma: no cover - exercised in a child process by the tests
        _sys.stderr.write("ornithopter-ocp: interrupted while starting (nothing recorded as done)\n")
        _sys.stderr.flush()
        _os._exit(130)

    previous = _signal.signal(_signal.SIGINT, interrupted)
    return lambda: _signal.signal(_signal.SIGINT, previous)


_restore_sigint = _quiet_interrupt_while_starting()
try:  # restored whatever happens to the imports below (about a second)
    from . import _compat  # noqa: E402
    from .analysis.modes import floquet
    from .analysis.simulate import SimulationResult, simulate, simulate_cvodes
    from .analysis.trim import TRIM_MESH, TrimError, TrimProblem, TrimResult, TrimWarning, trim
    from .control.predictive import (
        ControllerTracking, MpcSettings, PredictiveController, PredictiveSetup, predictive_setup, track_controller)
    from .control.planner.planner import PlanError, Planner, PlannerSettings, PlanResult, plan_altitude_change
    from .control.stabilize.closed_loop import ClosedLoopFloquet, closed_loop_floquet
    from .control.stabilize.law import FeedbackLaw, Flight, Gust, fly
    from .control.stabilize.lqr import PeriodicLqr, StabilizationError, periodic_lqr
    from .control.stabilize.stabilization import StabilizationResult, stabilize
    from .control.stabilize.track import TrackingResult, track_plan, tracking_law
    from .core.model import ModelDescription, PeriodSpec, Variable
    from .core.record import Check, SolveRecord
    from .core.solver import SolverError, VerificationError
    from .core.system import PeriodicSystem
    from .core.version import __version__
    from .design.boundary import refine_boundary
    from .design.map import DesignMap, DesignSpec, design_map, design_spec
    from .design.optimize import DesignOptError, DesignOptResult, optimize_design
    from .design.sensitivity import TrimSensitivity, trim_sensitivity
    from .periodic.bifurcation import (
        Bifurcation, BoundaryCurve, ContinuationError, OrbitBranch, continue_boundary, continue_orbit, switch_branch)
    from .periodic.collocation import Mesh
    from .periodic.floquet import FloquetError, FloquetResult, Mode
    from .periodic.orbit import OrbitError, PeriodicOrbit, periodic_orbit
    from .periodic.riccati import LqrWeights
    from .vehicle.dynamics import Model, Model6, build_model
    from .vehicle.file import ConfigError, Vehicle, load_vehicle
    from .vehicle.tail_schedule import TailSchedule

    _compat.install(__name__)
finally:
    _restore_sigint()

__all__ = [
    "__version__",
    "Check",
    "ConfigError",
    "FloquetError",
    "FloquetResult",
    "Mesh",
    "Mode",
    "Model",
    "Model6",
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
    "ControllerTracking",
    "MpcSettings",
    "PredictiveController",
    "PredictiveSetup",
    "predictive_setup",
    "track_controller",
    "DesignOptError",
    "DesignOptResult",
    "optimize_design",
    "TrimSensitivity",
    "trim_sensitivity",
    "Bifurcation",
    "ContinuationError",
    "OrbitBranch",
    "continue_orbit",
    "switch_branch",
    "BoundaryCurve",
    "continue_boundary",
]

del _restore_sigint, _quiet_interrupt_while_starting, _os, _signal, _sys, _threading
