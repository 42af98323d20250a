"""The reasoner's commonsense table: covers the vocabulary, is its own table, reads room names sensibly."""

from __future__ import annotations

from coneqsa.catalog import CATEGORIES, ROOM_TYPES
from coneqsa.reasoning.commonsense import LEVELS, UNLISTED, Commonsense


def test_it_knows_every_catalog_thing_on_its_own_verbal_scale():
    cs = Commonsense.default()
    assert set(cs.table) == set(CATEGORIES)
    for thing, row in cs.table.items():
        assert row, thing
        for room, p in row.items():
            assert p in LEVELS.values(), (thing, room)
            assert room in ROOM_TYPES or any(t in room for t in ROOM_TYPES), (thing, room)


def test_it_is_not_the_worlds_table():
    """Written apart from the catalog: different rooms listed for many things, different numbers."""
    cs = Commonsense.default()
    other_rooms = sum(set(cs.table[n]) != set(c.rooms) for n, c in CATEGORIES.items())
    same_numbers = sum(cs.table[n].get(t) == p for n, c in CATEGORIES.items() for t, p in c.rooms.items())
    n_pairs = sum(len(c.rooms) for c in CATEGORIES.values())
    assert other_rooms >= 20
    assert same_numbers <= n_pairs // 4


def test_room_prior_reads_names_types_and_unknowns():
    cs = Commonsense.default()
    assert cs.room_prior("teddy bear", "child's bedroom") > cs.room_prior("teddy bear", "master bedroom")
    # a room labelled only "bedroom" may be the child's bedroom
    assert cs.room_prior("teddy bear", "bedroom") == cs.room_prior("teddy bear", "child's bedroom")
    assert cs.room_prior("towel", "guest bathroom") == cs.room_prior("towel", "bathroom")
    assert cs.room_prior("kettle", "Kitchen") > cs.room_prior("kettle", "bathroom") == UNLISTED
    assert cs.room_prior("unicorn", "kitchen") == UNLISTED and not cs.knows("unicorn")
    assert cs.cooccurrence("stove", "refrigerator") > cs.cooccurrence("stove", "bed")


def test_flat_commonsense_knows_nothing():
    flat = Commonsense.flat()
    assert not flat.knows("kettle")
    assert flat.room_prior("kettle", "kitchen") == flat.room_prior("kettle", "bathroom")
    assert flat.cooccurrence("stove", "refrigerator") == 0.0


def test_the_memo_stays_bounded_and_answers_as_before(monkeypatch) -> None:
    from coneqsa.reasoning import commonsense as cs

    monkeypatch.setattr(cs, "_MEMO_KEPT", 8)
    table = cs.Commonsense.default()
    fresh = cs.Commonsense.default()
    for k in range(40):
        assert table.room_prior(f"thing {k}", "kitchen") == fresh._room_prior(f"thing {k}", "kitchen")
        assert table.cooccurrence("stove", f"thing {k}") == fresh._cooccurrence("stove", f"thing {k}")
        assert len(table._memo) <= 8
