"""``escagent train data``: expert decisions on generated training levels, as planner examples.

Levels come from the generator (:mod:`escagent.levels.generate`) with ``split="train"`` only: the
test split and the thesis' layouts are excluded by signature there, and :func:`check_levels`
checks it again against the thesis' layouts and every shipped test set before a single episode
runs. Each level is played once per condition (:data:`CONDITIONS`: the world-model slot empty, the
level's gold rules, or the discovery agent's own verified memory), with the history length drawn
in turn from ``histories``, by the condition's expert through the real loop
(:mod:`escagent.train.teacher`). An episode's decisions are kept only if it reached the goal and
its expert's reliance held (:meth:`~escagent.train.experts.Expert.trusted`); the rest are counted
by reason in the manifest. With ``noise`` some turns run a random other option while the
expert's pick is recorded (DART-style: the data then holds the expert's way back from
departures like a learner's own, whose answer the prompt's history shows).

The file is JSONL: the first line is the :class:`~escagent.types.TrainManifest` (the command,
the generator settings and seed, the levels with their signatures and text, the package version,
the counts), every further line a :class:`~escagent.types.TrainExample`.
"""

from __future__ import annotations

import os
import random
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from escagent.levels import Level
from escagent.types import TrainExample, TrainLevel, TrainManifest

from .experts import EXPERTS
from .teacher import ExpertStuck, Slot, TeacherBackend, condition_agent


@dataclass(frozen=True)
class Condition:
    """A prompt condition of the data: the agent and its world-model slot, and its expert."""

    agent: str
    expert: str
    nlwm: str | None = None  # feedback agent only


#: The conditions, by name (``--conditions``).
CONDITIONS: dict[str, Condition] = {
    "none": Condition("feedback", "explorer", nlwm="none"),
    "gold": Condition("feedback", "oracle", nlwm="gold"),
    "discovered": Condition("discovery", "explorer"),
}
#: The conditions of the default data: each world-model slot with its natural expert, plus the
#: oracle under the discovered memory (a goal-directed teacher where the explorer would survey).
DEFAULT_CONDITIONS = ("none", "gold", "discovered", "discovered:oracle")


def parse_condition(text: str) -> tuple[str, Condition]:
    """``NAME`` or ``NAME:EXPERT`` (another expert than the condition's own) -> its condition."""
    name, _, expert = text.strip().partition(":")
    if name not in CONDITIONS:
        raise DataError(f"unknown condition {name!r}; known: {', '.join(CONDITIONS)}")
    if expert and expert not in EXPERTS:
        raise DataError(f"unknown expert {expert!r} in {text!r}; known: {', '.join(EXPERTS)}")
    base = CONDITIONS[name]
    return text.strip(), Condition(base.agent, expert or base.expert, base.nlwm)


#: Mechanic sets of the default data: the shipped test sets' sets (levels of other layouts).
DEFAULT_MIXES = (
    "false_wall",
    "crate_button",
    "key_keydoor",
    "keycrate_creation",
    "keycrate_duplication",
    "false_wall,crate_button",
    "crate_button,key_keydoor",
    "keycrate_creation,keycrate_duplication",
)
DEFAULT_SIZES = ("8x8", "10x10", "12x12")


class DataError(ValueError):
    """A training-data request or file that cannot be used; says what to change."""


def training_levels(
    mixes: Sequence[str], sizes: Sequence[str], per_mix: int, seed: int
) -> list[Level]:
    """``per_mix`` generated ``train``-split levels of each mechanic set, sizes in turn."""
    from escagent.levels import parse_level
    from escagent.levels.generate import Spec, generate, parse_mechanics, parse_size

    levels: list[Level] = []
    for m, mix in enumerate(mixes):
        mechanics = parse_mechanics(mix)
        for k in range(per_mix):
            width, height = parse_size(sizes[(m + k) % len(sizes)])
            spec = Spec(mechanics, width, height, split="train")
            name = f"train-{'+'.join(x.value for x in mechanics)}-{width}x{height}-s{seed}-{k:03d}"
            for level in generate(spec, 1, seed * 1000 + k).levels:
                renamed = level.model_copy(update={"name": name})
                levels.append(parse_level(renamed.to_text(), source=name))
    return levels


def held_out_signatures() -> dict[str, str]:
    """Signature -> ``generated:SET/INDEX`` of every level of every shipped test set."""
    from escagent.levels.generate import signature
    from escagent.levels.generated import set_members, shipped_sets
    from escagent.levels.load import load_level

    found = {}
    for name in shipped_sets():
        for ref in set_members(name):
            found[signature(load_level(ref).grid)] = ref
    return found


def check_levels(levels: Sequence[Level]) -> None:
    """Raise :class:`DataError` if any level's layout is a thesis layout or a test-set layout
    (up to translation)."""
    from escagent.levels.generate import signature, thesis_signatures

    thesis, tests = thesis_signatures(), held_out_signatures()
    for level in levels:
        sig = signature(level.grid)
        if sig in thesis:
            raise DataError(f"level {level.name} has a thesis layout: not training data")
        if sig in tests:
            raise DataError(f"level {level.name} is the test level {tests[sig]}: not training data")


def level_records(levels: Sequence[Level]) -> list[TrainLevel]:
    """The manifest's record of each level: name, layout signature, mechanics, size, text."""
    from escagent.levels.generate import signature

    return [
        TrainLevel(
            name=lv.name,
            signature=signature(lv.grid),
            mechanics=[m.value for m in lv.discoveries],
            size=f"{lv.width}x{lv.height}",
            optimal_steps=lv.optimal_steps,
            text=lv.to_text(),
        )
        for lv in levels
    ]


def episodes(
    levels: Sequence[Level], conditions: Sequence[str], histories: Sequence[int]
) -> Iterator[tuple[Level, str, int, int]]:
    """(level, condition, history, seed) of every episode, in a fixed order."""
    index = 0
    for level in levels:
        for name in conditions:
            yield level, name, histories[index % len(histories)], index
            index += 1


def play(
    level: Level,
    condition: str,
    history: int,
    seed: int,
    llm_calls: int,
    env_steps: int,
    noise: float = 0.0,
) -> tuple[list[TrainExample], str]:
    """One expert episode: its examples, or none and the reason it was dropped; ``noise``:
    the probability that a turn runs a random other option (:class:`TeacherBackend`), drawn
    from the episode's seed."""
    from escagent.levels.generate import signature

    _, cond = parse_condition(condition)
    slot = Slot(EXPERTS[cond.expert])
    agent = condition_agent(
        cond.agent,
        cond.nlwm,
        slot,
        TeacherBackend(slot, noise, random.Random(seed)),
        history=history,
        llm_calls=llm_calls,
        env_steps=env_steps,
    )
    try:
        record = agent.run(level, seed=seed)
    except ExpertStuck as err:
        return [], f"expert stuck: {err}"
    if not record.completed:
        return [], "goal not reached"
    if slot.expert is None or not slot.expert.trusted():
        return [], "a relied-on rule was retracted"
    sig = signature(level.grid)
    return [
        TrainExample(
            messages=[m.model_dump() for m in d.messages],
            reply=d.reply,
            level=level.name,
            signature=sig,
            condition=condition,
            expert=cond.expert,
            history=history,
            seed=seed,
            turn=turn,
            choice=d.choice,
            options=d.options,
            ran=d.ran,
        )
        for turn, d in enumerate(slot.decisions)
    ], ""


def collect(
    *,
    mixes: Sequence[str] = DEFAULT_MIXES,
    sizes: Sequence[str] = DEFAULT_SIZES,
    per_mix: int = 4,
    seed: int = 0,
    conditions: Sequence[str] = DEFAULT_CONDITIONS,
    histories: Sequence[int] = (1, 2, 3),
    llm_calls: int = 60,
    env_steps: int = 600,
    noise: float = 0.0,
    command: str = "",
    progress: Callable[[int, int], None] | None = None,
) -> tuple[TrainManifest, list[TrainExample]]:
    """Generate the training levels, play every episode, keep the trusted successes
    (``noise``: see :func:`play`)."""
    from escagent import __version__

    if not histories or min(histories) < 1:
        raise DataError("histories must be positive turn counts, e.g. 1,2,3")
    if not 0.0 <= noise < 1.0:
        raise DataError(f"noise {noise}: a probability from 0 up to (not including) 1, e.g. 0.2")
    for text in conditions:
        parse_condition(text)
    levels = training_levels(mixes, sizes, per_mix, seed)
    if not levels:
        raise DataError("the generator made no level: ask for more levels or other mechanics")
    check_levels(levels)
    plan = list(episodes(levels, conditions, histories))
    manifest = TrainManifest(
        command=command,
        escagent_version=__version__,
        seed=seed,
        generator={
            "mixes": list(mixes),
            "sizes": list(sizes),
            "per_mix": per_mix,
            "split": "train",
            "seeds": f"seed * 1000 + k for the k-th level of each mix (seed {seed})",
        },
        conditions={c: parse_condition(c)[1].expert for c in conditions},
        histories=list(histories),
        levels=level_records(levels),
        noise=noise,
    )
    examples: list[TrainExample] = []
    dropped: Counter[str] = Counter()
    for done, (level, condition, history, ep_seed) in enumerate(plan, 1):
        kept, why = play(level, condition, history, ep_seed, llm_calls, env_steps, noise)
        if why:
            dropped[why.split(":")[0]] += 1
        else:
            manifest.kept_episodes += 1
            examples.extend(kept)
        if progress is not None:
            progress(done, len(plan))
    manifest.episodes = len(plan)
    manifest.dropped = dict(sorted(dropped.items()))
    manifest.examples = len(examples)
    return manifest, examples


def write_data(path: Path, manifest: TrainManifest, examples: Sequence[TrainExample]) -> None:
    """The JSONL file (manifest first), written to a temporary file and renamed into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.{os.getpid()}.part")
    with partial.open("w", encoding="utf-8") as out:
        out.write(manifest.model_dump_json() + "\n")
        for example in examples:
            out.write(example.model_dump_json() + "\n")
    os.replace(partial, path)


def read_data(path: Path) -> tuple[TrainManifest, list[TrainExample]]:
    """The manifest and examples of a file written by :func:`write_data`."""
    from pydantic import ValidationError

    if not path.is_file():
        raise DataError(f"no training-data file at {path}; make one with: escagent train data")
    lines = path.read_text(encoding="utf-8").splitlines()
    try:
        manifest = TrainManifest.model_validate_json(lines[0]) if lines else None
    except ValidationError:
        manifest = None
    if manifest is None:
        raise DataError(f"{path} does not start with an escagent train data manifest")
    examples = []
    for number, line in enumerate(lines[1:], 2):
        try:
            examples.append(TrainExample.model_validate_json(line))
        except ValidationError as err:
            raise DataError(f"{path} line {number} is not a training example: {err}") from None
    if len(examples) != manifest.examples:
        raise DataError(
            f"{path} holds {len(examples)} examples, its manifest says {manifest.examples}: "
            "the file is truncated; make it again"
        )
    return manifest, examples


def summary(manifest: TrainManifest, examples: Sequence[TrainExample]) -> dict[str, object]:
    """Counts for the command's output: episodes, kept, dropped, examples per condition."""
    per = Counter(e.condition for e in examples)
    return {
        "levels": len(manifest.levels),
        "episodes": manifest.episodes,
        "kept_episodes": manifest.kept_episodes,
        "dropped": manifest.dropped,
        "examples": len(examples),
        "examples_per_condition": dict(sorted(per.items())),
        **(
            {"noise": manifest.noise, "noised_turns": sum(e.ran is not None for e in examples)}
            if manifest.noise
            else {}
        ),
    }


__all__ = [
    "CONDITIONS",
    "DEFAULT_CONDITIONS",
    "DataError",
    "check_levels",
    "collect",
    "read_data",
    "summary",
    "write_data",
]
