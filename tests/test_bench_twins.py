"""A method configured exactly like an earlier one is run once and relabelled: same logs as running it."""

from __future__ import annotations

import pytest

from coneqsa.bench.runner import _twins, run_episodes
from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import method, method_names, resolve
from coneqsa.protocol import dump_event


@pytest.fixture(scope="module")
def dataset():
    ds = generate_dataset("test", 2, 0)
    return ds


def _lines(ep) -> list[str]:
    return [dump_event(e) for e in ep.events]


def test_twins_pair_only_equal_configurations():
    base = method("coneqsa")
    configs = {"a": resolve(base.renamed("a")), "b": resolve(base.renamed("b", "other words")),
               "c": resolve(base.renamed("c").with_component("planner", preempt_margin=0.35)),
               # the same agent, its default written out: normalized, the two are equal
               "d": resolve(base.renamed("d").with_component("stopping", tau_stop=0.8)),
               # another implementation with the same parameters is another agent
               "e": resolve(base.renamed("e").with_component("pool", use="fifo"))}
    assert _twins(configs) == {"b": "a", "d": "a"}
    # Every named method paired with another really configures the same agent: equal specs, but for the
    # allocation of a single robot, which never asks it (the team baselines are coneqsa for one robot).
    named = {n: resolve(n) for n in method_names()}
    for twin, source in _twins(named).items():
        spec = named[twin].spec.renamed(source, named[source].description)
        if spec.agent.robots == 1:
            spec = spec.model_copy(update={"allocation": named[source].spec.allocation})
        assert spec == named[source].spec
    assert {t for t, s in _twins(named).items() if s == "coneqsa"} >= {"team-nearest", "team-independent"}
    # With a team they are other agents.
    team = {n: named[n].with_robots(2) for n in ("coneqsa", "team-nearest", "team-independent")}
    assert _twins(team) == {}


def test_relabelled_twin_logs_equal_running_it(dataset):
    base = method("coneqsa")
    twin = base.renamed("coneqsa-twin", "the same agent under another name")
    seen: list[str] = []
    both = run_episodes(dataset, [base, twin], on_done=lambda ep: seen.append(ep.method))
    alone = run_episodes(dataset, [twin])  # alone: nothing to pair with, so it really runs
    assert seen.count("coneqsa-twin") == len(dataset.scenarios)
    got, want = both.by_method("coneqsa-twin"), alone.by_method("coneqsa-twin")
    assert [_lines(e) for e in got] == [_lines(e) for e in want]
    assert [e.steps for e in got] == [e.steps for e in want]
    assert [e.model_calls for e in got] == [e.model_calls for e in want]
    assert all("coneqsa-twin" in e.events[0].episode for e in got)


def test_resumed_source_gives_its_twins(dataset):
    base = method("coneqsa")
    twin = base.renamed("coneqsa-twin", "the same agent under another name")
    first = run_episodes(dataset, [base])
    finished = {(e.method, e.scenario_index): e for e in first.episodes}
    ran: list[str] = []
    resumed = run_episodes(dataset, [base, twin], finished=finished, on_done=lambda ep: ran.append(ep.method))
    assert ran == ["coneqsa-twin"] * len(dataset.scenarios)  # nothing ran again; the twins were derived
    alone = run_episodes(dataset, [twin])
    assert [_lines(e) for e in resumed.by_method("coneqsa-twin")] == [_lines(e) for e in alone.episodes]
