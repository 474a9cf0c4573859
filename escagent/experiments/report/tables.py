"""Report tables: rates by condition with Wilson intervals and the thesis' numbers, efficiency.

Every table is written twice, as CSV (numbers, for further analysis) and as Markdown (for
reading), by :func:`write_table`. Rates are the event-based ones of the sweep (completion = the
goal was reached, interaction = an intended discovery of the level was triggered) next to the
thesis-rule scores of the same episodes (:func:`escagent.metrics.thesis_score`), which are what the
thesis' numbers count.
"""

from __future__ import annotations

import csv
import statistics
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from escagent.metrics import Rate, wilson

from .anchors import ANCHOR_NAMES, Anchor, anchors_for, level_anchors
from .data import AXES, Episode


def level_order(name: str) -> tuple[int, str]:
    """lvl_2 before lvl_10, variants after their base level."""
    digits = "".join(ch for ch in name.split("_", 1)[-1] if ch.isdigit())
    return (int(digits) if digits else 10**6, name)


@dataclass
class GroupRow:
    """One condition of one agent (``agent`` is empty in the by-agent table)."""

    axis: str
    agent: str
    value: str
    episodes: list[Episode] = field(repr=False)
    anchors: dict[str, Anchor] = field(default_factory=dict)

    def rate(self, metric: str) -> Rate:
        attribute = {
            "completion": "completed",
            "interaction": "interacted",
            "thesis_completion": "thesis_completed",
            "thesis_interaction": "thesis_interacted",
        }[metric]
        return wilson(sum(bool(getattr(e, attribute)) for e in self.episodes), len(self.episodes))


def _ordered(values: Iterable[str], axis: str) -> list[str]:
    unique = list(dict.fromkeys(values))
    return sorted(unique, key=level_order) if axis == "level" else unique


def group_rows(episodes: Sequence[Episode], axis: str, variants: bool = False) -> list[GroupRow]:
    """Rows of one grouping: per agent and value of ``axis`` (per agent only for ``agent``);
    episodes where the axis does not apply (value None) are left out."""
    if axis == "agent":
        rows = []
        for label in dict.fromkeys(e.label for e in episodes):
            mine = [e for e in episodes if e.label == label]
            mine_levels = sorted({e.level for e in mine}, key=level_order)
            anchors = anchors_for("agent", label, mine[0].agent, mine_levels)
            rows.append(GroupRow("agent", "", label, mine, anchors))
        return rows
    buckets: dict[tuple[str, str], list[Episode]] = defaultdict(list)
    for e in episodes:
        value = e.value(axis)
        if value is not None:
            buckets[(e.label, str(value))].append(e)
    rows = []
    for label in dict.fromkeys(e.label for e in episodes):
        for value in _ordered((v for (lab, v) in buckets if lab == label), axis):
            anchors = (
                level_anchors(value, variants) if axis == "level" else anchors_for(axis, value)
            )
            rows.append(GroupRow(axis, label, value, buckets[(label, value)], anchors))
    return rows


# ----------------------------------------------------------------------------- writing


def _ci(rate: Rate) -> str:
    return f"{rate.rate:.0%} [{rate.low:.0%}, {rate.high:.0%}]"


def markdown_table(headers: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A GitHub-flavoured Markdown table."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    for row in rows:
        lines.append("| " + " | ".join(str(c).replace("|", "/") for c in row) + " |")
    return "\n".join(lines) + "\n"


def write_table(
    folder: Path,
    name: str,
    title: str,
    csv_rows: list[dict[str, Any]],
    md_headers: Sequence[str],
    md_rows: Sequence[Sequence[Any]],
    notes: Sequence[str] = (),
) -> tuple[Path, Path]:
    """Write ``name.csv`` and ``name.md``; returns both paths."""
    folder.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = folder / f"{name}.csv", folder / f"{name}.md"
    fields = list(dict.fromkeys(k for row in csv_rows for k in row))
    with csv_path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        writer.writerows(csv_rows)
    text = f"# {title}\n\n" + markdown_table(md_headers, md_rows)
    if notes:
        text += "\n" + "\n".join(f"- {n}" for n in notes) + "\n"
    md_path.write_text(text, encoding="utf-8")
    return csv_path, md_path


def rates_table(folder: Path, rows: list[GroupRow], name: str, title: str) -> tuple[Path, Path]:
    """The completion / interaction table of one grouping."""
    heading = AXES[rows[0].axis][1] if rows else name
    csv_rows, md_rows = [], []
    for row in rows:
        rates = {m: row.rate(m) for m in ("completion", "interaction")}
        thesis = {m: row.rate(m) for m in ("thesis_completion", "thesis_interaction")}
        item: dict[str, Any] = {"agent": row.agent, heading: row.value, "n": len(row.episodes)}
        for metric, r in {**rates, **thesis}.items():
            item.update(
                {f"{metric}_k": r.successes, metric: round(r.rate, 4)},
                **{f"{metric}_low": round(r.low, 4), f"{metric}_high": round(r.high, 4)},
            )
        for source in ANCHOR_NAMES:
            a = row.anchors.get(source)
            key = source.replace(" ", "_").lower()
            item[f"{key}_completion"] = _round(a.completion if a else None)
            item[f"{key}_interaction"] = _round(a.interaction if a else None)
            item[f"{key}_total"] = a.total if a else None
        csv_rows.append(item)
        md_rows.append(
            [
                row.agent or row.value,
                *([row.value] if row.agent else []),
                len(row.episodes),
                _ci(rates["completion"]),
                _ci(rates["interaction"]),
                f"{thesis['thesis_completion'].rate:.0%}",
                f"{thesis['thesis_interaction'].rate:.0%}",
                *(
                    (row.anchors[s].text(m) if s in row.anchors else "")
                    for s in ANCHOR_NAMES
                    for m in ("completion", "interaction")
                    if not (s == "human" and m == "interaction")
                ),
            ]
        )
    headers = [
        "agent",
        *([heading] if rows and rows[0].agent else []),
        "n",
        "completion [95% CI]",
        "interaction [95% CI]",
        "thesis-rule completion",
        "thesis-rule interaction",
        "thesis LLM completion",
        "thesis LLM interaction",
        "thesis PPO completion",
        "thesis PPO interaction",
        "human completion",
    ]
    notes = [
        "completion / interaction: event-based (goal reached; an intended discovery of the "
        "level triggered), Wilson 95% intervals",
        "thesis-rule: the same episodes scored by the thesis' own state-comparison rules, which "
        "is what the thesis columns count",
        "thesis columns: the thesis' published counts for the same condition (escagent/data/"
        "thesis_results.json); by-NLWM/encoding/prompt/model counts cover the thesis' 6 levels",
    ]
    return write_table(folder, name, title, csv_rows, headers, md_rows, notes)


def _round(value: float | None) -> float | None:
    return None if value is None else round(value, 4)


# ----------------------------------------------------------------------------- efficiency


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def _mean(values: list[float]) -> float | None:
    return statistics.fmean(values) if values else None


def efficiency_rows(episodes: Sequence[Episode]) -> list[dict[str, Any]]:
    """Per agent (all levels, then per level): steps/optimal of solved episodes, LLM calls and
    tokens per solved episode, wall time per episode; with priced models, the cost per episode
    and per solved episode (failed attempts' cost is in the database's ``failures`` table)."""
    priced = any(e.cost is not None for e in episodes)
    out = []
    for label in dict.fromkeys(e.label for e in episodes):
        mine = [e for e in episodes if e.label == label]
        groups = [("all", mine)] + [
            (lvl, [e for e in mine if e.level == lvl])
            for lvl in sorted({e.level for e in mine}, key=level_order)
        ]
        for level, group in groups:
            solved = [e for e in group if e.completed]
            ratios = [r for e in solved if (r := e.step_ratio) is not None]
            out.append(
                {
                    "agent": label,
                    "level": level,
                    "episodes": len(group),
                    "solved": len(solved),
                    "steps_per_optimal_median": _round(_median(ratios)),
                    "steps_per_optimal_mean": _round(_mean(ratios)),
                    "llm_calls_per_solved": _per(sum(e.llm_calls for e in group), len(solved)),
                    "tokens_per_solved": _per(sum(e.tokens for e in group), len(solved)),
                    "seconds_per_episode": _round(_mean([e.seconds for e in group])),
                }
            )
            if priced:
                cost = sum(e.cost or 0.0 for e in group)
                out[-1]["cost_per_episode"] = _round(cost / len(group)) if group else None
                out[-1]["cost_per_solved"] = _round(cost / len(solved)) if solved else None
    return out


def _per(total: int, solved: int) -> float | None:
    return round(total / solved, 1) if solved else None


def efficiency_table(folder: Path, episodes: Sequence[Episode], note: str | None) -> Path:
    rows = efficiency_rows(episodes)
    show: Callable[[Any], str] = lambda v: "" if v is None else str(v)  # noqa: E731
    md = [[show(r[k]) for k in r] for r in rows]
    notes = [
        "steps/optimal: solved episodes only, against the oracle's shortest solution",
        "LLM calls and tokens per solved episode: all calls of the group / solved episodes "
        "(what a solution costs, failures included)",
    ]
    if rows and "cost_per_solved" in rows[0]:
        notes.append(
            "cost: tokens at the config's price per 1k input/output tokens; per solved episode "
            "= the cost of every stored episode of the group / solved episodes"
        )
    if note:
        notes.append(note)
    headers = list(rows[0]) if rows else ["agent"]
    write_table(folder, "efficiency", "Efficiency", rows, headers, md, notes)
    return folder / "efficiency.md"


def world_model_table(folder: Path, episodes: Sequence[Episode]) -> Path | None:
    """Mean precision and recall of the memory agents' world models against each level's gold
    rules, and how well they predict the level's steps, by agent, condition and level (None when
    no episode had a memory)."""
    groups: dict[tuple[str, str, str], list[tuple[float | None, float, dict[str, Any]]]] = {}
    for e in episodes:
        record = e.record()
        if record is None or record.memory_result is None:
            continue
        groups.setdefault((e.agent, e.label, e.level), []).append(
            (
                record.memory_result.world_model_precision,
                record.memory_result.world_model_recall,
                record.extra.get("world_model_prediction") or {},
            )
        )
    if not groups:
        return None
    rows = []
    for (agent, label, level), values in sorted(
        groups.items(), key=lambda kv: (kv[0][0], kv[0][1], level_order(kv[0][2]))
    ):
        precisions = [p for p, _, _ in values if p is not None]
        predicted = [
            q["interaction_accuracy"]
            for _, _, q in values
            if q.get("interaction_accuracy") is not None
        ]
        unknown = [
            q["unknown_fraction"] for _, _, q in values if q.get("unknown_fraction") is not None
        ]
        rows.append(
            {
                "agent": agent,
                "condition": label,
                "level": level,
                "episodes": len(values),
                "precision": _round(_mean(precisions)),
                "recall": _round(_mean([r for _, r, _ in values])),
                "full_recall": sum(1 for _, r, _ in values if r >= 1.0),
                "prediction": _round(_mean(predicted)),
                "unknown": _round(_mean(unknown)),
            }
        )
    show: Callable[[Any], str] = lambda v: "" if v is None else str(v)  # noqa: E731
    notes = [
        "precision: share of the verified rules about the level's colours that hold there "
        "(episodes that verified none are left out); recall: share of the level's gold rules "
        "verified; full_recall: episodes that verified every gold rule; prediction: share of "
        "the interaction steps of random-action traces of the level that the world model "
        "predicts exactly, unknown: share it has no rule for (escagent.memory.predict)",
    ]
    write_table(
        folder,
        "world_model",
        "World-model quality of the memory agents",
        rows,
        list(rows[0]),
        [[show(r[k]) for k in r] for r in rows],
        notes,
    )
    return folder / "world_model.md"


# ----------------------------------------------------------------------------- headline


def headline(episodes: Sequence[Episode]) -> tuple[list[str], list[list[str]]]:
    """Completion by level (rows) and agent (columns), with the thesis' LLM, PPO and human
    completion for the level."""
    labels = list(dict.fromkeys(e.label for e in episodes))
    levels = sorted({e.level for e in episodes}, key=level_order)
    headers = ["level", *labels, "thesis LLM", "thesis PPO", "human"]
    rows = []
    for level in levels:
        cells = [level]
        for label in labels:
            group = [e for e in episodes if e.level == level and e.label == label]
            cells.append(_ci(wilson(sum(e.completed for e in group), len(group))) if group else "")
        anchors = level_anchors(level)
        cells += [anchors[s].text("completion") if s in anchors else "" for s in ANCHOR_NAMES]
        rows.append(cells)
    total = ["all"]
    for label in labels:
        group = [e for e in episodes if e.label == label]
        total.append(_ci(wilson(sum(e.completed for e in group), len(group))))
    rows.append([*total, "", "", ""])
    return headers, rows
