"""The reasoner's old hand-written commonsense table (git e849242, ``reasoning/commonsense.py``), for comparison.

It was written "from general knowledge" on a five-word scale, but is in effect the world's catalog
rewritten (Pearson r = 0.956 with the catalog's room priors). The package now ships a belief built
from MiniLM (``scripts/build_commonsense.py``); this copy lives only in ``benchmarks/`` so that
``prior_agreement.py`` can print both. Never imported by the package.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from coneqsa.reasoning.commonsense import Commonsense

__all__ = ["handwritten"]

_LEVELS: Mapping[str, float] = MappingProxyType(
    {"always": 0.9, "usually": 0.65, "often": 0.4, "sometimes": 0.2, "rarely": 0.07})

_TABLE = """
refrigerator: kitchen = always; laundry room = rarely; dining room = rarely
stove: kitchen = always
oven: kitchen = usually
dishwasher: kitchen = often
kitchen counter: kitchen = always; laundry room = rarely
sink: kitchen = always; bathroom = always; laundry room = sometimes
microwave: kitchen = always; office = rarely; living room = rarely
kettle: kitchen = usually; dining room = sometimes; office = rarely; bedroom = rarely
toaster: kitchen = often
cabinet: kitchen = always; bathroom = usually; laundry room = often; hallway = sometimes; office = often;
    dining room = sometimes; living room = sometimes
fire extinguisher: kitchen = sometimes; hallway = sometimes; laundry room = rarely; office = rarely
trash can: kitchen = always; office = usually; bathroom = usually; bedroom = sometimes; living room = sometimes
dining table: dining room = always; kitchen = often; living room = sometimes
chair: dining room = always; kitchen = often; bedroom = sometimes; office = sometimes; living room = sometimes
vase: living room = often; dining room = often; hallway = sometimes; bedroom = sometimes; kitchen = rarely
candle: living room = often; dining room = often; bathroom = sometimes; bedroom = sometimes
cup: kitchen = usually; dining room = often; office = often; living room = often; bedroom = sometimes
sofa: living room = always; office = rarely; bedroom = rarely
armchair: living room = usually; bedroom = sometimes; office = rarely
coffee table: living room = usually
tv stand: living room = usually; bedroom = sometimes
tv: living room = usually; bedroom = often; kitchen = rarely
bookshelf: living room = often; office = usually; bedroom = often; hallway = rarely; child's bedroom = usually
floor lamp: living room = often; bedroom = sometimes; office = sometimes
plant: living room = usually; hallway = sometimes; office = often; dining room = sometimes; kitchen = sometimes;
    bedroom = sometimes; bathroom = rarely
remote control: living room = usually; bedroom = sometimes
rug: living room = usually; bedroom = often; hallway = often; dining room = sometimes; bathroom = sometimes
space heater: living room = rarely; bedroom = sometimes; office = sometimes; bathroom = sometimes
fan: bedroom = often; living room = sometimes; office = sometimes; kitchen = rarely
guitar: living room = sometimes; bedroom = sometimes; office = rarely
bed: bedroom = always
nightstand: bedroom = always
wardrobe: bedroom = usually; hallway = sometimes
dresser: bedroom = usually; child's bedroom = usually
crib: child's bedroom = usually; bedroom = rarely
teddy bear: child's bedroom = always; bedroom = rarely; living room = rarely
table lamp: bedroom = usually; living room = often; office = often; hallway = rarely
window: living room = always; bedroom = always; kitchen = usually; office = usually; dining room = usually;
    bathroom = often; laundry room = often; hallway = sometimes
toilet: bathroom = always
bathtub: bathroom = often
shower: bathroom = usually
towel: bathroom = always; laundry room = often; kitchen = sometimes; bedroom = rarely
mirror: bathroom = always; bedroom = often; hallway = often; living room = sometimes
first aid kit: bathroom = often; kitchen = sometimes; hallway = rarely; laundry room = rarely
desk: office = always; bedroom = often; child's bedroom = often; living room = rarely
office chair: office = always; bedroom = sometimes
laptop: office = usually; bedroom = often; living room = often; dining room = sometimes; kitchen = rarely
monitor: office = usually; bedroom = sometimes
printer: office = often; bedroom = rarely; hallway = rarely
book: living room = often; bedroom = usually; office = usually; dining room = rarely
backpack: bedroom = often; hallway = often; office = sometimes; living room = sometimes; child's bedroom = usually
shoe rack: hallway = usually; bedroom = rarely
coat rack: hallway = often
umbrella: hallway = often
suitcase: bedroom = sometimes; hallway = rarely
smoke detector: hallway = usually; kitchen = often; bedroom = often; living room = sometimes
washing machine: laundry room = always; bathroom = sometimes; kitchen = sometimes
dryer: laundry room = usually; bathroom = rarely
laundry basket: laundry room = usually; bedroom = often; bathroom = often
ironing board: laundry room = often; bedroom = rarely
iron: laundry room = often; bedroom = rarely
vacuum cleaner: hallway = sometimes; laundry room = sometimes; living room = rarely; bedroom = rarely
toolbox: laundry room = sometimes; hallway = rarely
"""


def _parse(text: str) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    entries: list[str] = []
    for line in text.strip().splitlines():
        if line.startswith(" ") and entries:
            entries[-1] += line
        else:
            entries.append(line)
    for line in entries:
        thing, _, rest = line.partition(":")
        row = {}
        for part in rest.split(";"):
            room, _, level = part.partition("=")
            row[room.strip()] = _LEVELS[level.strip()]
        out[thing.strip()] = row
    return out




def handwritten() -> Commonsense:
    """The old table, with its unlisted level 0.02."""
    return Commonsense.from_table(_parse(_TABLE), unlisted=0.02)
