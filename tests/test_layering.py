"""The layering is a contract: protocol and types at the bottom, then the world and the model roles,
then the modules, then methods and runtimes, then the bench and the command line. No import runs
back up, and no file imports itself round a cycle."""

from __future__ import annotations

import ast
import pathlib

import networkx as nx

SRC = pathlib.Path(__file__).resolve().parents[1] / "src" / "coneqsa"

#: Layer of each top-level module or package of ``coneqsa``; an import may only go to the same or a lower layer.
LAYERS: dict[str, int] = {
    "errors": 0, "types": 0, "catalog": 0, "rooms": 0, "text": 0, "levels": 0, "protocol": 0, "memo": 0,
    "sim": 1, "dataset": 1, "metrics": 1, "metrics_calibration": 1, "timeline": 1, "reference_protocol": 1,
    "memory": 2, "reasoning": 2, "perception": 2, "envs": 2, "config": 2,
    "modules": 3,
    "methods": 4, "runtime": 4, "interop": 4,
    "bench": 5,
    "console": 5,
    "cli": 6, "__init__": 6, "__main__": 6,
}
#: Command-line sub-apps that live beside what they drive but belong to the top layer.
TOP = {"config.cli", "runtime.redis.cli"}


def _module_name(path: pathlib.Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    return ".".join(rel.parts).removesuffix(".__init__") or "__init__"


def _imports(path: pathlib.Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and node.module.startswith("coneqsa"):
            out.add(node.module.removeprefix("coneqsa").lstrip("."))
        elif isinstance(node, ast.Import):
            out.update(a.name.removeprefix("coneqsa").lstrip(".") for a in node.names if a.name.startswith("coneqsa"))
    return {m for m in out if m}


def _layer(module: str) -> int:
    if module in TOP or any(module.startswith(t + ".") for t in TOP):
        return LAYERS["cli"]
    head = module.split(".")[0]
    assert head in LAYERS, f"coneqsa.{head} has no layer: add it to LAYERS in tests/test_layering.py"
    return LAYERS[head]


def test_no_import_runs_back_up_a_layer():
    wrong = []
    for path in sorted(SRC.rglob("*.py")):
        me = _module_name(path)
        for target in _imports(path):
            if _layer(target) > _layer(me):
                wrong.append(f"coneqsa.{me} (layer {_layer(me)}) imports coneqsa.{target} (layer {_layer(target)})")
    assert not wrong, "\n".join(wrong)


def test_no_import_cycle():
    graph = nx.DiGraph()
    modules = {_module_name(p): p for p in SRC.rglob("*.py")}
    for me, path in modules.items():
        for target in _imports(path):
            # ``from coneqsa.x import y`` may name a submodule y or a name in x: resolve to a known file.
            graph.add_edge(me, target if target in modules else target.rsplit(".", 1)[0])
    cycles = list(nx.simple_cycles(graph))
    package_inits = {m for m, p in modules.items() if p.name == "__init__.py"}
    real = [c for c in cycles if not set(c) & package_inits]
    assert not real, real

