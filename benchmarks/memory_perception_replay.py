"""Group Memory and simulated perception alone: record their inputs in real episodes, then replay them.

Runs the methods on the first N test scenes once while recording every GroupMemory write, retrieval
and snapshot, and every observation the simulated annotators see; then replays each stream several
times and prints the best CPU time (the replays are what the per-step cost of these parts is made of,
without the rest of the episode). Asserts nothing; prints figures and a digest of the replayed
outputs, so two versions of the code can be compared on the same inputs (same digest: same results).

    python benchmarks/memory_perception_replay.py [--methods coneqsa,explore-eqa] [--scenes 6] [--reps 10]
"""

from __future__ import annotations

import argparse
import hashlib
import time
from collections.abc import Callable
from typing import Any

from coneqsa.bench.runner import run_episodes
from coneqsa.dataset.generator import generate_dataset
from coneqsa.memory.group_memory import GroupMemory
from coneqsa.perception.simulated import PerceptionMemo, SimulatedAnnotator


def _record(names: list[str], scenes: int) -> tuple[list[tuple], list[tuple]]:
    """The GroupMemory and annotator calls of one run, in order (patched in this process only)."""
    memory_ops: list[tuple] = []
    perception_ops: list[tuple] = []
    G, A = GroupMemory, SimulatedAnnotator
    saved = {(G, n): getattr(G, n) for n in ("__init__", "add", "item_views", "reset", "track_views")}
    saved |= {(A, n): getattr(A, n) for n in ("__init__", "annotate", "reset")}

    def wrap(cls: type, name: str, log: list[tuple], entry: Callable[..., tuple]) -> None:
        inner = saved[(cls, name)]

        def patched(self: Any, *args: Any, **kwargs: Any) -> Any:
            log.append((id(self), name, entry(*args, **kwargs)))  # before: a constructor calls reset
            return inner(self, *args, **kwargs)

        setattr(cls, name, patched)

    wrap(G, "__init__", memory_ops, lambda *a, scope="memory", **k: (scope,))
    wrap(G, "add", memory_ops, lambda record, *, ref=None: (record, ref))
    wrap(G, "item_views", memory_ops, lambda q, k, t: (q, k, tuple(t)))
    wrap(G, "reset", memory_ops, lambda scope=None: (scope,))
    wrap(G, "track_views", memory_ops, lambda floor=0.0: (floor,))
    wrap(A, "__init__", perception_ops, lambda scene, config=None, *, seed=None, memo=None: (scene, config, seed))
    wrap(A, "annotate", perception_ops, lambda obs: (obs,))
    wrap(A, "reset", perception_ops, lambda *, seed=None: (seed,))
    try:
        run_episodes(generate_dataset("test", scenes, 0), names, workers=1)
    finally:
        for (cls, name), fn in saved.items():
            setattr(cls, name, fn)
    return memory_ops, perception_ops


def _replay_memory(ops: list[tuple], digest: Any = None) -> None:
    mems: dict[int, GroupMemory] = {}
    for key, name, args in ops:
        if name == "__init__":
            mems[key] = GroupMemory(scope=args[0])
            continue
        mem = mems[key]
        if name == "add":
            mem.add(args[0], ref=args[1])
        elif name == "item_views":
            out = mem.item_views(*args)
            if digest is not None:
                digest.update(repr(out).encode())
        elif name == "track_views":
            out = (mem.track_views(*args), mem.views_per_room())
            if digest is not None:
                digest.update(repr(out).encode())
        else:
            mem.reset(args[0])


def _replay_perception(ops: list[tuple], digest: Any = None) -> None:
    memo, anns = PerceptionMemo(), {}
    for key, name, args in ops:
        if name == "__init__":
            scene, cfg, seed = args
            anns[key] = SimulatedAnnotator(scene, cfg, seed=seed, memo=memo)
        elif name == "reset":
            anns[key].reset(seed=args[0])
        else:
            out = anns[key].annotate(args[0])
            if digest is not None:
                digest.update(repr(out).encode())


def _best(fn: Callable[[], None], reps: int) -> float:
    best = float("inf")
    for _ in range(reps):
        t = time.process_time()
        fn()
        best = min(best, time.process_time() - t)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", default="coneqsa,explore-eqa,memory-eqa,wo-scope,oracle")
    ap.add_argument("--scenes", type=int, default=6)
    ap.add_argument("--reps", type=int, default=10)
    args = ap.parse_args()
    memory_ops, perception_ops = _record(args.methods.split(","), args.scenes)
    for label, ops, replay in (("group memory", memory_ops, _replay_memory),
                               ("annotator", perception_ops, _replay_perception)):
        digest = hashlib.sha256()
        replay(ops, digest)
        best = _best(lambda ops=ops, replay=replay: replay(ops), args.reps)
        print(f"{label:12s} {len(ops):6d} calls: best {best:.3f} s CPU of {args.reps}; "
              f"digest {digest.hexdigest()[:16]}")


if __name__ == "__main__":
    main()
