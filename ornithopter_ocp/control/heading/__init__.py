"""Heading changes: planned by multiple shooting over wingbeats, re-flown independently, tracked by TV-LQR."""

from .plan import HeadingPlanError, HeadingSettings, default_beats, min_beats, plan_heading_change
from .result import HeadingPlan

__all__ = ["HeadingPlan", "HeadingPlanError", "HeadingSettings", "default_beats", "min_beats",
           "plan_heading_change"]
