"""The ``oracle`` agent plays the oracle's plan in the real environment and records it."""

from __future__ import annotations

from escagent.levels import parse_level

from escagent.agents import AGENTS, make_agent


def test_oracle_is_registered_and_solves_lvl_1_in_14_steps() -> None:
    assert "oracle" in AGENTS
    record = make_agent("oracle").run("lvl_1")
    assert record.completed and record.steps == 14 and record.actions == [2] * 14
    assert record.agent == "oracle" and record.error is None
    assert record.oracle.optimal is True
    assert record.plan == "oracle plan of 14 steps (proven shortest)"
    assert record.turns[0].actions == record.actions


def test_oracle_says_when_its_plan_is_not_proven_shortest() -> None:
    record = make_agent("oracle", max_configs=50, beam=80).run("lvl_12")
    assert record.completed and record.steps == 47 and record.oracle.optimal is False
    bound = record.oracle.lower_bound
    assert 0 < bound <= 40
    assert (
        record.plan
        == f"oracle plan of 47 steps (not proven shortest: no plan has fewer than {bound} steps)"
    )


def test_oracle_on_a_random_goal_level_uses_the_seeded_goal() -> None:
    seen: list[int] = []
    a = make_agent("oracle").run("lvl_9_rand", seed=1, observer=lambda t: seen.append(t.index))
    b = make_agent("oracle").run("lvl_9_rand", seed=2)
    assert a.completed and b.completed and seen == [0]
    assert (a.steps, b.steps) == (17, 21)  # goals drawn at rows 10 and 14 by these seeds


def test_oracle_reports_an_unsolvable_level() -> None:
    level = parse_level(
        "name: locked\nstart: 1, 1\ngrid:\nwwwwww\nw....w\nwwwwtw\nwwwwgw\nwwwwww\n"
    )
    record = make_agent("oracle").run(level)
    assert not record.completed and record.steps == 0
    assert record.error is not None and "no plan" in record.error
