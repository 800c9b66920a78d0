"""The study's models with servos and their trims: every controller of the study commands servos (one servo model,
:mod:`~ornithopter_ocp.vehicle.servo`), so each stage that plans or closes a loop re-solves its trim on
``with_servos(model)`` (the servo deflections at their commands)."""

from __future__ import annotations

from ..analysis.servo_trim import servo_trim
from .context import StudyContext

__all__ = ["with_servo_trim"]


def with_servo_trim(ctx: StudyContext, model, trim):
    """``with_servos(model)`` and ``trim`` re-solved on it (same free quantities, targets and mesh), verified.

    Parameters
    ----------
    ctx : StudyContext
        The study context (unused: the trim gives its own altitude; kept for the callers).
    model : Model
        A model without servos (3 or 6 degrees of freedom).
    trim : TrimResult
        A verified trim of ``model``.
    """
    return servo_trim(model, trim)
