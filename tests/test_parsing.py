import inspect
from collections import Counter

import pytest

from coneqsa.catalog import CATEGORIES
from coneqsa.errors import UnknownNameError, ValidationError
from coneqsa.reasoning.dependencies import infer_dependencies
from coneqsa.reasoning.parsing import Parser, parse_question
from coneqsa.reasoning.urgency import (
    CENTRES,
    RubricUrgency,
    UrgencyClassifier,
    estimator,
    level_of,
    load_examples,
)

YES_NO = ("Yes", "No", "(Do not choose this option)", "(Do not choose this option)")


class FixedUrgency:
    def estimate(self, text: str) -> float:
        return 0.4


@pytest.fixture(scope="module")
def parser():
    return Parser(FixedUrgency())


@pytest.fixture(scope="module")
def classifier():
    return UrgencyClassifier.from_examples()


@pytest.mark.parametrize(
    ("text", "kind", "obj", "room", "scope"),
    [
        ("Is there a bathtub in the bathroom?", "existence", "bathtub", "bathroom", "local"),
        ("Is there a bathtub?", "existence", "bathtub", None, "global"),
        ("How many chairs are around the dining table?", "counting", "chair", None, "local"),
        ("How many chairs are in the house?", "counting", "chair", None, "global"),
        ("How many bookshelves are in the living room?", "counting", "bookshelf", "living room", "local"),
        ("Is the refrigerator door open?", "state", "refrigerator", None, "local"),
        ("Is the TV in the living room on?", "state", "tv", "living room", "local"),
        ("Are any windows open?", "state", "window", None, "global"),
        ("Where is the vacuum cleaner?", "location", "vacuum cleaner", None, "global"),
        ("Which room is the guitar in?", "location", "guitar", None, "global"),
        ("What is on top of the coffee table?", "relation", "coffee table", None, "local"),
        ("Is the remote on the sofa?", "relation", "remote control", None, "local"),
        ("What color is the couch?", "color", "sofa", None, "local"),
        ("Is the bathtub white?", "color", "bathtub", None, "local"),
        ("Is the window in the child's bedroom open?", "state", "window", "child's bedroom", "local"),
    ],
)
def test_kind_object_room_scope(parser, text, kind, obj, room, scope):
    p = parser.parse(text, YES_NO)
    assert (p.kind, p.object, p.room, p.scope) == (kind, obj, room, scope)


def test_targets_relation_and_attribute(parser):
    p = parser.parse("How many chairs are around the dining table?", ())
    assert p.targets == {"chair", "dining table"}
    assert (p.landmark, p.relation) == ("dining table", "around")
    s = parser.parse("Is the window in the child's bedroom open?", YES_NO)
    assert s.targets == {"window", "child's bedroom"} and s.room_type == "bedroom" and s.attribute == "open"
    on_state = parser.parse("Is the stove on in the kitchen?", YES_NO)
    assert (on_state.kind, on_state.attribute, on_state.relation) == ("state", "on", None)
    on_place = parser.parse("Is there a cup on the kitchen counter?", YES_NO)
    assert (on_place.kind, on_place.relation, on_place.landmark) == ("existence", "on", "kitchen counter")
    assert parser.parse("What color is the sofa?", ()).attribute == "color"
    on_top = parser.parse("What is on the coffee table?", ())
    under = parser.parse("What is the laptop standing on?", ())
    both = parser.parse("Is the remote on the sofa?", YES_NO)
    assert (on_top.object, on_top.asks) == ("coffee table", "subject")
    assert (under.object, under.asks, under.relation) == ("laptop", "reference", "on")
    assert (both.object, both.landmark, both.asks) == ("remote control", "sofa", None)


@pytest.mark.parametrize(
    ("text", "category"),
    [("Is the couch blue?", "sofa"), ("Is the fridge open?", "refrigerator"),
     ("Where is the hoover?", "vacuum cleaner"), ("Is the television on?", "tv"),
     ("Where is the first-aid kit?", "first aid kit"), ("Is the gas on?", "stove")],
)
def test_synonyms_resolve_to_catalog_names(parser, text, category):
    p = parser.parse(text, YES_NO)
    assert p.object == category and category in CATEGORIES


def test_choices_decide_kind_when_text_does_not(parser):
    rooms = ("kitchen", "bedroom", "office", "hallway")
    assert parser.parse("The vase: which one?", rooms).kind == "location"
    assert parser.parse("Chairs by the desk?", ("1", "2", "3", "4")).kind == "counting"


def test_parser_never_sees_annotations():
    assert list(inspect.signature(parse_question).parameters) == ["text", "choices", "urgency"]
    assert list(inspect.signature(Parser.parse).parameters) == ["self", "text", "choices"]
    with pytest.raises(ValidationError, match="text"):
        Parser(FixedUrgency()).parse("  ", YES_NO)


def test_parse_question_default_urgency_ranks_stove_above_sofa():
    stove = parse_question("Is the stove on?", YES_NO)
    assert stove.urgency > parse_question("What color is the sofa?", ()).urgency


# --- urgency ---------------------------------------------------------------------------------------


def test_level_of_boundaries():
    levels = [level_of(u) for u in (0.0, 0.29, 0.3, 0.69, 0.7, 1.0)]
    assert levels == ["low", "low", "medium", "medium", "high", "high"]
    with pytest.raises(ValidationError):
        level_of(1.2)


def test_shipped_examples_are_enough_and_cover_levels():
    examples = load_examples()
    counts = Counter(e.level for e in examples)
    assert len(examples) >= 150 and set(counts) == {"low", "medium", "high"}
    assert len({e.text for e in examples}) == len(examples)


def test_classifier_ranks_safety_above_general(classifier):
    assert classifier.estimate("Is the stove on?") > classifier.estimate("What color is the sofa?")
    assert classifier.level("Is the stove on?") == "high"
    assert classifier.level("What color is the sofa?") == "low"
    assert all(CENTRES["low"] - 1e-9 <= classifier.estimate(t) <= CENTRES["high"] + 1e-9
               for t in ("", "Is the oven on?", "zzz qqq"))


def test_training_is_deterministic(classifier):
    again = UrgencyClassifier.from_examples()
    for text in ("Is the iron on?", "Where is the guitar?", "Is the fridge open?"):
        assert again.proba(text) == classifier.proba(text)


def test_classifier_beats_constant_predictor_on_held_out_examples():
    examples = load_examples()
    held = [e for i, e in enumerate(examples) if i % 5 == 0]
    train = [e for i, e in enumerate(examples) if i % 5 != 0]
    model = UrgencyClassifier.fit(train)
    majority = Counter(e.level for e in train).most_common(1)[0][0]
    constant_acc = sum(e.level == majority for e in held) / len(held)
    assert model.accuracy(held) > constant_acc + 0.15


def test_bad_examples_file_reports_every_line(tmp_path):
    path = tmp_path / "ex.jsonl"
    path.write_text('{"text": "Is the oven on?", "level": "urgent"}\nnot json\n{"level": "low"}\n')
    with pytest.raises(ValidationError) as err:
        UrgencyClassifier.from_examples(path)
    assert len(err.value.problems) == 3


def test_rubric_levels():
    r = RubricUrgency()
    assert r.level("Is the stove on?") == "high"
    assert r.level("Where is the fire extinguisher?") == "high"
    assert r.level("Is the window in the child's bedroom open?") == "high"
    assert r.level("Is the TV on?") == "medium"
    assert r.level("What is on the coffee table?") == "low"
    assert r.level("What color is the stove?") == "low"
    assert r.estimate("How many chairs are there?") == CENTRES["low"]
    with pytest.raises(UnknownNameError):
        estimator("oracle")


# --- dependencies ----------------------------------------------------------------------------------


def test_locating_before_checking_state_gives_an_edge(parser):
    find = parser.parse("Where is the laptop?", ())
    check = parser.parse("Is the laptop open?", YES_NO)
    assert infer_dependencies(("q2", check), [("q1", find)]) == ["q1"]
    assert infer_dependencies(("q1", find), [("q2", check)]) == []  # location needs nothing first


def test_unrelated_or_conflicting_questions_give_no_edge(parser):
    earlier = [("q1", parser.parse("Where is the vacuum cleaner?", ())),
               ("q2", parser.parse("How many chairs are in the house?", ())),
               ("q3", parser.parse("Is there a tv in the bedroom?", YES_NO))]
    assert infer_dependencies(("q4", parser.parse("Is the stove on?", YES_NO)), earlier) == []
    assert infer_dependencies(("q5", parser.parse("Is the TV in the living room on?", YES_NO)), earlier) == []
    assert infer_dependencies(("q6", parser.parse("Is the TV in the bedroom on?", YES_NO)), earlier) == ["q3"]


def test_relation_depends_on_finding_its_reference_object(parser):
    earlier = [("q1", parser.parse("Where is the sofa?", ()))]
    assert infer_dependencies(("q2", parser.parse("Is the remote on the sofa?", YES_NO)), earlier) == ["q1"]
