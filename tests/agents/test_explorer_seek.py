"""The goal-directed explorer (``strategy="seek"``): hand-made layouts where the fixed test order
makes an irreversible move and then has nothing left to try, and a property on random small
solvable levels: it never spoils a level while a safe test was left."""

from __future__ import annotations

import random

import pytest
from escagent.env import make
from escagent.levels import Level, parse_level

from escagent.agents.explorer import ExplorerAgent
from escagent.planning.oracle import solve
from escagent.planning.simulator import from_env
from escagent.types import EpisodeRecord


def layout(name: str, rows: list[str], max_steps: int = 300) -> Level:
    text = f"name: {name}\nstart: 1, 1\ndirection: right\nmax_steps: {max_steps}\ngrid:\n"
    return parse_level(text + "\n".join(rows) + "\n")


#: The crate sits above the one brown gap to the goal: pushed into the gap it is lost there.
CRATE_GAP = layout(
    "crate_gap",
    ["wwwwwwww", "w......w", "w..c...w", "wwwfwwww", "wwg..www", "wwwwwwww"],
)
#: The key lies in a pocket; a crate stands before its mouth (pushed in, it absorbs the key in a
#: dead end). The goal is behind the cyan door.
KEY_POCKET = layout(
    "key_pocket",
    ["wwwwwwwww", "w.......w", "w.c.....w", "ww.wwwwtw", "wwkwwwwgw", "wwwwwwwww"],
)
#: One crate is needed on the button; a distractor crate stands apart.
DISTRACTOR = layout(
    "distractor",
    [
        "wwwwwwwwww",
        "w........w",
        "w.c....p.w",
        "w........w",
        "w.....c..w",
        "wwwwwwdwww",
        "wwwwwwgwww",
        "wwwwwwwwww",
    ],
)
#: Two buttons, two crates, the door opens once both are covered.
TWO_BUTTONS = layout(
    "two_buttons",
    [
        "wwwwwwwww",
        "w.......w",
        "w.c...p.w",
        "w.c...p.w",
        "w.......w",
        "wwwwwdwww",
        "wwwwwgwww",
        "wwwwwwwww",
    ],
)


def _replay_completes(record: EpisodeRecord, level: Level) -> bool:
    env = make(level)
    env.reset(seed=record.seed)
    for a in record.actions:
        _, _, terminated, _, _ = env.step(a)
        if terminated:
            return True
    return False


@pytest.mark.parametrize(
    ("level", "first"),
    [
        (CRATE_GAP, "walk orange floor"),
        (KEY_POCKET, "walk cyan floor"),
        (DISTRACTOR, "walk orange floor"),
    ],
)
def test_seek_solves_layouts_the_fixed_order_spoils(level: Level, first: str) -> None:
    assert solve(*from_env(_reset(level))).solved  # solvable: the oracle says so
    record = ExplorerAgent(strategy="seek").run(level, seed=0)
    assert record.completed, (record.error, record.plan)
    assert _replay_completes(record, level)
    assert record.tests[0] == first
    assert record.memory_result.world_model_precision == 1.0
    assert record.extra["strategy"] == "seek"


@pytest.mark.parametrize("level", [DISTRACTOR, TWO_BUTTONS, "generated:test-crate_button/003"])
def test_the_fixed_order_keeps_the_crates_it_needs(level: Level | str) -> None:
    """The crate guard (``planning/spoil.py``): the survey's tests never leave fewer crates that
    can reach a button than it needs (it used to spoil the distractor and two-buttons rooms, and
    push the generated level's only crate against the wall by walking into it)."""
    record = ExplorerAgent().run(level, seed=0)
    assert record.completed, (record.error, record.plan)
    assert record.memory_result.world_model_precision == 1.0
    assert "walk orange floor" in record.tests and "push orange pink floor" in record.tests


def test_a_walk_that_moved_nothing_is_tried_again_elsewhere() -> None:
    """The level's nearest crate stands at the grid's edge: walking into it moves nothing and
    verifies nothing, so the walk is asked again at another crate (it used to end the tests)."""
    record = ExplorerAgent().run("generated:test-false_wall+crate_button/000", seed=0)
    assert record.completed, (record.error, record.plan)
    assert record.tests[3:5] == ["walk orange floor", "walk orange floor"]


def test_pushes_while_carrying_are_asked_when_the_key_cannot_be_put_down() -> None:
    """On the way to a test the agent picks up the level's second key and carries it from
    then on: the empty-handed pushes are out of reach, so the same pushes carrying the key are
    asked instead (last of all); they used to be asked only into crates, and the tests ended."""
    record = ExplorerAgent().run("generated:test-crate_button+key_keydoor/008", seed=0)
    assert record.completed, (record.error, record.plan)
    assert "push orange pink yellow" in record.tests
    assert "push orange pink floor" not in record.tests


def test_the_fixed_order_loses_the_crate_in_the_gap() -> None:
    """The case the seeker exists for: the survey pushes the crate into the brown gap."""
    record = ExplorerAgent().run(CRATE_GAP, seed=0)
    assert not record.completed
    assert "push orange brown floor" in record.tests


def test_seek_plans_to_the_goal_under_a_hypothesis_and_skips_what_no_plan_needs() -> None:
    record = ExplorerAgent(strategy="seek").run("lvl_3", seed=0)
    assert record.completed
    assert record.plan.startswith("goal under tests")  # tried at once; events verified it
    assert len(record.tests) < len(ExplorerAgent().run("lvl_3", seed=0).tests)


def test_seek_solves_lvl_12_from_an_empty_memory() -> None:
    record = ExplorerAgent(strategy="seek").run("lvl_12", seed=0)
    assert record.completed, record.error
    assert record.memory_result.world_model_precision == 1.0


def test_seek_two_buttons_two_crates() -> None:
    """The crate guard applies to the seeker's own tests and plans (it used to walk a crate
    against the wall by testing whether it moves)."""
    record = ExplorerAgent(strategy="seek").run(TWO_BUTTONS, seed=0)
    assert record.completed, (record.error, record.plan)
    assert _replay_completes(record, TWO_BUTTONS)


def test_unknown_strategy_is_refused_with_the_choices() -> None:
    with pytest.raises(ValueError, match="survey, seek"):
        ExplorerAgent(strategy="bold")


def _reset(level: Level) -> object:
    env = make(level)
    env.reset(seed=0)
    return env


def _small_level(rng: random.Random, i: int) -> Level:
    """A walled 8x7 room: a crate, a button and a door before the goal, or a key and a key
    door, plus a spare crate now and then."""
    w, h = 8, 7
    rows = [["w"] * w for _ in range(h)]
    inner = [(x, y) for y in range(1, h - 2) for x in range(1, w - 1)]
    for x, y in inner:
        rows[y][x] = "."
    gx = rng.randrange(1, w - 1)
    rows[h - 2][gx] = "g"
    rows[h - 3][gx] = rng.choice("dt")
    free = [c for c in inner if c != (1, 1) and c[1] != h - 3]
    rng.shuffle(free)
    needs = ["c", "p"] if rows[h - 3][gx] == "d" else ["k"]
    if rng.random() < 0.5:
        needs.append("c")
    for letter, (x, y) in zip(needs, free, strict=False):
        rows[y][x] = letter
    return layout(f"small_{i}", ["".join(r) for r in rows], max_steps=200)


def _solvable(env: object) -> bool:
    world, state = from_env(env)  # type: ignore[arg-type]
    return solve(world, state, max_configs=20000).solved


@pytest.fixture(scope="module")
def small_runs() -> list[tuple[Level, EpisodeRecord]]:
    """20 random small rooms the oracle solves, each played once from an empty memory."""
    rng = random.Random(7)
    levels = [lv for lv in (_small_level(rng, i) for i in range(40)) if _solvable(_reset(lv))]
    assert len(levels) >= 20
    return [(lv, ExplorerAgent(strategy="seek").run(lv, seed=0)) for lv in levels[:20]]


def test_seek_solves_most_random_small_rooms(
    small_runs: list[tuple[Level, EpisodeRecord]],
) -> None:
    solved = [record for _, record in small_runs if record.completed]
    assert len(solved) >= 18  # measured: 19 of these 20 (the survey: 18)
    assert all(_replay_completes(record, level) for level, record in small_runs if record.completed)


def test_never_spoils_a_solvable_level_while_a_safe_test_is_left(
    small_runs: list[tuple[Level, EpisodeRecord]],
) -> None:
    """Replaying each episode turn by turn, a turn that turns a solvable state unsolvable is
    always one the seeker ran as its last resort."""
    for level, record in small_runs:
        env = make(level)
        env.reset(seed=0)
        for turn in record.turns:
            before = _solvable(env)
            for a in turn.actions:
                env.step(a)
            if before and not record.completed and not _solvable(env):
                assert "last resort" in turn.reasoning, (level.name, turn.reasoning)
