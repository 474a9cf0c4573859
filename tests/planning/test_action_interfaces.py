"""Action interfaces: validation messages, compilation, expectations, and the believed world."""

from __future__ import annotations

import pytest
from escagent.env import make
from escagent.levels import parse_level

from escagent.planning.actions import BelievedWorld, Skill, describe_item, get_interface
from escagent.planning.paths import plan_path, turns_to_face
from escagent.types import MOVE_EVENTS

OPEN = parse_level("name: open\nstart: 0, 0\ngrid:\n.....\n.....\n..g..\n.....\n")


def env_of(level):
    env = make(level)
    env.reset(seed=0)
    return env


def actions_of(name: str, items, level="lvl_1", believed=None):
    steps, invalid = get_interface(name).compile(items, env_of(level), believed)
    return [s.action for s in steps], invalid


def test_lrf_and_udlr_compile() -> None:
    assert actions_of("lrf", [0, 1, 2]) == ([0, 1, 2], [])
    # facing right: RIGHT is forward, DOWN a right turn, LEFT a half turn (right, right), UP left
    assert actions_of("udlr", [0, 1]) == ([2, 1, 2], [])
    assert actions_of("udlr", [2]) == ([1, 1, 2], [])
    assert actions_of("udlr", [3]) == ([0, 2], [])
    actions, invalid = actions_of("lrf", [2, 7, 2])
    assert (
        actions == [2] and "item 2 (7): expected 0 (left), 1 (right) or 2 (forward)" in invalid[0]
    )
    assert "the 1 item(s) after it were not run" in invalid[0]


def test_go_to_plans_over_the_believed_world_only() -> None:
    # lvl_1: the agent at (5,8) is inside a brown ring; brown is unknown, (2,8) is unreachable
    actions, invalid = actions_of("skills", [Skill(skill="go_to", x=2, y=8)])
    assert actions == [] and "cannot plan it" in invalid[0]
    # believing brown passable, the path crosses the ring at (3,8)
    brown = BelievedWorld(passable=frozenset({"brown"}))
    actions, invalid = actions_of("skills", [Skill(skill="go_to", x=2, y=8)], believed=brown)
    assert invalid == [] and actions == [1, 1, 2, 2, 2]


def test_go_to_refuses_an_unknown_target_and_probe_enters_it() -> None:
    _, invalid = actions_of("skills", [Skill(skill="go_to", x=3, y=8)])
    assert "(3,8) is brown, which the world model does not say is passable; use probe" in invalid[0]
    steps, invalid = get_interface("skills").compile(
        [Skill(skill="probe", x=3, y=8)], env_of("lvl_1")
    )
    assert invalid == [] and [s.action for s in steps] == [1, 1, 2, 2]
    assert all(s.expects == MOVE_EVENTS for s in steps)


def test_paths_never_cross_the_goal_unless_it_is_the_target() -> None:
    env = env_of("lvl_1")
    # (19,7) lies beyond the goal (19,8) through the gap (18,8): no path avoids the goal
    _, invalid = get_interface("skills").compile([Skill(skill="go_to", x=20, y=8)], env)
    assert "cannot plan it" in invalid[0]
    steps, invalid = get_interface("skills").compile([Skill(skill="go_to", x=19, y=8)], env)
    assert invalid == [] and len(steps) == 14 and "goal_reached" in steps[-1].expects


def test_push_expects_crate_moves_and_step_does_not() -> None:
    steps, _ = get_interface("skills").compile(
        [Skill(skill="push", direction="right", n=5)], env_of("lvl_3")
    )
    assert [s.action for s in steps] == [2] * 5 and all("crate_pushed" in s.expects for s in steps)
    steps, _ = get_interface("skills").compile(
        [Skill(skill="step", direction="up", n=2)], env_of("lvl_3")
    )
    assert [s.action for s in steps] == [0, 2, 2] and all(
        "crate_pushed" not in s.expects for s in steps
    )


@pytest.mark.parametrize(
    ("skill", "message"),
    [
        (Skill(skill="go_to", x=1), "go_to needs x and y"),
        (Skill(skill="go_to", x=30, y=1), "(30,1) is outside the grid (x 0..4, y 0..3)"),
        (Skill(skill="step"), "step needs a direction"),
        (Skill(skill="probe", x=0, y=0), "the agent already stands there"),
    ],
)
def test_invalid_skills_say_why(skill: Skill, message: str) -> None:
    _, invalid = get_interface("skills").compile([skill], env_of(OPEN))
    assert message in invalid[0]


def test_a_chunk_of_skills_continues_from_the_planned_pose() -> None:
    items = [Skill(skill="step", direction="down", n=2), Skill(skill="go_to", x=2, y=2)]
    steps, invalid = get_interface("skills").compile(items, env_of(OPEN))
    env = env_of(OPEN)
    for step in steps:
        *_, terminated, _, _ = env.step(step.action)
    assert invalid == [] and terminated and env.agent_pos == (2, 2)


def test_unknown_interface_and_item_text() -> None:
    with pytest.raises(ValueError, match="choose one of lrf, udlr, skills"):
        get_interface("joystick")
    assert describe_item(Skill(skill="step", x=3, direction="up", n=2)) == "step(direction=up, n=2)"
    assert describe_item(2) == "2"


def test_plan_path_is_shortest_and_turns_are_minimal() -> None:
    result = plan_path((0, 0, 0), [(3, 0)], lambda x, y: True, 5, 5)
    assert result.actions == [2, 2, 2]
    result = plan_path((0, 0, 0), [(0, 3)], lambda x, y: True, 5, 5)
    assert result.actions == [1, 2, 2, 2]
    blocked = plan_path((0, 0, 0), [(4, 4)], lambda x, y: x < 2, 5, 5)
    assert not blocked.ok and "no known-passable path" in blocked.reason
    assert (
        turns_to_face(0, 2) == [1, 1] and turns_to_face(0, 3) == [0] and turns_to_face(1, 1) == []
    )
