"""Report figures (matplotlib, Agg backend): rates by condition beside the thesis' numbers, and
efficiency. Each function writes one PNG and returns its path (None when there is nothing to draw).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .anchors import ANCHOR_NAMES
from .data import AXES, Episode
from .tables import GroupRow, efficiency_rows

#: How each thesis anchor is drawn: marker, colour.
ANCHOR_STYLE = {
    "thesis LLM": ("D", "black"),
    "thesis PPO": ("^", "tab:blue"),
    "human": ("*", "tab:green"),
}


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def rates_figure(rows: Sequence[GroupRow], metric: str, path: Path, title: str) -> Path | None:
    """Grouped bars (one per agent) with Wilson error bars per value of the axis, a short black
    line on each bar for the same episodes scored by the thesis' rules (what the thesis' numbers
    count), and the thesis' LLM / PPO / human numbers for that value as markers."""
    if not rows:
        return None
    plt = _pyplot()
    values = list(dict.fromkeys(r.value for r in rows))
    agents = list(dict.fromkeys(r.agent for r in rows))
    width = 0.8 / len(agents)  # the agents' bars centred on the value's tick
    fig, ax = plt.subplots(figsize=(max(7.5, 1.1 * len(values) + 3.5), 4.2))
    for i, agent in enumerate(agents):
        xs, ys, lo, hi, thesis_rule = [], [], [], [], []
        for j, value in enumerate(values):
            row = next((r for r in rows if r.agent == agent and r.value == value), None)
            if row is None:
                continue
            rate = row.rate(metric)
            xs.append(j - 0.4 + width * (i + 0.5))
            ys.append(rate.rate)
            lo.append(rate.rate - rate.low)
            hi.append(rate.high - rate.rate)
            thesis_rule.append(row.rate(f"thesis_{metric}").rate)
        ax.bar(xs, ys, width * 0.92, yerr=[lo, hi], capsize=3, label=agent or "ours", alpha=0.85)
        ax.plot(
            xs,
            thesis_rule,
            marker="_",
            markersize=max(8.0, 60 * width),
            color="black",
            linestyle="none",
            markeredgewidth=2,
            label="ours, thesis rule" if i == 0 else None,
        )
    drawn: set[str] = set()
    for j, value in enumerate(values):
        anchors = next(r.anchors for r in rows if r.value == value)
        for offset, source in enumerate(ANCHOR_NAMES):
            a = anchors.get(source)
            value_ = (
                None if a is None else (a.completion if metric == "completion" else a.interaction)
            )
            if value_ is None:
                continue
            marker, colour = ANCHOR_STYLE[source]
            ax.plot(
                [j + (offset - 1) * 0.12],  # on the tick, spread a little per source
                [value_],
                marker=marker,
                color=colour,
                markersize=11 if marker == "*" else 8,
                linestyle="none",
                markeredgecolor="white",
                label=source if source not in drawn else None,
            )
            drawn.add(source)
    ax.set_xticks(range(len(values)))
    ax.set_xticklabels(
        values, rotation=30 if len(values) > 6 else 0, ha="right" if len(values) > 6 else "center"
    )
    ax.set_ylim(0, 1.05)
    ax.set_ylabel(f"{metric} rate (95% Wilson CI)")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), framealpha=0.8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def axis_title(axis: str, metric: str) -> str:
    return f"{metric.capitalize()} by {AXES[axis][1]}"


def steps_ratio_figure(episodes: Sequence[Episode], path: Path) -> Path | None:
    """Box plot of steps / optimal steps of solved episodes, per agent."""
    data = {}
    for label in dict.fromkeys(e.label for e in episodes):
        ratios = [r for e in episodes if e.label == label and (r := e.step_ratio) is not None]
        if ratios:
            data[label] = ratios
    if not data:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(max(5.0, 1.3 * len(data) + 2), 4.0))
    ax.boxplot(list(data.values()), showmeans=True)
    ax.set_xticks(range(1, len(data) + 1))
    ax.set_xticklabels([f"{k}\n(n={len(v)})" for k, v in data.items()])
    ax.axhline(1.0, color="grey", linestyle="--", linewidth=1)
    ax.set_ylabel("steps / optimal steps (solved episodes)")
    ax.set_title("Path efficiency")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def cost_figure(episodes: Sequence[Episode], path: Path) -> Path | None:
    """LLM calls and tokens per solved episode, per agent (agents that made LLM calls)."""
    rows = [r for r in efficiency_rows(episodes) if r["level"] == "all"]
    rows = [r for r in rows if r["llm_calls_per_solved"] is not None or r["solved"] == 0]
    if not rows or all(not r["llm_calls_per_solved"] for r in rows):
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(max(7.0, 1.6 * len(rows) + 3), 3.8))
    labels = [f"{r['agent']}\n({r['solved']}/{r['episodes']} solved)" for r in rows]
    for ax, key, title in (
        (axes[0], "llm_calls_per_solved", "LLM calls per solved episode"),
        (axes[1], "tokens_per_solved", "tokens per solved episode"),
    ):
        heights = [r[key] or 0 for r in rows]
        bars = ax.bar(range(len(rows)), heights, color="tab:purple", alpha=0.8)
        for bar, r in zip(bars, rows, strict=True):
            if r[key] is None:
                ax.annotate(
                    "none solved",
                    (bar.get_x() + bar.get_width() / 2, 0),
                    ha="center",
                    va="bottom",
                    fontsize=7,
                )
        ax.set_xticks(range(len(rows)))
        ax.set_xticklabels(labels, fontsize=8)
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def world_model_figure(episodes: Sequence[Episode], path: Path) -> Path | None:
    """Per memory agent (label): mean precision and recall against the gold rules beside the mean
    share of interaction steps its world model predicts (and leaves unknown), over its episodes."""

    metrics: dict[str, dict[str, list[float]]] = {}
    for e in episodes:
        record = e.record()
        if record is None or record.memory_result is None:
            continue
        result = record.memory_result
        m = metrics.setdefault(
            e.label, {"precision": [], "recall": [], "prediction": [], "unknown": []}
        )
        if result.world_model_precision is not None:
            m["precision"].append(result.world_model_precision)
        m["recall"].append(result.world_model_recall)
        predicted = record.extra.get("world_model_prediction") or {}
        if predicted.get("interaction_accuracy") is not None:
            m["prediction"].append(float(predicted["interaction_accuracy"]))
            m["unknown"].append(float(predicted["unknown_fraction"]))
    if not metrics or not any(m["prediction"] for m in metrics.values()):
        return None
    plt = _pyplot()
    names = ("precision", "recall", "prediction", "unknown")
    labels = list(metrics)
    width = 0.8 / len(names)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.8 * len(labels) + 3), 4.0))
    for i, name in enumerate(names):
        heights = [
            sum(metrics[k][name]) / len(metrics[k][name]) if metrics[k][name] else 0.0
            for k in labels
        ]
        xs = [j - 0.4 + width * (i + 0.5) for j in range(len(labels))]
        ax.bar(xs, heights, width * 0.92, label=name, alpha=0.85)
    ax.set_xticks(range(len(labels)))
    ax.set_xticklabels([f"{k}\n(n={len(metrics[k]['recall'])})" for k in labels], fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("mean over episodes")
    ax.set_title("World model: gold precision / recall vs next-step prediction")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
