"""Compatibility: :func:`reproduce` moved to :mod:`ornithopter_ocp.study.reproduce` (same signature, extended)."""

from .study.reproduce import reproduce

__all__ = ["reproduce"]
