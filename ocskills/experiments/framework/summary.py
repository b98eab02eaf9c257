"""The end-of-run summary table: metric | ours | thesis reference."""

from __future__ import annotations

from collections.abc import Mapping


def format_value(value: float | int | str | None) -> str:
    """A metric or reference value for the table (numbers with 6 significant digits)."""
    if value is None:
        return "nan"
    if isinstance(value, str):
        return value
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    return f"{value:.6g}"


def format_summary(
    metrics: Mapping[str, float | None], reference: Mapping[str, float | str]
) -> str:
    """A plain-text table of our metrics next to the thesis' values.

    Rows are our metrics in their order, then reference values we have no metric for; the
    thesis column is blank where the thesis gives no value, the ours column where we compute
    none.
    """
    names = list(metrics) + [k for k in reference if k not in metrics]
    rows = [("metric", "ours", "thesis reference")]
    for name in names:
        ours = format_value(metrics[name]) if name in metrics else ""
        ref = format_value(reference[name]) if name in reference else ""
        rows.append((name, ours, ref))
    widths = [max(len(r[i]) for r in rows) for i in range(3)]
    lines = [
        f"{r[0]:<{widths[0]}}  {r[1]:>{widths[1]}}  {r[2]:>{widths[2]}}".rstrip() for r in rows
    ]
    lines.insert(1, "-" * (sum(widths) + 4))
    return "\n".join(lines)
