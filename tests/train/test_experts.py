"""The training experts through the real loop: the ``explorer`` expert follows the explorer's
plan through the menu (the side a cell is entered from matters) and, like the explorer agent, asks
a walk or push test that showed nothing again elsewhere."""

from __future__ import annotations

from escagent.levels import parse_level

from escagent.agents.explorer import ExplorerAgent
from escagent.train.data import play
from escagent.train.experts import EXPERTS
from escagent.train.teacher import Slot, TeacherBackend, condition_agent

#: The crate stands on the grid's top edge, right above the agent, which faces it: walking up
#: into it moves nothing and verifies nothing. Only from the side does it move (and it must be
#: pushed along the edge onto the button to open the blue door before the goal).
EDGE_CRATE = parse_level(
    "name: edge_crate\nstart: 1, 1\ndirection: up\nmax_steps: 200\ngrid:\n"
    + "\n".join([".c...p.", ".......", ".......", "wwwdwww", "...g..."])
    + "\n"
)


def _expert_turns() -> list[str]:
    slot = Slot(EXPERTS["explorer"])
    agent = condition_agent(
        "discovery", None, slot, TeacherBackend(slot), history=2, llm_calls=60, env_steps=200
    )
    record = agent.run(EDGE_CRATE, seed=0)
    assert record.completed, record.stop_reason
    return [turn.reasoning for turn in record.turns]


def test_the_explorer_agent_needs_the_retry_here() -> None:
    record = ExplorerAgent().run(EDGE_CRATE, seed=0)
    assert record.completed
    assert record.tests[0] == "walk orange floor" and "walk orange floor" in record.tests[1:]


def test_a_test_that_showed_nothing_is_asked_again_elsewhere() -> None:
    """The first walk into the crate shows nothing; the expert asks it again from the side
    (walking there a step at a time) and then pushes the crate onto the button."""
    turns = _expert_turns()
    assert turns[0] == "Test next: walk orange floor."
    asked = [i for i, t in enumerate(turns) if t == "Test next: walk orange floor."]
    assert len(asked) == 2  # the second time from the side, where the crate moves
    assert any(t.startswith("Test next: push orange pink floor") for t in turns[asked[1] :])


def test_the_expert_episode_is_kept_as_data() -> None:
    examples, reason = play(EDGE_CRATE, "discovered", 2, 0, 60, 200)
    assert examples, reason
    assert examples[0].reply == '{"choice": 1, "reasoning": "Test next: walk orange floor."}'


class _FirstTurnNoise:
    """A noise source that replaces the first turn's pick by the menu's last option only."""

    def __init__(self) -> None:
        self.draws = 0

    def random(self) -> float:
        self.draws += 1
        return 0.0 if self.draws == 1 else 0.999

    def choice(self, numbers: list[int]) -> int:
        return numbers[-1]


def test_a_pick_another_option_replaced_leaves_its_test_wanted() -> None:
    """The first pick is the walk into the crate; noise runs another option instead, so that
    test never ran and the expert asks it again next turn (it is not marked tried)."""
    slot = Slot(EXPERTS["explorer"])
    teacher = TeacherBackend(slot, 0.5, _FirstTurnNoise())  # type: ignore[arg-type]
    agent = condition_agent(
        "discovery", None, slot, teacher, history=2, llm_calls=60, env_steps=200
    )
    assert agent.run(EDGE_CRATE, seed=0).completed
    first, second = slot.decisions[:2]
    assert first.ran is not None and first.ran != first.choice and second.ran is None
    assert '"Test next: walk orange floor."' in first.reply
    assert '"Test next: walk orange floor."' in second.reply


def test_a_learner_choosing_otherwise_leaves_the_experts_test_wanted() -> None:
    """The same in an expert-iteration episode: the learner answers another option on the
    first turn, and the expert's label of the second turn is still the untried walk."""
    from escagent.backends import ScriptedBackend
    from escagent.train.teacher import LearnerBackend

    slot = Slot(EXPERTS["explorer"])
    learner = LearnerBackend(slot, ScriptedBackend([{"choice": 8, "reasoning": "mine"}] * 2))
    agent = condition_agent("discovery", None, slot, learner, history=2, llm_calls=2, env_steps=200)
    agent.run(EDGE_CRATE, seed=0)
    labels = [d.expert for d in learner.labelled]
    assert [d.choice for d in learner.labelled] == [8, 8]
    assert all(label is not None for label in labels)
    assert all('"Test next: walk orange floor' in label.reply for label in labels if label)
