"""Methods as values: specs from and to TOML, implementations by name, bad input named, plugins found."""

from __future__ import annotations

import importlib.metadata as md
import textwrap
from pathlib import Path

import pytest

from coneqsa.bench.outdir import method_digest
from coneqsa.errors import UnknownNameError
from coneqsa.methods import (
    ROLES,
    MethodError,
    MethodSpec,
    Registry,
    builtin_methods,
    method,
    method_names,
    resolve,
)
from coneqsa.methods.registry import BUILTIN

PLUGIN = '''
from dataclasses import dataclass
from typing import ClassVar


@dataclass(frozen=True)
class FirstParams:
    bonus: float = 1.0


class FirstCome:
    """Scores by arrival: the earliest first (a toy scheduler)."""

    Params: ClassVar[type] = FirstParams
    gate = True
    uses_costs = False
    order = "score"

    def __init__(self, params):
        self.bonus = params.bonus

    def scores(self, view):
        return {q.qid: self.bonus - q.arrival_t for q in view.questions}


class Exploding(FirstCome):
    def scores(self, view):
        raise ZeroDivisionError("the plugin divided by zero")


class Forgetful(FirstCome):
    def scores(self, view):
        return {q.qid: 0.0 for q in view.questions[1:]}


class Greedy(FirstCome):
    def scores(self, view):
        view.costs.clear()
        return super().scores(view)


class NoArgs(FirstCome):
    def __init__(self):
        pass


class Loose:
    """Parameters that are neither a dataclass nor a pydantic model."""

    Params = dict
    gate, uses_costs, order = True, False, "score"

    def __init__(self, params):
        pass


@dataclass
class CountParams:
    calls: int = 0


class Counting(FirstCome):
    Params = CountParams

    def __init__(self, params):
        self.params = params
        params.calls += 1


class BadAnswer:
    def __init__(self, params):
        pass

    def choose(self, case):
        return case.assessment.letter, 1.5


class PaddingAnswer(BadAnswer):
    def choose(self, case):
        pad = [l for l, c in zip("ABCD", case.question.choices) if c.startswith("(Do not choose")]
        return (pad or ["E"])[0], 0.5


class NotAMemory:
    def __init__(self, params):
        pass


def methods():
    from coneqsa.methods import method
    return [method("coneqsa").renamed("first-come", "coneqsa, first come first served by score")
            .with_component("pool", use="first-come", bonus=2.0)]
'''


@pytest.fixture
def plugin(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Registry:
    """A plugin package on sys.path, registered through (stand-in) entry points as an installed one is."""
    pkg = tmp_path / "toy_plugin"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(textwrap.dedent(PLUGIN))
    monkeypatch.syspath_prepend(str(tmp_path))
    eps = {"coneqsa.pool": [md.EntryPoint("first-come", "toy_plugin:FirstCome", "coneqsa.pool"),
                            md.EntryPoint("exploding", "toy_plugin:Exploding", "coneqsa.pool")]
           + [md.EntryPoint(n.lower(), f"toy_plugin:{n}", "coneqsa.pool") for n in ("Forgetful", "Greedy", "NoArgs")],
           "coneqsa.methods": [md.EntryPoint("toy", "toy_plugin:methods", "coneqsa.methods")]}
    return Registry(entry_points=lambda group: eps.get(group, []), builtin_methods=builtin_methods)


def test_every_built_in_method_round_trips_through_its_method_file() -> None:
    for name in method_names():
        m = resolve(name)
        again = resolve(MethodSpec.from_toml(m.spec.to_toml(), f"{name}.toml"))
        assert again.spec == m.spec and method_digest(again) == method_digest(m)
        assert set(m.parts) == set(ROLES)


def test_a_method_file_names_only_what_differs_and_defaults_fill_the_rest(tmp_path: Path) -> None:
    f = tmp_path / "mine.toml"
    f.write_text('name = "mine"\n[stopping]\nuse = "confidence"\ntau_stop = 0.9\n[pool]\nuse = "priority"\nw_u = 2\n')
    mine = resolve(f)
    base = resolve("coneqsa")
    assert mine.params("stopping").tau_stop == 0.9 and mine.params("pool").w_u == 2.0  # an int is a float here
    assert mine.spec.planner == base.spec.planner and mine.spec.memory == base.spec.memory
    assert not mine.same_agent(base)
    assert resolve(method("coneqsa").renamed("copy")).same_agent(base)


@pytest.mark.parametrize(("body", "field", "reason"), [
    ('name = "x"\n[pool]\nuse = "cheapest"\n', "pool.use", "unknown pool implementation 'cheapest'; known: "),
    ('name = "x"\n[pool]\nuse = "no_such_module_here:Sched"\n', "pool.use", "cannot import 'no_such_module_here'"),
    ('name = "x"\n[stopping]\nuse = "confidence"\ntau_stop = "high"\n', "stopping.tau_stop", "valid number"),
    ('name = "x"\n[stopping]\nuse = "confidence"\ntau = 0.9\n', "stopping.tau", "unknown parameter"),
    ('name = "x"\n[pool]\nuse = "priority"\nw_u = -1.0\n', "pool", "w_u: must be a finite number >= 0"),
    ('name = "x"\n[agent]\nperception = "blurry"\n', "agent.perception", "'blurry' is not one of"),
    ('name = "a b"\n', "name", "letters, digits"),
    ('name = "x"\n[stoping]\nuse = "confidence"\n', "stoping", "unknown field"),
    ('name = "x"\n[pool\nuse = "priority"\n', "TOML", "line 2"),
])
def test_a_bad_method_file_is_one_line_naming_the_file_the_field_and_the_reason(tmp_path: Path, body: str,
                                                                                field: str, reason: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(body)
    with pytest.raises(MethodError) as err:
        resolve(f)
    lines = str(err.value).splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"error: {f}: {field}: ") and reason in lines[0], lines[0]


def test_an_unknown_method_lists_the_known_ones() -> None:
    with pytest.raises(UnknownNameError, match=r"unknown method 'conesqa'; known: .*coneqsa"):
        method("conesqa")
    with pytest.raises(MethodError, match=r"^error: nowhere\.toml: file: No such file or directory$"):
        method("nowhere.toml")


def test_built_in_names_are_the_registry_table() -> None:
    reg = Registry(entry_points=lambda group: [])
    for role in ROLES:
        assert reg.names(role) == tuple(BUILTIN[role])
        for name in BUILTIN[role]:
            assert reg.implementation(role, name).builtin


def test_a_plugin_is_found_by_its_entry_points_and_by_its_dotted_path(plugin: Registry) -> None:
    assert "first-come" in plugin.names("pool")
    assert "first-come" in plugin.methods() and plugin.origin_of("coneqsa") == "built-in"
    m = plugin.resolve(plugin.method("first-come"))
    assert m.params("pool").bonus == 2.0 and m.plugins() == {"pool": "first-come (plugin)"}
    dotted = plugin.resolve(method("coneqsa").renamed("d").with_component("pool", use="toy_plugin:FirstCome"))
    assert dotted.implementation("pool").obj is m.implementation("pool").obj
    with pytest.raises(MethodError, match=r"pool\.bonus: Input should be a valid number"):
        plugin.resolve(method("coneqsa").renamed("d").with_component("pool", use="first-come", bonus="big"))


def test_the_method_digest_covers_a_plugins_code(plugin: Registry, tmp_path: Path) -> None:
    first = method_digest(plugin.resolve(plugin.method("first-come")))
    src = tmp_path / "toy_plugin" / "__init__.py"
    src.write_text(src.read_text() + "\n# a new version of the plugin\n")
    again = Registry(entry_points=lambda g: [], builtin_methods=builtin_methods)
    spec = method("coneqsa").renamed("first-come", "coneqsa, first come first served by score")
    changed = method_digest(again.resolve(spec.with_component("pool", use="toy_plugin:FirstCome", bonus=2.0)))
    assert changed != first


@pytest.mark.slow
def test_a_plugin_that_raises_fails_its_episode_naming_itself_and_the_others_finish(plugin: Registry) -> None:
    from coneqsa.bench.runner import run_episodes
    from coneqsa.dataset.generator import generate_dataset

    ds = generate_dataset("test", 2, 0)
    bad = plugin.resolve(method("coneqsa").renamed("boom").with_component("pool", use="exploding"))
    run = run_episodes(ds, ["explore-eqa", bad])
    failed = run.by_method("boom")
    assert [e.failure is not None for e in failed] == [True, True]
    assert "pool implementation 'exploding' (plugin) raised ZeroDivisionError in scores()" in failed[0].failure
    assert all(e.failure is None and e.events for e in run.by_method("explore-eqa"))


def test_the_built_in_implementations_pass_their_conformance_checks() -> None:
    from coneqsa.methods import checker
    from coneqsa.modules.answering import BestChoice
    from coneqsa.modules.scheduling import FifoScheduler, PriorityScheduler
    from coneqsa.modules.stopping import ConfidenceStop

    checker.check_scheduler(PriorityScheduler)
    checker.check_scheduler(FifoScheduler)
    checker.check_stop_rule(ConfidenceStop)
    checker.check_answer_rule(BestChoice)


def test_the_conformance_checks_catch_what_breaks_a_protocol() -> None:
    from coneqsa.errors import ConformanceError
    from coneqsa.methods import checker
    from coneqsa.modules.scheduling import PriorityScheduler

    class Forgetful(PriorityScheduler):
        def scores(self, view):
            return dict(list(super().scores(view).items())[:1])

    class Restless(PriorityScheduler):
        calls = 0

        def scores(self, view):
            Restless.calls += 1
            return {q.qid: float(Restless.calls) for q in view.questions}

    class Chatty:
        def due(self, progress):
            return 1

        def decide(self, case):
            return ""

    class Padder:
        def choose(self, case):
            return "D" if len(case.question.choices) < 4 else "E", 0.5

    with pytest.raises(ConformanceError, match="scores"):
        checker.check_scheduler(Forgetful)
    with pytest.raises(ConformanceError, match="other scores"):
        checker.check_scheduler(Restless)
    with pytest.raises(ConformanceError, match="must return a bool"):
        checker.check_stop_rule(Chatty)
    with pytest.raises(ConformanceError, match="not one of the question's choices"):
        checker.check_answer_rule(Padder)



@pytest.mark.slow
@pytest.mark.parametrize(("pool", "says"), [
    ("forgetful", "scores() must give a score for each question of the pool"),
    ("greedy", "raised AttributeError in scores(): 'mappingproxy' object has no attribute 'clear'"),
    ("noargs", "could not be made: TypeError"),
])
def test_a_plugin_answering_outside_its_protocol_fails_its_episode_naming_itself(plugin: Registry, pool: str,
                                                                                   says: str) -> None:
    from coneqsa.bench.runner import run_episodes
    from coneqsa.dataset.generator import generate_dataset

    ds = generate_dataset("test", 1, 0)
    bad = plugin.resolve(method("coneqsa").renamed("bad").with_component("pool", use=pool))
    (ep,) = run_episodes(ds, [bad]).episodes
    assert ep.failure is not None and f"pool implementation {pool!r} (plugin)" in ep.failure and says in ep.failure


@pytest.mark.slow
def test_an_answer_outside_the_choices_fails_the_episode(plugin: Registry) -> None:
    from coneqsa.bench.runner import run_episodes
    from coneqsa.dataset.generator import generate_dataset

    ds = generate_dataset("test", 1, 0)
    bad = plugin.resolve(method("coneqsa").renamed("bad").with_component("answering", use="toy_plugin:BadAnswer"))
    pad = plugin.resolve(method("coneqsa").renamed("pad").with_component("answering", use="toy_plugin:PaddingAnswer"))
    (ep,) = run_episodes(ds, [bad]).by_method("bad")
    assert ep.failure is not None and "confidence must be a number in [0, 1], got 1.5" in ep.failure
    (ep,) = run_episodes(ds, [pad]).by_method("pad")
    assert ep.failure is not None and "not the letter of a real choice" in ep.failure


def test_each_episode_gets_its_own_copy_of_a_plugins_parameters(plugin: Registry) -> None:
    m = plugin.resolve(method("coneqsa").renamed("c").with_component("pool", use="toy_plugin:Counting"))
    first, second = m.make("pool"), m.make("pool")
    assert first.params.calls == second.params.calls == 1 and m.params("pool").calls == 0


def test_what_cannot_play_its_role_is_refused_before_any_episode(plugin: Registry) -> None:
    with pytest.raises(MethodError, match=r"pool\.use: .*its Params must be a dataclass or a pydantic model"):
        plugin.resolve(method("coneqsa").renamed("x").with_component("pool", use="toy_plugin:Loose"))
    with pytest.raises(MethodError, match=r"memory\.use: .*must subclass coneqsa\.modules\.group_memory"):
        plugin.resolve(method("coneqsa").renamed("x").with_component("memory", use="toy_plugin:NotAMemory"))


def test_finishing_off_by_its_dotted_path_is_off() -> None:
    m = resolve(method("coneqsa").renamed("x").with_component("finishing", use="coneqsa.modules.finishing:NoFinishing"))
    assert not m.finishing and resolve("coneqsa").finishing and not resolve("explore-eqa").finishing


def test_the_digest_of_a_top_level_module_covers_the_helpers_beside_it(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "helper_w.py").write_text("W = 1.0\n")
    (tmp_path / "uses_helper.py").write_text(textwrap.dedent('''
        from helper_w import W


        class Sched:
            Params = None
            gate, uses_costs, order = True, False, "score"

            def __init__(self, params):
                pass

            def scores(self, view):
                return {q.qid: W for q in view.questions}
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    spec = method("coneqsa").renamed("h").with_component("pool", use="uses_helper:Sched")

    def digest() -> str:
        return method_digest(Registry(entry_points=lambda g: []).resolve(spec))

    before = digest()
    (tmp_path / "helper_w.py").write_text("W = 2.0\n")
    assert digest() != before
