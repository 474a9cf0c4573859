"""``escagent report``: a folder of tables, figures and media from one or more sweep databases.

Layout of the folder::

    README.md                      index: headline table, what is where, the thesis source
    headline.md / headline.csv     completion by level and agent beside the thesis' numbers
    tables/by_<axis>.{md,csv}      completion + interaction by level, world model, encoding,
                                   prompt, model and agent (Wilson 95% CIs, thesis columns)
    tables/lvl5_variants.{md,csv}  the goal-shift experiment's levels (when present)
    tables/efficiency.{md,csv}     steps/optimal, LLM calls and tokens per solved episode
    tables/comparisons.{md,csv}    two-condition tests (chi-square Yates, Fisher, McNemar)
    figures/*.png                  the same as charts, thesis numbers drawn as markers
    media/gifs/<level>/*.gif       one animation per episode
    media/overlays/<level>/*.png   all episodes of a level and condition over its first frame
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from escagent.metrics import anchor_source

from .anchors import LVL5_VARIANTS
from .comparisons import comparisons_table
from .data import AXES, Episode, attach_optimal, load_episodes
from .figures import (
    axis_title,
    cost_figure,
    rates_figure,
    steps_ratio_figure,
    world_model_figure,
)
from .media import episode_gifs, overlays
from .tables import (
    efficiency_table,
    group_rows,
    headline,
    markdown_table,
    rates_table,
    world_model_table,
    write_table,
)

__all__ = ["Report", "ReportError", "build_report", "load_episodes"]


class ReportError(ValueError):
    """Nothing to report (an empty database) or an unusable source."""


@dataclass
class Report:
    """What :func:`build_report` wrote."""

    out: Path
    episodes: int
    headline_headers: list[str]
    headline_rows: list[list[str]]
    tables: list[Path] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    gifs: list[Path] = field(default_factory=list)
    overlays: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def build_report(
    source: str | Path,
    out: str | Path | None = None,
    *,
    experiment: str | None = None,
    media: bool = True,
    gif_frames: int = 60,
    progress: Callable[[str], None] | None = None,
) -> Report:
    """Write the report folder for the database(s) at ``source`` (see the module docstring)."""
    say = progress or (lambda message: None)
    episodes = load_episodes(source, experiment)
    if not episodes:
        which = f" of experiment {experiment!r}" if experiment else ""
        raise ReportError(f"{source}: no finished episodes{which} to report on")
    src = Path(source)
    out_dir = Path(out) if out is not None else (src.parent if src.is_file() else src) / "report"
    tables_dir, figures_dir = out_dir / "tables", out_dir / "figures"
    report = Report(out_dir, len(episodes), *headline(episodes))
    say(f"{len(episodes)} episodes -> {out_dir}")

    say("optimal step counts (the oracle's plan of each solved level)")
    note = attach_optimal(episodes, _throttled(say, "optimal plans"))
    if note:
        report.notes.append(note)
    for axis in AXES:
        rows = group_rows(episodes, axis)
        if not rows:
            continue
        say(f"table and figures by {AXES[axis][1]}")
        report.tables.append(
            rates_table(
                tables_dir, rows, f"by_{axis}", f"Completion and interaction by {AXES[axis][1]}"
            )[1]
        )
        if len({r.value for r in rows}) < 2:  # one bar group: the table says it all
            report.notes.append(f"no figure by {AXES[axis][1]}: the sweep has one value of it")
            continue
        for metric in ("completion", "interaction"):
            made = rates_figure(
                rows, metric, figures_dir / f"{metric}_by_{axis}.png", axis_title(axis, metric)
            )
            if made:
                report.figures.append(made)
    variants = [e for e in episodes if e.level in LVL5_VARIANTS]
    if {e.level for e in variants} - {"lvl_5"}:
        rows = group_rows(variants, "level", variants=True)
        report.tables.append(
            rates_table(tables_dir, rows, "lvl5_variants", "lvl_5 and its goal-shift variants")[1]
        )
        for metric in ("completion", "interaction"):
            made = rates_figure(
                rows,
                metric,
                figures_dir / f"{metric}_lvl5_variants.png",
                f"{metric.capitalize()} on lvl_5 and its goal-shift variants",
            )
            if made:
                report.figures.append(made)
    say("efficiency, world-model and comparison tables and figures")
    report.tables.append(efficiency_table(tables_dir, episodes, note))
    world_models = world_model_table(tables_dir, episodes)
    if world_models:
        report.tables.append(world_models)
    compared = comparisons_table(tables_dir, episodes)
    if compared:
        report.tables.append(compared)
    for made in (
        steps_ratio_figure(episodes, figures_dir / "efficiency_steps_per_optimal.png"),
        cost_figure(episodes, figures_dir / "efficiency_llm_cost.png"),
        world_model_figure(episodes, figures_dir / "world_model_prediction.png"),
    ):
        if made:
            report.figures.append(made)
    say(f"{len(report.tables)} tables, {len(report.figures)} figures")
    if media:
        say("overlays (every episode replayed, one picture per level and condition)")
        report.overlays = overlays(
            episodes, out_dir / "media" / "overlays", progress=_throttled(say, "overlays")
        )
        say(f"{len(report.overlays)} overlays; writing {len(episodes)} GIFs")
        report.gifs = episode_gifs(
            episodes, out_dir / "media" / "gifs", gif_frames, progress=_throttled(say, "GIFs")
        )
    _write_index(report, episodes)
    return report


#: How the report's two interaction rates differ (they can be 100% and 0% for one agent).
INTERACTION_NOTE = (
    "`interaction` (ours, event-based) counts an episode when any step caused an object event "
    "(a crate pushed, a button pressed, a door opened, a key picked up); `thesis_interaction` "
    "(the short black line on each bar) applies the thesis' state-based rule: the episode's "
    "states must show the level's intended interaction (e.g. the crate on the button). A PPO "
    "agent that bumps crates around on lvl_3 without ever pressing the button scores 100% on "
    "the first and 0% on the second."
)


def _throttled(say: Callable[[str], None], what: str) -> Callable[..., None]:
    """A ``progress(done, total[, name])`` callback saying ``what: done/total (name)`` about ten
    times over the whole step, and at its end."""

    def progress(done: int, total: int, name: str = "") -> None:
        step = max(1, total // 10)
        if done % step == 0 or done == total:
            say(f"{what}: {done}/{total}" + (f" ({name})" if name else ""))

    return progress


def _write_index(report: Report, episodes: list[Episode]) -> None:
    out = report.out
    csv_rows = [
        dict(zip(report.headline_headers, row, strict=True)) for row in report.headline_rows
    ]
    write_table(
        out,
        "headline",
        "Completion by level and agent",
        csv_rows,
        report.headline_headers,
        report.headline_rows,
        [
            "ours: rate [Wilson 95% CI]; thesis: published counts "
            "(escagent/data/thesis_results.json)"
        ],
    )
    experiments = sorted({e.experiment for e in episodes})
    lines = [
        "# Sweep report",
        "",
        f"{len(episodes)} episodes of {', '.join(experiments)}.",
        "",
        "## Completion by level and agent",
        "",
        markdown_table(report.headline_headers, report.headline_rows),
        "## Two interaction measures",
        "",
        INTERACTION_NOTE,
        "",
        "## Contents",
        "",
        *(f"- [{p.relative_to(out)}]({p.relative_to(out)})" for p in report.tables),
        *(f"- ![{p.stem}]({p.relative_to(out)})" for p in report.figures),
    ]
    if report.gifs or report.overlays:
        lines.append(
            f"- media/: {len(report.gifs)} episode GIFs, {len(report.overlays)} overlays "
            "(all episodes of a level and condition over its initial frame)"
        )
    lines += ["", "## Notes", "", f"- Thesis numbers: {anchor_source()}"]
    lines += [f"- {n}" for n in report.notes]
    (out / "README.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
