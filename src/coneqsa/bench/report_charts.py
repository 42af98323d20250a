"""The HTML report's charts: one colour per method, in a hue per family, and the metric and grouped bar charts.

A family is a table of the terminal: Table I, Table II (tuned weights), Table II (the paper's weights),
the bounds and the floors. Within a family each method has its own shade, so that no two methods of a
bench share a colour; bounds are hatched ``//`` and floors ``..``.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from coneqsa.methods import BOUNDS, FLOORS, TABLE_I, TABLE_II, TABLE_II_PAPER

__all__ = ["CHART_HEADS", "FAMILIES", "family_of", "grouped_chart", "method_colors", "metric_chart", "png",
           "reliability_chart", "sort_by_family"]

#: (family name, its methods, its shades), in the order the tables are printed; a method in two tables
#: (``wo-priority``) belongs to the first.
FAMILIES: tuple[tuple[str, tuple[str, ...], tuple[str, ...]], ...] = (
    ("Table I", TABLE_I, ("#d62728", "#1f5fbf", "#2ca02c")),
    ("Table II, tuned weights", TABLE_II[1:],
     ("#3f007d", "#54278f", "#6a51a3", "#807dba", "#9e9ac8", "#bcbddc")),
    ("Table II, paper's weights", tuple(m for m in TABLE_II_PAPER if m not in TABLE_II),
     ("#7f2704", "#a63603", "#d94801", "#f16913", "#fd8d3c", "#fdae6b")),
    ("Bounds (ground truth)", BOUNDS, ("#969696", "#cccccc", "#737373")),
    ("Floors (no perception)", FLOORS, ("#252525", "#636363")),
)
#: Colours for methods outside every family (a bench of hand-made names): tab20's, none of the above.
_OTHERS = ("#17becf", "#bcbd22", "#e377c2", "#8c564b", "#9edae5", "#dbdb8d", "#f7b6d2", "#c49c94", "#aec7e8",
           "#98df8a", "#ff9896", "#c5b0d5")
_HATCH = {"Bounds (ground truth)": "//", "Floors (no perception)": ".."}
#: Titles of the metric charts; each NUWL chart names its reading.
CHART_HEADS: dict[str, str] = {
    "acc": "Acc ↑", "dar": "DAR ↑ (every answer without a step of its own)",
    "dar_on_arrival": "DAR@arrival ↑ (settled as it arrived)", "ns": "NS ↓",
    "nuwl_exact": "NUWL-exact ↓ (headline: steps actually waited)",
    "nuwl": "NUWL ↓ (start rule)", "nuwl_printed": "NUWL-printed ↓ (printed equation)",
}
_CHART_METRICS = ("acc", "dar", "dar_on_arrival", "ns", "nuwl_exact", "nuwl", "nuwl_printed")


def family_of(name: str) -> str:
    """The family (table) of a method: the first that lists it, else "Other methods"."""
    return next((fam for fam, names, _ in FAMILIES if name in names), "Other methods")


def sort_by_family(methods: Sequence[str]) -> list[str]:
    """``methods`` in the order of the tables (each family in its own order), the others after, as given."""
    order = [m for _, names, _ in FAMILIES for m in names]
    known = sorted((m for m in dict.fromkeys(methods) if m in order), key=order.index)
    return known + [m for m in dict.fromkeys(methods) if m not in order]


def method_colors(methods: Sequence[str]) -> list[str]:
    """A colour per method, no two alike while there are colours left: a shade of its family's hue."""
    out, others = [], iter(_OTHERS)
    seen: dict[str, str] = {}
    for m in methods:
        if m not in seen:
            fam = next(((names, shades) for _, names, shades in FAMILIES if m in names), None)
            seen[m] = fam[1][fam[0].index(m) % len(fam[1])] if fam else next(others, "#777777")
        out.append(seen[m])
    return out


def _hatch(name: str) -> str | None:
    return _HATCH.get(family_of(name))


def png(fig: Figure, dpi: int = 90) -> bytes:
    from coneqsa.bench.glyphs import drawable

    buf = io.BytesIO()
    drawable(fig).savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def _legend_handles(methods: Sequence[str]) -> list[Patch]:
    colors = dict(zip(methods, method_colors(methods), strict=True))
    return [Patch(facecolor=colors[m], edgecolor="black", linewidth=0.4, hatch=_hatch(m),
                  label=f"{m}  ({family_of(m)})") for m in methods]


def metric_chart(summary: dict[str, dict[str, float]], intervals: dict[str, dict[str, tuple[float, float]]],
                 methods: Sequence[str]) -> bytes:
    """A bar chart per metric (Acc, both DARs, NS and the three NUWL readings, each titled with its reading),
    one bar per method in its colour with its 95% interval, and the colour key in the eighth panel."""
    methods = sort_by_family(methods)
    fig = Figure(figsize=(14.0, 7.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 4).ravel()
    x = np.arange(len(methods))
    colors = method_colors(methods)
    for ax, metric in zip(axes, _CHART_METRICS, strict=False):
        vals = np.array([summary[m][metric] for m in methods], dtype=float)
        ci = np.array([intervals.get(m, {}).get(metric, (v, v)) for m, v in zip(methods, vals, strict=True)])
        err = np.clip(np.vstack([vals - ci[:, 0], ci[:, 1] - vals]), 0.0, None)
        bars = ax.bar(x, vals, yerr=err, color=colors, capsize=2, edgecolor="black", linewidth=0.4,
                      error_kw={"elinewidth": 0.8})
        for bar, m in zip(bars, methods, strict=True):
            if h := _hatch(m):
                bar.set_hatch(h)
        ax.set_title(CHART_HEADS[metric], fontsize=9)
        ax.set_xticks(x)
        ax.set_xticklabels(methods, rotation=60, ha="right", fontsize=6)
        ax.tick_params(axis="y", labelsize=7)
        ax.grid(axis="y", color="#e6e6e6", linewidth=0.6)
        ax.set_axisbelow(True)
    key = axes[-1]
    key.axis("off")
    key.legend(handles=_legend_handles(methods), loc="center", fontsize=6.5, frameon=False, title="colour key",
               title_fontsize=8)
    fig.suptitle("Metrics per method (bars: value; whiskers: 95% bootstrap interval over scenarios)", fontsize=10)
    fig.tight_layout()
    return png(fig)


def grouped_chart(groups: Sequence[str], series: dict[str, list[float]], title: str, ylabel: str,
                  size: tuple[float, float] = (12.0, 4.2)) -> bytes:
    """Grouped bars: one group per entry of ``groups``, one bar per series (method) in its colour."""
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    names = sort_by_family(list(series))
    width = 0.8 / max(1, len(names))
    for i, (name, color) in enumerate(zip(names, method_colors(names), strict=True)):
        xs = np.arange(len(groups)) + (i - (len(names) - 1) / 2) * width
        ax.bar(xs, np.nan_to_num(series[name], nan=0.0), width, label=name, color=color, edgecolor="black",
               linewidth=0.3, hatch=_hatch(name))
    ax.set_xticks(np.arange(len(groups)))
    ax.set_xticklabels(groups, fontsize=8)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.set_title(title, fontsize=10)
    ax.tick_params(axis="y", labelsize=7)
    ax.grid(axis="y", color="#e6e6e6", linewidth=0.6)
    ax.set_axisbelow(True)
    ax.legend(fontsize=7, ncol=min(len(names), 7), loc="upper center", bbox_to_anchor=(0.5, -0.1), frameon=False)
    fig.tight_layout()
    return png(fig)


def reliability_chart(blocks: dict[str, dict], methods: Sequence[str], columns: int = 5) -> bytes:
    """A reliability diagram per method (summary.json's ``calibration`` blocks): each non-empty bin's accuracy
    as a bar at its mean confidence, the diagonal of perfect calibration, the answers per bin above the bars,
    and ECE and Brier in the panel's title. A bar under the diagonal is over-confidence."""
    methods = [m for m in sort_by_family(methods) if m in blocks]
    rows = max(1, -(-len(methods) // columns))
    fig = Figure(figsize=(14.0, 2.9 * rows))
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(rows, columns, squeeze=False).ravel())
    for ax, m, color in zip(axes, methods, method_colors(methods), strict=False):
        b = blocks[m]
        ax.plot([0, 1], [0, 1], color="#888888", linewidth=0.8, linestyle="--")
        full = [x for x in b["bins"] if x["n"]]
        width = full[0]["hi"] - full[0]["lo"] if full else 0.1
        for x in full:
            ax.bar((x["lo"] + x["hi"]) / 2, x["accuracy"], width * 0.9, color=color, edgecolor="black",
                   linewidth=0.4, hatch=_hatch(m))
            ax.plot([x["confidence"]], [x["accuracy"]], marker="o", markersize=2.5, color="black")
            ax.text((x["lo"] + x["hi"]) / 2, min(x["accuracy"] + 0.03, 0.97), str(x["n"]), ha="center", fontsize=5.5)
        ece = "—" if b.get("ece") is None else f"{b['ece']:.3f}"
        brier = "—" if b.get("brier") is None else f"{b['brier']:.3f}"
        ax.set_title(f"{m}\nECE {ece} · Brier {brier} · n {b.get('n', 0)}", fontsize=7.5)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.05)
        ax.tick_params(labelsize=6)
        ax.set_xlabel("confidence", fontsize=6.5)
        ax.set_ylabel("accuracy", fontsize=6.5)
        ax.grid(color="#eeeeee", linewidth=0.5)
        ax.set_axisbelow(True)
    for ax in axes[len(methods):]:
        ax.axis("off")
    fig.suptitle("Reliability diagrams (10 equal-width confidence bins; bars: accuracy per bin, dots: the bin's "
                 "mean confidence; dashed: perfect calibration; numbers: answers per bin)", fontsize=9)
    fig.tight_layout()
    return png(fig)
