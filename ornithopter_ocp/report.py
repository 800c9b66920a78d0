"""Compatibility: the report moved to :mod:`ornithopter_ocp.study.report` (same functions, extended)."""

from .study.report import render_report, write_report

__all__ = ["render_report", "write_report"]
