"""The :class:`Reporter`: one object per episode that the closed loop asks for text.

It fixes the mode (colour terms or object names) and the compression once, describes states,
reports executed chunks, and keeps the :class:`~escagent.reporting.marks.Contacts` of the episode
up to date as chunks are reported, so "unknown colours" come for free.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from escagent.types import Snapshot

from . import terms as t
from .events import StepEvents, classify, report_steps
from .marks import Contacts, colours_present, describe_marks
from .state import describe_state

if TYPE_CHECKING:
    from escagent.env import EscGridEnv


class Reporter:
    """Text for the planner, in one fixed vocabulary.

    Args:
        mode: ``"colours"`` (default: the agent sees colours only) or ``"names"`` (ablation).
        compress: compress runs of the same move into one sentence (default) or report each step.
        numbered: prefix event sentences with the chunk's step numbers ("Steps 1-4: ").
    """

    def __init__(
        self, mode: t.ReportMode = "colours", compress: bool = True, numbered: bool = False
    ) -> None:
        self.mode = t.check_mode(mode)
        self.compress = compress
        self.numbered = numbered
        self.contacts = Contacts()

    def describe(self, state: Snapshot | EscGridEnv, coordinates_note: bool = True) -> str:
        """The full state description (see :func:`~escagent.reporting.state.describe_state`)."""
        return describe_state(state, self.mode, coordinates_note)

    def report(
        self, steps: Sequence[StepEvents], after: Snapshot | EscGridEnv | None = None
    ) -> str:
        """The report of one executed chunk; also records the chunk's contacts."""
        for i, events in enumerate(steps, start=1):
            self.contacts.record(classify(i, events).events)
        return report_steps(steps, after, self.mode, self.compress, self.numbered)

    def colours_present(self, state: Snapshot | EscGridEnv) -> list[str]:
        return colours_present(state)

    def unknown_colours(self, state: Snapshot | EscGridEnv) -> list[str]:
        """Colours in ``state`` never touched in the chunks reported so far."""
        return self.contacts.untouched(state)

    def marks(self, state: Snapshot | EscGridEnv) -> str:
        """ "Colours in the level: ...; Not touched yet: ..." for the prompt."""
        return describe_marks(state, self.contacts)

    def reset(self) -> None:
        """Forget the contacts (a new episode)."""
        self.contacts = Contacts()
