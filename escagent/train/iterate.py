"""``escagent train iterate``: expert iteration of the trained planner on fresh training levels.

One round: generate fresh ``train``-split levels (a seed no earlier round or the base data used;
checked by layout against the thesis' layouts, the shipped test sets and every level trained on
so far), run the current adapter on the embedded backend through the real loop with sampling
(:class:`~escagent.train.teacher.LearnerBackend`: the learner's replies run, the condition's
expert labels every turn), and keep

* the learner's **own** decisions of the episodes it finished (the goal reached and, for the
  explorer-labelled conditions, no rule the expert's memory verified retracted): its replies,
  verified by the environment;
* the **expert's corrections** of the episodes it failed: at each of their turns, the reply that
  picks the expert's option in exactly the situation the learner was in (the learner's own
  states, so the data covers the mistakes it makes; DAgger's relabelling).

Then the adapter is trained again, from the base model, on the base data plus every round's
examples (:func:`escagent.train.fit.fit`, the run's settings), and the next round runs the new
adapter. Each round reports the learner's completion on its fresh levels: the number the
iteration is meant to raise. Everything lands under ``OUT/round-N`` (the data file, the fit run
with its ``metrics.json`` and adapter) and ``OUT/rounds.json``.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from escagent.levels import Level
from escagent.types import TrainExample, TrainManifest

from .data import (
    DEFAULT_MIXES,
    DEFAULT_SIZES,
    DataError,
    check_levels,
    level_records,
    parse_condition,
    training_levels,
    write_data,
)
from .experts import EXPERTS
from .teacher import ExpertStuck, LearnerBackend, Slot, condition_agent, reply_text

#: The ``expert`` field of the learner's own examples.
LEARNER = "learner"
#: Seeds of round levels: ``ROUND_SEED + round`` apart from the base data's seed.
ROUND_SEED = 1000


class RoundReport(BaseModel):
    """What one round did."""

    round: int
    adapter: str  # the adapter the learner ran
    levels: int
    episodes: int
    completed: int
    own_examples: int
    corrections: int
    train_examples: int  # examples the round's fit trained on (base data and all rounds)
    fit_run: str
    heldout_choice_accuracy: float | None
    seconds: float


@dataclass(frozen=True)
class Episode:
    """A learner episode's outcome and the examples it gives."""

    completed: bool
    own: list[TrainExample]
    corrections: list[TrainExample]


def learner_episode(
    level: Level,
    condition: str,
    history: int,
    seed: int,
    learner: Any,
    *,
    temperature: float,
    llm_calls: int,
    env_steps: int,
) -> Episode:
    """One episode of ``learner`` (a backend) on ``level`` under ``condition``, labelled by the
    condition's expert."""
    from escagent.levels.generate import signature

    _, cond = parse_condition(condition)
    slot = Slot(EXPERTS[cond.expert])
    backend = LearnerBackend(slot, learner)
    agent = condition_agent(
        cond.agent,
        cond.nlwm,
        slot,
        backend,
        history=history,
        llm_calls=llm_calls,
        env_steps=env_steps,
        temperature=temperature,
        max_tokens=96,
    )
    try:
        record = agent.run(level, seed=seed)
        completed = bool(record.completed)
    except ExpertStuck:
        completed = False
    trusted = slot.expert is not None and slot.expert.trusted()
    sig = signature(level.grid)

    def example(
        messages: Any, reply: str, choice: int, options: int, turn: int, expert: str
    ) -> TrainExample:
        return TrainExample(
            messages=[m.model_dump() for m in messages],
            reply=reply,
            level=level.name,
            signature=sig,
            condition=condition,
            expert=expert,
            history=history,
            seed=seed,
            turn=turn,
            choice=choice,
            options=options,
        )

    own: list[TrainExample] = []
    fixes: list[TrainExample] = []
    for turn, d in enumerate(backend.labelled):
        if completed and trusted and d.choice is not None and 1 <= d.choice <= d.options:
            reply = reply_text(d.choice, _reasoning(d.reply))  # the grammar's spacing, normalised
            own.append(example(d.messages, reply, d.choice, d.options, turn, LEARNER))
        elif d.expert is not None:
            e = d.expert
            fixes.append(example(e.messages, e.reply, e.choice, d.options, turn, cond.expert))
    if completed and trusted:
        return Episode(True, own, [])
    return Episode(completed, [], fixes)


def _reasoning(text: str) -> str:
    try:
        value = json.loads(text)
    except ValueError:
        return ""
    reasoning = value.get("reasoning") if isinstance(value, dict) else None
    return reasoning if isinstance(reasoning, str) else ""


def round_levels(
    mixes: Sequence[str], sizes: Sequence[str], per_mix: int, seed: int, seen: set[str]
) -> list[Level]:
    """Fresh training levels for a round: none with a thesis or test-set layout, none whose
    layout was trained on already (``seen``: signatures)."""
    from escagent.levels.generate import signature

    levels = training_levels(mixes, sizes, per_mix, seed)
    check_levels(levels)
    fresh = [lv for lv in levels if signature(lv.grid) not in seen]
    if not fresh:
        raise DataError(f"round seed {seed} made no level that was not trained on already")
    return fresh


Progress = Callable[[str], None]


def iterate(
    base: tuple[TrainManifest, list[TrainExample]],
    out: Path,
    *,
    adapter: str,
    rounds: int,
    fit_config: Any,
    model: Any,
    tokenizer: Any,
    mixes: Sequence[str] = DEFAULT_MIXES,
    sizes: Sequence[str] = DEFAULT_SIZES,
    per_mix: int = 1,
    conditions: Sequence[str] = ("none", "gold", "discovered"),
    histories: Sequence[int] = (1, 2, 3),
    temperature: float = 0.7,
    llm_calls: int = 12,
    env_steps: int = 300,
    n_threads: int = 2,
    progress: Progress | None = None,
) -> list[RoundReport]:
    """Run ``rounds`` rounds from ``adapter`` (a shipped name, peft directory or GGUF file);
    returns the reports (also written to ``OUT/rounds.json``)."""
    import time

    from escagent.backends import make_backend
    from escagent.levels.generate import signature

    from .data import summary
    from .fit import fit

    manifest, examples = base
    pool = list(examples)
    seen = {lv.signature for lv in manifest.levels}
    reports: list[RoundReport] = []
    current = adapter
    for number in range(rounds):
        started = time.perf_counter()
        folder = out / f"round-{number}"
        levels = round_levels(mixes, sizes, per_mix, manifest.seed + ROUND_SEED + number, seen)
        seen |= {signature(lv.grid) for lv in levels}
        learner = make_backend("llamacpp", adapter=current, n_threads=n_threads)
        own: list[TrainExample] = []
        fixes: list[TrainExample] = []
        done = episodes = 0
        for level in levels:
            for c, condition in enumerate(conditions):
                history = histories[(episodes + c) % len(histories)]
                result = learner_episode(
                    level, condition, history, episodes, learner,
                    temperature=temperature, llm_calls=llm_calls, env_steps=env_steps,
                )  # fmt: skip
                episodes += 1
                done += result.completed
                own += result.own
                fixes += result.corrections
                if progress is not None:
                    progress(f"round {number}: episode {episodes}, {done} completed")
        round_manifest = manifest.model_copy(
            update={
                "command": f"escagent train iterate (round {number}, adapter {current})",
                "seed": manifest.seed + ROUND_SEED + number,
                "episodes": episodes,
                "kept_episodes": done,
                "examples": len(own) + len(fixes),
                "dropped": {},
                "levels": level_records(levels),
            }
        )
        write_data(folder / "data.jsonl", round_manifest, own + fixes)
        pool += own + fixes
        run = folder / "fit"
        info = {"command": f"escagent train iterate round {number}", **summary(manifest, pool)}
        metrics = fit(pool, run, fit_config, model=model, tokenizer=tokenizer, data_info=info)
        current = str(run / "adapter")
        reports.append(
            RoundReport(
                round=number,
                adapter=str(getattr(learner, "adapter", None) or "none"),
                levels=len(levels),
                episodes=episodes,
                completed=done,
                own_examples=len(own),
                corrections=len(fixes),
                train_examples=metrics.train_examples,
                fit_run=str(run),
                heldout_choice_accuracy=metrics.heldout_choice_accuracy_after,
                seconds=round(time.perf_counter() - started, 1),
            )
        )
        (out / "rounds.json").write_text(
            json.dumps([r.model_dump() for r in reports], indent=2) + "\n", encoding="utf-8"
        )
    return reports
