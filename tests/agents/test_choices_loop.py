"""The closed loop under the ``choices`` interface: the menu in the prompt, a reply schema that
admits exactly the menu's numbers, chunks re-validated after each choice, bad replies reported
back, and the random planner choosing uniformly among the listed options."""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path
from typing import Any

from escagent.agents import make_agent
from escagent.backends import ScriptedBackend
from escagent.backends.random_choice import RandomChoiceBackend


def choose(*numbers: int, reasoning: str = "") -> dict[str, Any]:
    return {"reasoning": reasoning, "hypotheses": [], "choices": list(numbers)}


def run(level: str, replies: Any, agent: str = "feedback", **options: Any):
    backend = ScriptedBackend(replies)
    options = {"retries": 0, "llm_calls": 6, **options}
    record = make_agent(agent, backend=backend, actions="choices", **options).run(level, seed=0)
    return record, backend


def menu_of(prompt: str) -> dict[int, str]:
    section = prompt.split("[Options]\n", 1)[1].split("\nChoose by number", 1)[0]
    return {int(m.group(1)): m.group(2) for m in re.finditer(r"^(\d+)\) (.*)$", section, re.M)}


def by_words(prompt: str, words: str) -> int:
    return next(n for n, text in menu_of(prompt).items() if words in text)


def test_the_prompt_lists_the_menu_and_the_schema_admits_its_numbers() -> None:
    record, backend = run("lvl_1", [choose(1)])
    assert record.completed and record.llm_calls == 1
    call = backend.calls[0]
    system, user = call.messages[0].content, call.messages[-1].content
    assert '"choices" (the numbers of up to 8 options' in system and '"actions"' not in system
    menu = menu_of(user)
    assert menu[1] == "walk to the green cell (the goal) at (19,8)"
    assert user.index("[Options]") < user.index("[Budget]")
    items = call.json_schema["properties"]["choices"]["items"]  # type: ignore[index]
    assert items["enum"] == list(range(1, len(menu) + 1))
    assert record.config["actions"] == "choices"
    assert record.turns[0].requested == ["1) walk to the green cell (the goal) at (19,8)"]


def test_one_choice_per_reply_uses_the_choice_field() -> None:
    record, backend = run("lvl_1", [{"reasoning": "", "choice": 1}], chunk=1)
    assert record.completed
    assert '"choice" (the number of one option' in backend.calls[0].messages[0].content
    assert "choice" in backend.calls[0].json_schema["required"]  # type: ignore[index]


def test_a_choice_off_the_menu_is_a_bad_reply_reported_back() -> None:
    record, backend = run("lvl_1", [choose(99), choose(1)])
    first = record.turns[0]
    assert first.actions == [] and first.call is not None and first.call.error_kind == "schema"
    assert "your reply could not be used (schema: choices.0" in first.invalid[0]
    assert "your reply could not be used" in backend.calls[1].messages[-1].content
    assert "Turn 1: you asked for no actions." in backend.calls[1].messages[-1].content
    assert record.completed and record.llm_calls == 2


def test_a_chunk_is_revalidated_after_each_choice(tmp_path: Path) -> None:
    # lvl_1 with no world model: the brown cells are untested. Choice A walks into brown (the
    # agent moves onto it and now believes brown passable), choice B (the same test) cannot be
    # planned any more: brown is no longer untested.
    def script(messages, schema):
        prompt = messages[-1].content
        if "untested" in prompt:
            test = by_words(prompt, "brown")
            return choose(test, test)
        return choose(1)

    record, _ = run("lvl_1", script)
    first = record.turns[0]
    assert first.requested[0] == first.requested[1] and "brown" in first.requested[0]
    assert first.actions and first.events[-1].kind == "moved"
    assert (
        "cannot be planned any more from where the previous choice left the agent"
        in (first.invalid[0])
    )
    assert record.completed


def test_a_chunk_runs_every_choice_in_order() -> None:
    def script(messages, schema):
        prompt = messages[-1].content
        down = by_words(prompt, "step one cell down")
        return choose(down, down)

    record, backend = run("lvl_1", script, llm_calls=2)
    turn = record.turns[0]
    assert turn.invalid == [] and turn.actions == [1, 2, 2]  # turn down once, two cells
    # the next prompt's history says what the numbers meant
    assert "you asked for [4) step one cell down, onto the floor at (5,9), 4) step one cell " in (
        backend.calls[1].messages[-1].content
    )


def test_discovery_verifies_what_a_test_option_showed(tmp_path: Path) -> None:
    def script(messages, schema):
        prompt = messages[-1].content
        menu = menu_of(prompt)
        tests = [n for n, text in menu.items() if "untested" in text]
        return choose(tests[0] if tests else 1)

    record, _ = run(
        "lvl_1", script, agent="discovery", memory_db=str(tmp_path / "m.db"), llm_calls=3
    )
    assert "passable(brown)" in record.discoveries
    assert record.completed


def test_names_ablation_names_the_objects_in_the_menu() -> None:
    _, backend = run("lvl_3", [choose(1)], report="names", llm_calls=1)
    menu = menu_of(backend.calls[0].messages[-1].content)
    assert any("orange crate" in text for text in menu.values())
    _, backend = run("lvl_3", [choose(1)], llm_calls=1)
    colours = menu_of(backend.calls[0].messages[-1].content)
    assert not any("crate" in text for text in colours.values())


def test_the_random_planner_chooses_uniformly_among_the_listed_options() -> None:
    agent = make_agent(
        "feedback", backend=RandomChoiceBackend(), actions="choices", chunk=1, llm_calls=30,
        env_steps=1000, retries=0,
    )  # fmt: skip
    counts: Counter[int] = Counter()
    sizes = set()
    for seed in range(4):
        record = agent.run("lvl_9", seed=seed)
        for turn in record.turns:
            assert turn.call is not None and turn.call.error is None and turn.invalid == []
            assert turn.actions  # every listed option runs
            size = len(menu_of(turn.call.messages[-1]["content"]))
            number = int(turn.requested[0].split(")")[0])
            assert 1 <= number <= size
            sizes.add(size)
            counts[number] += 1
    assert len(counts) >= 6  # every rank is drawn, not only the first options
    assert len(sizes) >= 2  # the menu changes with the state
