"""The stages of the paper study, in the order ``reproduce`` runs them (each stage's module says what it computes)."""

from __future__ import annotations

from .stages_aero import MASS, SWEEP
from .stages_branches import BRANCHES
from .stages_control import STABILIZE
from .stages_design import DESIGN
from .stages_flight import LEVELUP, SIMULATE
from .stages_heading import HEADING
from .stages_lateral import LATERAL, STABILIZE_6DOF, TURNS
from .stages_modes import MODES
from .stages_sensitivity import SENSITIVITY
from .stages_trim import CALIBRATION, TRIM, TRIM_CURVE

__all__ = ["STAGES", "stage_plan"]


def stage_plan():
    """The stages in order."""
    return [SWEEP, CALIBRATION, TRIM, TRIM_CURVE, MODES, LATERAL, TURNS, MASS, SIMULATE, LEVELUP, BRANCHES, SENSITIVITY,
            STABILIZE, STABILIZE_6DOF, HEADING, DESIGN]


#: the stages of the paper study, in order
STAGES = ("sweep", "calibration", "trim", "trim_curve", "modes", "lateral", "turns", "mass", "simulate", "levelup",
          "branches", "sensitivity", "stabilize", "stabilize_6dof", "heading", "design")
