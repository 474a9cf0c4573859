"""The event reporter, one crafted level per event kind, in both modes; run compression; the flat
event splitter; and step dicts from run records."""

from __future__ import annotations

import random

import pytest
from escagent.env import make
from escagent.levels import builtin_names

from escagent.reporting import classify, report_steps, split_steps

from .helpers import play, tiny_env

NOT_YET = "The goal is not reached yet."


def _report(rows, start, direction, actions, mode="colours", **kw):
    env = tiny_env(rows, start, direction)
    steps = play(env, actions)
    assert split_steps([e for step in steps for e in step]) == steps
    return report_steps(steps, env, mode, **kw).split("\n")


def test_turns_are_compressed_with_the_final_facing() -> None:
    lines = _report(["...", "...", "..g"], (1, 1), "right", "LL")
    assert lines[0] == "Turned left twice, now facing left."
    lines = _report(["...", "...", "..g"], (1, 1), "right", "LLRRRL")
    assert lines[0] == "Turned left twice, then right 3 times, then left, now facing right."


def test_moves_are_compressed_and_name_what_was_crossed() -> None:
    lines = _report(["..f...", "......", ".....g"], (0, 0), "right", "FFFF")
    assert lines[0] == (
        "Moved right 4 cells, from (0,0) to (4,0), crossing the brown cell at (2,0)."
    )
    lines = _report(["..ff..", "......", ".....g"], (0, 0), "right", "FFF", "names")
    assert lines[0] == (
        "Moved right 3 cells, from (0,0) to (3,0), crossing the brown false wall at (2,0). "
        "You now stand on the brown false wall at (3,0)."
    )
    assert lines[1] == (
        "Now you are at (3,0), facing right, carrying nothing, standing on a brown false wall."
    )


def test_long_crossings_are_ranges() -> None:
    lines = _report([".ffff.", "......", ".....g"], (0, 0), "right", "FFFFF")
    assert lines[0] == (
        "Moved right 5 cells, from (0,0) to (5,0), crossing the brown cells from (1,0) to (4,0)."
    )


def test_per_step_and_numbered_reports() -> None:
    lines = _report(["....", "....", "...g"], (0, 0), "right", "FFR", compress=False, numbered=True)
    assert lines[:3] == [
        "Step 1: Moved right one cell, from (0,0) to (1,0).",
        "Step 2: Moved right one cell, from (1,0) to (2,0).",
        "Step 3: Turned right, now facing down.",
    ]
    lines = _report(["....", "....", "...g"], (0, 0), "right", "FFR", numbered=True)
    assert lines[:2] == [
        "Steps 1-2: Moved right 2 cells, from (0,0) to (2,0).",
        "Step 3: Turned right, now facing down.",
    ]


@pytest.mark.parametrize(
    ("direction", "start", "sentence"),
    [
        ("up", (1, 0), "Could not move up from (1,0): that is the edge of the grid."),
        ("left", (0, 1), "Could not move left from (0,1): that is the edge of the grid."),
        ("down", (1, 2), "Could not move down from (1,2): that is the edge of the grid."),
        ("right", (2, 0), "Could not move right from (2,0): that is the edge of the grid."),
    ],
)
def test_edge_of_the_grid_blocks(direction: str, start: tuple[int, int], sentence: str) -> None:
    lines = _report(["...", "...", "g.."], start, direction, "F")
    assert lines[0] == sentence


def test_repeated_blocks_are_compressed() -> None:
    lines = _report([".w.", "...", "..g"], (0, 0), "right", "FFF")
    assert (
        lines[0] == "Tried 3 times to move right from (0,0): the grey cell at (1,0) is in the way."
    )
    lines = _report([".w.", "...", "..g"], (0, 0), "right", "FFF", "names")
    assert (
        lines[0] == "Tried 3 times to move right from (0,0): the grey wall at (1,0) is in the way."
    )
    lines = _report(["...", "...", "..g"], (0, 0), "up", "FF")
    assert lines[0] == "Tried twice to move up from (0,0): that is the edge of the grid."


def test_crate_that_does_not_move_says_what_is_behind_it() -> None:
    lines = _report([".cw", "...", "..g"], (0, 0), "right", "F")
    assert lines[0] == (
        "Could not move right from (0,0): the orange cell at (1,0) did not move; behind it is "
        "the grey cell at (2,0)."
    )
    lines = _report(["..c", "...", "..g"], (1, 0), "right", "F", "names")
    assert lines[0] == (
        "Could not move right from (1,0): the orange crate at (2,0) did not move; behind it is "
        "the edge of the grid."
    )


def test_push_onto_and_off_a_button_opens_and_closes_the_door() -> None:
    rows = ["...d", ".cp.", "...g"]
    lines = _report(rows, (0, 1), "right", "F")
    assert lines[0] == (
        "Pushed the orange cell right one cell, from (1,1) to (2,1); you moved from (0,1) to "
        "(1,1). It now lies on the pink cell at (2,1). The blue cell at (3,0) turned hollow."
    )
    lines = _report(rows, (0, 1), "right", "FF")
    assert lines[0] == (
        "Pushed the orange cell right 2 cells, from (1,1) to (3,1); you moved from (0,1) to "
        "(2,1). On the way it passed over the pink cell at (2,1). You now stand on the pink cell "
        "at (2,1). The blue cell at (3,0) turned hollow. The hollow blue cell at (3,0) turned "
        "solid blue again."
    )
    lines = _report(rows, (0, 1), "right", "FF", "names", compress=False)
    assert lines[0] == (
        "Pushed the orange crate right one cell, from (1,1) to (2,1); you moved from (0,1) to "
        "(1,1). It now lies on the pink button at (2,1). The blue door at (3,0) opened."
    )
    assert lines[1] == (
        "Pushed the orange crate right one cell, from (2,1) to (3,1); you moved from (1,1) to "
        "(2,1). It uncovered the pink button at (2,1). You now stand on the pink button at "
        "(2,1). The blue door at (3,0) closed."
    )


def test_key_pick_up_and_key_door_by_the_agent() -> None:
    rows = [".k.t.", ".....", "....g"]
    lines = _report(rows, (0, 0), "right", "FFFF")
    assert lines[0] == (
        "Moved right 4 cells, from (0,0) to (4,0). At (1,0) the yellow cell vanished as you "
        "walked into it; you are now drawn purple and carry a yellow object. At (3,0) the cyan "
        "cell vanished as you walked into it; the yellow object you carried is gone and you are "
        "drawn red again."
    )
    lines = _report(rows, (0, 0), "right", "FF", "names")
    assert lines[0] == (
        "Moved right 2 cells, from (0,0) to (2,0). At (1,0) you picked up the yellow key; you "
        "are now drawn purple."
    )
    assert lines[1] == "Now you are at (2,0), facing right, carrying a yellow key."
    lines = _report(rows, (0, 0), "right", "FFFF", "names")
    assert (
        "At (3,0) your key opened the cyan key door: the door vanished, your key is used up"
        in (lines[0])
    )


def test_cyan_without_key_and_second_key_block() -> None:
    lines = _report([".t.", "...", "..g"], (0, 0), "right", "F")
    assert lines[0] == "Could not move right from (0,0): the cyan cell at (1,0) is in the way."
    lines = _report([".kk", "...", "..g"], (0, 0), "right", "FF")
    assert lines[1] == "Could not move right from (1,0): the yellow cell at (2,0) is in the way."


def test_key_crate_made_by_absorbing_a_key() -> None:
    lines = _report([".ck", "...", "..g"], (0, 0), "right", "F")
    assert lines[0] == (
        "You pushed the orange cell at (1,0) into the yellow cell at (2,0): the yellow cell "
        "vanished and the orange cell turned purple. Nothing moved."
    )
    lines = _report([".ck", "...", "..g"], (0, 0), "right", "F", "names")
    assert lines[0] == (
        "You pushed the orange crate at (1,0) into the yellow key at (2,0): the crate absorbed "
        "the key and is now a purple key crate. Nothing moved."
    )


def test_key_crate_made_with_the_carried_key_then_duplicated() -> None:
    lines = _report([".kccK", ".....", "....g"], (0, 0), "right", "FFFF")
    assert lines[1] == (
        "You pushed the orange cell at (2,0): it did not move but turned purple, and the yellow "
        "object you carried is gone (you are drawn red again)."
    )
    assert lines[2] == (
        "You pushed the purple cell at (2,0) into the orange cell at (3,0): the orange cell "
        "turned purple. Nothing moved."
    )
    assert lines[3] == (
        "Could not move right from (1,0): the purple cell at (2,0) did not move; behind it is "
        "the purple cell at (3,0)."
    )
    names = _report([".kccK", ".....", "....g"], (0, 0), "right", "FFFF", "names")
    assert names[2] == (
        "You pushed the purple key crate at (2,0) into the orange crate at (3,0): it became a "
        "purple key crate too. Nothing moved."
    )


def test_carried_key_used_up_on_a_key_crate() -> None:
    lines = _report([".kKK.", ".....", "....g"], (0, 0), "right", "FF")
    assert lines[1] == (
        "You pushed the purple cell at (2,0): it did not move and stayed purple, and the yellow "
        "object you carried is gone (you are drawn red again)."
    )


def test_key_crate_opens_a_key_door() -> None:
    lines = _report([".Kt.", "....", "...g"], (0, 0), "right", "F")
    assert lines[0] == (
        "You pushed the purple cell at (1,0) into the cyan cell at (2,0): the cyan cell vanished "
        "and the purple cell turned orange. Nothing moved."
    )
    lines = _report([".Kt.", "....", "...g"], (0, 0), "right", "F", "names")
    assert lines[0] == (
        "You pushed the purple key crate at (1,0) into the cyan key door at (2,0): the door "
        "vanished and the crate is an orange crate again. Nothing moved."
    )


def test_goal_reached_in_both_modes() -> None:
    lines = _report(["..g", "...", "..."], (0, 0), "right", "FF")
    assert lines == [
        "Moved right 2 cells, from (0,0) to (2,0). You reached the goal, the green cell at (2,0).",
        "Now you are at (2,0), facing right, carrying nothing.",
        "The goal is reached.",
    ]
    lines = _report(["..g", "...", "..."], (0, 0), "right", "FF", "names")
    assert lines[0].endswith("You reached the green goal at (2,0).")


def test_without_after_state_and_empty_chunk() -> None:
    env = tiny_env(["...", "...", "..g"], (0, 0))
    steps = play(env, "F")
    assert report_steps(steps) == f"Moved right one cell, from (0,0) to (1,0).\n{NOT_YET}"
    assert report_steps([]) == f"No action was executed.\n{NOT_YET}"


def test_colour_mode_never_names_objects() -> None:
    words = ("crate", "button", "key", "door", "false wall", "wall")
    for rows, actions in (
        ([".kccK", ".....", "....g"], "FFFF"),
        ([".Kt.", "....", "...g"], "F"),
        (["...d", ".cp.", "...g"], "FF"),
        ([".k.t.", ".....", "....g"], "FFFF"),
    ):
        text = "\n".join(_report(rows, (0, 0 if rows[0][0] == "." else 1), "right", actions))
        assert not any(w in text for w in words), text


def test_step_dicts_give_the_same_report() -> None:
    env = tiny_env([".kccK", ".....", "....g"], (0, 0))
    steps = play(env, "FFFF")
    dicts = [[e.to_dict() for e in step] for step in steps]
    assert report_steps(dicts, env) == report_steps(steps, env)


def test_split_steps_recovers_the_steps_of_random_play() -> None:
    rng = random.Random(5)
    for name in builtin_names():
        env = make(name)
        env.reset(seed=0)
        steps = []
        for _ in range(150):
            _, _, done, _, info = env.step(rng.choice((0, 1, 2, 2, 2)))
            steps.append(info["events"])
            if done:
                break
        flat = [e for step in steps for e in step]
        assert split_steps(flat) == steps, name
        assert all(classify(i, s).kind != "none" for i, s in enumerate(steps))
