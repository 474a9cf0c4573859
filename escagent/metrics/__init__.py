"""Episode metrics, the thesis' own scoring rules, statistics and the thesis' anchor numbers.

- :mod:`.events`: event-based interaction (which intended discoveries an episode triggered),
  efficiency and :func:`episode_metrics` for any agent's :class:`~escagent.types.EpisodeRecord`.
- :mod:`.thesis`: the thesis-compatible Interaction / Completeness (:func:`thesis_score`).
- :mod:`.recorded`: recorded-run files and their tables in the shape of ``thesis_results.json``.
- :mod:`.stats`: Wilson intervals, chi-square (Yates), z, Fisher and McNemar tests.
- :mod:`.anchors`: the thesis' published numbers bundled with the package.
- :mod:`.matrix`: the thesis' matrix encoding of a state.
"""

from .anchors import anchor, anchor_source, load_anchors, strip_notes
from .events import (
    DETECTORS,
    EpisodeMetrics,
    episode_events,
    episode_metrics,
    interacted,
    interaction,
    replay_events,
    step_ratio,
    triggered,
)
from .matrix import thesis_matrix
from .recorded import (
    Counts,
    RecordedRun,
    RecordedRunsError,
    ScoredRun,
    counts_by,
    load_runs,
    replay_files,
    score_runs,
    tally,
    thesis_tables,
)
from .stats import (
    Comparison,
    Rate,
    chi2_2x2,
    compare,
    fisher_2x2,
    mcnemar,
    mcnemar_by_key,
    mcnemar_paired,
    two_proportion_z,
    wilson,
)
from .thesis import CHECKS, ThesisScore, ThesisState, replay_states, score_states, thesis_score

__all__ = [
    "CHECKS",
    "DETECTORS",
    "Comparison",
    "Counts",
    "EpisodeMetrics",
    "Rate",
    "RecordedRun",
    "RecordedRunsError",
    "ScoredRun",
    "ThesisScore",
    "ThesisState",
    "anchor",
    "anchor_source",
    "chi2_2x2",
    "compare",
    "counts_by",
    "episode_events",
    "episode_metrics",
    "fisher_2x2",
    "interacted",
    "interaction",
    "load_anchors",
    "load_runs",
    "mcnemar",
    "mcnemar_by_key",
    "mcnemar_paired",
    "replay_events",
    "replay_files",
    "replay_states",
    "score_runs",
    "score_states",
    "step_ratio",
    "strip_notes",
    "tally",
    "thesis_matrix",
    "thesis_score",
    "thesis_tables",
    "triggered",
    "two_proportion_z",
    "wilson",
]
