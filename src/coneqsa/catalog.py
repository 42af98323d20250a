"""The household vocabulary: room types, object categories, their sizes, states, colours and room priors.

One table shared by the scene generator (where objects go), the simulated annotator (which labels it
confuses), the dataset generator (what questions can be asked) and the reasoner (which words name a
category). It describes kinds of things, never a particular scene, so any module may read it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from coneqsa.errors import UnknownNameError

__all__ = [
    "CATEGORIES",
    "COLORS",
    "ROOM_TYPES",
    "STATE_PAIRS",
    "Category",
    "category",
    "category_names",
    "opposite_state",
]

Placement = Literal["floor", "surface", "wall", "ceiling"]

ROOM_TYPES: tuple[str, ...] = (
    "kitchen",
    "living room",
    "dining room",
    "bedroom",
    "bathroom",
    "hallway",
    "office",
    "laundry room",
)

COLORS: tuple[str, ...] = (
    "red", "blue", "green", "yellow", "white", "black", "gray", "brown", "orange", "pink", "purple", "beige",
)

#: Binary states; a question "Is the X on?" has the other member of its pair as the alternative.
STATE_PAIRS: tuple[tuple[str, str], ...] = (("on", "off"), ("open", "closed"))


def opposite_state(state: str) -> str:
    for a, b in STATE_PAIRS:
        if state == a:
            return b
        if state == b:
            return a
    raise UnknownNameError("state", state, [s for pair in STATE_PAIRS for s in pair])


@dataclass(frozen=True, slots=True)
class Category:
    """A kind of object.

    ``size`` is (x, y, height) in metres before jitter. ``rooms`` maps a room type to the chance that a
    room of that type holds at least one; ``count`` is the (min, max) number placed when it does.
    ``on`` lists the categories it may stand on when ``placement`` is "surface". ``similar`` are the
    labels a detector confuses it with. ``movable`` objects are the subjects of location questions.
    ``urgency`` is the rubric level of questions about its state: "low" general information, "medium"
    function, "high" safety (the paper's Fig. 4).
    """

    name: str
    size: tuple[float, float, float]
    placement: Placement
    rooms: dict[str, float]
    count: tuple[int, int] = (1, 1)
    states: tuple[str, ...] = ()
    colors: tuple[str, ...] = ()
    on: tuple[str, ...] = ()
    surface: bool = False
    tall: bool = False
    movable: bool = False
    similar: tuple[str, ...] = ()
    synonyms: tuple[str, ...] = ()
    urgency: Literal["low", "medium", "high"] = "low"
    plural: str = ""
    elevation: float = 0.0
    extra: dict[str, str] = field(default_factory=dict)

    @property
    def plural_name(self) -> str:
        return self.plural or (self.name + "s")


_WOOD = ("brown", "white", "black", "beige", "gray")
_FABRIC = ("red", "blue", "green", "gray", "beige", "brown", "black", "yellow", "pink", "purple", "orange")
_APPLIANCE = ("white", "black", "gray")
_SMALL = ("red", "blue", "green", "yellow", "white", "black", "orange", "pink", "purple")

_ALL: tuple[Category, ...] = (
    # --- kitchen -----------------------------------------------------------------------------------
    Category("refrigerator", (0.8, 0.7, 1.8), "floor", {"kitchen": 1.0}, states=("open", "closed"),
             colors=_APPLIANCE, tall=True, similar=("cabinet",), synonyms=("fridge",), urgency="medium"),
    Category("stove", (0.75, 0.65, 0.9), "floor", {"kitchen": 1.0}, states=("on", "off"),
             colors=_APPLIANCE, surface=True, similar=("dishwasher", "oven"), synonyms=("cooktop", "hob"),
             urgency="high"),
    Category("oven", (0.6, 0.6, 0.9), "floor", {"kitchen": 0.5}, states=("on", "off"), colors=_APPLIANCE,
             similar=("stove", "dishwasher"), urgency="high"),
    Category("dishwasher", (0.6, 0.6, 0.85), "floor", {"kitchen": 0.6}, states=("open", "closed"),
             colors=_APPLIANCE, similar=("oven", "washing machine"), urgency="medium"),
    Category("kitchen counter", (1.8, 0.6, 0.9), "floor", {"kitchen": 1.0}, surface=True, colors=_WOOD,
             similar=("cabinet", "desk"), synonyms=("counter", "countertop")),
    Category("sink", (0.6, 0.5, 0.9), "floor", {"kitchen": 1.0, "bathroom": 1.0, "laundry room": 0.4},
             colors=("white", "gray"), similar=("bathtub",), synonyms=("washbasin", "basin")),
    Category("microwave", (0.5, 0.4, 0.3), "surface", {"kitchen": 0.8}, states=("open", "closed"),
             colors=_APPLIANCE, on=("kitchen counter",), similar=("oven", "tv"), urgency="medium"),
    Category("kettle", (0.2, 0.2, 0.25), "surface", {"kitchen": 0.7}, states=("on", "off"),
             colors=_SMALL, on=("kitchen counter", "dining table"), similar=("vase", "cup"), urgency="high"),
    Category("toaster", (0.3, 0.2, 0.2), "surface", {"kitchen": 0.5}, states=("on", "off"), colors=_SMALL,
             on=("kitchen counter",), similar=("microwave",), urgency="high"),
    Category("cabinet", (1.0, 0.5, 1.0), "floor", {"kitchen": 0.7, "bathroom": 0.5, "laundry room": 0.6,
             "hallway": 0.3, "office": 0.3}, states=("open", "closed"), colors=_WOOD,
             similar=("dresser", "wardrobe"), synonyms=("cupboard",), urgency="low"),
    Category("fire extinguisher", (0.2, 0.2, 0.55), "floor", {"kitchen": 0.45, "hallway": 0.35,
             "laundry room": 0.25, "office": 0.15}, colors=("red",), similar=("trash can",),
             urgency="high"),
    Category("trash can", (0.35, 0.35, 0.6), "floor", {"kitchen": 0.8, "office": 0.5, "bathroom": 0.4},
             colors=(*_SMALL, "gray"), similar=("fire extinguisher", "laundry basket"),
             synonyms=("bin", "garbage can", "trash bin")),
    # --- dining room -------------------------------------------------------------------------------
    Category("dining table", (1.6, 0.9, 0.75), "floor", {"dining room": 1.0, "kitchen": 0.2},
             surface=True, colors=_WOOD, similar=("desk", "coffee table"), synonyms=("table",)),
    Category("chair", (0.45, 0.45, 0.9), "floor", {"dining room": 1.0, "kitchen": 0.2, "bedroom": 0.2},
             count=(2, 6), colors=(*_WOOD, "red", "blue", "green"), similar=("armchair", "office chair"),
             synonyms=("dining chair",)),
    Category("vase", (0.18, 0.18, 0.35), "surface", {"dining room": 0.6, "living room": 0.6, "hallway": 0.3},
             colors=_SMALL, on=("dining table", "coffee table", "tv stand", "dresser"),
             similar=("kettle", "cup"), movable=True),
    Category("candle", (0.08, 0.08, 0.2), "surface", {"dining room": 0.4, "living room": 0.3,
             "bedroom": 0.15, "bathroom": 0.2}, states=("on", "off"), colors=("white", "red", "yellow"),
             on=("dining table", "coffee table", "nightstand"), similar=("cup",), urgency="high",
             synonyms=("candles",)),
    Category("cup", (0.1, 0.1, 0.12), "surface", {"dining room": 0.4, "kitchen": 0.5, "office": 0.3,
             "living room": 0.3}, count=(1, 3), colors=_SMALL, on=("dining table", "kitchen counter",
             "desk", "coffee table"), similar=("vase", "candle"), synonyms=("mug",)),
    # --- living room -------------------------------------------------------------------------------
    Category("sofa", (2.0, 0.9, 0.85), "floor", {"living room": 1.0}, colors=_FABRIC,
             similar=("armchair", "bed"), synonyms=("couch",)),
    Category("armchair", (0.85, 0.85, 0.9), "floor", {"living room": 0.7, "bedroom": 0.2, "office": 0.15},
             count=(1, 2), colors=_FABRIC, similar=("sofa", "chair")),
    Category("coffee table", (1.1, 0.6, 0.45), "floor", {"living room": 0.9}, surface=True, colors=_WOOD,
             similar=("dining table", "nightstand")),
    Category("tv stand", (1.5, 0.45, 0.5), "floor", {"living room": 0.9, "bedroom": 0.2}, surface=True,
             colors=_WOOD, similar=("dresser", "cabinet")),
    Category("tv", (1.2, 0.15, 0.7), "surface", {"living room": 0.9, "bedroom": 0.2}, states=("on", "off"),
             colors=("black", "gray"), on=("tv stand",), similar=("monitor",),
             synonyms=("television",), urgency="medium"),
    Category("bookshelf", (1.0, 0.4, 1.9), "floor", {"living room": 0.5, "office": 0.8, "bedroom": 0.2},
             tall=True, colors=_WOOD, similar=("cabinet", "wardrobe"), synonyms=("bookcase",)),
    Category("floor lamp", (0.4, 0.4, 1.6), "floor", {"living room": 0.6, "bedroom": 0.3, "office": 0.3},
             states=("on", "off"), colors=("black", "white", "gray", "brown"), similar=("plant",),
             synonyms=("lamp",), urgency="medium"),
    Category("plant", (0.45, 0.45, 1.0), "floor", {"living room": 0.7, "hallway": 0.4, "office": 0.4,
             "dining room": 0.3, "bedroom": 0.2}, count=(1, 2), colors=("green",), similar=("floor lamp",),
             synonyms=("potted plant", "houseplant")),
    Category("remote control", (0.05, 0.18, 0.03), "surface", {"living room": 0.6}, colors=("black", "gray"),
             on=("coffee table", "sofa"), similar=("book",), synonyms=("remote",), movable=True),
    Category("rug", (2.0, 1.4, 0.02), "floor", {"living room": 0.6, "bedroom": 0.4, "hallway": 0.3},
             colors=_FABRIC, similar=("towel",), synonyms=("carpet",)),
    Category("space heater", (0.4, 0.3, 0.6), "floor", {"living room": 0.2, "bedroom": 0.2, "office": 0.2,
             "bathroom": 0.1}, states=("on", "off"), colors=("white", "black", "gray"),
             similar=("fan", "trash can"), synonyms=("heater",), urgency="high"),
    Category("fan", (0.4, 0.4, 1.2), "floor", {"living room": 0.25, "bedroom": 0.3, "office": 0.3},
             states=("on", "off"), colors=("white", "black"), similar=("floor lamp", "space heater"),
             urgency="medium"),
    Category("guitar", (0.4, 0.15, 1.0), "floor", {"living room": 0.15, "bedroom": 0.15, "office": 0.1},
             colors=("brown", "black", "red"), similar=("plant",), movable=True),
    # --- bedroom -----------------------------------------------------------------------------------
    Category("bed", (1.6, 2.0, 0.6), "floor", {"bedroom": 1.0}, colors=_FABRIC, similar=("sofa",)),
    Category("nightstand", (0.5, 0.4, 0.55), "floor", {"bedroom": 0.9}, count=(1, 2), surface=True,
             colors=_WOOD, similar=("coffee table", "cabinet"), synonyms=("bedside table",)),
    Category("wardrobe", (1.2, 0.6, 2.0), "floor", {"bedroom": 0.8, "hallway": 0.2}, tall=True,
             states=("open", "closed"), colors=_WOOD, similar=("cabinet", "bookshelf"),
             synonyms=("closet",)),
    Category("dresser", (1.2, 0.5, 0.85), "floor", {"bedroom": 0.6}, surface=True, colors=_WOOD,
             similar=("cabinet", "tv stand"), synonyms=("chest of drawers",)),
    Category("crib", (1.3, 0.7, 1.0), "floor", {}, colors=("white", "brown"), similar=("bed",),
             synonyms=("cot",), extra={"room_name": "child's bedroom"}),
    Category("teddy bear", (0.3, 0.25, 0.35), "surface", {}, colors=("brown", "pink", "white"),
             on=("bed", "dresser", "nightstand"), similar=("backpack",), movable=True,
             extra={"room_name": "child's bedroom"}),
    Category("table lamp", (0.25, 0.25, 0.45), "surface", {"bedroom": 0.7, "living room": 0.3,
             "office": 0.4}, states=("on", "off"), colors=("white", "black", "beige"),
             on=("nightstand", "desk", "dresser"), similar=("vase",), urgency="medium"),
    Category("window", (1.2, 0.1, 1.2), "wall", {"bedroom": 0.9, "living room": 0.9, "kitchen": 0.7,
             "office": 0.7, "dining room": 0.6, "bathroom": 0.4, "laundry room": 0.3},
             states=("open", "closed"), colors=("white",), similar=("mirror",),
             elevation=0.9, urgency="medium"),
    # --- bathroom ----------------------------------------------------------------------------------
    Category("toilet", (0.4, 0.7, 0.75), "floor", {"bathroom": 1.0}, colors=("white",),
             similar=("sink",)),
    Category("bathtub", (1.6, 0.75, 0.55), "floor", {"bathroom": 0.6}, colors=("white",),
             similar=("sink", "shower"), synonyms=("tub", "bath")),
    Category("shower", (0.9, 0.9, 2.0), "floor", {"bathroom": 0.5}, tall=True, states=("on", "off"),
             colors=("white", "gray"), similar=("bathtub",), urgency="medium"),
    Category("towel", (0.5, 0.1, 0.7), "wall", {"bathroom": 0.9, "laundry room": 0.3}, colors=_FABRIC,
             similar=("rug",), elevation=0.8),
    Category("mirror", (0.6, 0.06, 0.8), "wall", {"bathroom": 0.9, "hallway": 0.4, "bedroom": 0.3},
             colors=("gray",), similar=("window",), elevation=1.0),
    Category("first aid kit", (0.3, 0.15, 0.2), "surface", {"bathroom": 0.35, "kitchen": 0.15},
             colors=("red", "white", "green"), on=("cabinet", "kitchen counter"), similar=("toolbox",),
             synonyms=("first-aid kit",), urgency="high", movable=True),
    # --- office ------------------------------------------------------------------------------------
    Category("desk", (1.3, 0.65, 0.75), "floor", {"office": 1.0, "bedroom": 0.3}, surface=True,
             colors=_WOOD, similar=("dining table", "kitchen counter")),
    Category("office chair", (0.6, 0.6, 1.0), "floor", {"office": 1.0}, colors=("black", "gray", "blue"),
             similar=("chair", "armchair"), synonyms=("desk chair",)),
    Category("laptop", (0.35, 0.25, 0.03), "surface", {"office": 0.8, "living room": 0.15, "bedroom": 0.2},
             states=("open", "closed"), colors=("gray", "black", "white"), on=("desk", "coffee table",
             "dining table", "bed"), similar=("book", "monitor"), movable=True, urgency="low",
             synonyms=("notebook computer",)),
    Category("monitor", (0.6, 0.2, 0.45), "surface", {"office": 0.8}, states=("on", "off"),
             colors=("black", "gray"), on=("desk",), similar=("tv", "laptop"), synonyms=("computer screen",),
             urgency="medium"),
    Category("printer", (0.45, 0.4, 0.25), "surface", {"office": 0.5}, states=("on", "off"),
             colors=("white", "black", "gray"), on=("desk", "cabinet"), similar=("microwave",),
             urgency="low"),
    Category("book", (0.2, 0.15, 0.04), "surface", {"office": 0.5, "living room": 0.4, "bedroom": 0.4},
             count=(1, 3), colors=_SMALL, on=("desk", "coffee table", "nightstand", "dining table"),
             similar=("laptop", "remote control")),
    Category("backpack", (0.35, 0.25, 0.45), "floor", {"bedroom": 0.25, "hallway": 0.25, "office": 0.2},
             colors=_SMALL, similar=("suitcase", "teddy bear"), synonyms=("bag",), movable=True),
    # --- hallway -----------------------------------------------------------------------------------
    Category("shoe rack", (0.9, 0.35, 0.6), "floor", {"hallway": 0.7}, colors=_WOOD,
             similar=("bookshelf", "cabinet")),
    Category("coat rack", (0.5, 0.5, 1.8), "floor", {"hallway": 0.5}, colors=("black", "brown"),
             similar=("floor lamp",), synonyms=("coat stand",)),
    Category("umbrella", (0.15, 0.15, 0.9), "floor", {"hallway": 0.3}, colors=_SMALL, similar=("guitar",),
             movable=True),
    Category("suitcase", (0.45, 0.3, 0.7), "floor", {"hallway": 0.15, "bedroom": 0.2},
             colors=("black", "blue", "red", "gray"), similar=("backpack",), movable=True),
    Category("smoke detector", (0.15, 0.15, 0.06), "ceiling", {"hallway": 0.6, "kitchen": 0.5,
             "bedroom": 0.3, "living room": 0.3}, colors=("white",), similar=(), urgency="high",
             synonyms=("smoke alarm",), elevation=2.4),
    # --- laundry room ------------------------------------------------------------------------------
    Category("washing machine", (0.6, 0.6, 0.85), "floor", {"laundry room": 1.0, "bathroom": 0.15},
             states=("on", "off"), colors=("white", "gray"), similar=("dryer", "dishwasher"),
             synonyms=("washer",), urgency="medium"),
    Category("dryer", (0.6, 0.6, 0.85), "floor", {"laundry room": 0.7}, states=("on", "off"),
             colors=("white", "gray"), similar=("washing machine",), synonyms=("tumble dryer",),
             urgency="medium"),
    Category("laundry basket", (0.5, 0.4, 0.5), "floor", {"laundry room": 0.8, "bedroom": 0.2,
             "bathroom": 0.2}, colors=("white", "blue", "brown", "gray"), similar=("trash can",),
             synonyms=("hamper",)),
    Category("ironing board", (1.2, 0.35, 0.9), "floor", {"laundry room": 0.4}, colors=("white", "blue"),
             similar=("desk",)),
    Category("iron", (0.25, 0.12, 0.15), "surface", {"laundry room": 0.5}, states=("on", "off"),
             colors=("white", "blue"), on=("ironing board", "cabinet"), similar=("kettle",),
             urgency="high"),
    Category("vacuum cleaner", (0.35, 0.35, 1.0), "floor", {"hallway": 0.25, "laundry room": 0.25,
             "living room": 0.1, "bedroom": 0.1, "office": 0.1}, colors=("red", "gray", "purple", "yellow"),
             similar=("fan", "trash can"), synonyms=("vacuum", "hoover"), movable=True),
    Category("toolbox", (0.45, 0.25, 0.25), "floor", {"laundry room": 0.3, "hallway": 0.1},
             colors=("red", "black", "yellow"), similar=("first aid kit", "suitcase"), movable=True),
)

CATEGORIES: dict[str, Category] = {c.name: c for c in _ALL}


def category(name: str) -> Category:
    """The category named ``name``; an unknown name lists the known ones."""
    try:
        return CATEGORIES[name]
    except KeyError:
        raise UnknownNameError("object category", name, CATEGORIES) from None


def category_names() -> tuple[str, ...]:
    return tuple(CATEGORIES)
