"""The menu holds what the LLM-free explorer would do: on lvl_1/3/5/9, an agent that each turn asks
the explorer's planner for its next interaction and picks the menu option realising it (the goal,
the test or use of that colour, the one-cell push of that cell in that direction) solves the
level. So the bounded menu never hides the move a systematic agent needs. The mapping is the
package's (:func:`escagent.planning.menu_moves.option_for`, used by the expert of
``escagent train data``)."""

from __future__ import annotations

import pytest
from escagent.env import make

from escagent.agents.llm_common import believed_from_rules
from escagent.planning.choices import ChoicesInterface
from escagent.train.experts import ExplorerExpert


@pytest.mark.parametrize("level", ["lvl_1", "lvl_3", "lvl_5", "lvl_9"])
def test_following_the_explorer_through_the_menu_solves(level: str) -> None:
    env = make(level)
    env.reset(seed=0)
    expert = ExplorerExpert(env)
    interface = ChoicesInterface()
    used: list[str] = []
    for _ in range(80):
        believed = believed_from_rules(expert.mem.world_model_rules())
        offer = interface.offer(env, believed, "colours")
        assert offer.menu is not None
        pick = expert.choose(env, offer.menu)
        assert pick is not None, "no option for the explorer's move in\n" + "\n".join(
            offer.menu.lines()
        )
        used.append(offer.menu.options[pick.number - 1].kind)
        outcome, invalid = interface.play(
            [pick.number], env, lambda b=believed: b, offer, max_steps=1000, on_step=expert.observe
        )
        assert invalid == []
        if outcome.terminated:
            break
    assert outcome.terminated, f"{level} not solved through the menu"
    assert used[-1] == "goal" and "test" in used, used
    assert expert.trusted()
    if level in ("lvl_3", "lvl_9"):
        assert {"push", "step"} & set(used[:-1]), used  # the crate was pushed on the way
