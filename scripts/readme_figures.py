"""The README's results tables, showcase episode and figures, regenerated from a bench folder or checked against one.

    coneqsa bench --workers 2 --out runs/bench      # the README's command (the default bench)
    python scripts/readme_figures.py                # docs/episode_<method>.png, docs/showcase.json, README blocks
    python scripts/readme_figures.py --check        # exit 1, with a diff, when any of them is stale

The README's generated text lies between ``<!-- readme_figures:NAME -->`` and ``<!-- /readme_figures:NAME -->``
and is never edited by hand. ``docs/showcase.json`` records the data the two episode figures are drawn from
(each log's SHA-256 and its story per question), so that ``--check`` compares data, not PNG bytes, which vary
with the matplotlib version. ``PAPER_TABLE_I`` and ``PAPER_TABLE_II`` are the paper's printed numbers.
"""

from __future__ import annotations

import argparse
import csv
import difflib
import hashlib
import json
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from coneqsa.errors import ConEQsAError

ROOT = Path(__file__).resolve().parents[1]
#: The showcase scenario and the two methods whose episode figures the README shows.
SHOWCASE = "test-038"
SHOWN: tuple[tuple[str, str], ...] = (("coneqsa", "ConEQsA"), ("explore-eqa", "Explore-EQA"))
#: What a default bench (``coneqsa bench`` with no option but --workers/--out) records in its manifest.
DEFAULT_DATASET = {"name": "caeqs-synthetic-test-seed0", "split": "test", "scenarios": 40}

_HEADS = {"acc": "Acc ↑", "dar": "DAR ↑", "dar_on_arrival": "DAR@arrival ↑", "ns": "NS ↓",
          "nuwl_exact": "NUWL-exact ↓ (headline)", "nuwl": "NUWL ↓ (start rule)",
          "nuwl_printed": "NUWL-printed ↓ (printed equation)"}
_COLS = ("acc", "dar", "dar_on_arrival", "ns", "nuwl_exact", "nuwl", "nuwl_printed")
_DELTAS = (("acc", "ΔAcc"), ("ns", "ΔNS"), ("nuwl_exact", "ΔNUWL-exact"))


@dataclass(frozen=True, slots=True)
class PaperRow:
    """One printed row of the paper's Table I or II, and the method of ours it is set beside."""

    printed: str
    ours: str
    acc: float
    dar: float
    ns: float
    nuwl: float


#: Table I of the paper (ConEQsA vs sequential baselines), as printed.
PAPER_TABLE_I: tuple[PaperRow, ...] = (
    PaperRow("ConEQsA (Ours)", "coneqsa", 0.65, 0.09, 0.321, 0.204),
    PaperRow("Explore-EQA", "explore-eqa", 0.62, 0.00, 0.472, 0.551),
    PaperRow("Memory-EQA", "memory-eqa", 0.64, 0.00, 0.410, 0.474),
)
#: Table II of the paper (ablations), as printed; the paper ran the weights 1, 1, 1, 3.
PAPER_TABLE_II: tuple[PaperRow, ...] = (
    PaperRow("ConEQsA", "coneqsa-paper-weights", 0.65, 0.090, 0.321, 0.204),
    PaperRow("w/o Priority", "wo-priority", 0.63, 0.085, 0.398, 0.232),
    PaperRow("w/o Urgency", "wo-urgency-paper", 0.63, 0.085, 0.385, 0.223),
    PaperRow("w/o Scope", "wo-scope-paper", 0.65, 0.090, 0.336, 0.213),
    PaperRow("w/o Reward", "wo-reward-paper", 0.64, 0.085, 0.374, 0.226),
    PaperRow("w/o Dependency", "wo-dependency-paper", 0.64, 0.085, 0.341, 0.218),
)


@dataclass(frozen=True, slots=True)
class EarlierRow:
    """One method's figures on the default bench of an earlier world, to set beside today's."""

    method: str
    acc: float
    dar: float
    ns: float
    nuwl_exact: float


#: The default bench on the 63-category world with the hand-written commonsense (main at e849242,
#: 2026-12-23), as its README printed it: what the open world of issue 19 changed.
BEFORE_OPEN_WORLD: tuple[EarlierRow, ...] = (
    EarlierRow("coneqsa", 0.675, 0.345, 0.337, 0.209),
    EarlierRow("explore-eqa", 0.600, 0.000, 0.722, 0.547),
    EarlierRow("memory-eqa", 0.625, 0.000, 0.376, 0.322),
    EarlierRow("wo-priority", 0.620, 0.420, 0.353, 0.239),
    EarlierRow("wo-urgency", 0.600, 0.335, 0.344, 0.230),
    EarlierRow("wo-reward", 0.670, 0.360, 0.340, 0.215),
    EarlierRow("wo-dependency", 0.670, 0.350, 0.340, 0.210),
    EarlierRow("wo-cost", 0.640, 0.370, 0.354, 0.227),
    EarlierRow("coneqsa-paper-weights", 0.660, 0.345, 0.345, 0.219),
    EarlierRow("coneqsa-reference", 0.615, 0.290, 0.525, 0.319),
    EarlierRow("oracle", 0.905, 0.440, 0.309, 0.168),
    EarlierRow("oracle-scheduler", 0.640, 0.425, 0.347, 0.224),
    EarlierRow("blind", 0.375, 0.505, 0.337, 0.356),
    EarlierRow("prior-only", 0.425, 0.505, 0.337, 0.356),
)


def _before_table(bench: Bench) -> list[str]:
    """Each earlier row beside the same method's figure on this bench (before -> now)."""
    head = ["Method", *(f"{_HEADS[k]} before → now" for k in ("acc", "dar", "ns", "nuwl_exact"))]
    rows = [[f"`{r.method}`", *(f"{getattr(r, k):.3f} → {bench.summary[r.method][k]:.3f}"
                                for k in ("acc", "dar", "ns", "nuwl_exact"))]
            for r in BEFORE_OPEN_WORLD if r.method in bench.summary]
    return _md(head, rows)


class ReadmeError(ConEQsAError):
    """A bench folder or README the script cannot use; the message says which file and why."""


@dataclass(frozen=True, slots=True)
class Bench:
    """What the script reads from a bench output folder."""

    root: Path
    summary: dict[str, dict]
    intervals: dict[str, dict[str, list[float]]]
    paired: dict[str, dict[str, dict]]
    manifest: dict
    questions: dict[str, list[dict[str, str]]]


def read_bench(root: Path) -> Bench:
    """summary.json, intervals.json, paired.json, manifest.json and questions.csv of ``root``."""
    def load(name: str) -> dict:
        path = root / name
        if not path.is_file():
            raise ReadmeError(f"{path}: not found; run the README's bench command first "
                              f"(coneqsa bench --workers 2 --out {root})")
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ReadmeError(f"{path}:{exc.lineno}: malformed JSON: {exc.msg}") from None

    summary, intervals, paired, manifest = (load(n) for n in ("summary.json", "intervals.json", "paired.json",
                                                              "manifest.json"))
    questions: dict[str, list[dict[str, str]]] = {}
    if not (root / "questions.csv").is_file():
        raise ReadmeError(f"{root / 'questions.csv'}: not found; run the README's bench command first")
    with (root / "questions.csv").open(newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            questions.setdefault(row["method"], []).append(row)
    return Bench(root, summary, intervals, paired, manifest, questions)


def default_bench_problems(bench: Bench) -> list[str]:
    """Why ``bench`` is not the README's default bench (every method, default settings), if it is not."""
    from coneqsa.bench.outdir import method_digest
    from coneqsa.methods import METHODS, resolve

    ds = bench.manifest.get("dataset", {})
    out = [f"dataset {k} is {ds.get(k)!r}, not {v!r}" for k, v in DEFAULT_DATASET.items() if ds.get(k) != v]
    recorded = bench.manifest.get("methods", {})
    if set(recorded) != set(METHODS):
        out.append(f"methods are {sorted(recorded)}, not all {len(METHODS)} (--methods all)")
    out += [f"method {m} ran with other settings (--perception?)" for m, config in METHODS.items()
            if m in recorded and recorded[m] != method_digest(resolve(config))]
    if bench.manifest.get("seed") != 0:
        out.append(f"seed is {bench.manifest.get('seed')}, not 0")
    if bench.manifest.get("config_digest") is not None:
        out.append("it ran with --config")
    return out


# ------------------------------------------------------------------------------------------ the tables
def _cell(bench: Bench, method: str, key: str) -> str:
    lo, hi = bench.intervals[method][key]
    return f"{bench.summary[method][key]:.3f} [{lo:.2f}, {hi:.2f}]"


def _md(head: Sequence[str], rows: Sequence[Sequence[str]], numbers: Sequence[int] | None = None) -> list[str]:
    """A pipe table; the columns ``numbers`` (default: all but the first) are right-aligned."""
    right = range(1, len(head)) if numbers is None else numbers
    rule = "| " + " | ".join("---:" if i in right else "---" for i in range(len(head))) + " |"
    return ["| " + " | ".join(head) + " |", rule, *("| " + " | ".join(r) + " |" for r in rows)]


def _metric_table(bench: Bench, names: Sequence[str], cols: Sequence[str], base: str | None = None) -> list[str]:
    """One row per method of ``names`` in the bench; with ``base``, the paired differences to it (paired.json)
    and ``= base`` for a method that is ``base`` by construction, as the terminal prints them."""
    head = ["Method", *(_HEADS[k] for k in cols), *((d for _, d in _DELTAS) if base else ())]
    rows = []
    for m in (n for n in names if n in bench.summary):
        pair = bench.paired.get(base, {}).get(m) if base else None
        if pair and pair.get("identical"):
            rows.append([f"`{m}`", f"= {base}", *("—" for _ in range(len(cols) - 1 + len(_DELTAS)))])
            continue
        cells = [_cell(bench, m, k) for k in cols]
        if base:
            cells += [_delta(pair[k]) if pair else "" for k, _ in _DELTAS]
        rows.append([f"`{m}`", *cells])
    return _md(head, rows)


def _delta(d: Sequence[float]) -> str:
    star = "*" if d[1] > 0 or d[2] < 0 else ""
    return f"{d[0]:+.3f}{star} [{d[1]:+.2f}, {d[2]:+.2f}]"


def reference_numbers(bench: Bench, name: str, *, order_branch: bool | None = None) -> dict[str, float]:
    """What the authors' evaluator gives ``name``'s episodes (``--protocol reference``), from questions.csv;
    ``order_branch`` forces one NUWL formula (None: the one the authors use for that method)."""
    from coneqsa.methods import resolve
    from coneqsa.reference_protocol import records_from_results, reference_metrics, uses_order_branch

    results = [_result(r) for r in bench.questions[name]]
    order = uses_order_branch(resolve(name)) if order_branch is None else order_branch
    return reference_metrics(records_from_results(results), order_branch=order).as_dict()


def _result(row: dict[str, str]):
    from coneqsa.metrics import ROW_FIELDS, QuestionResult

    kinds = QuestionResult.__annotations__
    out: dict[str, object] = {}
    for name in ROW_FIELDS:
        raw, kind = row[name], kinds[name]
        if kind == "bool":
            out[name] = raw == "True"
        elif kind == "int":
            out[name] = int(raw)
        elif kind == "float":
            out[name] = float(raw)
        elif kind.startswith("str |"):
            out[name] = raw or None
        else:
            out[name] = raw
    return QuestionResult(**out)


def _paper_table(bench: Bench, rows: Sequence[PaperRow], extra: Sequence[str] = ()) -> list[str]:
    heads = ("Acc ↑", "DAR ↑", "NS ↓", "NUWL ↓ (their two rules)")
    head = ["Paper's row", "ours", *(f"{h} {w}" for h in heads for w in ("ours", "paper"))]
    body = []
    for p in rows:
        if p.ours not in bench.summary:
            continue
        ref = reference_numbers(bench, p.ours)
        body.append([p.printed, f"`{p.ours}`", *(v for k in ("acc", "dar", "ns", "nuwl")
                                                  for v in (f"{ref[k]:.3f}", f"{getattr(p, k):.3f}"))])
    for m in (m for m in extra if m in bench.summary):
        ref = reference_numbers(bench, m)
        body.append(["—", f"`{m}`", *(v for k in ("acc", "dar", "ns", "nuwl") for v in (f"{ref[k]:.3f}", "—"))])
    return _md(head, body)


def results_block(bench: Bench) -> str:
    """The README's results: Tables I and II with intervals and paired differences, bounds and floors, and
    our episodes scored by the authors' evaluator beside the paper's printed numbers."""
    from coneqsa.bench.tables import chance_accuracy
    from coneqsa.dataset.io import load_dataset
    from coneqsa.methods import BOUNDS, FLOORS, TABLE_I, TABLE_II, TABLE_II_PAPER

    n_q = bench.summary["coneqsa"]["n_questions"]
    n_s = bench.manifest["dataset"]["scenarios"]
    chance = chance_accuracy(load_dataset(bench.root / "dataset.json", check_scenes=False))
    lines = [
        f"The default bench ({n_s} scenes, {n_q} questions per method); each cell is the mean over questions and "
        "its 95% bootstrap interval over scenes. NUWL-exact is the headline reading; NUWL counts the questions "
        "started before q_i was started, NUWL-printed follows the printed equation (The metrics, above).",
        "",
        "**Table I: ConEQsA vs the sequential baselines**",
        "",
        *_metric_table(bench, TABLE_I, _COLS),
        "",
        f"**Table II: ablations of the priority score, tuned weights** (Δ: paired difference to `{TABLE_II[0]}` on "
        "the same scene resamples, * where its 95% interval excludes 0; `= coneqsa`: that term's tuned weight is "
        "already 0, so the method is `coneqsa` itself)",
        "",
        *_metric_table(bench, TABLE_II, _COLS, base=TABLE_II[0]),
        "",
        "**Table II with the paper's weights (1, 1, 1, 3)** (`wo-priority` has no weights, so it is the row above), "
        "and `coneqsa-reference`, what the authors' released code runs "
        f"(Δ: paired difference to `{TABLE_II_PAPER[0]}`)",
        "",
        *_metric_table(bench, TABLE_II_PAPER, _COLS, base=TABLE_II_PAPER[0]),
        "",
        f"**Bounds (read ground truth) and floors (no perception)**; a uniform guess among the real choices "
        f"scores Acc {chance:.3f}",
        "",
        *_metric_table(bench, (*BOUNDS, *FLOORS), _COLS),
        "",
        "**Beside the paper.** Our episodes scored the way the authors' evaluator scores theirs (`coneqsa bench "
        "--protocol reference`: Acc, DAR and NS averaged per scene first, NS over explored questions only, NUWL "
        "by the printed time rule for ConEQsA and its ablations but by a running sum in finish order for the two "
        "baselines), next to the paper's printed Tables I and II (HM3D scenes, GPT models).",
        "",
        *_paper_table(bench, PAPER_TABLE_I),
        "",
        *_paper_table(bench, PAPER_TABLE_II, extra=("coneqsa-reference",)),
        "",
        _one_formula_sentence(bench),
        "",
        "**Before the open world.** The same bench on the first world (63 categories, hand-written commonsense; "
        "main at e849242, 2026-12-23) beside this one:",
        "",
        *_before_table(bench),
    ]
    return "\n".join(lines)


def _one_formula_sentence(bench: Bench) -> str:
    """Table I's methods by one NUWL formula each: the printed time rule, and NUWL-exact (the headline)."""
    names = [m for m in ("coneqsa", "explore-eqa", "memory-eqa") if m in bench.summary]
    if not names:
        return ""
    time = ", ".join(f"`{m}` {reference_numbers(bench, m, order_branch=False)['nuwl']:.3f}" for m in names)
    order = ", ".join(f"`{m}` {reference_numbers(bench, m, order_branch=True)['nuwl']:.3f}" for m in names[1:])
    exact = ", ".join(f"`{m}` {bench.summary[m]['nuwl_exact']:.3f}" for m in names)
    return (f"One NUWL formula for every method of Table I: the printed time rule gives {time}"
            + (f" (the running sum the authors score the baselines with: {order})" if order else "")
            + f"; NUWL-exact gives {exact}.")


# ------------------------------------------------------------------------------------------ the showcase
def showcase_data(bench: Bench, scenario: str = SHOWCASE) -> dict:
    """What the showcase figures are drawn from: per method, the log's SHA-256 and each question's story."""
    from coneqsa.timeline import read_episode

    episodes = {}
    for m, _ in SHOWN:
        log = bench.root / "logs" / m / f"{scenario}.jsonl"
        if not log.is_file():
            raise ReadmeError(f"{log}: not found; the showcase needs {m} on {scenario}")
        ep = read_episode(log)
        episodes[m] = {
            "log": f"logs/{m}/{scenario}.jsonl",
            "sha256": hashlib.sha256(log.read_bytes()).hexdigest(),
            "figure": f"docs/episode_{m}.png",
            "steps": len(ep.steps),
            "questions": [{"qid": q.qid, "label": q.label, "text": q.text, "urgency": q.urgency,
                           "arrived_s": q.t_arrived, "first_selected_s": q.t_first_selected,
                           "answered_s": q.t_answer, "answer": q.answer, "truth": q.truth, "direct": q.direct,
                           "steps": q.steps, "budget_spent": q.budget_spent,
                           "preempted_by": [by for _, by in q.preemptions]} for q in ep.questions],
        }
    return {"scenario": scenario, "dataset_digest": bench.manifest["dataset"]["digest"], "episodes": episodes}


def _how(q: dict) -> tuple[str, str]:
    """How a question of ``showcase_data`` was answered, and the mark of its answer (✓ or ✗ and the truth)."""
    mark = f"✓ {q['answer']}" if q["answer"] == q["truth"] else f"✗ {q['answer']} (true {q['truth']})"
    if q["answered_s"] is None:
        return "not answered", mark
    if q["direct"]:
        wait = q["answered_s"] - q["arrived_s"]
        return ("from memory as it arrived" if wait == 0 else f"from memory after waiting {wait:.0f} s"), mark
    wait = (q["first_selected_s"] if q["first_selected_s"] is not None else q["arrived_s"]) - q["arrived_s"]
    how = f"after waiting {wait:.0f} s, {q['steps']} steps" if wait else f"{q['steps']} steps"
    if q["budget_spent"]:
        how += " (budget spent)"
    if q["preempted_by"]:
        how += f", preempted {len(q['preempted_by'])}x"
    return how, mark


def _cell_how(q: dict) -> str:
    how, mark = _how(q)
    return how if q["answered_s"] is None else f"{q['answered_s']:.0f} s, {how}: {mark}"


def showcase_block(data: dict) -> str:
    """The showcase's story as a table, and a sentence on its most urgent question, from ``showcase_data``."""
    eps = data["episodes"]
    first = eps[SHOWN[0][0]]["questions"]
    head = ["question", "urgency", "arrives", *(f"{label}: answered at, how" for _, label in SHOWN)]
    rows = []
    for i, q in enumerate(first):
        text = q["text"].replace("|", "\\|")
        rows.append([f"{q['label']} {text}", f"{q['urgency']:.2f}", f"{q['arrived_s']:.0f} s",
                     *(_cell_how(eps[m]["questions"][i]) for m, _ in SHOWN)])
    totals = "; ".join(
        f"{label}: {sum(q['answer'] == q['truth'] for q in eps[m]['questions'])} of {len(first)} right, "
        f"{eps[m]['steps']} steps" for m, label in SHOWN)
    urgent = max(range(len(first)), key=lambda i: first[i]["urgency"])
    story = []
    for m, label in SHOWN:
        q = eps[m]["questions"][urgent]
        how, mark = _how(q)
        story.append(f"{label} answers it at {q['answered_s']:.0f} s, {how} ({mark})")
    return "\n".join([
        f"Scenario {data['scenario']} of the default test split, from the bench's logs "
        f"(`runs/bench/logs/<method>/{data['scenario']}.jsonl`). {totals}.",
        "",
        *_md(head, rows, numbers=(1, 2)),
        "",
        f"The most urgent question, {first[urgent]['label']} (u = {first[urgent]['urgency']:.2f}, arriving at "
        f"{first[urgent]['arrived_s']:.0f} s): " + "; ".join(story) + ".",
    ])


# ------------------------------------------------------------------------------------------ the README
def _markers(name: str) -> tuple[str, str]:
    return f"<!-- readme_figures:{name} -->", f"<!-- /readme_figures:{name} -->"


def replace_block(text: str, name: str, block: str, *, where: str = "README.md") -> str:
    """``text`` with the lines between ``name``'s markers replaced by ``block``."""
    begin, end = _markers(name)
    pattern = re.compile(re.escape(begin) + r"\n.*?" + re.escape(end), re.DOTALL)
    if len(pattern.findall(text)) != 1:
        raise ReadmeError(f"{where}: needs exactly one '{begin}' ... '{end}' pair, each on its own line")
    return pattern.sub(lambda _: f"{begin}\n{block}\n{end}", text)


def expected(bench: Bench, readme: Path, scenario: str = SHOWCASE) -> tuple[str, str]:
    """The text of ``readme`` with its blocks as ``bench`` makes them, and the showcase.json text."""
    data = showcase_data(bench, scenario)
    text = replace_block(readme.read_text(encoding="utf-8"), "results", results_block(bench), where=str(readme))
    text = replace_block(text, "showcase", showcase_block(data), where=str(readme))
    return text, json.dumps(data, indent=2, ensure_ascii=False) + "\n"


def stale(readme_path: Path, showcase_path: Path, bench: Bench, scenario: str = SHOWCASE) -> list[str]:
    """A unified diff per file that differs from what ``bench`` makes (empty: all current)."""
    want_readme, want_json = expected(bench, readme_path, scenario)
    out = []
    for path, want in ((readme_path, want_readme), (showcase_path, want_json)):
        have = path.read_text(encoding="utf-8") if path.is_file() else ""
        if have != want:
            out.append("".join(difflib.unified_diff(have.splitlines(True), want.splitlines(True),
                                                    f"{path} (as it is)", f"{path} (from {bench.root})")))
    return out


def write(readme_path: Path, docs: Path, bench: Bench, scenario: str = SHOWCASE) -> list[Path]:
    """Draw the showcase figures into ``docs`` and rewrite showcase.json and the README's blocks."""
    from coneqsa.bench.figures import save_episode_figure

    want_readme, want_json = expected(bench, readme_path, scenario)
    written = [save_episode_figure(bench.root / "logs" / m / f"{scenario}.jsonl", docs / f"episode_{m}.png",
                                   dataset=bench.root / "dataset.json") for m, _ in SHOWN]
    (docs / "showcase.json").write_text(want_json, encoding="utf-8")
    readme_path.write_text(want_readme, encoding="utf-8")
    return [*written, docs / "showcase.json", readme_path]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bench", type=Path, default=ROOT / "runs" / "bench", help="bench output folder")
    ap.add_argument("--readme", type=Path, default=ROOT / "README.md")
    ap.add_argument("--docs", type=Path, default=ROOT / "docs", help="where the figures and showcase.json go")
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 with a diff when anything is stale")
    ap.add_argument("--scenario", default=SHOWCASE, help="the showcase scenario")
    ap.add_argument("--any-bench", action="store_true", help="accept a bench that is not the default one")
    args = ap.parse_args(argv)
    try:
        bench = read_bench(args.bench)
        problems = [] if args.any_bench else default_bench_problems(bench)
        if problems:
            raise ReadmeError(f"{args.bench}: not the README's default bench: {'; '.join(problems)}")
        if args.check:
            diffs = stale(args.readme, args.docs / "showcase.json", bench, args.scenario)
            for d in diffs:
                sys.stdout.write(d)
            missing = [f"docs/episode_{m}.png" for m, _ in SHOWN if not (args.docs / f"episode_{m}.png").is_file()]
            if diffs or missing:
                print(f"stale: {len(diffs)} file(s) differ from {args.bench}"
                      + (f"; missing {', '.join(missing)}" if missing else "")
                      + "; run python scripts/readme_figures.py", file=sys.stderr)
                return 1
            print(f"README.md and docs/showcase.json match {args.bench}")
            return 0
        for path in write(args.readme, args.docs, bench, args.scenario):
            print(f"wrote {path}")
        return 0
    except (ReadmeError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
