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
    "errors": 0, "types": 0, "catalog": 0, "rooms": 0, "text": 0, "levels": 0, "protocol": 0, "memo": 0, "logline": 0,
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



# ------------------------------------------------------------------------------ the agent's knowledge
#: The agent's side: its reasoning, its memory and the paper's boxes (scheduling and exploration among
#: them), and the method definitions. It shares the world's language, never the world's facts.
AGENT_SIDE = ("reasoning", "memory", "modules", "methods")
#: What the agent side may take from ``coneqsa.catalog``: the words a user's question is written in.
LANGUAGE = {"ROOM_TYPES", "COLORS", "STATE_PAIRS", "opposite_state", "category_names", "KINDS"}
#: The one agent-side module that reads the catalog's categories, for their words only.
LEXICON = "reasoning.lexicon"
#: Fields of a catalog category that are facts of the generated world (``Category``), not language.
WORLD_FIELDS = {"size", "placement", "rooms", "count", "states", "colors", "on", "surface", "tall", "movable",
                "similar", "urgency", "elevation", "extra", "kind"}
#: World-side modules: the generator, the simulator and its perception, the bounds' ground truth.
WORLD_MODULES = ("sim", "dataset.generator", "dataset.targets", "dataset.drafts", "dataset.slots",
                 "dataset.templates", "dataset.phrasing", "perception.simulated", "perception.persistent",
                 "runtime.world_priors", "runtime.oracle")


def _agent_files() -> list[pathlib.Path]:
    return [p for p in sorted(SRC.rglob("*.py")) if _module_name(p).split(".")[0] in AGENT_SIDE]


def _catalog_names(path: pathlib.Path) -> set[str]:
    """Names a file takes from ``coneqsa.catalog`` (``*`` for a plain ``import coneqsa.catalog``)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module == "coneqsa.catalog":
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom | ast.Import):
            whole = ("catalog",) if isinstance(node, ast.ImportFrom) and node.module == "coneqsa" else (
                ("coneqsa.catalog",) if isinstance(node, ast.Import) else ())
            if any(a.name in whole for a in node.names):
                out.add("*")
    return out


def test_the_agent_side_takes_only_the_language_from_the_catalog():
    """Sizes, placements, room priors, confusions and the colours and states a category is drawn with are
    the world's; the agent's beliefs of them come from ``reasoning.commonsense`` and ``reasoning.object_beliefs``."""
    wrong = []
    for path in _agent_files():
        me = _module_name(path)
        allowed = LANGUAGE | ({"CATEGORIES"} if me == LEXICON else set())
        taken = _catalog_names(path) - allowed
        if taken:
            wrong.append(f"coneqsa.{me} takes {sorted(taken)} from coneqsa.catalog (allowed: {sorted(allowed)})")
    assert not wrong, "\n".join(wrong)


def test_the_lexicon_reads_only_the_words_of_a_category():
    tree = ast.parse((SRC / "reasoning" / "lexicon.py").read_text())
    read = {node.attr for node in ast.walk(tree) if isinstance(node, ast.Attribute)}
    assert not read & WORLD_FIELDS, f"reasoning/lexicon.py reads world fields {sorted(read & WORLD_FIELDS)}"


def test_the_agent_side_imports_no_world_module():
    wrong = []
    for path in _agent_files():
        me = _module_name(path)
        for target in _imports(path):
            if any(target == w or target.startswith(w + ".") for w in WORLD_MODULES):
                wrong.append(f"coneqsa.{me} imports the world's coneqsa.{target}")
    assert not wrong, "\n".join(wrong)


def test_the_checks_would_catch_a_world_read(tmp_path):
    """The checks above look at what they should: a file reading the catalog's sizes is caught."""
    bad = tmp_path / "bad.py"
    bad.write_text("from coneqsa.catalog import CATEGORIES, ROOM_TYPES\nfrom coneqsa.sim.house import House\n")
    assert _catalog_names(bad) - LANGUAGE == {"CATEGORIES"}
    assert "sim.house" in _imports(bad)
    for whole in ("import coneqsa.catalog\n", "from coneqsa import catalog\n"):
        bad.write_text(whole)
        assert _catalog_names(bad) == {"*"}
    bad.write_text("from coneqsa.catalog import ROOM_TYPES\nimport coneqsa.text\n")
    assert _catalog_names(bad) <= LANGUAGE
