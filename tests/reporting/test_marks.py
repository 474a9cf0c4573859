"""Colours present and colours never touched, from the typed events."""

from __future__ import annotations

from escagent.env import make

from escagent.reporting import Contacts, Reporter, colours_present, contacts_of
from escagent.types import Blocked, CratePushed, KeyCrateDuplicated, Moved

from .helpers import play, tiny_env


def test_colours_present_in_vocabulary_order() -> None:
    env = make("lvl_13b")
    env.reset(seed=0)
    assert colours_present(env) == [
        "grey",
        "green",
        "orange",
        "pink",
        "blue",
        "yellow",
        "cyan",
        "brown",
    ]


def test_contacts_of_each_event() -> None:
    assert contacts_of(Moved((0, 0), (1, 0), None, None)) == []
    assert contacts_of(Moved((0, 0), (1, 0), "brown", "false_wall")) == [("brown", "entered")]
    assert contacts_of(Blocked((0, 0), (1, 0), "grey", "wall")) == [("grey", "blocked")]
    assert contacts_of(Blocked((0, 0), (1, 0), None, "edge")) == []
    assert contacts_of(Blocked((0, 0), (1, 0), "orange", "crate", "cyan", "key_door")) == [
        ("orange", "pushed"),
        ("cyan", "pushed_into"),
    ]
    push = CratePushed((1, 0), (2, 0), "orange", "pink", "button", None, None)
    assert contacts_of(push) == [("orange", "pushed"), ("pink", "pushed_into")]
    assert contacts_of(KeyCrateDuplicated((1, 0), (2, 0))) == [
        ("purple", "pushed"),
        ("orange", "pushed_into"),
    ]


def test_untouched_colours_shrink_as_the_agent_acts() -> None:
    env = make("lvl_3")
    env.reset(seed=0)
    reporter = Reporter()
    assert reporter.unknown_colours(env) == ["green", "orange", "pink", "blue", "brown"]
    reporter.report(play(env, "FFFF"), env)  # pushes the orange crate once
    assert reporter.unknown_colours(env) == ["green", "pink", "blue", "brown"]
    reporter.report(play(env, "FF"), env)  # onto the pink button
    assert reporter.contacts.how["pink"] == {"pushed_into"}
    assert reporter.marks(env) == (
        "Colours in the level: green, orange, pink, blue, brown. Not touched yet: green, blue, "
        "brown."
    )
    reporter.reset()
    assert reporter.contacts.touched() == []


def test_stay_events_count_as_contacts() -> None:
    env = tiny_env([".kccK", ".....", "....g"], (0, 0))
    contacts = Contacts()
    for step in play(env, "FFFF"):
        contacts.record(step)
    assert contacts.how == {
        "yellow": {"entered"},
        "orange": {"pushed", "pushed_into"},
        "purple": {"pushed", "pushed_into"},
    }
    assert contacts.untouched(env) == ["green"]
