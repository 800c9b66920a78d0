"""Figures. Every ``plot_*(result, ax=None)`` returns the matplotlib Figure; matplotlib is imported lazily.

Plotting never computes physics: it reads result objects only (``result.plot()`` calls the function its
type names in ``PLOT``).

May import: :mod:`ornithopter_ocp.control`, :mod:`ornithopter_ocp.design` and the layers below them.
"""

from .aero import plot_mass_properties, plot_phase_curves, plot_sweep_maps
from .bifurcation import plot_boundary, plot_orbit_branch
from .common import save_figure
from .control import plot_stabilize_gain, plot_stabilize_gust, plot_stabilize_multipliers
from .design import plot_design_map
from .flight import plot_levelup, plot_trajectory
from .heading import plot_heading_change
from .lateral import plot_lateral_flight, plot_lateral_modes, plot_six_dof_gusts, plot_turn_branch
from .sensitivity import plot_sensitivity
from .tracking import plot_tracking
from .trim_modes import (
    plot_branches, plot_exponent_continuation, plot_mode_growth, plot_mode_shapes, plot_multipliers, plot_trim_curve)

__all__ = ["plot_sweep_maps", "plot_phase_curves", "plot_mass_properties", "plot_trajectory", "plot_trim_curve",
           "plot_branches", "plot_multipliers", "plot_exponent_continuation", "plot_mode_shapes", "plot_mode_growth",
           "plot_levelup", "plot_stabilize_gain", "plot_stabilize_gust", "plot_stabilize_multipliers",
           "plot_design_map", "plot_sensitivity", "plot_orbit_branch", "plot_boundary", "plot_lateral_modes", "plot_lateral_flight", "plot_turn_branch", "plot_six_dof_gusts",
           "plot_heading_change", "plot_tracking",
           "save_figure"]
