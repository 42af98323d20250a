"""The HTML report's tables: metrics with intervals, paired differences, accuracy by category, latency by urgency.

Plain functions from numbers to HTML text. Every method's name carries the swatch of its chart colour;
a method that is another by construction says ``= <base>``, as the terminal does.
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

from coneqsa.dataset.templates import LEVEL_BANDS

__all__ = ["DELTA_HEADS", "METRIC_HEADS", "TABLE_METRICS", "calibration_table", "category_table", "fmt", "level_table",
           "metric_table", "paired_table"]

#: Column heads of the metric tables; arrows say which way is better, each NUWL names its reading.
METRIC_HEADS: dict[str, str] = {"acc": "Acc ↑", "dar": "DAR ↑", "dar_on_arrival": "DAR@arrival ↑", "ns": "NS ↓",
                                "nuwl_exact": "NUWL-exact ↓ (headline)", "nuwl": "NUWL ↓ (start rule)",
                                "nuwl_printed": "NUWL-printed ↓ (printed equation)"}
#: The metric tables' columns, in order: the headline NUWL-exact first of the three readings.
TABLE_METRICS: tuple[str, ...] = tuple(METRIC_HEADS)
#: The paired differences' columns (paired.json), as the terminal prints them.
DELTA_HEADS: dict[str, str] = {"acc": "ΔAcc ↑", "nuwl_exact": "ΔNUWL-exact ↓ (headline)",
                               "nuwl": "ΔNUWL ↓ (start rule)", "ns": "ΔNS ↓"}


def fmt(v: float | None) -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3f}"


def _ci(v: float) -> str:
    """An interval bound to two decimals, as the terminal prints it."""
    return "—" if math.isnan(v) else f"{v:.2f}"


def _name(m: str, colors: Mapping[str, str], same_as: str | None = None) -> str:
    swatch = f'<span class="sw" style="background:{colors.get(m, "#777777")}"></span>'
    same = f' <span class="same">= {html.escape(same_as)}</span>' if same_as else ""
    return f'<td class="name">{swatch}{html.escape(m)}{same}</td>'


def metric_table(table_id: str, names: Sequence[str], summary: Mapping[str, Mapping[str, float]],
                 intervals: Mapping[str, Mapping[str, tuple[float, float]]], colors: Mapping[str, str],
                 same: Mapping[str, str]) -> str:
    """A row per method of ``names`` in ``summary``: each metric's value and interval. A method in ``same``
    (method -> the base it equals by construction) is marked ``= base`` and dimmed; its numbers are the base's."""
    rows = [m for m in names if m in summary]
    if not rows:
        return ""
    head = "".join(f"<th>{html.escape(METRIC_HEADS[k])}</th>" for k in TABLE_METRICS)
    body = []
    for m in rows:
        cells = []
        for k in TABLE_METRICS:
            lo, hi = intervals.get(m, {}).get(k, (math.nan, math.nan))
            cells.append(f'<td data-method="{html.escape(m)}" data-metric="{k}"><span class="v">{fmt(summary[m][k])}'
                         f'</span> <span class="ci">[{_ci(lo)}, {_ci(hi)}]</span></td>')
        cls = ' class="same"' if m in same else ' class="hl"' if m == "coneqsa" else ""
        n = int(summary[m]["n_questions"])
        body.append(f'<tr{cls}>{_name(m, colors, same.get(m))}{"".join(cells)}'
                    f'<td data-method="{html.escape(m)}" data-metric="n_questions">{n}</td></tr>')
    return (f'<table id="{table_id}" class="metrics"><thead><tr><th class="name">Method</th>{head}'
            f'<th>questions</th></tr></thead><tbody>{"".join(body)}</tbody></table>')


def paired_table(table_id: str, base: str, rows: Mapping[str, Mapping[str, Any]], colors: Mapping[str, str]) -> str:
    """Each method of ``rows`` (paired.json's entries under ``base``) minus ``base``: difference and 95%
    interval over the same scenario resamples, * where it excludes 0; ``= base`` for an identical method."""
    if not rows:
        return ""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in DELTA_HEADS.values())
    body = []
    for m, row in rows.items():
        if row["identical"]:
            body.append(f'<tr class="same">{_name(m, colors, base)}<td colspan="{len(DELTA_HEADS)}" '
                        f'class="note" data-method="{html.escape(m)}" data-delta="identical">identical by '
                        f"construction (a term whose weight is already 0): no difference to measure</td></tr>")
            continue
        cells = []
        for k in DELTA_HEADS:
            d, lo, hi = row[k]
            star = "*" if lo > 0.0 or hi < 0.0 else ""
            cells.append(f'<td data-method="{html.escape(m)}" data-delta="{k}"><span class="d">{d:+.3f}{star}</span> '
                         f'<span class="ci">[{lo:+.2f}, {hi:+.2f}]</span></td>')
        body.append(f"<tr>{_name(m, colors)}{''.join(cells)}</tr>")
    return (f'<table id="{table_id}" class="paired"><thead><tr><th class="name">Method − {html.escape(base)}</th>'
            f'{head}</tr></thead><tbody>{"".join(body)}</tbody></table>')


def category_table(acc: Mapping[str, Mapping[str, tuple[float, int]]], colors: Mapping[str, str]) -> str:
    cats = list(dict.fromkeys(c for d in acc.values() for c in d))
    head = "".join(f"<th>{html.escape(c)}</th>" for c in cats)
    body = []
    for m, d in acc.items():
        cells = "".join(f"<td>{fmt(d[c][0])} <span class=\"ci\">n={d[c][1]}</span></td>" if c in d else "<td>—</td>"
                        for c in cats)
        body.append(f"<tr>{_name(m, colors)}{cells}</tr>")
    return (f'<table id="by-category"><thead><tr><th class="name">Method</th>{head}</tr></thead>'
            f'<tbody>{"".join(body)}</tbody></table>')


def level_table(lat: Mapping[str, Mapping[str, tuple[float, float, int]]], colors: Mapping[str, str]) -> str:
    """Per urgency level: mean latency in seconds and mean NUWL-exact term (the headline reading)."""
    head = "".join(f"<th>{name} [{lo:g}, {hi:g}{')' if hi < 1 else ']'}<br>latency s / NUWL-exact term</th>"
                   for name, (lo, hi) in LEVEL_BANDS.items())
    body = []
    for m, d in lat.items():
        cells = "".join(f'<td>{"—" if math.isnan(d[n][0]) else f"{d[n][0]:.1f}"} / {fmt(d[n][1])} '
                        f'<span class="ci">n={d[n][2]}</span></td>' for n in LEVEL_BANDS)
        body.append(f"<tr>{_name(m, colors)}{cells}</tr>")
    return (f'<table id="by-urgency"><thead><tr><th class="name">Method</th>{head}</tr></thead>'
            f'<tbody>{"".join(body)}</tbody></table>')


#: The calibration table's columns: (key of summary.json's ``calibration`` block, head).
CALIBRATION_HEADS: dict[str, str] = {"n": "answers", "ece": "ECE ↓", "brier": "Brier ↓", "accuracy": "Acc",
                                     "confidence": "mean confidence", "direct_n": "direct answers",
                                     "direct_accuracy": "direct Acc", "tau_direct": "tau_direct"}


def calibration_table(blocks: Mapping[str, Mapping[str, Any]], colors: Mapping[str, str]) -> str:
    """Per method (summary.json's ``calibration`` blocks): ECE, Brier score, accuracy and mean confidence of its
    answers, and its direct answers' accuracy against its ``tau_direct`` ("—" where nothing was measured)."""
    if not blocks:
        return ""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in CALIBRATION_HEADS.values())
    body = []
    for m, b in blocks.items():
        cells = []
        for k in CALIBRATION_HEADS:
            v = b.get(k)
            text = str(v) if isinstance(v, int) and not isinstance(v, bool) else fmt(v)
            cells.append(f'<td data-method="{html.escape(m)}" data-calibration="{k}">{text}</td>')
        tau, acc = b.get("tau_direct"), b.get("direct_accuracy")
        verdict = "—" if tau is None or acc is None else "yes" if acc >= tau else "no"
        body.append(f"<tr>{_name(m, colors)}{''.join(cells)}<td>{verdict}</td></tr>")
    return (f'<table id="calibration"><thead><tr><th class="name">Method</th>{head}<th>direct Acc ≥ tau_direct</th>'
            f'</tr></thead><tbody>{"".join(body)}</tbody></table>')
