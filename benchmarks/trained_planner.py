"""The trained embedded planner against its floors and ceilings, on paired levels and seeds.

Usage: nice -n 10 .venv/bin/python benchmarks/trained_planner.py [-l lvl_1 -l lvl_3]
       [--seeds 10] [--rows trained-feedback,random-choices] [--adapter planner] [--llm-calls 6]
       [--records out.jsonl] [--out out.json]

Rows (:func:`rows`) share one budget (300 environment steps, ``--llm-calls`` planner calls,
default 6, one choice per reply under ``--actions choices``): the trained planner (the shipped
LoRA adapter on the embedded Gemma 3 270M, ``--backend-opt adapter=NAME``) under feedback (no
world model), feedback with the level's gold rules as world model (``trained-gold``) and
discovery, the same model single-shot with the thesis prompt, the untrained Gemma under the same
loop, the random-choice planner, a script that always answers option 1 (``always-first``: the
menu's top-ranked option), ``follow-advice`` (a script in the discovery loop answering the option
its ``[Safe experiment]`` section names, option 1 where it names none: a planner that copies the
explorer's advice perfectly), the LLM-free explorer and the oracle. A trained planner that scores
like ``follow-advice`` passes on the explorer's decision, not its own. Per row: solved with a 95%
Wilson interval, median seconds per planner decision (LLM-call latency), and McNemar's exact
test of each row against the random-choice planner on the same (level, seed) pairs, plus the
trained planner's single-shot vs feedback, gold world model vs none, discovery (the discovered
world model) vs feedback and discovery vs follow-advice contrasts.

Every row but the random-choice planner is deterministic on a level without a random goal (the
thesis' levels): greedy decoding, LLM-free experts. With ``--replay`` (the default) such a row
runs the first two seeds of each level and, when the two episodes took the same actions, counts
that outcome for the level's remaining seeds instead of playing them again (printed as
"replayed"); when they differ, every seed is played. ``--played 1`` replays the first seed's
outcome without that check, for rows already seen to repeat (half the cost of long episodes).
Pairs with the random-choice planner stay per seed.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any

from cli_options import add_levels, add_out, parse  # the CLI's option grammar

from escagent.agents import make_agent
from escagent.metrics.stats import mcnemar_by_key, wilson

_LOOP = {
    "env_steps": 300,
    "llm_calls": 6,
    "chunk": 1,
    "actions": "choices",
    "max_tokens": 96,
    "retries": 0,
}
_MEMORY = {"memory_db": ":memory:"}


def _embedded(adapter: str) -> dict[str, Any]:
    return {"backend": "llamacpp", "backend_options": {"n_threads": 1, "adapter": adapter}}


def rows(adapter: str, llm_calls: int = 6) -> dict[str, tuple[str, dict[str, Any]]]:
    """Row label -> (agent name, options); ``adapter`` is the trained adapter's name or path,
    ``llm_calls`` the planner calls of every closed-loop row."""
    trained, base = _embedded(adapter), _embedded("none")
    loop = {**_LOOP, "llm_calls": llm_calls}
    return {
        "trained-feedback": ("feedback", {**loop, **trained}),
        "trained-discovery": ("discovery", {**loop, **trained, **_MEMORY}),
        "trained-gold": ("feedback", {**loop, **trained, "nlwm": "gold"}),
        "trained-single-shot": ("single-shot", {**trained, "max_tokens": 256}),
        "gemma-feedback": ("feedback", {**loop, **base}),
        "gemma-discovery": ("discovery", {**loop, **base, **_MEMORY}),
        "random-choices": ("feedback", {**loop, "backend": "random"}),
        "always-first": ("feedback", {**loop, "backend": ALWAYS_FIRST}),
        "follow-advice": ("discovery", {**loop, **_MEMORY, "backend": FOLLOW_ADVICE}),
        "explorer": ("explorer", {**_MEMORY, "max_steps": 300}),
        "oracle": ("oracle", {}),
    }


#: The ``always-first`` row's backend: a script answering option 1 on every turn (built fresh
#: per episode): what a planner that never reads the prompt scores through the ranked menu.
ALWAYS_FIRST = "always-first"


#: The ``follow-advice`` row's backend: a script answering the option the turn's
#: ``[Safe experiment]`` section names (1 where it names none).
FOLLOW_ADVICE = "follow-advice"


def _built(options: dict[str, Any]) -> dict[str, Any]:
    from escagent.backends import ScriptedBackend

    if options.get("backend") == ALWAYS_FIRST:
        reply = {"choice": 1, "reasoning": "always the first option"}
        return {**options, "backend": ScriptedBackend([reply] * options["llm_calls"])}
    if options.get("backend") == FOLLOW_ADVICE:
        from discovery_advice import follow_reply  # the same scripted copier

        return {**options, "backend": ScriptedBackend(follow_reply)}
    return options


CONTRASTS = [
    ("trained-feedback", "trained-single-shot"),
    ("trained-discovery", "trained-feedback"),
    ("trained-gold", "trained-feedback"),
    ("trained-feedback", "gemma-feedback"),
    ("trained-feedback", "always-first"),
    ("trained-discovery", "follow-advice"),
]
FLOOR = "random-choices"


def decision_seconds(record: Any) -> list[float]:
    """Latency of every planner call of an episode (closed-loop turns), or the episode's
    seconds per call for an agent without turns (single-shot)."""
    out = [float(t.call.latency_s) for t in record.turns if t.call is not None]
    if not out and record.llm_calls:
        out.append(record.seconds / record.llm_calls)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_levels(parser, ["lvl_1", "lvl_3", "lvl_5", "lvl_9", "lvl_11", "lvl_12"])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--adapter", default="planner", help="trained adapter: name or path")
    parser.add_argument("--rows", default="", help="comma-separated rows (default: all)")
    parser.add_argument(
        "--llm-calls", type=int, default=_LOOP["llm_calls"],
        help="planner calls of every closed-loop row",
    )  # fmt: skip
    parser.add_argument("--records", default="", help="append every episode record (JSONL)")
    add_out(parser, "write the summary here (JSON)")
    parser.add_argument(
        "--no-replay", dest="replay", action="store_false",
        help="play every seed of deterministic rows too",
    )  # fmt: skip
    parser.add_argument(
        "--played", type=int, choices=(1, 2), default=2,
        help="seeds a deterministic row plays per level before its outcome is replayed: 2 "
        "(the second checks that the first repeats) or 1 (no check: for rows already seen "
        "to repeat, at half the cost)",
    )  # fmt: skip
    args = parse(parser)
    table = rows(args.adapter, args.llm_calls)
    chosen = [r for r in args.rows.split(",") if r] or list(table)
    unknown = [r for r in chosen if r not in table]
    if unknown:
        parser.error(f"unknown rows {unknown}; known: {', '.join(table)}")
    levels = args.levels
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    outcomes: dict[str, dict[tuple[str, int], bool]] = {r: {} for r in chosen}
    latencies: dict[str, list[float]] = {r: [] for r in chosen}
    wall: dict[str, float] = dict.fromkeys(chosen, 0.0)
    replayed: dict[str, int] = dict.fromkeys(chosen, 0)
    for level in levels:
        first: dict[str, tuple[list[int], bool]] = {}
        for n, seed in enumerate(seeds):
            for label in chosen:
                same = first.get(label)
                if args.replay and label != FLOOR and n >= args.played and same is not None:
                    outcomes[label][(level, seed)] = same[1]
                    replayed[label] += 1
                    continue
                name, options = table[label]
                started = time.perf_counter()
                record = make_agent(name, **_built(options)).run(level, seed=seed)
                wall[label] += time.perf_counter() - started
                outcomes[label][(level, seed)] = bool(record.completed)
                latencies[label] += decision_seconds(record)
                if n == 0:
                    first[label] = (list(record.actions), bool(record.completed))
                elif n == 1 and first.get(label, ([], False))[0] != list(record.actions):
                    first.pop(label, None)  # not deterministic here: play every seed
                if args.records:
                    with open(args.records, "a", encoding="utf-8") as handle:
                        row = {"row": label, **record.model_dump(mode="json")}
                        handle.write(json.dumps(row) + "\n")
            print(f"# {level} seed {seed} done", flush=True)
    summary: dict[str, Any] = {"levels": levels, "seeds": list(seeds), "rows": {}}
    print(
        "| row | solved | 95% Wilson | s/decision (median) | vs random-choices (McNemar p) "
        "| replayed |"
    )
    print("|---|---|---|---|---|---|")
    for label in chosen:
        won = sum(outcomes[label].values())
        total = len(outcomes[label])
        rate = wilson(won, total)
        per = statistics.median(latencies[label]) if latencies[label] else None
        versus = "-"
        if FLOOR in outcomes and label != FLOOR:
            test = mcnemar_by_key(outcomes[label], outcomes[FLOOR])
            versus = f"{test.b}-{test.c}, p={test.p_value:.3g}"
        per_text = f"{per:.2f}" if per is not None else "-"
        print(
            f"| {label} | {won}/{total} | [{rate.low:.0%}, {rate.high:.0%}] | {per_text} "
            f"| {versus} | {replayed[label]} |"
        )
        summary["rows"][label] = {
            "solved": won,
            "episodes": total,
            "wilson": [rate.low, rate.high],
            "seconds_per_decision": per,
            "seconds": wall[label],
            "replayed": replayed[label],
        }
    for a, b in CONTRASTS:
        if a in outcomes and b in outcomes:
            test = mcnemar_by_key(outcomes[a], outcomes[b])
            print(f"- {a} vs {b}: only {a} {test.b}, only {b} {test.c}, p={test.p_value:.3g}")
            summary.setdefault("contrasts", {})[f"{a} vs {b}"] = [test.b, test.c, test.p_value]
    if args.out:
        with open(args.out, "w", encoding="utf-8") as handle:
            json.dump(summary, handle, indent=1)


if __name__ == "__main__":
    main()
