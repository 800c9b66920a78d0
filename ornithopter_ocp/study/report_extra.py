"""Report sections of the later stages (lateral modes, branches, sensitivity, stabilisation, design), each present only
when its stage has written its results."""

from __future__ import annotations

from pathlib import Path

__all__ = ["extra_sections"]


def extra_sections(out: Path) -> list[str]:
    """Markdown lines of the later stages' sections."""
    lines: list[str] = []
    for name in ("lateral", "heading", "branches", "sensitivity", "stabilize", "design"):
        try:
            module = __import__(f"{__package__}.stages_{'control' if name == 'stabilize' else name}",
                                fromlist=["report_lines"])
        except ImportError:
            continue
        fn = getattr(module, "report_lines", None)
        if fn is not None:
            lines += fn(Path(out))
    return lines
