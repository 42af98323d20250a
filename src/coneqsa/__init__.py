"""coneqsa: Embodied Questions Answering, the ConEQsA framework and the CAEQs benchmark, offline by default.

The names below are the stable entry points; everything else is reachable through its module. They
load lazily (PEP 562), so ``import coneqsa`` and the command line stay quick.
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version

#: public name -> the module that defines it
_EXPORTS: dict[str, str] = {
    "Annotator": "coneqsa.perception.base",
    "AnnotatorConfig": "coneqsa.perception.simulated",
    "BackendUnavailableError": "coneqsa.errors",
    "ConEQsAError": "coneqsa.errors",
    "Dataset": "coneqsa.dataset.schema",
    "DatasetError": "coneqsa.errors",
    "DependencyCycleError": "coneqsa.errors",
    "Detection": "coneqsa.types",
    "Environment": "coneqsa.envs.base",
    "EpisodeResult": "coneqsa.runtime.embedded",
    "GroupMemory": "coneqsa.memory.group_memory",
    "HouseholdEnv": "coneqsa.sim.household",
    "METHODS": "coneqsa.methods",
    "MessageError": "coneqsa.errors",
    "MethodSpec": "coneqsa.methods",
    "NavigationError": "coneqsa.errors",
    "NullAnnotator": "coneqsa.perception.simulated",
    "Observation": "coneqsa.types",
    "Pose": "coneqsa.types",
    "Question": "coneqsa.dataset.schema",
    "QuestionResult": "coneqsa.metrics",
    "Registry": "coneqsa.methods",
    "ResolvedMethod": "coneqsa.methods",
    "Scenario": "coneqsa.dataset.schema",
    "SceneSpec": "coneqsa.sim.spec",
    "SceneSpecError": "coneqsa.errors",
    "SemanticRecord": "coneqsa.types",
    "SimulatedAnnotator": "coneqsa.perception.simulated",
    "Summary": "coneqsa.metrics",
    "UnknownNameError": "coneqsa.errors",
    "ValidationError": "coneqsa.errors",
    "dataset_problems": "coneqsa.dataset.io",
    "generate_dataset": "coneqsa.dataset.generator",
    "generate_scene": "coneqsa.sim.scenegen",
    "load_dataset": "coneqsa.dataset.io",
    "load_scene": "coneqsa.sim.spec",
    "method": "coneqsa.methods",
    "question_results": "coneqsa.metrics",
    "read_log": "coneqsa.protocol",
    "read_scene": "coneqsa.sim.spec",
    "resolve": "coneqsa.methods",
    "results_from_log_file": "coneqsa.metrics",
    "run_scenario": "coneqsa.runtime.embedded",
    "save_dataset": "coneqsa.dataset.io",
    "summarize": "coneqsa.metrics",
    "write_log": "coneqsa.protocol",
}

try:
    __version__ = version("coneqsa")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0"

__all__ = [*sorted(_EXPORTS), "__version__"]


def __getattr__(name: str) -> object:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'coneqsa' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
