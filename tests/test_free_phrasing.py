"""The Parser on 60 questions written by hand in free English (not by the generator's templates).

Each row gives the parse a careful reader expects: kind, targets, room as named, attribute, scope and
whether the question names anything of the catalog. The test asserts at least 54 of 60 fully right and
prints the rows it gets wrong, so a regression names the phrasing that broke.
"""

from __future__ import annotations

import pytest

from coneqsa.reasoning.parsing import Parser

YN = ("Yes", "No", "(Do not choose this option)", "(Do not choose this option)")
NUM = ("1", "2", "3", "4")
COL = ("red", "blue", "green", "white")
ROOMS = ("kitchen", "bedroom", "hallway", "office")
PICK = ("cup", "book", "vase", "laptop")
PAD = " A) Yes B) No C) (Do not choose this option) D) (Do not choose this option)"

# text, choices, kind, targets, room, attribute, scope, grounded
CASES: list[tuple[str, tuple[str, ...], str, set[str], str | None, str | None, str, bool]] = [
    # --- existence ---
    ("Is there a toaster anywhere in this flat?", YN, "existence", {"toaster"}, None, None, "global", True),
    ("Any towels hanging in the guest bathroom?" + PAD, (), "existence", {"towel", "guest bathroom"},
     "guest bathroom", None, "local", True),
    ("Do we still have an ironing board somewhere?", YN, "existence", {"ironing board"}, None, None, "global",
     True),
    ("Have you seen a fire extinguisher near the front door?", YN, "existence", {"fire extinguisher", "front door"},
     None, None, "local", True),
    ("Is there a crib in the kids' room?", YN, "existence", {"crib", "child's bedroom", "kids' room"},
     "kids' room", None, "local", True),
    ("There's a laundry basket in the laundry room, right?", YN, "existence", {"laundry basket", "laundry room"},
     "laundry room", None, "local", True),
    ("Is there any smoke coming from the kitchen?", YN, "existence", {"smoke", "kitchen"}, "kitchen", None, "local",
     True),
    ("Can you find a rubber duck in the bathtub?", YN, "existence", {"bathtub"}, None, None, "local", True),
    ("Isn't there a smoke alarm in the hallway?", YN, "existence", {"smoke detector", "hallway"}, "hallway",
     None, "local", True),
    ("Do you see a kettle on the counter?", YN, "existence", {"kettle", "kitchen counter"}, None, None, "local",
     True),
    # --- counting ---
    ("How many pillows are on the bed?", NUM, "counting", {"pillow", "bed"}, None, None, "local", True),
    ("How many mugs are sitting on the kitchen counter?", NUM, "counting", {"cup", "kitchen counter"}, None,
     None, "local", True),
    ("Count the books on the nightstand, please.", NUM, "counting", {"book", "nightstand"}, None, None, "local",
     True),
    ("How many chairs does the office have?", NUM, "counting", {"chair", "office"}, "office", None, "local",
     True),
    ("What's the number of windows in the master bedroom?", NUM, "counting", {"window", "master bedroom"},
     "master bedroom", None, "local", True),
    ("How many plants are there throughout the house?", NUM, "counting", {"plant"}, None, None, "global", True),
    ("How many red armchairs are in the lounge?", NUM, "counting", {"armchair", "living room"}, "living room",
     "red", "local", True),
    ("How many cushions are on the sofa in the sitting room?", NUM, "counting", {"cushion", "sofa", "living room"},
     "living room", None, "local", True),
    ("How many picture frames hang in the hallway?", NUM, "counting", {"picture frame", "hallway"}, "hallway", None,
     "local", True),
    ("How many bins are in the kitchen?", NUM, "counting", {"trash can", "kitchen"}, "kitchen", None, "local",
     True),
    # --- state ---
    ("Did I leave the iron on?", YN, "state", {"iron"}, None, "on", "local", True),
    ("Did I leave my keys on the dresser?", YN, "existence", {"keys", "dresser"}, None, None, "local", True),
    ("Is the bathroom window still open?", YN, "state", {"window", "bathroom"}, "bathroom", "open", "local",
     True),
    ("Is the oven not switched off?", YN, "state", {"oven"}, None, "on", "local", True),
    ("Isn't the fridge door closed?", YN, "state", {"refrigerator"}, None, "closed", "local", True),
    ("Has anyone switched off the TV in the living room?", YN, "state", {"tv", "living room"}, "living room",
     "off", "local", True),
    ("Is the washer running right now?", YN, "state", {"washing machine"}, None, "on", "local", True),
    ("Is the candle on the dining table still lit?", YN, "state", {"candle", "dining table"}, None, "on",
     "local", True),
    ("Are any of the windows in the kids' room open?", YN, "state", {"window", "kids' room"}, "kids' room",
     "open", "local", True),
    ("Could you check whether the space heater in the office is turned off?", YN, "state",
     {"space heater", "office"}, "office", "off", "local", True),
    ("Is the kettle boiling?", YN, "state", {"kettle"}, None, "on", "local", True),
    ("Is the wardrobe in the guest bedroom shut?", YN, "state", {"wardrobe", "guest bedroom"}, "guest bedroom",
     "closed", "local", True),
    # --- color ---
    ("What colour's the rug in the hallway?", COL, "color", {"rug", "hallway"}, "hallway", "color", "local",
     True),
    ("Which colour is the couch in the lounge?", COL, "color", {"sofa", "living room"}, "living room", "color",
     "local", True),
    ("Is the teddy bear pink?", YN, "color", {"teddy bear", "child's bedroom"}, None, "color", "local", True),
    ("What colors are the towels in the guest bathroom?", COL, "color", {"towel", "guest bathroom"},
     "guest bathroom", "color", "local", True),
    ("Tell me the colour of the armchair.", COL, "color", {"armchair"}, None, "color", "local", True),
    ("What color is the lampshade on the floor lamp?", COL, "color", {"floor lamp"}, None, "color", "local",
     True),
    ("What colour is the suitcase under the bed?", COL, "color", {"suitcase", "bed"}, None, "color", "local",
     True),
    ("Is my backpack blue or black?", ("blue", "black", "(Do not choose this option)",
                                       "(Do not choose this option)"), "color", {"backpack"}, None, "color",
     "local", True),
    # --- location ---
    ("Where's the remote?", ROOMS, "location", {"remote control"}, None, None, "global", True),
    ("Where did I put my umbrella?", ROOMS, "location", {"umbrella"}, None, None, "global", True),
    ("Which room has the vacuum in it?", ROOMS, "location", {"vacuum cleaner"}, None, None, "global", True),
    ("Where can I grab a first-aid kit?", ROOMS, "location", {"first aid kit"}, None, None, "global", True),
    ("I'm in a rush. Where's my suitcase?", ROOMS, "location", {"suitcase"}, None, None, "global", True),
    ("In which room did we leave the guitar?", ROOMS, "location", {"guitar"}, None, None, "global", True),
    ("Where could my laptop be?", ROOMS, "location", {"laptop"}, None, None, "global", True),
    ("Where is the toolbox kept?", ROOMS, "location", {"toolbox"}, None, None, "global", True),
    ("Do you know where the hoover is?", ROOMS, "location", {"vacuum cleaner"}, None, None, "global", True),
    ("Where are the spare blankets?", ROOMS, "location", {"blanket"}, None, None, "global", True),
    # --- relation ---
    ("What's on the coffee table?", PICK, "relation", {"coffee table"}, None, None, "local", True),
    ("What is sitting on top of the dresser?", PICK, "relation", {"dresser"}, None, None, "local", True),
    ("What's next to the bathtub?", PICK, "relation", {"bathtub"}, None, None, "local", True),
    ("What is the laptop resting on?", PICK, "relation", {"laptop"}, None, None, "local", True),
    ("Is the mug on the desk?", YN, "relation", {"cup", "desk"}, None, None, "local", True),
    ("What is under the nightstand in the master bedroom?", PICK, "relation", {"nightstand", "master bedroom"},
     "master bedroom", None, "local", True),
    ("Is the ironing board beside the dryer?", YN, "relation", {"ironing board", "dryer"}, None, None, "local",
     True),
    ("What can I find on the shoe rack?", PICK, "relation", {"shoe rack"}, None, None, "local", True),
    ("Which appliance sits on the kitchen counter?", PICK, "relation", {"kitchen counter"}, None, None, "local",
     True),
    ("What is in front of the TV in the lounge?", PICK, "relation", {"tv", "living room"}, "living room", None,
     "local", True),
]


@pytest.fixture(scope="module")
def parser():
    class Fixed:
        def estimate(self, text: str) -> float:
            return 0.3

    return Parser(Fixed())


def _got(parser, text, choices):
    p = parser.parse(text, choices)
    return (p.kind, set(p.targets), p.room, p.attribute, p.scope, p.grounded)


def test_sixty_cases_of_every_kind():
    assert len(CASES) == 60
    kinds = {c[2] for c in CASES}
    assert kinds == {"existence", "counting", "state", "color", "location", "relation"}
    assert len({c[0] for c in CASES}) == 60


def test_at_least_54_of_60_free_phrased_questions_parse_fully_right(parser):
    failures = []
    for text, choices, *expected in CASES:
        got = _got(parser, text, choices)
        if got != tuple(expected):
            failures.append(f"{text!r}: expected {tuple(expected)}, got {got}")
    assert len(failures) <= 6, "\n".join(failures)
    print(f"{60 - len(failures)}/60 fully right", *failures, sep="\n")
