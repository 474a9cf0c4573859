"""The thesis' numbers that match a report row (from the bundled ``escagent.metrics.anchors``).

A row is a condition: a level, a world-model condition, an encoding, a prompt, a model or an agent.
The thesis published, for the same condition, single-shot LLM counts (its 432-run grid, and its
lvl_5 goal-shift experiment), PPO counts (trained on lvl_1, 100 episodes per level) and human
completion rates; :func:`anchors_for` returns whichever of them exists for the row.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from escagent.metrics import anchor

#: Our world-model values -> the thesis' experiment names (exp1 without NLWM, exp2 with).
WORLD_MODEL_EXPERIMENT = {"none": "exp1", "gold": "exp2"}
LVL5_VARIANTS = ("lvl_5", "lvl_5b", "lvl_5c", "lvl_5d", "lvl_5e")
ANCHOR_NAMES = ("thesis LLM", "thesis PPO", "human")


@dataclass(frozen=True)
class Anchor:
    """One published number: counts out of ``total`` episodes, or a human mean rate."""

    source: str
    completion: float | None
    interaction: float | None = None
    completed: int | None = None
    interacted: int | None = None
    total: int | None = None
    note: str = ""

    def text(self, metric: str) -> str:
        rate = self.completion if metric == "completion" else self.interaction
        if rate is None:
            return ""
        k = self.completed if metric == "completion" else self.interacted
        if k is None or self.total is None:
            return f"{rate:.0%}"
        return f"{k}/{self.total} ({rate:.0%})"


def _counts(source: str, data: dict[str, Any], note: str = "") -> Anchor:
    total = int(data["Total"])
    return Anchor(
        source,
        data["Completeness"] / total,
        data["Interaction"] / total,
        int(data["Completeness"]),
        int(data["Interaction"]),
        total,
        note,
    )


def _sum(source: str, parts: list[dict[str, Any]], note: str) -> Anchor | None:
    if not parts:
        return None
    total = {k: sum(int(p[k]) for p in parts) for k in ("Completeness", "Interaction", "Total")}
    return _counts(source, total, note)


def _get(section: str, *path: str) -> dict[str, Any] | None:
    try:
        value = anchor(section, *path)
    except KeyError:
        return None
    return value if isinstance(value, dict) else None


def level_anchors(level: str, variants: bool = False) -> dict[str, Anchor]:
    """Anchors of one level; ``variants`` prefers the lvl_5 goal-shift experiment's numbers."""
    out: dict[str, Anchor] = {}
    llm = (_get("llm_lvl5_variants", level) if variants else None) or _get(
        "llm_single_shot", "byLevel", level
    )
    if llm is None:
        llm = _get("llm_lvl5_variants", level)
    if llm is not None:
        out["thesis LLM"] = _counts("thesis LLM", llm)
    ppo = (_get("ppo_lvl5_variants", level) if variants else None) or _get("ppo_by_level", level)
    if ppo is None:
        ppo = _get("ppo_lvl5_variants", level)
    if ppo is not None:
        out["thesis PPO"] = _counts("thesis PPO", ppo)
    human = _get("human_completion_rate", level)
    if human is not None:
        out["human"] = Anchor("human", float(human["mean"]), note=f"std {human['std']}")
    return out


def anchors_for(
    axis: str, value: Any, agent: str | None = None, levels: list[str] | None = None
) -> dict[str, Anchor]:
    """The thesis' numbers for the row ``axis == value`` (see the module docstring).

    For the agent axis the thesis' single-shot (agent ``single-shot``) or PPO (``ppo``) counts
    are summed over the ``levels`` of our data that the thesis also ran.
    """
    if value is None:
        return {}
    if axis == "level":
        return level_anchors(str(value))
    table = {"world_model": "byAffs", "encoding": "byEncoding", "prompt": "byPrompt"}.get(axis)
    if table is not None:
        name = (
            WORLD_MODEL_EXPERIMENT.get(str(value), str(value)) if axis == "world_model" else value
        )
        data = _get("llm_single_shot", table, str(name))
        note = "the thesis' 6 levels"
        return {"thesis LLM": _counts("thesis LLM", data, note)} if data else {}
    if axis == "model":
        data = _get("llm_single_shot", "byModel", str(value))
        return {"thesis LLM": _counts("thesis LLM", data, "the thesis' 6 levels")} if data else {}
    if axis == "agent":
        return _agent_anchor(agent or str(value), levels or [])
    return {}


def _agent_anchor(agent: str, levels: list[str]) -> dict[str, Anchor]:
    note = "summed over the levels both ran"
    if agent == "single-shot":
        found = [_get("llm_single_shot", "byLevel", lvl) for lvl in levels]
        parts = [p for p in found if p is not None]
        made = _sum("thesis LLM", parts, note)
        return {"thesis LLM": made} if made else {}
    if agent == "ppo":
        found = [_get("ppo_by_level", lvl) or _get("ppo_lvl5_variants", lvl) for lvl in levels]
        parts = [p for p in found if p is not None]
        made = _sum("thesis PPO", parts, note)
        return {"thesis PPO": made} if made else {}
    return {}
