"""The notes ``coneqsa ask`` shows about what the agent did not understand of a question: said for the cases
a user met (a Spanish question, "in the garage", a "where" question with Yes/No choices), and never for
the questions the generator writes, which name only rooms and objects the agent knows."""

from __future__ import annotations

import pytest

from coneqsa.dataset.generator import generate_dataset
from coneqsa.dataset.schema import DUMMY_CHOICE
from coneqsa.modules.parser import ParserModule
from coneqsa.protocol.messages import QuestionAsked, QuestionParsed
from coneqsa.reasoning.parsing import Parser
from coneqsa.reasoning.port import SeparateRoles
from coneqsa.reasoning.understanding import Understanding


@pytest.fixture(scope="module")
def read():
    """``notes`` of a question as the live agent's Parser module reads it (choices padded, as live pads them)."""
    module, understanding = ParserModule(SeparateRoles(Parser())), Understanding()

    def notes(text: str, choices: tuple[str, ...] = ("Yes", "No")) -> tuple[str, ...]:
        padded = (*choices, *[DUMMY_CHOICE] * (4 - len(choices)))
        parsed: QuestionParsed = module.on_question_asked(QuestionAsked(qid="q", text=text, choices=padded))[0]
        return understanding.notes(parsed)

    return notes


def test_a_question_in_another_language_is_said_not_understood(read):
    (note,) = read("¿Hay una silla en la cocina?", ("Sí", "No"))
    assert note.startswith("not understood:") and "English" in note and "guess" in note


def test_an_object_it_cannot_recognise_is_named(read):
    assert read("Is there a trampoline?") == ("not understood: 'trampoline' is not something it can recognise; the "
                                              "answer is a guess",)
    # the passport is what is asked about: the table it may lie on does not ground the question (it did once)
    assert read("Did I leave my passport on the table?") == (
        "not understood: 'passport' is not something it can recognise; the answer is a guess",)


@pytest.mark.parametrize("text", ["Is there a chair in the garage?", "Is the TV on in the basement right now?",
                                  "I'm in a hurry. Is there a sofa in the attic?"])
def test_a_place_that_is_not_a_known_room_is_said_dropped(read, text):
    (note,) = read(text)
    place = text.split(" the ")[-1].split()[0].rstrip("?")
    assert note == (f"part of the question was dropped: '{place}' is not a room the agent knows, so the question "
                    "was taken as about anywhere in the house")


@pytest.mark.parametrize(("text", "name"), [("Where is the stove?", "a 'where' question"),
                                            ("How many chairs are in the kitchen?", "a 'how many' question"),
                                            ("What color is the sofa?", "a colour question")])
def test_yes_no_choices_for_a_question_they_cannot_answer_are_said(read, text, name):
    (note,) = read(text)
    assert note.startswith(f"{name} with Yes/No choices: the answer can only be Yes or No")
    assert read(text, ("kitchen", "bedroom") if "Where" in text else ("1", "2") if "many" in text
                else ("white", "red")) == ()


@pytest.mark.parametrize("text", ["Is the stove on?", "Is the stove on in the kitchen at the moment?",
                                  "How many chairs are in the kids' room?", "I'm in a hurry. Is the oven off?",
                                  "Is there a lamp in the corner of the living room?"])
def test_understood_questions_get_no_note(read, text):
    assert read(text, ("1", "2", "3") if "many" in text else ("Yes", "No")) == ()


@pytest.mark.parametrize("split", ["test", "val"])
def test_no_generated_question_gets_a_note(read, split):
    """The generator names only catalog objects and known room types, with choices that fit the question:
    a note on one of its questions would be a false alarm."""
    ds = generate_dataset(split, 12, 0)
    noted = [(q.text, read(q.text, q.choices)) for sc in ds.scenarios for q in sc.questions if read(q.text, q.choices)]
    assert noted == []
