"""The accuracy table printed by the offline simulator and by the bag report."""

from __future__ import annotations

from dataclasses import dataclass

from uvm_correction.core.runners.metrics import ErrorSummary

MM = 1000.0


@dataclass(frozen=True)
class AccuracyRow:
    """One run's deviations: from the desired point P(t) and from the path curve."""

    label: str
    point: ErrorSummary
    path: ErrorSummary
    rotation_max: float | None = None
    """[rad] largest tool orientation error (pose mode), else None."""


def _ratio(numerator: float, denominator: float) -> str:
    return "inf" if denominator == 0.0 else f"{numerator / denominator:.0f}x"


def format_table(rows: list[AccuracyRow], comparisons: list[tuple[str, str]]) -> str:
    """Markdown table of the rows, then one ratio line per (without, with) label pair.

    With a rotation error on any row (pose mode) the table has an ``eps_rot_max [mrad]`` column.
    """
    first = rows[0].point.window
    rotation = any(row.rotation_max is not None for row in rows)
    lines = [
        f"window {first[0]:.3f} s to {first[1]:.3f} s; eps in mm (RMS over samples)",
        "",
        "| run | eps_max to P(t) | eps_rms to P(t) | eps_max to path | eps_rms to path |"
        + (" eps_rot_max [mrad] |" if rotation else ""),
        "|---|---:|---:|---:|---:|" + ("---:|" if rotation else ""),
    ]
    for row in rows:
        extra = ""
        if rotation:
            extra = " - |" if row.rotation_max is None else f" {row.rotation_max * MM:.4f} |"
        lines.append(
            f"| {row.label} | {row.point.maximum * MM:.4f} | {row.point.rms * MM:.4f} "
            f"| {row.path.maximum * MM:.4f} | {row.path.rms * MM:.4f} |" + extra
        )
    by_label = {row.label: row for row in rows}
    if comparisons:
        lines.append("")
    for without, with_ in comparisons:
        a, b = by_label[without], by_label[with_]
        point, path = _ratio(a.point.maximum, b.point.maximum), _ratio(a.path.maximum, b.path.maximum)
        lines.append(f"ratio eps_max({without}) / eps_max({with_}): to P(t) {point}, to path {path}")
    return "\n".join(lines)
