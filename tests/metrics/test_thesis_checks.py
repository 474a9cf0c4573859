"""The thesis' Interaction and Completeness rules on small crafted action lists."""

from __future__ import annotations

import pytest
from escagent.levels import load_level

from escagent.metrics.thesis import CHECKS, ThesisState, replay_states, thesis_score

LEFT, RIGHT, FWD = 0, 1, 2
#: Two turns that leave the agent where it was: a first action that is never compared.
NOOP = [LEFT, RIGHT]


def test_falsewall_fires_only_in_the_ring_corners() -> None:
    # Straight through the right-hand wall at y = 8 reaches the goal but is no FalseWall: the
    # thesis' region test needs x <= 3 or x >= 18 AND y <= 5 or y >= 16 in both states.
    straight = thesis_score("lvl_1", [FWD] * 14)
    assert straight.completed and not straight.fired["FalseWall"] and not straight.interaction
    # Up to (5, 5), left to (3, 5) then (2, 5): the last two positions are both in the corner.
    corner = [LEFT, FWD, FWD, FWD, LEFT, FWD, FWD]
    assert not thesis_score("lvl_1", corner[:-1]).fired["FalseWall"]
    score = thesis_score("lvl_1", [*corner, FWD])
    assert score.fired["FalseWall"] and score.interaction
    assert score.interactions == ("FalseWall",)


def test_key_obtained_then_keydoor_opened_then_goal_on_lvl_5() -> None:
    # lvl_5: key at (13, 8), key door at (18, 8), goal at (19, 8); the agent starts at (5, 8).
    assert thesis_score("lvl_5", [FWD] * 7).interactions == ()
    picked = thesis_score("lvl_5", [FWD] * 8)
    assert picked.interactions == ("Key_obtained",) and not picked.completed
    opened = thesis_score("lvl_5", [FWD] * 13)
    assert opened.interactions == ("Key_obtained", "KeyDoor_opened")
    assert thesis_score("lvl_5", [FWD] * 14).completed


def test_completeness_needs_the_goal_step_to_be_a_later_state(tiny) -> None:
    level = tiny("..g..")  # agent at (1, 1), goal at (2, 1)
    assert not thesis_score(level, [FWD]).completed  # one state: nothing is compared
    assert not thesis_score(level, [FWD, FWD]).completed  # on the goal first, then beyond it
    assert not thesis_score(level, [FWD, LEFT]).completed  # the goal hidden in both states
    assert thesis_score(level, [*NOOP, FWD]).completed
    assert thesis_score(level, [*NOOP, FWD, FWD, FWD]).completed  # executed to the end


def test_empty_and_single_action_runs_score_nothing() -> None:
    for actions in ([], [FWD]):
        score = thesis_score("lvl_1", actions)
        assert not score.completed and not score.interaction
        assert score.steps == len(actions)


def test_button_pressed_never_fires_though_the_doors_open(tiny) -> None:
    # Crate (2, 1) pushed onto the button (3, 1) opens the door (5, 1).
    level = tiny("..cp.d", discoveries="crate_button")
    initial, states = replay_states(level, [*NOOP, FWD])
    assert initial.cells("blue") == [(5, 1)] and states[-1].cells("blue") == []
    check = CHECKS["Button_pressed"]
    assert check.test(states[-2], states[-1])  # the comparison itself sees blue vanish ...
    score = thesis_score(level, [*NOOP, FWD])
    assert "Button_pressed" in score.counted
    assert not score.fired["Button_pressed"]  # ... but AND over an initial False stays False
    assert not score.interaction


def test_keycrate_made_and_key_obtained_when_a_crate_absorbs_the_key(tiny) -> None:
    level = tiny("..ck..", discoveries="keycrate_creation")
    score = thesis_score(level, [*NOOP, FWD])
    assert score.fired["KeyCrate_made"] and score.fired["Key_obtained"]
    assert score.interactions == ("Key_obtained", "KeyCrate_made")
    assert not thesis_score(level, [FWD]).interaction  # made by the first, uncompared action


def test_keycrate_used_when_a_key_crate_opens_a_key_door(tiny) -> None:
    # Absorb the key, push the key crate on, then into the key door: purple 1 -> 0.
    level = tiny("..ck.t.")
    actions = [*NOOP, FWD, FWD, FWD, FWD]
    score = thesis_score(level, actions)
    assert score.fired["KeyCrate_used"] and score.fired["KeyDoor_opened"]
    assert score.interaction
    assert not thesis_score(level, actions[:-1]).fired["KeyCrate_used"]


def test_keycrate_used_when_a_key_crate_is_duplicated(tiny) -> None:
    # A key crate pushed into an orange crate: purple 1 -> 2. No yellow in the level, so neither
    # KeyCrate check counts (both require orange and yellow).
    level = tiny("..Kc..")
    score = thesis_score(level, [*NOOP, FWD])
    assert score.fired["KeyCrate_used"]
    assert "KeyCrate_used" not in score.counted and not score.interaction


def test_checks_count_only_when_their_colours_are_in_the_initial_matrix(tiny) -> None:
    # No brown: the tiny grid lies in the thesis' corner region, so FalseWall fires everywhere,
    # and no yellow: a key crate opening a key door fires KeyDoor_opened and KeyCrate_used.
    level = tiny("..Kt..")
    score = thesis_score(level, [*NOOP, FWD])
    assert score.fired["FalseWall"] and score.fired["KeyDoor_opened"]
    assert score.fired["KeyCrate_used"]
    assert score.counted == () and not score.interaction


def test_checks_on_hand_written_states() -> None:
    before = ThesisState.from_matrix([["agent", "yellow", "cyan"], ["", "", "green"]])
    after = ThesisState.from_matrix([["", "agent", "cyan"], ["", "", "green"]])
    assert CHECKS["Key_obtained"].test(before, after)
    assert not CHECKS["KeyDoor_opened"].test(before, after)
    assert not CHECKS["KeyDoor_opened"].test(after, after)
    made = ThesisState.from_matrix([["agent", "purple", ""]])
    plain = ThesisState.from_matrix([["agent", "orange", ""]])
    two = ThesisState.from_matrix([["agent", "purple", "purple"]])
    assert CHECKS["KeyCrate_made"].test(plain, made) and not CHECKS["KeyCrate_made"].test(made, two)
    assert CHECKS["KeyCrate_used"].test(made, two) and CHECKS["KeyCrate_used"].test(made, plain)
    assert not CHECKS["KeyCrate_used"].test(plain, made)
    with pytest.raises(ValueError, match="exactly one 'agent'"):
        ThesisState.from_matrix([["", ""]])


def test_bad_action_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="invalid action"):
        thesis_score(load_level("lvl_1"), [FWD, 7])


def test_rand_levels_have_no_goal_unless_asked_for() -> None:
    from escagent.env import make

    env = make("lvl_1_rand")
    env.reset(seed=5)
    assert env.goal_pos is not None
    gx, gy = env.goal_pos
    turn, back = (RIGHT, LEFT) if gy > 8 else (LEFT, RIGHT)
    actions = [turn] + [FWD] * abs(gy - 8) + [back] + [FWD] * (gx - 5)
    assert thesis_score("lvl_1_rand", actions, random_goal=True, seed=5).completed
    assert not thesis_score("lvl_1_rand", actions).completed  # as recorded: no goal placed


def test_counts_by_orders_groups_like_the_thesis() -> None:
    from escagent.metrics.recorded import counts_by

    rows = [
        ("qwen", True, False),
        ("llama3", False, True),
        ("mine", True, True),
        ("qwen", False, False),
    ]
    table = counts_by(rows, order=("llama3", "qwen", "deepseek"))
    assert list(table) == ["llama3", "qwen", "mine"]
    assert table["qwen"].to_dict() == {"Interaction": 1, "Completeness": 0, "Total": 2}
