"""The household vocabulary in figures, and what questions ask about: the real CAEQs sample against a
generated split.

Prints (1) the vocabulary's size by kind (object, hazard, light, fixture, surface) and by target group;
(2) for the real CAEQs questions in ``--sample`` (a folder of the authors' YAML files, read only) and
for the generated test split, the share of questions by the group of the thing asked about
(furniture/appliance, small object, non-object: surfaces, lights, hazards, doors and windows; "none"
when no category of the vocabulary is named) and by question kind. The asked thing of a real question
is the first category its stem names (``coneqsa.dataset.targets.mentioned_category``); of a generated
one, its ``meta.targets[0]``. Prints figures only.
Run: ``python benchmarks/vocabulary_stats.py [--sample ../shared/caeqs-sample] [--scenes 40] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import re
from collections import Counter
from pathlib import Path

import yaml

from coneqsa.catalog import KINDS, builtin_vocabulary
from coneqsa.dataset.generator import generate_dataset
from coneqsa.dataset.targets import TARGET_GROUPS, mentioned_category, question_kind, target_group

_KIND_OF_TEMPLATE = {"exists_room": "existence", "exists_house": "existence", "count_room": "counting",
                     "count_house": "counting", "count_group": "counting", "state": "state", "color": "color",
                     "where": "location", "on_top": "relation", "on_top_device": "relation", "under": "relation",
                     "next_to": "relation"}
_QKINDS = ("existence", "counting", "state", "color", "material", "location", "relation", "other")


def _stem(text: str) -> str:
    return re.split(r"\s[A-D]\)", " " + text, maxsplit=1)[0].strip()


def sample_questions(folder: Path) -> list[tuple[str, str, str]]:
    """(group, question kind, category kind) of every question of the sample's YAML files."""
    vocab = builtin_vocabulary()
    out = []
    for path in sorted(folder.glob("*.yaml")):
        doc = yaml.safe_load(path.read_text())
        for key in ("questions_init", "questions_follow_up"):
            for q in doc.get(key) or []:
                stem = _stem(str(q["question"]))
                name = mentioned_category(stem)
                cat = vocab.categories[name] if name else None
                out.append((target_group(cat) if cat else "none", question_kind(stem), cat.kind if cat else "none"))
    return out


def generated_questions(scenes: int, seed: int) -> list[tuple[str, str, str]]:
    vocab = builtin_vocabulary()
    ds = generate_dataset("test", n_scenes=scenes, seed=seed)
    out = []
    for sc in ds.scenarios:
        for q in sc.questions:
            cat = vocab.categories[q.meta["targets"][0]]
            out.append((target_group(cat), _KIND_OF_TEMPLATE[q.meta["kind"]], cat.kind))
    return out


def _shares(items: list[str], keys: tuple[str, ...]) -> list[str]:
    n = max(1, len(items))
    c = Counter(items)
    return [f"{100 * c[k] / n:5.1f}%" for k in keys]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = Path(__file__).resolve().parents[1]
    near = [p / "shared" / "caeqs-sample" for p in (here, here.parent, here.parents[1])]
    ap.add_argument("--sample", type=Path, default=next((p for p in near if p.is_dir()), near[1]))
    ap.add_argument("--scenes", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    vocab = builtin_vocabulary()
    cats = list(vocab.categories.values())
    print(f"vocabulary: {len(cats)} categories ({vocab.digest[:19]}...)")
    kinds = Counter(c.kind for c in cats)
    print("  by kind:  " + ", ".join(f"{k} {kinds[k]}" for k in KINDS))
    groups = Counter(target_group(c) for c in cats)
    print("  by group: " + ", ".join(f"{g} {groups[g]}" for g in TARGET_GROUPS))
    real = sample_questions(args.sample) if args.sample.is_dir() else []
    gen = generated_questions(args.scenes, args.seed)
    rows = (("real CAEQs sample", real), (f"generated test ({args.scenes} scenes, seed {args.seed})", gen))
    gkeys = (*TARGET_GROUPS, "none")
    print("\nasked thing, share of questions     n   " + "  ".join(f"{g:>19}" for g in gkeys))
    for label, items in rows:
        shares = _shares([g for g, _, _ in items], gkeys)
        print(f"  {label:<33}{len(items):4d}   " + "  ".join(f"{s:>19}" for s in shares))
    print("\nquestion kind, share                n   " + "  ".join(f"{k:>9}" for k in _QKINDS))
    for label, items in rows:
        shares = _shares([k for _, k, _ in items], _QKINDS)
        print(f"  {label:<33}{len(items):4d}   " + "  ".join(f"{s:>9}" for s in shares))
    print("\nnon-object targets by kind, share   n   " + "  ".join(f"{k:>9}" for k in KINDS[1:]))
    for label, items in rows:
        kinds_of = [c for _, _, c in items if c not in ("object", "none")]
        shares = _shares(kinds_of, KINDS[1:])
        print(f"  {label:<33}{len(kinds_of):4d}   " + "  ".join(f"{s:>9}" for s in shares))


if __name__ == "__main__":
    main()
