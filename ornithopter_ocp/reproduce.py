"""Compatibility: :func:`reproduce` moved to :mod:`ornithopter_ocp.study.reproduce` (same signature, extended)."""

from .study.reproduce import STAGES, check_output_folder, reproduce

__all__ = ["reproduce", "STAGES", "check_output_folder"]
