"""Where an agent's memory lives: one rule for every agent that keeps a memory.

* no ``memory_db``: a private in-memory database owned by the agent object, carried across the
  episodes that object plays (a curriculum keeps what earlier levels verified) and gone when the
  process ends;
* ``memory_db=FILE``: that SQLite file, read and written;
* ``memory_db="global"``: the one memory shared by every run of this user (``$ESCAGENT_MEMORY_DB``
  or ``memory.db`` in the user's data folder), only when asked for by name.

Every run says which of these it uses (:meth:`MemoryPlace.describe`; the CLI prints it at the start
of every episode, the record keeps the path).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from escagent.memory.store import MemoryStore

#: The ``memory_db`` value that selects the user's shared memory database.
GLOBAL = "global"
IN_MEMORY = ":memory:"


class MemoryPlace:
    """The memory database one agent object reads and writes (see the module docstring)."""

    def __init__(self, memory_db: str | Path | None) -> None:
        if memory_db is not None and not str(memory_db).strip():
            raise ValueError("memory_db must be a file, 'global' or left out (in-memory)")
        self.requested = memory_db
        self._private: MemoryStore | None = None  # the MemoryStore of the in-memory case

    @property
    def path(self) -> Path | None:
        """The database file, or None for the private in-memory database."""
        from escagent.memory.store import default_db_path

        if self.requested is None or str(self.requested) == IN_MEMORY:
            return None
        if str(self.requested) == GLOBAL:
            return default_db_path()
        return Path(self.requested).expanduser()

    def db(self) -> Path | MemoryStore:
        """What :meth:`escagent.memory.Memory.open` takes: the file, or the private store (made
        once, so that every episode of this agent sees the same in-memory database)."""
        path = self.path
        if path is not None:
            return path
        if self._private is None:
            from escagent.memory.store import MemoryStore

            self._private = MemoryStore(IN_MEMORY)
        return self._private

    def describe(self, name: str) -> str:
        """One line for the user: which memory this run reads and writes, and where."""
        path = self.path
        if path is None:
            return (
                f"memory {name!r}: private, in this process only (kept across this agent's "
                "episodes, lost at exit; --memory-db FILE keeps it, --memory-db global shares "
                "the user's)"
            )
        if str(self.requested) == GLOBAL:
            return f"memory {name!r}: the shared global memory {path}"
        return f"memory {name!r}: {path}"


def nlwm_source(nlwm: object) -> str | None:
    """Where a ``memory:`` world model condition (``--nlwm memory:...``) reads from, as one line
    for the start of a run; None for any other condition. Raises ``ValueError`` saying how to
    name a database when the condition names none (see
    :func:`escagent.memory.store.chosen_db_path`)."""
    if not (isinstance(nlwm, str) and nlwm.startswith("memory:")):
        return None
    from escagent.memory.sources import describe_source

    return describe_source(nlwm)
