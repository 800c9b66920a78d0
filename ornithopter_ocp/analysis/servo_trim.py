"""A trim of a model with its servos: every controller commands servos (one servo model,
:mod:`~ornithopter_ocp.vehicle.servo`), so whatever plans or closes a loop re-solves its trim on
``with_servos(model)`` (the servo deflections at their commands)."""

from __future__ import annotations

from ..vehicle.actuated import augment_trim_guess, with_servos
from .trim import TrimProblem

__all__ = ["servo_trim"]


def servo_trim(model, trim):
    """``with_servos(model)`` and ``trim`` re-solved on it (same free quantities, targets and mesh), verified.

    Parameters
    ----------
    model : Model
        A model without servos (3 or 6 degrees of freedom).
    trim : TrimResult
        A verified trim of ``model``.

    Returns
    -------
    tuple
        ``(model_with_servos, trim_on_it)``.

    Examples
    --------
    >>> import math
    >>> import ornithopter_ocp as oo
    >>> from ornithopter_ocp.analysis.servo_trim import servo_trim
    >>> model = oo.build_model(oo.load_vehicle())          # the shipped Cybird-P1 vehicle
    >>> trim = oo.trim(model, tail_pitch=math.radians(9.6), altitude=10.5, guess_speed=8.0)
    >>> plant, trim_s = servo_trim(model, trim)
    >>> plant.state_names[-1], trim_s.success
    ('tail_pitch_servo', True)
    """
    plant = with_servos(model)
    prob = TrimProblem(plant, free=trim.free, targets=tuple(trim.targets), mesh=trim.mesh,
                       objective=getattr(trim, "objective", None))
    return plant, prob.solve(tuple(trim.targets.values()), p=trim.p, tail_pitch=trim.tail_pitch,
                             altitude=float(model.altitude_of(trim.x0)), guess=augment_trim_guess(trim, plant),
                             cold_starts=False)
