"""A self-contained HTML report of a bench output folder: tables, paired differences, charts and episode figures.

The file needs nothing but itself: images are base64 data URIs, the CSS is inline, there are no
scripts and no network references, and links only point inside the page. It says what the terminal
says: the tables of ``coneqsa bench`` (Table I, both Tables II with their paired differences from
paired.json, the bounds, the floors and chance), DAR@arrival, and ``= coneqsa`` for a method that is
another by construction. Table numbers are those of summary.json and intervals.json, formatted to three
decimals; the per-category and per-urgency breakdowns come from questions.csv (the NUWL term there is
NUWL-exact's, the headline reading); the episode figures from the logs (``bench.figures``). Each method
has one colour in every chart and beside its name in the tables (``bench.report_charts``).
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from coneqsa.bench.outdir import atomic_write_text
from coneqsa.bench.report_charts import (
    grouped_chart,
    method_colors,
    metric_chart,
    png,
    reliability_chart,
    sort_by_family,
)
from coneqsa.bench.report_tables import (
    DELTA_HEADS,
    calibration_table,
    category_table,
    level_table,
    metric_table,
    paired_table,
)
from coneqsa.dataset.schema import QUESTION_CATEGORIES
from coneqsa.dataset.templates import LEVEL_BANDS, level_of
from coneqsa.errors import ValidationError
from coneqsa.methods import BOUNDS, FLOORS, METHODS, TABLE_I, TABLE_II, TABLE_II_PAPER, identical_by_construction
from coneqsa.metrics import SUMMARY_METRICS

__all__ = [
    "LEVELS",
    "BenchOutput",
    "QuestionRow",
    "accuracy_by_category",
    "build_report",
    "calibration_blocks",
    "grouped_chart",
    "latency_by_level",
    "metric_chart",
    "read_bench",
    "write_report",
]

#: The report's tables as the terminal's: (id, title, methods, base of the paired differences or None).
TABLES: tuple[tuple[str, str, tuple[str, ...], str | None], ...] = (
    ("table-1", "Table I: ConEQsA vs sequential baselines", TABLE_I, None),
    ("table-2", "Table II: ablations of the priority score, tuned weights", TABLE_II, TABLE_II[0]),
    ("table-2-paper", "Table II (paper's weights 1, 1, 1, 3): ablations, and the authors' released code",
     TABLE_II_PAPER, TABLE_II_PAPER[0]),
    ("table-bound", "Bounds (read ground truth; not methods)", BOUNDS, None),
    ("table-floor", "Floors: no perception (blind also knows nothing of homes)", FLOORS, None),
)
#: Urgency levels of the paper, (name, low, high): low [0, 0.3), medium [0.3, 0.7), high [0.7, 1].
LEVELS: tuple[tuple[str, float, float], ...] = tuple((name, lo, hi) for name, (lo, hi) in LEVEL_BANDS.items())
Progress = Callable[[int, int, str], None]


@dataclass(frozen=True, slots=True)
class QuestionRow:
    """The columns of questions.csv the report uses."""

    method: str
    scenario: str
    qid: str
    category: str
    urgency: float
    correct: bool
    t_req: float
    t_answer: float
    nuwl_term: float
    nuwl_exact_term: float


@dataclass(frozen=True, slots=True)
class BenchOutput:
    """What a bench run wrote into its folder; ``logs`` maps (method, scenario) to its episode log, ``paired``
    is paired.json (base -> method -> its row; empty for a folder without one)."""

    root: Path
    summary: dict[str, dict[str, float]]
    intervals: dict[str, dict[str, tuple[float, float]]]
    questions: tuple[QuestionRow, ...]
    logs: dict[tuple[str, str], Path]
    paired: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)

    @property
    def methods(self) -> list[str]:
        return list(self.summary)

    @property
    def scenarios(self) -> list[str]:
        return list(dict.fromkeys(q.scenario for q in self.questions))


# ------------------------------------------------------------------------------------------ reading
def read_bench(root: str | Path) -> BenchOutput:
    """Read summary.json, intervals.json, paired.json (when there), questions.csv and the log index of a folder.

    A missing or malformed file raises ``ValidationError`` with a one-line message naming the file
    (and the line, for a malformed one).
    """
    root = Path(root)
    if not root.is_dir():
        raise ValidationError(f"{root}: not a folder (expected a bench output folder)")
    summary = _read_json(root / "summary.json")
    intervals = _read_json(root / "intervals.json")
    _check_summary(root / "summary.json", summary)
    cis = {m: {k: (float(v[0]), float(v[1])) for k, v in d.items()} for m, d in _mapping(
        root / "intervals.json", intervals).items()}
    logs = {(p.parent.name, p.stem): p for p in sorted((root / "logs").glob("*/*.jsonl"))}
    paired = _read_paired(root / "paired.json") if (root / "paired.json").is_file() else {}
    return BenchOutput(root, summary, cis, tuple(_read_questions(root / "questions.csv")), logs, paired)


def _read_paired(path: Path) -> dict[str, dict[str, dict[str, Any]]]:
    """paired.json: base -> method -> {"identical", metric: [difference, lo, hi]}; a bad entry names its place."""
    data = _mapping(path, _read_json(path))
    for base, rows in data.items():
        for name, row in _mapping(path, rows).items():
            if not isinstance(row, dict) or not isinstance(row.get("identical"), bool):
                raise ValidationError(f"{path}: {base} -> {name}: field 'identical' is missing or not true/false")
            for key in DELTA_HEADS if not row["identical"] else ():
                v = row.get(key)
                if not (isinstance(v, list) and len(v) == 3 and all(isinstance(x, int | float) for x in v)):
                    raise ValidationError(f"{path}: {base} -> {name}: field {key!r} is not [difference, lo, hi]")
    return data


def _read_json(path: Path) -> Any:
    if not path.is_file():
        raise ValidationError(f"{path}: not found (is {path.parent} a bench output folder?)")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValidationError(f"{path}:{exc.lineno}: malformed JSON: {exc.msg}") from None


def _mapping(path: Path, data: Any) -> dict[str, dict[str, Any]]:
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise ValidationError(f"{path}: expected an object of objects keyed by method name")
    return data


def _check_summary(path: Path, data: Any) -> None:
    for method, row in _mapping(path, data).items():
        for key in (*SUMMARY_METRICS, "n_questions"):
            if not isinstance(row.get(key), int | float) or isinstance(row.get(key), bool):
                raise ValidationError(f"{path}: method {method!r}: field {key!r} is missing or not a number")
        if "calibration" in row:
            _check_calibration(path, method, row["calibration"])


def _check_calibration(path: Path, method: str, block: Any) -> None:
    """A ``calibration`` block (a summary.json written before it was measured has none): its bins must be
    objects with a count and, where the count is not 0, a mean confidence and an accuracy."""
    where = f"{path}: method {method!r}: calibration"
    if not isinstance(block, dict) or not isinstance(block.get("bins"), list):
        raise ValidationError(f"{where}: field 'bins' is missing or not a list")
    for i, b in enumerate(block["bins"]):
        if not isinstance(b, dict) or not isinstance(b.get("n"), int) or isinstance(b.get("n"), bool):
            raise ValidationError(f"{where}: bin {i}: field 'n' is missing or not a count")
        for key in ("lo", "hi", *(("confidence", "accuracy") if b["n"] else ())):
            if not isinstance(b.get(key), int | float) or isinstance(b.get(key), bool):
                raise ValidationError(f"{where}: bin {i}: field {key!r} is missing or not a number")


def calibration_blocks(bench: BenchOutput) -> dict[str, dict[str, Any]]:
    """Each method's ``calibration`` block of summary.json, in the tables' order (methods without one left out)."""
    return {m: bench.summary[m]["calibration"] for m in sort_by_family(bench.methods)  # type: ignore[misc]
            if isinstance(bench.summary[m].get("calibration"), dict)}


def _read_questions(path: Path) -> list[QuestionRow]:
    if not path.is_file():
        raise ValidationError(f"{path}: not found (is {path.parent} a bench output folder?)")
    rows = []
    with path.open(newline="", encoding="utf-8") as fh:
        for n, raw in enumerate(csv.DictReader(fh), start=2):
            rows.append(_question_row(path, n, raw))
    return rows


def _question_row(path: Path, n: int, raw: dict[str, str]) -> QuestionRow:
    def num(key: str) -> float:
        try:
            return float(raw[key])
        except (KeyError, TypeError, ValueError):
            raise ValidationError(f"{path}:{n}: column {key!r}: expected a number, got {raw.get(key)!r}") from None

    correct = raw.get("correct")
    if correct not in ("True", "False"):
        raise ValidationError(f"{path}:{n}: column 'correct': expected True or False, got {correct!r}")
    return QuestionRow(raw.get("method", ""), raw.get("scenario", ""), raw.get("qid", ""), raw.get("category", ""),
                       num("urgency"), correct == "True", num("t_req"), num("t_answer"), num("nuwl_term"),
                       num("nuwl_exact_term"))


# ------------------------------------------------------------------------------------------ breakdowns
def accuracy_by_category(rows: Sequence[QuestionRow],
                         methods: Sequence[str]) -> dict[str, dict[str, tuple[float, int]]]:
    """method -> category -> (accuracy, number of questions); categories with no question are left out."""
    out: dict[str, dict[str, tuple[float, int]]] = {}
    for m in methods:
        mine = [r for r in rows if r.method == m]
        cats = [c for c in QUESTION_CATEGORIES if any(r.category == c for r in mine)]
        cats += sorted({r.category for r in mine} - set(cats))
        out[m] = {c: _mean([float(r.correct) for r in mine if r.category == c]) for c in cats}
    return out


def latency_by_level(rows: Sequence[QuestionRow],
                     methods: Sequence[str]) -> dict[str, dict[str, tuple[float, float, int]]]:
    """method -> level -> (mean t_answer - t_req in s, mean NUWL-exact term, number of questions)."""
    out: dict[str, dict[str, tuple[float, float, int]]] = {}
    for m in methods:
        out[m] = {}
        for name, _, _ in LEVELS:
            sel = [r for r in rows if r.method == m and level_of(r.urgency) == name]
            lat, n = _mean([r.t_answer - r.t_req for r in sel])
            out[m][name] = (lat, _mean([r.nuwl_exact_term for r in sel])[0], n)
    return out


def _mean(values: Sequence[float]) -> tuple[float, int]:
    return (math.fsum(values) / len(values) if values else math.nan, len(values))


# ------------------------------------------------------------------------------------------ html
_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:24px auto;max-width:1240px;
color:#222;line-height:1.4;padding:0 16px}
h1{font-size:1.6em;margin-bottom:.2em}h2{font-size:1.25em;margin-top:1.8em;border-bottom:1px solid #ddd}
h3{font-size:1.05em;margin-top:1.2em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
th,td{border:1px solid #d0d0d0;padding:3px 8px;text-align:right;white-space:nowrap}
th{background:#f3f3f3;white-space:normal;vertical-align:bottom}td.name,th.name{text-align:left}
tr.hl td{background:#fff3f0}tr.same td{color:#999}.same{color:#666;font-style:italic}
.sw{display:inline-block;width:.8em;height:.8em;margin-right:.4em;border:1px solid #555;vertical-align:-.05em}
td.note{text-align:left;color:#666;font-style:italic}
.ci{color:#777;font-size:.85em}
img{max-width:100%;height:auto}
.meta{color:#555}
.gallery td,.gallery thead th{text-align:center;vertical-align:top;white-space:normal}
.gallery img{width:280px;border:1px solid #ccc}
.gallery .cap{font-size:.8em;color:#444}
figure.episode{margin:1.5em 0;border-top:1px solid #eee;padding-top:.8em}
figure.episode figcaption{font-size:.9em;color:#444}
nav a{margin-right:1em}
"""


def _img(data: bytes, alt: str) -> str:
    """An inline PNG; its pixel size is written out so that the layout (and #anchors) do not move on load."""
    from PIL import Image

    with Image.open(io.BytesIO(data)) as im:
        w, h = im.size
    src = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
    return f'<img alt="{html.escape(alt)}" width="{w}" height="{h}" src="{src}">'


@dataclass(frozen=True, slots=True)
class _EpisodeImage:
    method: str
    scenario: str
    full: bytes
    thumb: bytes
    caption: str

    @property
    def anchor(self) -> str:
        return _anchor(self.method, self.scenario)


def _anchor(method: str, scenario: str) -> str:
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in f"{method}-{scenario}")
    return f"ep-{safe}"


_FIGURES: dict[str, object] = {}  # per process: the bench folder's dataset, loaded once by _init_figures


def _init_figures(root: Path) -> None:
    import multiprocessing as mp
    import signal

    from coneqsa.dataset.io import load_dataset

    if mp.parent_process() is not None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    if _FIGURES.get("root") == root:
        return  # a forked worker inherits what the parent loaded
    ds_path = root / "dataset.json"
    _FIGURES.update(root=root, ds=load_dataset(ds_path, check_scenes=False) if ds_path.is_file() else None)


def _episode_image(job: tuple[str, str, Path]) -> _EpisodeImage:
    from PIL import Image

    from coneqsa.bench.figures import SceneContext, episode_figure, scene_context, scheduling_table
    from coneqsa.timeline import read_episode

    m, s, log = job
    root, ds = _FIGURES["root"], _FIGURES["ds"]
    ep = read_episode(log, scheduling=scheduling_table())
    ctx = (scene_context(ds, s, root, "dataset.json") if ds is not None  # type: ignore[arg-type]
           else SceneContext(None, None, "no dataset.json in the bench folder"))
    full = png(episode_figure(ep, ctx), dpi=90)
    with Image.open(io.BytesIO(full)) as im:
        rgb = im.convert("RGB")
    full = _palette_png(rgb)
    rgb.thumbnail((300, 300))
    thumb = _palette_png(rgb)
    sm = ep.summary
    return _EpisodeImage(m, s, full, thumb, f"Acc {sm.acc:.2f} · NS {sm.ns:.2f} · NUWL-exact {sm.nuwl_exact:.2f}")


def _episode_images(bench: BenchOutput, methods: Sequence[str], scenarios: Sequence[str],
                    on_progress: Progress | None, workers: int = 1) -> list[_EpisodeImage]:
    """Every episode figure, in (scenario, method) order whatever the number of worker processes."""
    import multiprocessing as mp
    import os

    jobs = [(m, s, bench.logs[(m, s)]) for s in scenarios for m in methods if (m, s) in bench.logs]
    out: list[_EpisodeImage] = []
    _init_figures(bench.root)
    import PIL.Image  # noqa: F401  # loaded once here, inherited by forked workers

    import coneqsa.bench.figures  # noqa: F401
    if workers <= 1 or len(jobs) <= 1:
        images = map(_episode_image, jobs)
        pool = None
    else:
        ctx = mp.get_context("fork" if os.name == "posix" else "spawn")
        pool = ctx.Pool(min(workers, len(jobs)), initializer=_init_figures, initargs=(bench.root,))
        images = pool.imap(_episode_image, jobs)
    try:
        for i, img in enumerate(images):
            out.append(img)
            if on_progress:
                on_progress(i + 1, len(jobs), f"{img.method}/{img.scenario}")
    finally:
        if pool is not None:
            pool.terminate()
    return out


def _palette_png(im) -> bytes:
    """A 256-colour PNG: the figures are flat colours, so this keeps them sharp at a third of the bytes."""
    from PIL import Image

    buf = io.BytesIO()
    im.quantize(colors=256, method=Image.Quantize.FASTOCTREE).save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def _gallery(images: Sequence[_EpisodeImage], methods: Sequence[str]) -> str:
    if not images:
        return "<p class=\"meta\">No episode logs in this bench folder.</p>"
    by = {(e.method, e.scenario): e for e in images}
    cols = [m for m in methods if any(e.method == m for e in images)]
    scen = list(dict.fromkeys(e.scenario for e in images))
    head = "".join(f"<th>{html.escape(m)}</th>" for m in cols)
    rows = []
    for s in scen:
        cells = []
        for m in cols:
            e = by.get((m, s))
            cells.append("<td>—</td>" if e is None else
                         f'<td><a href="#{e.anchor}">{_img(e.thumb, f"{m} on {s}")}</a>'
                         f'<div class="cap">{html.escape(e.caption)}</div></td>')
        rows.append(f'<tr><th class="name">{html.escape(s)}</th>{"".join(cells)}</tr>')
    return (f'<table class="gallery" id="gallery-table"><thead><tr><th class="name">Scenario</th>{head}</tr></thead>'
            f'<tbody>{"".join(rows)}</tbody></table>')


def _figures(images: Sequence[_EpisodeImage]) -> str:
    return "".join(
        f'<figure class="episode" id="{e.anchor}">{_img(e.full, f"{e.method} on {e.scenario}")}'
        f'<figcaption>{html.escape(e.scenario)} · {html.escape(e.method)} — {html.escape(e.caption)} · '
        f'<a href="#episodes">back to the thumbnails</a></figcaption></figure>' for e in images)


def _same(bench: BenchOutput, method: str, base: str) -> bool:
    """Whether ``method`` is ``base`` by construction: paired.json's record, else the method table's."""
    if base in bench.paired:
        return bool(bench.paired[base].get(method, {}).get("identical"))
    return method in METHODS and base in METHODS and method != base and identical_by_construction(method, base)


def _chance(root: Path) -> float | None:
    """The accuracy of a uniform guess among the real choices, from dataset.json (None without one)."""
    from coneqsa.bench.tables import chance_accuracy
    from coneqsa.dataset.io import load_dataset

    if not (root / "dataset.json").is_file():
        return None
    return chance_accuracy(load_dataset(root / "dataset.json", check_scenes=False))


def _tables(bench: BenchOutput, colors: dict[str, str]) -> list[str]:
    """The terminal's tables in its order, each ablation table followed by its paired differences."""
    methods = bench.methods
    out = []
    others = tuple(m for m in methods if all(m not in names for _, _, names, _ in TABLES))
    for table_id, title, names, base in (*TABLES, ("table-other", "Other methods", others, None)):
        if not any(m in methods for m in names):
            continue
        same = {m: base for m in names if base and m != base and _same(bench, m, base)}
        out += [f"<h3>{html.escape(title)}</h3>",
                metric_table(table_id, names, bench.summary, bench.intervals, colors, same)]
        if base and (rows := {m: r for m, r in bench.paired.get(base, {}).items() if m in methods}):
            out += [f'<p class="meta" id="paired-{base}-note">Paired differences to {html.escape(base)} '
                    "(paired.json: the same scenario resamples for both, so the spread between houses cancels; "
                    "* where the 95% interval excludes 0).</p>",
                    paired_table(f"paired-{base}", base, rows, colors)]
        if table_id == "table-floor" and (chance := _chance(bench.root)) is not None:
            out.append(f'<p class="meta" id="chance">chance (a uniform guess among the real choices): '
                       f"Acc {chance:.3f}</p>")
    return out


def _calibration_section(blocks: dict[str, dict[str, Any]], colors: dict[str, str]) -> list[str]:
    """The calibration table and the reliability diagrams; nothing for a summary.json without calibration."""
    if not blocks:
        return []
    return ['<h2 id="calibration-head">Calibration of the answers\' confidence</h2>',
            '<p class="meta">Each answer\'s confidence against whether it is right: ECE over 10 equal-width bins '
            "(weighted by the answers in each), the Brier score of the chosen answer's confidence, and the accuracy "
            "of the direct answers (settled from memory by the Finishing Module, no step of their own), which "
            "tau_direct promises. A bar under the diagonal is an over-confident bin.</p>",
            calibration_table(blocks, colors),
            _img(reliability_chart(blocks, list(blocks)), "reliability diagrams: accuracy per confidence bin, "
                                                          "one panel per method")]


def build_report(bench: BenchOutput, *, episode_methods: Sequence[str] | None = ("coneqsa", "explore-eqa"),
                 max_scenarios: int | None = None, on_progress: Progress | None = None, workers: int = 1) -> str:
    """The HTML text of the report. ``episode_methods`` (None: all) get a figure per scenario, at most
    ``max_scenarios`` scenarios (None: all), drawn by ``workers`` processes; ``on_progress(done, total,
    what)`` follows the figures."""
    methods = sort_by_family(bench.methods)
    colors = dict(zip(methods, method_colors(methods), strict=True))
    ep_methods = [m for m in (bench.methods if episode_methods is None else episode_methods) if m in bench.methods]
    scenarios = bench.scenarios[: max_scenarios] if max_scenarios is not None else bench.scenarios
    acc = accuracy_by_category(bench.questions, methods)
    lat = latency_by_level(bench.questions, methods)
    cats = list(dict.fromkeys(c for d in acc.values() for c in d))
    levels = [n for n, _, _ in LEVELS]
    charts = {
        "metrics": metric_chart(bench.summary, bench.intervals, methods),
        "category": grouped_chart(cats, {m: [acc[m].get(c, (math.nan, 0))[0] for c in cats] for m in methods},
                                  "Accuracy by question category", "accuracy"),
        "latency": grouped_chart(levels, {m: [lat[m][n][0] for n in levels] for m in methods},
                                 "Mean latency (t_answer − t_req) by annotated urgency level", "seconds"),
        "nuwl": grouped_chart(levels, {m: [lat[m][n][1] for n in levels] for m in methods},
                              "Mean NUWL-exact term (the headline reading) by annotated urgency level",
                              "NUWL-exact term"),
    }
    cal = calibration_blocks(bench)
    images = _episode_images(bench, ep_methods, scenarios, on_progress, workers)
    n_q = len({(q.scenario, q.qid) for q in bench.questions})
    sections = [
        "<h1>ConEQsA bench report</h1>",
        f'<p class="meta">{len(bench.scenarios)} scenarios, {n_q} questions, {len(methods)} methods. Values are '
        "means over all questions; brackets give the 95% bootstrap interval over scenarios. "
        f"<b>NUWL-exact is the headline reading</b> (the exploration steps taken between a question's arrival and "
        "its answer); NUWL (start rule) counts the questions started before it was started, NUWL-printed follows "
        "the paper's printed equation. DAR counts every answer without a step of its own, DAR@arrival only those "
        "settled as they arrived. Each method keeps one colour in every table and chart.</p>",
        '<nav><a href="#tables">Tables</a><a href="#charts">Charts</a>'
        + ('<a href="#calibration-head">Calibration</a>' if cal else "") + '<a href="#categories">By category</a>'
        '<a href="#urgency">By urgency</a><a href="#episodes">Episodes</a></nav>',
        '<h2 id="tables">Tables</h2>', *_tables(bench, colors),
        '<h2 id="charts">Metrics with intervals</h2>',
        _img(charts["metrics"], "bar charts of Acc, DAR, DAR@arrival, NS, NUWL-exact (headline), NUWL (start rule) "
                                "and NUWL-printed"),
        *_calibration_section(cal, colors),
        '<h2 id="categories">Accuracy by question category</h2>', category_table(acc, colors),
        _img(charts["category"], "accuracy by category"),
        '<h2 id="urgency">Latency and NUWL-exact by urgency level</h2>',
        '<p class="meta">Latency is the mean of t_answer − t_req over the questions of a level; the NUWL-exact term '
        "is u · (the steps taken between the question's arrival and its answer) / its step budget, whose mean over "
        "all questions is the NUWL-exact column.</p>",
        level_table(lat, colors), _img(charts["latency"], "latency by urgency level"),
        _img(charts["nuwl"], "NUWL-exact term by urgency level"),
        '<h2 id="episodes">Episodes</h2>',
        '<p class="meta">Each thumbnail links to its full figure below: the floor plan with the trajectory '
        "coloured by question (left) and the question timeline (right).</p>",
        _gallery(images, ep_methods), _figures(images),
    ]
    body = "\n".join(s for s in sections if s)
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>ConEQsA bench report</title>'
            f"<style>{_CSS}</style></head><body>\n{body}\n</body></html>\n")


def write_report(root: str | Path, out: str | Path, *,
                 episode_methods: Sequence[str] | None = ("coneqsa", "explore-eqa"),
                 max_scenarios: int | None = None, on_progress: Progress | None = None) -> Path:
    """Read the bench folder ``root`` and write its report to ``out``; return the path written."""
    text = build_report(read_bench(root), episode_methods=episode_methods, max_scenarios=max_scenarios,
                        on_progress=on_progress)
    out = Path(out)
    atomic_write_text(out, text)
    return out
