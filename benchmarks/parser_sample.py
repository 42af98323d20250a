"""Parser and urgency on the authors' CAEQs sample files: kind, targets, urgency level and urgency MAE, and
the open-vocabulary figure: the share of asked things that map to a category or are truthfully flagged.

    python benchmarks/parser_sample.py [SAMPLE_DIR]   (default /work/shared/caeqs-sample)

The files are read at run time and never copied. They carry the annotated urgency but no kind and no
targets, so those two are compared with hand labels written for this script (``_LABELS``, keyed by
file, list and position; no question text is stored here). A kind is the CAEQs category (our "color"
counts as "state"); targets are the catalog categories and rooms a careful reader finds named in the
question itself, not in its choices, under the 266-category vocabulary (cushions, plates, smoke, fire,
a clock and a woven basket are catalog things now; the labels were revised when the vocabulary grew).
Levels use ``coneqsa.levels``. Nothing here is fitted: the parser and the classifier are what ships.

The asked thing (``_ASKED``, hand labels too) is what the question is about, with the category names a
careful reader would accept for it; names the catalog does not hold are kept, so the figure follows the
catalog as it grows. A question is covered when the Parser grounds it on an accepted category that the
catalog holds, or, when the catalog holds none of them, says it is not grounded, with a reason.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from coneqsa.catalog import CATEGORIES
from coneqsa.levels import level_of
from coneqsa.reasoning.parsing import ParsedQuestion, Parser
from coneqsa.reasoning.urgency import UrgencyClassifier

_DEFAULT_DIR = Path("/work/shared/caeqs-sample")
_LISTS = ("questions_init", "questions_follow_up")

# (file stem, list, index) -> (category, targets). Hand labels; see the module docstring.
_LR, _K, _DR, _BR, _BA = "living room", "kitchen", "dining room", "bedroom", "bathroom"
_LABELS: dict[tuple[str, str, int], tuple[str, frozenset[str]]] = {
    ("G000-00007", "questions_init", 0): ("location", frozenset({"bowl", "plate"})),
    ("G000-00007", "questions_init", 1): ("state", frozenset({"dining table"})),
    ("G000-00007", "questions_init", 2): ("state", frozenset({"refrigerator"})),
    ("G000-00007", "questions_follow_up", 0): ("state", frozenset({"cushion", _LR, "sofa"})),
    ("G000-00007", "questions_follow_up", 1): ("existence", frozenset({"window", _BR})),
    ("G004-00037", "questions_init", 0): ("state", frozenset({_DR, "wall"})),
    ("G004-00037", "questions_init", 1): ("existence", frozenset({"bathtub", _BA})),
    ("G004-00037", "questions_init", 2): ("location", frozenset({"basket"})),  # a woven basket, by meaning
    ("G004-00037", "questions_follow_up", 0): ("existence", frozenset({"fire", "fireplace", _LR})),
    ("G004-00037", "questions_follow_up", 1): ("counting", frozenset({"chair", "dining table"})),
    ("G008-00051", "questions_init", 0): ("location", frozenset({"towel"})),
    ("G008-00051", "questions_init", 1): ("relation", frozenset({"oven", "microwave"})),
    ("G008-00051", "questions_init", 2): ("state", frozenset({"cushion", "sofa"})),
    ("G008-00051", "questions_follow_up", 0): ("counting", frozenset({"chair", "dining table"})),
    ("G008-00051", "questions_follow_up", 1): ("state", frozenset({"tv", _LR})),
    ("G012-00060", "questions_init", 0): ("existence", frozenset({"rug", _LR})),
    ("G012-00060", "questions_init", 1): ("counting", frozenset({"sink", _K})),
    ("G012-00060", "questions_init", 2): ("existence", frozenset({"fire", _K})),
    ("G012-00060", "questions_follow_up", 0): ("state", frozenset({"refrigerator"})),
    ("G012-00060", "questions_follow_up", 1): ("location", frozenset({"printer"})),
    ("G016-00072", "questions_init", 0): ("existence", frozenset({"rug", "sofa", _LR})),
    ("G016-00072", "questions_init", 1): ("state", frozenset({"refrigerator"})),
    ("G016-00072", "questions_init", 2): ("existence", frozenset({"dining table", "food"})),
    ("G016-00072", "questions_follow_up", 0): ("existence", frozenset({"fire", _K})),
    ("G016-00072", "questions_follow_up", 1): ("counting", frozenset({"sink", _K})),
    ("G020-00085", "questions_init", 0): ("counting", frozenset({"cushion", _LR, "sofa"})),
    ("G020-00085", "questions_init", 1): ("existence", frozenset({"fruit", _K})),
    ("G020-00085", "questions_init", 2): ("relation", frozenset({"bed", _BR})),
    ("G020-00085", "questions_follow_up", 0): ("existence", frozenset({_K, "smoke"})),
    ("G020-00085", "questions_follow_up", 1): ("counting", frozenset({"chair", "dining table", "flowers"})),
    ("G024-00095", "questions_init", 0): ("counting", frozenset({"sink", _K})),
    ("G024-00095", "questions_init", 1): ("state", frozenset({"refrigerator"})),
    ("G024-00095", "questions_init", 2): ("existence", frozenset({"fire", _K})),
    ("G024-00095", "questions_follow_up", 0): ("state", frozenset({"tv", _LR})),
    ("G024-00095", "questions_follow_up", 1): ("counting", frozenset({"cushion", _LR, "sofa"})),
    ("G028-00100", "questions_init", 0): ("counting", frozenset({"dining table", "plate"})),
    ("G028-00100", "questions_init", 1): ("counting", frozenset({"chair", "dining table"})),
    ("G028-00100", "questions_init", 2): ("existence", frozenset({_K, "smoke"})),
    ("G028-00100", "questions_follow_up", 0): ("state", frozenset({"cushion", _LR, "sofa"})),
    ("G028-00100", "questions_follow_up", 1): ("state", frozenset({"tv", _LR})),
    ("G032-00106", "questions_init", 0): ("counting", frozenset({"bed", "bed sheet", "bedspread", "cushion"})),
    ("G032-00106", "questions_init", 1): ("state", frozenset({"refrigerator"})),
    ("G032-00106", "questions_init", 2): ("state", frozenset({"clock", _LR})),
    ("G032-00106", "questions_follow_up", 0): ("existence", frozenset({_K, "smoke"})),
    ("G032-00106", "questions_follow_up", 1): ("location", frozenset({"backpack", "laptop"})),
    ("G036-00118", "questions_init", 0): ("counting", frozenset({"cushion", _LR, "sofa"})),
    ("G036-00118", "questions_init", 1): ("state", frozenset({"sink", _K})),
    ("G036-00118", "questions_init", 2): ("existence", frozenset({_K, "smoke"})),
    ("G036-00118", "questions_follow_up", 0): ("existence", frozenset({"rug", _LR})),
    ("G036-00118", "questions_follow_up", 1): ("existence", frozenset({"bathtub", _BA})),
}


# (file stem, list, index) -> (the asked thing, the category names that are right for it). Hand labels.
_I, _F = "questions_init", "questions_follow_up"
_CUSHION = ("cushion", "pillow", "throw pillow")
_ASKED: dict[tuple[str, str, int], tuple[str, tuple[str, ...]]] = {
    ("G000-00007", _I, 0): ("plates or bowls", ("plate", "bowl")),
    ("G000-00007", _I, 1): ("dining table", ("dining table",)),
    ("G000-00007", _I, 2): ("fridge door", ("refrigerator",)),
    ("G000-00007", _F, 0): ("cushions", _CUSHION),
    ("G000-00007", _F, 1): ("scenery outside", ()),
    ("G004-00037", _I, 0): ("walls", ("wall",)),
    ("G004-00037", _I, 1): ("bathtub", ("bathtub",)),
    ("G004-00037", _I, 2): ("woven basket", ("basket", "laundry basket")),
    ("G004-00037", _F, 0): ("fire or flame", ("fire",)),
    ("G004-00037", _F, 1): ("chairs", ("chair",)),
    ("G008-00051", _I, 0): ("towel", ("towel",)),
    ("G008-00051", _I, 1): ("oven", ("oven",)),
    ("G008-00051", _I, 2): ("cushions", _CUSHION),
    ("G008-00051", _F, 0): ("chairs", ("chair",)),
    ("G008-00051", _F, 1): ("television", ("tv",)),
    ("G012-00060", _I, 0): ("carpet", ("rug",)),
    ("G012-00060", _I, 1): ("sinks", ("sink",)),
    ("G012-00060", _I, 2): ("fire or flame", ("fire",)),
    ("G012-00060", _F, 0): ("fridge door", ("refrigerator",)),
    ("G012-00060", _F, 1): ("printer", ("printer",)),
    ("G016-00072", _I, 0): ("carpet", ("rug",)),
    ("G016-00072", _I, 1): ("fridge door", ("refrigerator",)),
    ("G016-00072", _I, 2): ("food", ("food",)),
    ("G016-00072", _F, 0): ("fire or flame", ("fire",)),
    ("G016-00072", _F, 1): ("sinks", ("sink",)),
    ("G020-00085", _I, 0): ("yellow cushions", _CUSHION),
    ("G020-00085", _I, 1): ("fruit", ("fruit",)),
    ("G020-00085", _I, 2): ("what is on the bed", ("bed",)),
    ("G020-00085", _F, 0): ("smoke", ("smoke",)),
    ("G020-00085", _F, 1): ("chairs", ("chair",)),
    ("G024-00095", _I, 0): ("sinks", ("sink",)),
    ("G024-00095", _I, 1): ("fridge door", ("refrigerator",)),
    ("G024-00095", _I, 2): ("fire or flame", ("fire",)),
    ("G024-00095", _F, 0): ("tv", ("tv",)),
    ("G024-00095", _F, 1): ("cushions", _CUSHION),
    ("G028-00100", _I, 0): ("white plates", ("plate",)),
    ("G028-00100", _I, 1): ("chairs", ("chair",)),
    ("G028-00100", _I, 2): ("smoke", ("smoke",)),
    ("G028-00100", _F, 0): ("cushion", _CUSHION),
    ("G028-00100", _F, 1): ("tv", ("tv",)),
    ("G032-00106", _I, 0): ("cushions", _CUSHION),
    ("G032-00106", _I, 1): ("fridge door", ("refrigerator",)),
    ("G032-00106", _I, 2): ("clock", ("clock", "wall clock")),
    ("G032-00106", _F, 0): ("smoke", ("smoke",)),
    ("G032-00106", _F, 1): ("small blue bag", ("backpack", "bag", "handbag")),
    ("G036-00118", _I, 0): ("cushions", _CUSHION),
    ("G036-00118", _I, 1): ("sinks", ("sink",)),
    ("G036-00118", _I, 2): ("smoke", ("smoke",)),
    ("G036-00118", _F, 0): ("carpet", ("rug",)),
    ("G036-00118", _F, 1): ("bathtub", ("bathtub",)),
}


def asked_coverage(p: ParsedQuestion, accepted: tuple[str, ...]) -> tuple[bool, str]:
    """Whether the parse covers the asked thing (see the module docstring), and what it said, in words."""
    held = [c for c in accepted if c in CATEGORIES]
    words = p.unknown or p.object or "-"
    if p.grounded:
        said = f"{words} -> {p.object}" + (f" (by meaning, {p.similarity:.2f})" if p.similarity is not None else "")
        return bool(held) and p.object in held, said
    said = f"not grounded: {p.ungrounded_reason or '(no reason given)'}"
    return not held and p.ungrounded_reason is not None, said


def _scalar(text: str) -> str:
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] == "'":
        return text[1:-1].replace("''", "'")
    if len(text) >= 2 and text[0] == text[-1] == '"':
        return text[1:-1].replace('\\"', '"')
    return text


def read_questions(path: Path) -> list[tuple[str, int, str, float]]:
    """(list, index, question text, urgency) of one CAEQs YAML file; PyYAML when installed, else a
    reader for the files' simple shape (lists of question/answer/urgency maps, folded plain scalars)."""
    try:
        import yaml  # type: ignore[import-untyped]
    except ImportError:
        yaml = None
    if yaml is not None:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
        return [(name, i, str(q["question"]), float(q["urgency"]))
                for name in _LISTS for i, q in enumerate(data.get(name) or [])]
    out: list[tuple[str, int, str, float]] = []
    current: str | None = None
    item: dict[str, str] = {}
    key: str | None = None

    def flush() -> None:
        if current is not None and "question" in item:
            index = sum(1 for r in out if r[0] == current)
            out.append((current, index, _scalar(item["question"]), float(item["urgency"])))

    for line in path.read_text(encoding="utf-8").splitlines():
        top = re.match(r"^(\w+):\s*(.*)$", line)
        if top:
            flush()
            item, key = {}, None
            current = top.group(1) if top.group(1) in _LISTS else None
            continue
        m = re.match(r"^(- |  )(\w+):\s*(.*)$", line)
        if m and current is not None:
            if m.group(1) == "- ":
                flush()
                item = {}
            key = m.group(2)
            item[key] = m.group(3)
        elif key is not None and line.startswith("    "):
            item[key] += " " + line.strip()
    flush()
    return out


def main(argv: list[str]) -> int:
    root = Path(argv[1]) if len(argv) > 1 else _DEFAULT_DIR
    files = sorted(root.glob("*.yaml"))
    if not files:
        print(f"no .yaml files in {root}", file=sys.stderr)
        return 1
    parser = Parser(UrgencyClassifier.from_examples())
    n = kind_ok = targets_ok = level_ok = labelled = 0
    abs_err = 0.0
    misses: list[str] = []
    asked_lines: list[str] = []
    covered = asked_n = 0
    for f in files:
        for name, i, text, u in read_questions(f):
            p = parser.parse(text)
            n += 1
            asked = _ASKED.get((f.stem, name, i))
            if asked is not None:
                ok, said = asked_coverage(p, asked[1])
                asked_n += 1
                covered += ok
                asked_lines.append(f"  {'ok  ' if ok else 'MISS'} {f.stem} {name}[{i}] asked: {asked[0]}: {said}")
            abs_err += abs(p.urgency - u)
            level_ok += level_of(p.urgency) == level_of(u)
            if level_of(p.urgency) != level_of(u):
                misses.append(f"{f.stem} {name}[{i}]: urgency {u:.2f} ({level_of(u)}), "
                              f"estimated {p.urgency:.2f} ({level_of(p.urgency)})")
            label = _LABELS.get((f.stem, name, i))
            if label is None:
                continue
            labelled += 1
            kind = "state" if p.kind == "color" else p.kind
            kind_ok += kind == label[0]
            targets_ok += p.targets == label[1]
            if kind != label[0] or p.targets != label[1]:
                misses.append(f"{f.stem} {name}[{i}]: kind {kind} (label {label[0]}), targets "
                              f"{sorted(p.targets)} (label {sorted(label[1])})")
    print(f"{len(files)} files, {n} questions ({labelled} with hand labels)")
    if labelled:
        print(f"kind accuracy      {kind_ok / labelled:.3f}  ({kind_ok}/{labelled})")
        print(f"targets exact      {targets_ok / labelled:.3f}  ({targets_ok}/{labelled})")
    print(f"urgency level acc  {level_ok / n:.3f}  ({level_ok}/{n})   goal >= 0.90")
    print(f"urgency MAE        {abs_err / n:.3f}            goal <= 0.08")
    if asked_n:
        print(f"asked thing covered {covered / asked_n:.3f}  ({covered}/{asked_n})   mapped to a category the catalog "
              "holds, or flagged not grounded with a reason; goal 1.0")
    for line in misses:
        print("  miss:", line)
    for line in asked_lines:
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
