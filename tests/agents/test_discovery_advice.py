"""The discovery agent's ``[Safe experiment]`` section: the explorer's next safe test from the
planner's state (``escagent.planning.advice``), seen through the real loop with the ``scripted``
backend. A scripted planner that only follows the section stands for "the advice is enough to act
on"; it says nothing about what an LLM does with it."""

from __future__ import annotations

from typing import Any

import pytest
from escagent.env import make
from escagent.levels import Level, parse_level

from escagent.agents import make_agent
from escagent.agents.explorer import ExplorerAgent
from escagent.backends import ScriptedBackend
from escagent.backends.base import ChatMessage
from escagent.planning.advice import advised_option
from escagent.planning.oracle import solve
from escagent.planning.simulator import from_env
from escagent.types import EpisodeRecord

from .test_explorer_seek import CRATE_GAP, DISTRACTOR, KEY_POCKET, TWO_BUTTONS

#: CRATE_GAP with the agent standing above the crate, facing it: the explorer's first test (the
#: nearest: walking into the crate) pushes it into the only gap to the goal, and both of its
#: strategies lose the level that way.
ABOVE_GAP = parse_level(
    "name: above_gap\nstart: 3, 1\ndirection: down\nmax_steps: 300\ngrid:\n"
    + "\n".join(["wwwwwwww", "w......w", "w..c...w", "wwwfwwww", "wwg..www", "wwwwwwww"])
    + "\n"
)

#: The crate stands on the grid's top edge right above the agent, which faces it: walking into it
#: moves nothing and verifies nothing; it moves only when walked into from the side (and must be
#: pushed along the edge onto the button that opens the blue door before the goal).
EDGE_CRATE = parse_level(
    "name: edge_crate\nstart: 1, 1\ndirection: up\nmax_steps: 200\ngrid:\n"
    + "\n".join([".c...p.", ".......", ".......", "wwwdwww", "...g..."])
    + "\n"
)

SECTION = "[Safe experiment]\n"


def section(prompt: str) -> str:
    """The turn's advice section (up to the next section)."""
    return prompt.split(SECTION, 1)[1].split("\n[", 1)[0]


def follow(messages: list[ChatMessage], schema: dict[str, Any] | None) -> dict[str, Any]:
    """A planner that picks the option the advice names (option 1 when it names none)."""
    return {"reasoning": "as advised", "choice": advised_option(messages[-1].content) or 1}


def discovery(backend: ScriptedBackend, llm_calls: int, **options: Any) -> Any:
    settings: dict[str, Any] = {"actions": "choices", "chunk": 1, **options}
    return make_agent(
        "discovery",
        backend=backend,
        memory_db=":memory:",
        retries=0,
        llm_calls=llm_calls,
        **settings,
    )


def _solvable(env: Any) -> bool:
    world, state = from_env(env)
    return solve(world, state, max_configs=20000).solved


def test_the_explorers_own_first_test_fails_above_the_gap() -> None:
    """The layout the advice exists for: the naive test loses the level."""
    env = make(ABOVE_GAP)
    env.reset(seed=0)
    assert _solvable(env)
    for strategy in ("survey", "seek"):
        record = ExplorerAgent(strategy=strategy).run(ABOVE_GAP, seed=0)
        assert record.tests[0] == "walk orange floor"
        assert not record.completed


def test_the_section_names_a_safe_test_and_the_unsafe_naive_one() -> None:
    backend = ScriptedBackend([{"reasoning": "", "choice": 1}])
    discovery(backend, llm_calls=1).run(ABOVE_GAP, seed=0)
    prompt = backend.calls[0].messages[-1].content
    text = section(prompt)
    assert text.startswith(
        "Next safe test (the explorer's choice from here): walk into the grey cell at (3,0), "
        "moving up."
    )
    assert "the rule vocabulary allows 4 outcomes (passable(grey); blocks(grey)" in text
    assert (
        "- walk into the orange cell at (3,2), moving down (tests walk orange floor): if "
        "pushable(orange) and push(orange onto brown) held, no plan to the goal would be left"
    ) in text
    # the menu lists the naive test first; the advice names the grey one
    assert "\n1) walk into the orange cell at (3,2) (untested" in prompt
    assert advised_option(prompt) == 2
    assert "\n2) walk into the grey cell at (3,0) (untested" in prompt
    assert "Experiment safely:" in backend.calls[0].messages[0].content


@pytest.mark.parametrize("level", [CRATE_GAP, KEY_POCKET, DISTRACTOR, TWO_BUTTONS])
def test_where_the_first_test_is_safe_the_section_names_the_explorers(level: Level) -> None:
    backend = ScriptedBackend([{"reasoning": "", "choice": 1}])
    discovery(backend, llm_calls=1).run(level, seed=0)
    first = ExplorerAgent().run(level, seed=0).tests[0]
    text = section(backend.calls[0].messages[-1].content)
    assert text.startswith("Next safe test")
    assert f"No verified rule says what walking into {first.split()[1]} does" in text


@pytest.mark.parametrize(
    "level", [ABOVE_GAP, CRATE_GAP, KEY_POCKET, DISTRACTOR, TWO_BUTTONS, EDGE_CRATE]
)
def test_following_the_advice_solves_and_never_spoils_the_level(level: Level) -> None:
    """Every turn of a planner that follows the section keeps the level solvable (oracle-checked
    turn by turn), unless the section said no safe test was left; and it reaches the goal."""
    backend = ScriptedBackend(follow)
    record: EpisodeRecord = discovery(backend, llm_calls=80).run(level, seed=0)
    assert record.completed, record.stop_reason
    env = make(level)
    env.reset(seed=0)
    for call, turn in zip(backend.calls, record.turns, strict=True):
        before = _solvable(env)
        for a in turn.actions:
            env.step(a)
        if before and not record.completed and not _solvable(env):
            assert "No safe test is left" in section(call.messages[-1].content)
    assert record.extra["advised_tests"]
    assert record.memory_result.world_model_precision == 1.0


def test_above_the_gap_the_naive_test_is_never_advised_while_the_crate_is_there() -> None:
    backend = ScriptedBackend(follow)
    record = discovery(backend, llm_calls=80).run(ABOVE_GAP, seed=0)
    assert record.completed
    advised = [section(call.messages[-1].content).split("\n")[0] for call in backend.calls]
    assert not any("walk into the orange cell at (3,2), moving down" in a for a in advised)
    assert any("walk into the orange cell at (3,2), moving right" in a for a in advised)


def test_advice_off_gives_the_plain_prompt() -> None:
    backend = ScriptedBackend([{"reasoning": "", "choice": 1}])
    record = discovery(backend, llm_calls=1, advice=False).run(ABOVE_GAP, seed=0)
    assert SECTION not in backend.calls[0].messages[-1].content
    assert "Experiment safely:" not in backend.calls[0].messages[0].content
    assert "advised_tests" not in record.extra


def test_the_advice_works_under_every_action_interface() -> None:
    """Without a menu the section still names the test and its first interaction."""
    for actions in ("lrf", "udlr", "skills"):
        backend = ScriptedBackend([{"reasoning": "", "hypotheses": [], "actions": []}])
        discovery(backend, llm_calls=1, actions=actions).run(ABOVE_GAP, seed=0)
        text = section(backend.calls[0].messages[-1].content)
        assert "walk into the grey cell at (3,0), moving up" in text, actions
        assert "Menu option" not in text


def test_a_test_tried_that_showed_nothing_is_advised_elsewhere() -> None:
    """As the explorer does: the walk up into the crate on the edge moves nothing, so the next
    turn advises the same test from the side instead of the same walk again."""
    backend = ScriptedBackend(follow)
    record = discovery(backend, llm_calls=40).run(EDGE_CRATE, seed=0)
    assert record.completed
    advised = [section(call.messages[-1].content).split("\n")[0] for call in backend.calls]
    up = "walk into the orange cell at (1,0), moving up"
    assert up in advised[0] and up not in advised[1]
    assert any("walk into the orange cell at (1,0), moving right" in a for a in advised)
