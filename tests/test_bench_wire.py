"""What a worker process sends back: episodes with their log text (``EventLog``, pickled as text alone) and
their question results, the twins relabelled there; the parent writes and scores them unchanged."""

from __future__ import annotations

import pickle

import pytest

from coneqsa.bench.runner import Episode, EventLog, _init_worker, _run_job, event_types, log_text, run_episodes
from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import method, resolve
from coneqsa.metrics import question_results
from coneqsa.protocol import dump_event


@pytest.fixture(scope="module")
def dataset():
    return generate_dataset("val", 2, 4)


@pytest.fixture(scope="module")
def plain(dataset):
    """Episodes as ``run_scenario`` makes them, before any packing."""
    from coneqsa.runtime.embedded import Toolkit, run_scenario

    kit = Toolkit()
    out = []
    for name in ("coneqsa", "explore-eqa"):
        r = run_scenario(dataset.scenarios[1], method(name), toolkit=kit)
        out.append(Episode(name, 1, dataset.scenarios[1].id, r.events, r.steps, r.wall_s, r.model_calls))
    return out


def test_an_event_log_pickles_as_its_text_and_decodes_to_the_same_events(plain):
    events = plain[0].events
    log = EventLog(events)
    text = "".join(dump_event(e) + "\n" for e in events)
    assert log.text == text
    back = pickle.loads(pickle.dumps(log))
    assert back._events is None  # nothing decoded until asked
    assert back.types == {e.type for e in events} and back._events is None  # known without decoding
    assert EventLog(text=text).types == back.types
    assert back == log and tuple(back) == tuple(events) and len(back) == len(events)
    assert back[0] == events[0] and back[-2:] == tuple(events[-2:])
    # the text is the smaller wire form once a log is long (short ones are about even): the longer episode
    longest = max((p.events for p in plain), key=len)
    assert len(pickle.dumps(EventLog(longest))) < len(pickle.dumps(tuple(longest)))
    assert EventLog(text=text).events == tuple(events)
    assert log != EventLog(events[:-1]) and log != "not a log"
    with pytest.raises(ValueError):
        EventLog()


def test_a_job_gives_its_episode_and_twins_packed(dataset, plain):
    twin = resolve(method("coneqsa").renamed("coneqsa-twin"))
    _init_worker(dataset, {"coneqsa": resolve("coneqsa"), "coneqsa-twin": twin}, None, 0)
    got = _run_job(("coneqsa", 1, ("coneqsa-twin",)))
    assert [e.method for e in got] == ["coneqsa", "coneqsa-twin"]
    ep, copy = (pickle.loads(pickle.dumps(e)) for e in got)
    assert isinstance(ep.events, EventLog) and ep.events == plain[0].events
    assert log_text(ep) == log_text(plain[0])  # the text the parent writes, as if dumped there
    assert list(ep.results) == question_results(list(plain[0].events), scenario=ep.scenario)
    assert ep.question_results() == plain[0].question_results()  # the parent's recomputation agrees
    assert event_types(ep) == event_types(plain[0]) and "model_call" not in event_types(ep)
    assert copy.events[0].method == "coneqsa-twin" and "coneqsa-twin" in copy.events[0].episode
    assert list(copy.results) == copy.question_results() and copy.results == ep.results


def test_an_episode_without_results_computes_them(plain):
    ep = plain[1]
    assert ep.results is None
    assert ep.question_results() == question_results(list(ep.events), scenario=ep.scenario)


def test_pool_and_in_process_runs_agree(dataset):
    names = ["coneqsa", "wo-scope", "explore-eqa"]
    one, two = run_episodes(dataset, names, workers=1), run_episodes(dataset, names, workers=2)
    assert [log_text(e) for e in one.episodes] == [log_text(e) for e in two.episodes]
    assert [e.results for e in one.episodes] == [e.results for e in two.episodes]
    assert all(e.results is not None for e in two.episodes)
