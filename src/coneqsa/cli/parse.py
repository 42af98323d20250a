"""``coneqsa parse DATASET [--json]``: what the agent understood of each question of a dataset.

Per question: kind, targets, room, attribute, scope, urgency (estimated from the text, never the
annotation), the earlier questions it depends on, and whether it is grounded: the asked thing names a
catalog category, directly or by meaning (the concept index), else the reason it cannot be perceived.
Registered on the ``coneqsa`` app by ``coneqsa.cli`` as ``parse``; heavy imports stay inside.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

__all__ = ["parse_command", "parsed_rows"]


def parsed_rows(path: Path) -> list[dict[str, Any]]:
    """One dict per question, scenarios in file order and questions in arrival order."""
    from coneqsa.dataset.io import load_dataset
    from coneqsa.levels import level_of
    from coneqsa.reasoning.dependencies import infer_dependencies
    from coneqsa.reasoning.parsing import Parser
    from coneqsa.reasoning.urgency import UrgencyClassifier

    ds = load_dataset(path, check_scenes=False)
    parser = Parser(UrgencyClassifier.from_examples())
    rows: list[dict[str, Any]] = []
    for sc in ds.scenarios:
        history = []
        for q in sorted(sc.questions, key=lambda q: q.arrival_s):
            p = parser.parse(q.text, q.choices)
            deps = infer_dependencies((q.id, p), history)
            history.append((q.id, p))
            rows.append({
                "scenario": sc.id, "qid": q.id, "text": q.text, "kind": p.kind, "targets": sorted(p.targets),
                "object": p.object, "landmark": p.landmark, "room": p.room, "room_type": p.room_type,
                "attribute": p.attribute, "relation": p.relation, "scope": p.scope,
                "urgency": round(p.urgency, 4), "level": level_of(p.urgency), "dependencies": deps,
                "grounded": p.grounded, "unknown": p.unknown, "negated": p.negated,
                "similarity": p.similarity, "ungrounded_reason": p.ungrounded_reason,
            })
    return rows


def _line(r: dict[str, Any]) -> str:
    parts = [f"{r['qid']}: {r['kind']}", f"targets={','.join(r['targets']) or '-'}"]
    for key in ("object", "landmark", "room", "attribute", "relation"):
        if r[key] is not None:
            parts.append(f"{key}={r[key]}")
    parts.append(f"scope={r['scope']}")
    parts.append(f"urgency={r['urgency']:.2f} ({r['level']})")
    if r["dependencies"]:
        parts.append(f"depends on {','.join(r['dependencies'])}")
    if r["negated"]:
        parts.append("negated")
    if not r["grounded"]:
        parts.append(f"NOT GROUNDED: {r['ungrounded_reason'] or 'names nothing the agent can look for'}")
    elif r["unknown"] and r["similarity"] is not None:
        parts.append(f"'{r['unknown']}' read as {r['object']} by meaning ({r['similarity']:.2f})")
    elif r["unknown"]:
        parts.append(f"unknown subject: {r['unknown']}")
    return "  ".join(parts)


def parse_command(
    dataset: Annotated[Path, typer.Argument(help="CAEQs dataset JSON file.")],
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object per question and line.")] = False,
) -> None:
    """Print what the agent understood of each question: kind, targets, room, scope, urgency, grounding."""
    rows = parsed_rows(dataset)
    if as_json:
        for r in rows:
            typer.echo(json.dumps(r, ensure_ascii=False))
        return
    scenario = None
    for r in rows:
        if r["scenario"] != scenario:
            scenario = r["scenario"]
            typer.echo(f"{scenario}")
        typer.echo(f"  {_line(r)}")
        typer.echo(f"    {r['text']}")
    n_bad = sum(not r["grounded"] for r in rows)
    typer.echo(f"{len(rows)} questions, {n_bad} not grounded")
