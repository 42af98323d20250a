"""Run many (method, scenario) episodes, in parallel over worker processes, with results independent of N.

Each job is one episode; its result is keyed by (method, scenario index) and assembled in that order,
so the output does not depend on how many workers ran or in which order they finished. Workers ignore
SIGINT: on Ctrl-C the parent alone gets ``KeyboardInterrupt``, terminates the pool and re-raises it, so
that every episode already passed to ``on_done`` is kept and no worker prints a traceback.
"""

from __future__ import annotations

import gc
import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import overload

from coneqsa.config.models import ConeqsaConfig
from coneqsa.dataset.schema import Dataset
from coneqsa.errors import ConEQsAError
from coneqsa.methods import ImplementationError, MethodLike, ResolvedMethod, resolve
from coneqsa.metrics import QuestionResult, question_results
from coneqsa.metrics_calibration import AnswerConfidence, answer_confidences
from coneqsa.protocol import Event, decode, dump_event

__all__ = ["BenchRun", "Episode", "EventLog", "event_types", "log_text", "run_episodes"]


class EventLog(Sequence[Event]):
    """An episode's events together with their log text (one ``dump_event`` line each), either made from the
    other when first asked for. It pickles as the text (and the set of event types) alone: a worker's
    episode crosses to the parent as one string, which is written out as it is and decoded only where its
    events are read."""

    __slots__ = ("_events", "_text", "_types")

    def __init__(self, events: Sequence[Event] | None = None, text: str | None = None,
                 types: frozenset[str] | None = None) -> None:
        if events is None and text is None:
            raise ValueError("EventLog needs its events or their log text")
        self._events = None if events is None else tuple(events)
        self._text = text
        self._types = types

    @property
    def text(self) -> str:
        if self._text is None:
            self._text = "".join(dump_event(e) + "\n" for e in self.events)
        return self._text

    @property
    def events(self) -> tuple[Event, ...]:
        if self._events is None:
            self._events = tuple(decode(line) for line in (self._text or "").splitlines() if line)  # type: ignore[misc]
        return self._events  # type: ignore[return-value]

    @property
    def types(self) -> frozenset[str]:
        """The ``type`` of every event, as a set (whether a log holds some kind of event, without decoding)."""
        if self._types is None:
            self._types = frozenset(e.type for e in self.events)
        return self._types

    def __len__(self) -> int:
        return len(self.events)

    @overload
    def __getitem__(self, i: int) -> Event: ...
    @overload
    def __getitem__(self, i: slice) -> tuple[Event, ...]: ...
    def __getitem__(self, i: int | slice) -> Event | tuple[Event, ...]:
        return self.events[i]

    def __iter__(self) -> Iterator[Event]:
        return iter(self.events)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, EventLog):
            return self.events == other.events
        return isinstance(other, Sequence) and self.events == tuple(other)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"EventLog({len(self)} events)"

    def __reduce__(self) -> tuple[type[EventLog], tuple[None, str, frozenset[str]]]:
        return (EventLog, (None, self.text, self.types))


@dataclass(frozen=True, slots=True)
class Episode:
    """One method's run on one scenario. ``results`` are ``question_results`` of the events when the worker
    that ran it computed them, ``confidences`` each answer's confidence by question id likewise (None:
    computed from the events where they are needed)."""

    method: str
    scenario_index: int
    scenario: str
    events: Sequence[Event]
    steps: int
    wall_s: float
    model_calls: dict[str, int] = field(default_factory=dict)
    results: tuple[QuestionResult, ...] | None = None
    failure: str | None = None  # why the episode failed (a plugin raised): it has no events and is not scored
    confidences: tuple[tuple[str, AnswerConfidence], ...] | None = None

    def question_results(self) -> list[QuestionResult]:
        """Per-question results of this episode (``coneqsa.metrics.question_results`` of its events)."""
        if self.results is not None:
            return list(self.results)
        return question_results(list(self.events), scenario=self.scenario)

    def answer_confidences(self) -> dict[str, AnswerConfidence]:
        """Each answered question's confidence and whether memory settled it, by question id."""
        if self.confidences is not None:
            return dict(self.confidences)
        return answer_confidences(self.events)


def _log(ep: Episode) -> EventLog:
    return ep.events if isinstance(ep.events, EventLog) else EventLog(ep.events)


def event_types(ep: Episode) -> frozenset[str]:
    """The ``type`` of every event of ``ep``, as a set (not decoding a log that crossed as text)."""
    return _log(ep).types


def log_text(ep: Episode) -> str:
    """The episode's log file: one ``dump_event`` line per event (as the worker sent it, when it did)."""
    return _log(ep).text


@dataclass(frozen=True, slots=True)
class BenchRun:
    episodes: tuple[Episode, ...]
    wall_s: float
    workers: int

    def by_method(self, name: str) -> list[Episode]:
        return [e for e in self.episodes if e.method == name]

    def calls_per_step(self, name: str) -> dict[str, float]:
        """A method's model calls per exploration step, by kind (``assess:<role>``, ``advise``, ``parse``)."""
        eps = self.by_method(name)
        steps = max(1, sum(e.steps for e in eps))
        total: dict[str, int] = {}
        for e in eps:
            for k, v in e.model_calls.items():
                total[k] = total.get(k, 0) + v
        calls = {k: round(v / steps, 3) for k, v in sorted(total.items())}
        calls["calls"] = round(sum(v for k, v in total.items() if k.startswith("assess:") or k in ("advise", "parse"))
                               / steps, 3)
        return calls


#: A job: (method, scenario index, the twins whose episodes are this one's, relabelled).
_Job = tuple[str, int, tuple[str, ...]]

# Worker-process state: set once by the pool initializer, read by each job in that process.
_WORKER: dict[str, object] = {}


def _init_worker(dataset: Dataset, configs: dict[str, ResolvedMethod], base_dir: str | None, seed: int,
                 perception: str = "realistic", config: ConeqsaConfig | None = None) -> None:
    from coneqsa.runtime.embedded import Toolkit

    _WORKER.update(dataset=dataset, configs=configs, base_dir=base_dir, seed=seed, toolkit=Toolkit(config),
                   perception=perception)
    if mp.parent_process() is not None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and terminates the pool
        # What the worker holds now (modules, the dataset) lives as long as it does: the collector need not
        # walk it again at each full collection (about half of a worker's collection time).
        gc.freeze()


def _init_pool_worker(*args: object) -> None:
    """``_init_worker`` in a pool worker, whose tasks are ``_run_jobs``: an episode allocates millions of
    short-lived containers, and the collector's passes over them cost about 6 % of a worker's CPU; nearly
    all are freed by reference counting. The cycles (an episode's modules, about 3,000 objects) are
    collected between episodes instead (``_collect``)."""
    _init_worker(*args)  # type: ignore[arg-type]
    gc.disable()
    _WORKER["jobs"] = 0


def _run_job(job: _Job) -> list[Episode]:
    """The episode of ``job`` (method, scenario index, twins) and, relabelled, those of its twins, each with
    its log text and question results, ready to cross to the parent."""
    from coneqsa.runtime.embedded import Toolkit, run_scenario

    name, idx, twins = job
    dataset: Dataset = _WORKER["dataset"]  # type: ignore[assignment]
    sc = dataset.scenarios[idx]
    config: ResolvedMethod = _WORKER["configs"][name]  # type: ignore[index]
    kit: Toolkit = _WORKER["toolkit"]  # type: ignore[assignment]
    try:
        r = run_scenario(sc, config, seed=int(_WORKER["seed"]),  # type: ignore[arg-type]
                         toolkit=kit, base_dir=_WORKER["base_dir"],  # type: ignore[arg-type]
                         perception=str(_WORKER["perception"]))
    except ImplementationError as exc:  # a plugin raised: this episode fails, naming it; the others go on
        failed = Episode(name, idx, sc.id, EventLog(()), 0, 0.0, {}, (), failure=str(exc))
        return [failed, *(relabel(failed, twin) for twin in twins)]
    ep = Episode(name, idx, sc.id, r.events, r.steps, r.wall_s, r.model_calls)
    return [_packed(e) for e in (ep, *(relabel(ep, twin) for twin in twins))]


def _packed(ep: Episode) -> Episode:
    """``ep`` with its events as an ``EventLog`` (sent as text) and its question results; a log that the
    results cannot be computed from is left to fail where it is scored, as before."""
    events = EventLog(ep.events)
    try:
        results: tuple[QuestionResult, ...] | None = tuple(question_results(list(events), scenario=ep.scenario))
    except ConEQsAError:
        results = None
    return Episode(ep.method, ep.scenario_index, ep.scenario, events, ep.steps, ep.wall_s, ep.model_calls, results,
                   confidences=tuple(answer_confidences(events).items()))


def run_episodes(
    dataset: Dataset,
    methods: Sequence[MethodLike],
    *,
    workers: int = 1,
    seed: int = 0,
    base_dir: str | Path | None = None,
    on_done: Callable[[Episode], None] | None = None,
    finished: Mapping[tuple[str, int], Episode] | None = None,
    perception: str = "realistic",
    config: ConeqsaConfig | None = None,
) -> BenchRun:
    """Every method on every scenario; ``on_done`` is called once per episode as soon as it finishes.
    ``perception`` is the annotator profile of methods that do not fix their own (the oracle's is perfect).

    A method is anything ``coneqsa.methods.resolve`` takes: a built-in or plugin name (an unknown one fails
    here, listing the known ones), a method file, or a spec of one's own, e.g. a weight candidate while
    tuning. An episode in which a plugin raised comes back with its ``failure`` and no events; the others
    go on. ``finished`` episodes, keyed by
    (method, scenario index), are taken as they are and not run again (a resumed run). ``config`` (a parsed
    ``coneqsa.toml``) puts reasoning roles on models and picks the annotator, embedder and environment
    (``runtime.stack``, built once per worker process); None keeps the embedded defaults.
    """
    from coneqsa.perception.simulated import AnnotatorConfig
    from coneqsa.runtime.stack import run_profile

    AnnotatorConfig.profile(perception)  # an unknown profile fails here, listing the known ones
    run_profile(config, perception)  # so does a --perception that the config's annotator.profile contradicts
    configs = {c.name: c for c in (resolve(m) for m in methods)}
    names = list(configs)
    jobs = [(name, i) for name in names for i in range(len(dataset.scenarios))]
    t0 = time.perf_counter()
    results: dict[tuple[str, int], Episode] = {j: finished[j] for j in jobs if finished and j in finished}
    # A method configured exactly like an earlier one (an ablation of a term whose weight is already 0)
    # is run once, as that one: its episodes are the twin's, relabelled (see ``_twins``).
    twins = _twins(configs) if config is None else {}
    copies: dict[tuple[str, int], list[str]] = {}
    for name, source in twins.items():
        for i in range(len(dataset.scenarios)):
            if (name, i) not in results:
                copies.setdefault((source, i), []).append(name)

    def done(ep: Episode) -> None:
        results[(ep.method, ep.scenario_index)] = ep
        if on_done:
            on_done(ep)

    for ep in list(results.values()):
        for name in copies.get((ep.method, ep.scenario_index), ()):
            done(relabel(ep, name))  # a resumed run: the twins of episodes finished before
    todo = [j for j in jobs if j not in results and j[0] not in twins]  # a twin's source is run or finished
    bdir = None if base_dir is None else str(base_dir)
    # Scenario by scenario: the methods of one scene run together, while the environment still remembers
    # that scene's moves and views (``sim.household``); a worker takes a whole scenario at a time. A job
    # names its twins: the worker relabels its episode for them.
    order = [(name, i, tuple(copies.get((name, i), ())))
             for name, i in sorted(todo, key=lambda j: (j[1], names.index(j[0])))]
    if workers <= 1 or len(todo) <= 1:
        _init_worker(dataset, configs, bdir, seed, perception, config)
        for job in order:
            for ep in _run_job(job):
                done(ep)
    else:
        ctx = mp.get_context("fork" if os.name == "posix" else "spawn")
        # Workers inherit SIGINT ignored from the moment they start (no traceback even in a worker's first
        # instant); the parent's handler is back before the first result is awaited.
        main = threading.current_thread() is threading.main_thread()  # signals can be set there only
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            pool = ctx.Pool(min(workers, len(order)), initializer=_init_pool_worker,
                            initargs=(dataset, configs, bdir, seed, perception, config))
        finally:
            if main:
                signal.signal(signal.SIGINT, previous)
        with pool:  # leaving the block, normally or on KeyboardInterrupt, terminates the workers
            for group in pool.imap_unordered(_run_jobs, _by_scenario(order, loose=min(workers, len(order)))):
                for ep in group:
                    done(ep)
    episodes = tuple(results[j] for j in jobs)
    return BenchRun(episodes, time.perf_counter() - t0, max(1, workers))


def _run_jobs(jobs: list[_Job]) -> list[Episode]:
    """A pool worker's task: the episodes, each followed by the collection its cycles need."""
    out = []
    for job in jobs:
        out.extend(_run_job(job))
        _collect()
    return out


def _collect(full_every: int = 32) -> None:
    """After an episode in a worker whose collector is off: the youngest generation (everything allocated
    since the last call, which holds the episode's cycles), and every ``full_every`` episodes all of them,
    so that no cycle reaching into older objects is kept for good."""
    n = int(_WORKER.get("jobs", 0)) + 1  # type: ignore[call-overload]
    _WORKER["jobs"] = n
    gc.collect(2 if n % full_every == 0 else 0)


def _by_scenario(order: list[_Job], loose: int = 0) -> list[list[_Job]]:
    """The jobs of each scenario together, so that one worker runs all methods on a scene while its
    environment remembers the scene's moves and views (about half of them recur across methods); the
    last ``loose`` scenarios' jobs one by one, so that the workers finish together."""
    groups: dict[int, list[_Job]] = {}
    for job in order:
        groups.setdefault(job[1], []).append(job)
    whole = list(groups.values())
    cut = max(0, len(whole) - loose)
    return whole[:cut] + [[job] for group in whole[cut:] for job in group]


def _twins(configs: Mapping[str, ResolvedMethod]) -> dict[str, str]:
    """Each method whose configuration equals an earlier method's in everything but name and description,
    mapped to that earlier method.

    Such a method builds the same modules with the same settings and seeds (``build_modules`` reads the
    name only to label the log, ``episode_seed`` takes the scenario alone), so its episode is the twin's
    with the labels changed: ``relabel``. Runs whose reasoning goes to models (``config``) are not paired.
    """
    out: dict[str, str] = {}
    names = list(configs)
    for i, name in enumerate(names):
        for earlier in names[:i]:
            if earlier not in out and configs[name].same_agent(configs[earlier]):
                out[name] = earlier
                break
    return out


def relabel(ep: Episode, method: str) -> Episode:
    """Episode ``ep`` as method ``method`` would have logged it: its episode name and the message ids
    built from it, and the method named by ``scenario_started``."""
    old, new = f"{ep.scenario}/{ep.method}", f"{ep.scenario}/{method}"

    def fix(label: str | None) -> str | None:
        if label is None or not (label == old or label.startswith(old + "#")):
            return label
        return new + label[len(old):]

    events = []
    for e in ep.events:
        update: dict[str, object] = {"id": fix(e.id), "episode": fix(e.episode), "cause": fix(e.cause)}
        if e.type == "scenario_started":
            update["method"] = method
        events.append(e.model_copy(update=update))
    return Episode(method, ep.scenario_index, ep.scenario, tuple(events), ep.steps, ep.wall_s, dict(ep.model_calls),
                   failure=ep.failure)
