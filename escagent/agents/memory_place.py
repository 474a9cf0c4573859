"""Where an agent's memory lives: one rule for every agent and every command.

* ``memory_db=FILE``: that SQLite file, read and written;
* ``memory_db="global"``: the one memory shared by every run of this user (``$ESCAGENT_MEMORY_DB``
  or ``memory.db`` in the user's data folder);
* no ``memory_db`` and ``$ESCAGENT_MEMORY_DB`` set: that file. Setting the variable is the user
  asking for it, as it is for the commands that read or import a memory
  (:func:`escagent.memory.store.chosen_db_path`);
* no ``memory_db`` and no variable: a private in-memory database owned by the agent object,
  carried across the episodes that object plays (a curriculum keeps what earlier levels verified)
  and gone when the process ends. ``memory_db=":memory:"`` asks for it whatever the variable says.

The shared file in the user's data folder is therefore never read or written unless asked for.

Every run says which of these it uses (:meth:`MemoryPlace.describe`; the CLI prints it at the start
of every episode, the record keeps the path).
"""

from __future__ import annotations

import os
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
            raise ValueError(
                "memory_db must be a file, 'global', ':memory:' or left out (then "
                "$ESCAGENT_MEMORY_DB if set, else a private in-memory database)"
            )
        self.requested = memory_db
        #: ``$ESCAGENT_MEMORY_DB`` when it decides (no ``memory_db`` given), read once: every
        #: episode of this agent object uses the same database.
        self.from_env: str | None = None
        if memory_db is None:
            from escagent.memory.store import ENV_DB

            self.from_env = os.environ.get(ENV_DB) or None
        self._private: MemoryStore | None = None  # the MemoryStore of the in-memory case

    @property
    def path(self) -> Path | None:
        """The database file, or None for the private in-memory database."""
        from escagent.memory.store import default_db_path

        if self.from_env is not None:
            return Path(self.from_env).expanduser()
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

    def forget(self) -> None:
        """Drop the private in-memory database, so the next episode starts from an empty one (a
        sweep's episodes are independent of which worker played what before); a file is kept."""
        self._private = None

    def describe(self, name: str) -> str:
        """One line for the user: which memory this run reads and writes, and where."""
        path = self.path
        if path is None:
            return (
                f"memory {name!r}: private, in this process only (kept across this agent's "
                "episodes, lost at exit; --memory-db FILE or $ESCAGENT_MEMORY_DB keeps it, "
                "--memory-db global shares the user's)"
            )
        if self.from_env is not None:
            return (
                f"memory {name!r}: {path} (from $ESCAGENT_MEMORY_DB; --memory-db :memory: for a "
                "private one)"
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
