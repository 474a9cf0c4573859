"""An explorer re-run on an already-filled memory (issue 18 measured 0.4 s -> 8.3 s -> 16.8 s
over successive re-runs). Every re-run does the same work: it tests nothing once everything is
known, plans to the goal once and plays the same episode; what grows with the memory is only its
evidence log, one row per judged interaction. The time went into test searches that spend their
whole budget on situations no plan can reach (a key crate meeting the only key, on lvl_9): a
colour-count proof (:mod:`escagent.planning.reachable`) skips them, so they are counted here."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from escagent.agents import make_agent
from escagent.planning import believed, probes


def _evidence(db: Path) -> int:
    with sqlite3.connect(db) as conn:
        return int(conn.execute("select count(*) from evidence").fetchone()[0])


def test_reruns_on_a_filled_memory_repeat_the_same_episode(tmp_path: Path) -> None:
    db = tmp_path / "m.sqlite"
    first = make_agent("explorer", memory_db=str(db), max_steps=300).run("lvl_3", seed=0)
    assert first.completed and first.discoveries
    # the second run may still test what the first had no reason to (58 steps, then 26)
    make_agent("explorer", memory_db=str(db), max_steps=300).run("lvl_3", seed=0)
    records, growth = [], []
    for _ in range(3):
        before = _evidence(db)
        record = make_agent("explorer", memory_db=str(db), max_steps=300).run("lvl_3", seed=0)
        growth.append(_evidence(db) - before)
        records.append(record)
    assert all(r.completed and not r.discoveries for r in records)
    assert {tuple(r.actions) for r in records} == {tuple(records[0].actions)}
    assert len(records[0].actions) < len(first.actions)  # it knows: no tests left
    assert len(set(growth)) == 1  # the same evidence per re-run, not more and more


def test_reruns_do_not_spend_searches_on_what_cannot_come_up(tmp_path: Path) -> None:
    db = tmp_path / "m.sqlite"
    spent: list[int] = []  # per episode: test searches that used their whole budget in vain

    def counted(*args: object, **kwargs: object) -> believed.Found | None:
        stats = believed.SearchStats()
        found = believed.search(*args, **{**kwargs, "stats": stats})  # type: ignore[arg-type]
        if found is None and not stats.exhausted:
            spent[-1] += 1
        return found

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(probes, "search", counted)
        records = []
        for _ in range(4):
            spent.append(0)
            records.append(make_agent("explorer", memory_db=str(db)).run("lvl_9", seed=0))
    assert all(r.completed for r in records)
    assert not records[-1].discoveries  # the memory is full: nothing new to verify
    # before the proof: 0, 3, 5, 6 (press purple pink, key crate + key, two keys, ... each ~1 s);
    # what is left are pushes of a key crate into the doors, reachable but deeper than the budget
    assert spent[0] == 0 and spent[-1] <= 2 and spent[-1] == spent[-2]
