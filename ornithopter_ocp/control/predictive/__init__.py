"""Nonlinear model predictive control of the tail (a real-time iteration on a structured QP), and the tracking
of a planned manoeuvre by it or by the time-varying LQR on the same cases."""

from .controller import MpcSettings, PredictiveController
from .setup import PredictiveSetup, predictive_setup
from .track import CONTROLLERS, ControllerTracking, track_controller

__all__ = ["MpcSettings", "PredictiveController", "PredictiveSetup", "predictive_setup", "CONTROLLERS",
           "ControllerTracking", "track_controller"]
