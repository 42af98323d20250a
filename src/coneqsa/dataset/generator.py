"""The synthetic CAEQs benchmark: household scenes with five related, asynchronous questions each.

``generate_dataset(split, n_scenes, seed)`` is deterministic, and scene k depends on (split, seed, k)
only: scenes are made in blocks of ``BLOCK_SCENES`` (40, the paper's test split), and a dataset of n
scenes is the first n of blocks 0, 1, ... (5 scenes are the first 5 of 40). Every draw of block b comes
from one generator seeded with (split, seed) (block 0, as before blocks existed) or spawned from it
with key b, and each scene from ``generate_scene`` with a seed derived so that two splits never share
one. Over each block's 200 questions the question categories and urgency levels have the paper's
proportions exactly (69/46/43/24/18 and 115/53/32), through a fixed multiset of (category, level)
slots dealt to its scenes; a partial block has them only approximately. Answers come from the scene
spec; the correct letter is balanced over A-D within a block. The slot table is ``dataset.slots``'s,
the questions a scene can host come from ``dataset.drafts``; this module deals the slots to scenes,
picks one draft per slot, lays out the choices and writes the scenarios.

``Question.meta`` records what the generator knows, for the evaluator only (the agent must never read
it): ``template``, ``kind``, ``level``, ``targets`` (object categories the question is about),
``rooms`` (room ids concerned), ``object_ids`` (objects the answer rests on) and, for the second
question of a dependent pair, ``depends_on`` (the id of the question whose answer it needs) with
``dependency`` (why).
"""

from __future__ import annotations

import math
import multiprocessing as mp
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from coneqsa.catalog import Vocabulary, builtin_vocabulary
from coneqsa.dataset.block_cache import BlockCache, BlockKey
from coneqsa.dataset.drafts import (
    Dependents,
    Draft,
    Facts,
    are_related,
    capacities,
    dependency_reason,
    enumerate_drafts,
    is_prerequisite,
)
from coneqsa.dataset.schema import DUMMY_CHOICE, LETTERS, Dataset, InitPose, Question, Scenario
from coneqsa.dataset.slots import JOINT_TABLE, PAPER_CATEGORY_COUNTS, PAPER_LEVEL_COUNTS, Cell, slot_table
from coneqsa.dataset.targets import proportion_weight
from coneqsa.errors import ConEQsAError, Problem, UnknownNameError, ValidationError
from coneqsa.memo import BoundedMemo
from coneqsa.sim.scenegen import generate_scene
from coneqsa.sim.spec import SceneSpec

if TYPE_CHECKING:  # imported where used: the house builders fork before numba is loaded
    from coneqsa.sim.navgrid import NavGrid

__all__ = [
    "BLOCK_SCENES",
    "JOINT_TABLE",
    "PAPER_CATEGORY_COUNTS",
    "PAPER_LEVEL_COUNTS",
    "QUESTIONS_PER_SCENE",
    "SPLITS",
    "generate_dataset",
    "scene_seed",
    "slot_table",
]

#: Known splits; a split's position is the residue of its scene seeds modulo ``len(SPLITS) + 1``.
SPLITS: tuple[str, ...] = ("test", "val", "train")
QUESTIONS_PER_SCENE = 5
#: Scenes dealt questions together (the paper's test split); a dataset is a prefix of whole blocks.
BLOCK_SCENES = 40
INITIAL_QUESTIONS = 3
FOLLOW_UP_DELAY_S = 120.0

_MAX_SCENES = 100_000
_MAX_ATTEMPTS = 1_000
_MAX_REDRAWS = 50
_P_DEPENDENT_PAIR = 0.6
_P_RELATED = 0.8
_INIT_ROOM_TYPES = ("hallway", "living room")


# ============================================================================================ public
def scene_seed(split: str, seed: int, index: int, attempt: int = 0) -> int:
    """The scene seed of scene ``index`` of ``split`` (redrawn ``attempt`` times).

    Injective in all four arguments, and seeds of different splits differ modulo ``len(SPLITS) + 1``,
    so two splits can never share a scene seed.
    """
    code = _split_code(split)
    if seed < 0 or not 0 <= index < _MAX_SCENES or not 0 <= attempt < _MAX_ATTEMPTS:
        raise ValidationError("invalid scene seed request", [Problem(
            "scene_seed", "seed/index/attempt",
            f"need seed >= 0, 0 <= index < {_MAX_SCENES}, 0 <= attempt < {_MAX_ATTEMPTS}")])
    return ((seed * _MAX_ATTEMPTS + attempt) * _MAX_SCENES + index) * (len(SPLITS) + 1) + code


def generate_dataset(split: str = "test", n_scenes: int = 40, seed: int = 0, *, workers: int = 1,
                     meanwhile: Callable[[], object] | None = None,
                     vocabulary: Vocabulary | None = None) -> Dataset:
    """A CAEQs dataset of ``n_scenes`` generated houses, five questions each (see the module docstring).

    Every block the scenes touch is made whole (1 scene costs the houses of 40). ``workers`` > 1 builds
    the houses (each a pure function of its seed) in that many forked processes; the dataset does not
    depend on it. ``meanwhile`` (a caller's own set-up) is called once, while those processes work, so
    that the two overlap (before anything else without them). ``vocabulary`` (default the built-in one):
    the categories houses and questions are drawn from; a user's category that a house does not hold
    changes nothing in its scenario."""
    code = _split_code(split)
    vocab = vocabulary if vocabulary is not None else builtin_vocabulary()
    problems = []
    if not 1 <= n_scenes <= _MAX_SCENES:
        problems.append(Problem("generate_dataset", "n_scenes",
                                f"must be in 1..{_MAX_SCENES}, got {n_scenes}"))
    if seed < 0:
        problems.append(Problem("generate_dataset", "seed", f"must be >= 0, got {seed}"))
    if problems:
        raise ValidationError("invalid dataset generator arguments", problems)
    n_blocks = -(-n_scenes // BLOCK_SCENES)
    disk = BlockCache.from_environment()
    keys = [BlockKey(split, seed, b, BLOCK_SCENES, vocab) for b in range(n_blocks)]
    blocks = [_BLOCKS.get(key.memo_key()) or _kept(disk, key) for key in keys]
    if all(blocks):
        if meanwhile is not None:
            meanwhile()
        houses: dict[int, SceneSpec] = {}
    else:
        houses = _houses(split, seed, n_blocks * BLOCK_SCENES, workers, meanwhile, vocab)
    scenarios = [sc for key, made in zip(keys, blocks, strict=True) for sc in made or _made(
        disk, key, _Builder(split, seed, key.block, _block_rng(code, seed, key.block), houses, vocab).build())]
    return Dataset(name=f"caeqs-synthetic-{split}-seed{seed}", split=split, scenarios=tuple(scenarios[:n_scenes]))


#: Blocks generated in this process, by (split, seed, block, block size, vocabulary): a block is a pure
#: function of them (its scenarios frozen), and a small dataset costs a whole block's houses, which tests
#: and small benches would otherwise build again for every call. Across processes: ``BlockCache``.
_BLOCKS: BoundedMemo[tuple[Scenario, ...]] = BoundedMemo(12)


def _kept(disk: BlockCache, key: BlockKey) -> tuple[Scenario, ...] | None:
    """A block from the disk cache (then kept in memory too), or None."""
    made = disk.get(key)
    return None if made is None else _BLOCKS.put(key.memo_key(), made)


def _made(disk: BlockCache, key: BlockKey, scenarios: tuple[Scenario, ...]) -> tuple[Scenario, ...]:
    """A block just built, kept in memory and on disk."""
    disk.put(key, scenarios)
    return _BLOCKS.put(key.memo_key(), scenarios)


def _block_rng(code: int, seed: int, block: int) -> np.random.Generator:
    """The draws of one block: block 0 from (split code, seed), as the generator drew before it had blocks
    (so the 40-scene datasets kept their bytes), block b > 0 from the stream spawned off it with key b."""
    return np.random.default_rng(np.random.SeedSequence([code, seed], spawn_key=(block,) if block else ()))


def _houses(split: str, seed: int, n_houses: int, workers: int,
            meanwhile: Callable[[], object] | None = None,
            vocabulary: Vocabulary | None = None) -> dict[int, SceneSpec]:
    """The first draw of the houses of scenes 0 to ``n_houses`` - 1, built over ``workers`` forked processes
    (none below 2 or where fork is unavailable: the builder then draws each house when it needs it);
    ``meanwhile`` runs here while they are built.

    Only the houses: a scene's drafts, built there too and sent back, cost the builders and the pickling
    about what they save here (0.16 s for 40 scenes), and under load the builders' time is not free."""
    if workers < 2 or n_houses < 2 or "fork" not in mp.get_all_start_methods():
        if meanwhile is not None:
            meanwhile()
        return {}
    seeds = [scene_seed(split, seed, i) for i in range(n_houses)]
    ids = [_scene_id(split, seed, i) for i in range(n_houses)]
    with ProcessPoolExecutor(min(workers, n_houses), mp_context=mp.get_context("fork")) as pool:
        built = pool.map(_house, seeds, ids, [vocabulary] * n_houses, chunksize=max(1, n_houses // (4 * workers)))
        if meanwhile is not None:
            try:
                meanwhile()
            except BaseException:
                pool.shutdown(cancel_futures=True)  # the caller gave up: build no more houses
                raise
        return dict(enumerate(built))


def _house(seed: int, scene_id: str, vocabulary: Vocabulary | None = None) -> SceneSpec:
    return generate_scene(seed, scene_id=scene_id, vocabulary=vocabulary)


def _scene_id(split: str, seed: int, index: int) -> str:
    return f"{split}-{seed}-{index:03d}"


def _split_code(split: str) -> int:
    if split not in SPLITS:
        raise UnknownNameError("split", split, SPLITS)
    return SPLITS.index(split)


# ============================================================================================ choices
def _choices(d: Draft, letter: str, rng: np.random.Generator) -> tuple[str, ...]:
    """Four choices with the true one at ``letter``."""
    at = LETTERS.index(letter)
    others = [k for k in range(4) if k != at]
    out = [DUMMY_CHOICE] * 4
    out[at] = d.answer
    if d.choice_kind == "yes_no":
        out[others[int(rng.integers(3))]] = "No" if d.answer == "Yes" else "Yes"
    elif d.choice_kind == "count":
        for k, v in zip(others, _count_distractors(int(d.answer), at), strict=True):
            out[k] = str(v)
    else:
        picked: list[str] = []
        for tier in d.pool:
            fresh = [c for c in tier if c != d.answer and c not in picked]
            take = min(3 - len(picked), len(fresh))
            picked += [fresh[i] for i in rng.choice(len(fresh), size=take, replace=False)] if take else []
        rng.shuffle(picked)
        for k, v in zip(others, picked, strict=False):
            out[k] = v
    return tuple(out)


def _count_distractors(true: int, at: int) -> list[int]:
    """Three other counts, ascending: the run of four that puts ``true`` at position ``at`` when it can,
    else every smaller count and the next larger ones."""
    lo = max(0, true - at)
    return [v for v in range(lo, lo + 4) if v != true][:3]


# ============================================================================================ builder
@dataclass
class _SceneState:
    index: int
    attempt: int
    spec: SceneSpec
    facts: Facts
    slots: list[Cell]
    drafts: dict[Cell, list[Draft]] = field(default_factory=dict)
    capacity: dict[Cell, int] = field(default_factory=dict)

    def can_host(self, cell: Cell, extra: int = 0) -> bool:
        """Whether the scene has enough distinct questions for its ``cell`` slots plus ``extra`` more."""
        return self.capacity.get(cell, 0) >= self.slots.count(cell) + extra


class _Builder:
    """Deals a block's slot multiset to its scenes, repairs what a scene cannot host, then writes the
    questions; nothing outside the block is read, so no scene depends on how many are asked for."""

    def __init__(self, split: str, seed: int, block: int, rng: np.random.Generator,
                 houses: dict[int, SceneSpec] | None = None, vocabulary: Vocabulary | None = None) -> None:
        self.split, self.seed, self.n, self.rng = split, seed, BLOCK_SCENES, rng
        self.vocab = vocabulary if vocabulary is not None else builtin_vocabulary()
        self.first = block * BLOCK_SCENES  # the block's first scene index
        self.houses = houses or {}  # first draws built ahead (``_houses``), by scene index
        self.table = slot_table(QUESTIONS_PER_SCENE * BLOCK_SCENES)
        self.cells = list(self.table)
        self.yes_no_tally: dict[str, Counter[str]] = {}  # per category, so no category leans yes or no

    def build(self) -> tuple[Scenario, ...]:
        slots = [cell for cell, k in self.table.items() for _ in range(k)]
        order = self.rng.permutation(len(slots))
        slots = [slots[i] for i in order]
        scenes = [self._scene(self.first + i, 0, slots[QUESTIONS_PER_SCENE * i: QUESTIONS_PER_SCENE * (i + 1)])
                  for i in range(self.n)]
        for s in range(self.n):
            while not self._repair(scenes, s):
                scenes[s] = self._redraw(scenes[s])
        chosen = []
        for s, state in enumerate(scenes):
            picked = self._select(state)
            while picked is None:
                state = self._redraw(state, keep_slots=True)
                scenes[s] = state
                picked = self._select(state)
            chosen.append(picked)
        letters = self._letters([d for picked in chosen for d, _ in picked])
        per = QUESTIONS_PER_SCENE
        return tuple(self._scenario(state, picked, letters[per * s: per * (s + 1)])
                     for s, (state, picked) in enumerate(zip(scenes, chosen, strict=True)))

    def _letters(self, drafts: Sequence[Draft]) -> list[str]:
        """Correct letters, each used for a quarter of each category's questions, in a random order
        (so that no letter, and no rank among the counts offered, is a better blind guess).

        A counting question whose true count is ``c`` takes one of the first ``c + 1`` letters when it
        can, so that its four counts can stand in ascending order (no count is below zero).
        """
        out = [""] * len(drafts)
        by_category: dict[str, list[int]] = {}
        for i, d in enumerate(drafts):
            by_category.setdefault(d.template.category, []).append(i)
        for idx in by_category.values():
            left = Counter(LETTERS[k % 4] for k in self.rng.permutation(len(idx)))
            allowed = {i: LETTERS[: int(drafts[i].answer) + 1] if drafts[i].choice_kind == "count" else LETTERS
                       for i in idx}
            order = sorted((idx[int(k)] for k in self.rng.permutation(len(idx))), key=lambda i: len(allowed[i]))
            for i in order:
                options = [x for x in allowed[i] if left[x] > 0] or [x for x in LETTERS if left[x] > 0]
                weights = np.array([left[x] for x in options], dtype=float)
                out[i] = options[int(self.rng.choice(len(options), p=weights / weights.sum()))]
                left[out[i]] -= 1
        return out

    # ---------------------------------------------------------------------------- scenes
    def _scene(self, index: int, attempt: int, slots: list[Cell]) -> _SceneState:
        spec = self.houses.get(index) if attempt == 0 else None
        if spec is None:
            spec = generate_scene(scene_seed(self.split, self.seed, index, attempt),
                                  scene_id=_scene_id(self.split, self.seed, index), vocabulary=self.vocab)
        facts = Facts(spec, self.vocab)
        state = _SceneState(index, attempt, spec, facts, list(slots))
        state.drafts = enumerate_drafts(facts, self.cells, self.rng)
        state.capacity = capacities(state.drafts)
        return state

    def _redraw(self, state: _SceneState, keep_slots: bool = False) -> _SceneState:
        """The next house for this scenario; with ``keep_slots`` only one that hosts its slots as they are."""
        attempt = state.attempt + 1
        while True:
            if attempt > _MAX_REDRAWS:
                raise ConEQsAError(f"scene {state.index}: none of {_MAX_REDRAWS + 1} generated houses "
                                   "can host its questions")
            new = self._scene(state.index, attempt, state.slots)
            if not keep_slots or all(new.can_host(c) for c in set(new.slots)):
                return new
            attempt += 1

    def _repair(self, scenes: list[_SceneState], s: int) -> bool:
        """Swap slots with other scenes until scene ``s`` can host all of its own; False if stuck."""
        me = scenes[s]
        while True:
            bad = next((c for c in me.slots if not me.can_host(c)), None)
            if bad is None:
                return True
            for t in self.rng.permutation(self.n):
                other = scenes[int(t)]
                if other is me or not other.can_host(bad, extra=1):
                    continue
                swap = next((c for c in dict.fromkeys(other.slots)
                             if c != bad and me.can_host(c, extra=1)), None)
                if swap is not None:
                    me.slots[me.slots.index(bad)] = swap
                    other.slots[other.slots.index(swap)] = bad
                    break
            else:
                return False

    # ---------------------------------------------------------------------------- questions
    def _select(self, state: _SceneState) -> list[tuple[Draft, int | None]] | None:
        """One draft per slot (in slot order) and, per draft, the slot index it depends on."""
        rng = self.rng
        chosen: dict[int, Draft] = {}
        depends: dict[int, int] = {}
        if rng.random() < _P_DEPENDENT_PAIR:
            pair = self._dependent_pair(state)
            if pair is not None:
                (a, da), (b, db) = pair
                chosen[a], chosen[b] = da, db
                depends[b] = a
                self._tally(da, db)
        for k in (int(i) for i in rng.permutation(len(state.slots))):
            if k in chosen:
                continue
            used = {d.key for d in chosen.values()}
            cands = [d for d in state.drafts[state.slots[k]] if d.key not in used]
            if not cands:
                return None
            if any(d.polarity for d in cands):
                wish = self._wished_polarity(state.slots[k][0])
                cands = [d for d in cands if d.polarity in (wish, None)] or cands
            if chosen and rng.random() < _P_RELATED:
                related = [d for d in cands if any(are_related(d, c) for c in chosen.values())]
                cands = related or cands
            weights = np.array([d.weight * proportion_weight(state.facts.cats[d.targets[0]]) for d in cands])
            chosen[k] = cands[int(rng.choice(len(cands), p=weights / weights.sum()))]
            self._tally(chosen[k])
        return [(chosen[k], depends.get(k)) for k in range(len(state.slots))]

    def _tally(self, *drafts: Draft) -> None:
        for d in drafts:
            if d.polarity is not None:
                self.yes_no_tally.setdefault(d.template.category, Counter())[d.polarity] += 1

    def _wished_polarity(self, category: str) -> str:
        tally = self.yes_no_tally.get(category, Counter())
        yes, no = tally["yes"], tally["no"]
        if yes == no:
            return "yes" if self.rng.random() < 0.5 else "no"
        return "yes" if yes < no else "no"

    def _dependent_pair(self, state: _SceneState) -> tuple[tuple[int, Draft], tuple[int, Draft]] | None:
        """A (prerequisite, dependent) pair of drafts for two of the scene's slots, chosen at random."""
        index = {cell: Dependents(state.drafts[cell]) for cell in dict.fromkeys(state.slots)}
        pairs = []
        for a, cell_a in enumerate(state.slots):
            for da in state.drafts[cell_a]:
                if not is_prerequisite(da):
                    continue
                for b, cell_b in enumerate(state.slots):
                    if b == a:
                        continue
                    pairs.extend(((a, da), (b, db)) for db in index[cell_b].of(da) if db.key != da.key)
        if not pairs:
            return None
        return pairs[int(self.rng.integers(len(pairs)))]

    def _scenario(self, state: _SceneState, picked: list[tuple[Draft, int | None]],
                  letters: Sequence[str]) -> Scenario:
        rng = self.rng
        n = len(picked)
        order = [int(i) for i in rng.permutation(n)]
        arrival = [0.0] * n
        for rank, k in enumerate(order):
            arrival[k] = max(0, rank - INITIAL_QUESTIONS + 1) * FOLLOW_UP_DELAY_S
        for k, (_, dep) in enumerate(picked):
            if dep is not None and arrival[dep] > arrival[k]:
                arrival[dep], arrival[k] = arrival[k], arrival[dep]
        listing = sorted(range(n), key=lambda k: (arrival[k], k))
        sid = f"{self.split}-{state.index:03d}"
        qids = {k: f"{sid}-q{pos + 1}" for pos, k in enumerate(listing)}
        questions = []
        for k in listing:
            d, dep = picked[k]
            meta: dict[str, object] = {
                "template": d.template.id, "kind": d.template.kind, "level": d.template.level,
                "targets": list(d.targets), "rooms": list(d.rooms), "object_ids": list(d.object_ids)}
            if dep is not None:
                meta["depends_on"] = qids[dep]
                meta["dependency"] = dependency_reason(picked[dep][0])
            choices = _choices(d, letters[k], rng)
            questions.append(Question(
                id=qids[k], text=d.template.render(rng, choices=choices, **d.slots), choices=choices,
                answer=letters[k], urgency=d.template.urgency(rng), arrival_s=arrival[k],
                category=d.template.category, meta=meta))
        from coneqsa.sim.navgrid import NavGrid

        grid = NavGrid.from_scene(state.spec)
        budget = max(1, int(3 * math.sqrt(grid.navigable_area_m2)))
        pose = _init_pose(state.spec, grid, rng)
        return Scenario(id=sid, scene=state.spec, max_steps=budget, init_pose=pose,
                        questions=tuple(questions))


def _init_pose(spec: SceneSpec, grid: NavGrid, rng: np.random.Generator) -> InitPose:
    """A random free cell of the main navigable region, in a hallway or living room when there is one."""
    rows, cols = np.nonzero(grid.labels == 0)
    xs = grid.origin[0] + (cols + 0.5) * grid.resolution
    ys = grid.origin[1] + (rows + 0.5) * grid.resolution
    preferred = np.zeros(len(xs), dtype=bool)
    for room in spec.rooms:
        if room.type in _INIT_ROOM_TYPES:
            x0, y0, x1, y1 = room.rect
            preferred |= (xs > x0) & (xs < x1) & (ys > y0) & (ys < y1)
    idx = np.nonzero(preferred)[0] if preferred.any() else np.arange(len(xs))
    i = int(idx[int(rng.integers(len(idx)))])
    x, y = round(float(xs[i]), 3), round(float(ys[i]), 3)
    yaw = round(float(rng.uniform(-math.pi, math.pi)), 3)
    return InitPose(x=x, y=y, yaw=yaw)
