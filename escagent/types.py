"""Types that cross a module boundary, in one place.

The environment emits :class:`Event` objects from every ``step``; the reporter, the metrics and the
discovery verifier read them, and nothing re-derives them from strings or grid diffs. Events are
small frozen dataclasses (cheap enough for the environment's hot path) with a ``kind`` tag and a
``to_dict`` for JSON records; inside records they are :data:`RecordedEvent`, a pydantic union
discriminated on that tag.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Literal, TypeAlias, Union

from pydantic import (
    BaseModel,
    Discriminator,
    Field,
    PlainSerializer,
    SerializerFunctionWrapHandler,
    Tag,
    TypeAdapter,
    model_serializer,
    model_validator,
)

Pos = tuple[int, int]


@dataclass(frozen=True, slots=True)
class Event:
    """Base class of everything the environment reports about one step."""

    kind: ClassVar[str] = "event"

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out


@dataclass(frozen=True, slots=True)
class Turned(Event):
    """The agent turned in place (directions: 0 right, 1 down, 2 left, 3 up)."""

    kind: ClassVar[str] = "turned"
    from_dir: int
    to_dir: int


@dataclass(frozen=True, slots=True)
class Moved(Event):
    """The agent moved one cell; ``entered`` is what it now stands on (None: empty floor)."""

    kind: ClassVar[str] = "moved"
    from_pos: Pos
    to_pos: Pos
    entered_colour: str | None
    entered_object: str | None


@dataclass(frozen=True, slots=True)
class Blocked(Event):
    """Moving forward did nothing. ``at`` is the cell that stopped the agent (``object`` "edge"
    when it lies outside the grid); for a crate that would not move, ``beyond`` names what was
    behind it."""

    kind: ClassVar[str] = "blocked"
    agent_pos: Pos
    at: Pos
    colour: str | None
    object: str
    beyond_colour: str | None = None
    beyond_object: str | None = None


@dataclass(frozen=True, slots=True)
class CratePushed(Event):
    """A crate moved from ``from_pos`` to ``to_pos``. ``covered`` is what it now hides,
    ``uncovered`` what reappeared where it stood (None: empty floor)."""

    kind: ClassVar[str] = "crate_pushed"
    from_pos: Pos
    to_pos: Pos
    colour: str
    covered_colour: str | None
    covered_object: str | None
    uncovered_colour: str | None
    uncovered_object: str | None


@dataclass(frozen=True, slots=True)
class ButtonPressed(Event):
    """A crate arrived on a button (standing on it does not press it)."""

    kind: ClassVar[str] = "button_pressed"
    at: Pos


@dataclass(frozen=True, slots=True)
class ButtonReleased(Event):
    """A crate left a button."""

    kind: ClassVar[str] = "button_released"
    at: Pos


@dataclass(frozen=True, slots=True)
class DoorsOpened(Event):
    """Button doors that changed from closed to open at this step."""

    kind: ClassVar[str] = "doors_opened"
    positions: tuple[Pos, ...]


@dataclass(frozen=True, slots=True)
class DoorsClosed(Event):
    """Button doors that changed from open to closed at this step."""

    kind: ClassVar[str] = "doors_closed"
    positions: tuple[Pos, ...]


@dataclass(frozen=True, slots=True)
class KeyPickedUp(Event):
    """The agent walked into a key and now carries it (it is drawn purple)."""

    kind: ClassVar[str] = "key_picked_up"
    at: Pos


@dataclass(frozen=True, slots=True)
class KeyDoorOpened(Event):
    """A key door disappeared, opened ``by`` the agent carrying a key or by a pushed key crate."""

    kind: ClassVar[str] = "key_door_opened"
    at: Pos
    by: str  # "agent" | "key_crate"
    crate_pos: Pos | None = None


@dataclass(frozen=True, slots=True)
class KeyCrateMade(Event):
    """A crate became a key crate: it absorbed the key it was pushed into (``how`` "key_absorbed",
    ``key_pos`` where the key was) or the agent's carried key (``how`` "carried_key")."""

    kind: ClassVar[str] = "key_crate_made"
    at: Pos
    how: str  # "key_absorbed" | "carried_key"
    key_pos: Pos | None = None


@dataclass(frozen=True, slots=True)
class CarriedKeyUsedUp(Event):
    """The agent pushed a key crate into a crate while carrying a key: the key is gone and the
    crate, already a key crate, stays one."""

    kind: ClassVar[str] = "carried_key_used_up"
    at: Pos


@dataclass(frozen=True, slots=True)
class KeyCrateDuplicated(Event):
    """A key crate pushed into an orange crate turned that crate into a key crate too."""

    kind: ClassVar[str] = "key_crate_duplicated"
    source: Pos
    target: Pos


@dataclass(frozen=True, slots=True)
class GoalReached(Event):
    """The agent stepped onto the goal; the episode terminates."""

    kind: ClassVar[str] = "goal_reached"
    at: Pos


#: Event kinds a plain move or turn produces; anything else surprises the actor.
MOVE_EVENTS: frozenset[str] = frozenset({"turned", "moved"})


@dataclass(frozen=True, slots=True)
class PlannedStep:
    """One environment action of a compiled chunk, with the event kinds it is expected to cause
    (the actor stops the chunk at any other) and the requested item it came from."""

    action: int
    expects: frozenset[str] = MOVE_EVENTS
    origin: str = ""


EVENT_TYPES: dict[str, type[Event]] = {
    cls.kind: cls
    for cls in (
        Turned,
        Moved,
        Blocked,
        CratePushed,
        ButtonPressed,
        ButtonReleased,
        DoorsOpened,
        DoorsClosed,
        KeyPickedUp,
        KeyDoorOpened,
        KeyCrateMade,
        CarriedKeyUsedUp,
        KeyCrateDuplicated,
        GoalReached,
    )
}


def _kind_of(value: Any) -> str | None:
    """The discriminator of :data:`RecordedEvent`: an event's ``kind`` (a dict's ``"kind"`` key)."""
    if isinstance(value, dict):
        kind = value.get("kind")
        return kind if isinstance(kind, str) else None
    return getattr(value, "kind", None)


def _event_out(value: Event) -> dict[str, Any]:
    return value.to_dict()


if TYPE_CHECKING:  # to a type checker, a recorded event is an Event
    RecordedEvent: TypeAlias = Event
else:
    #: An event inside a record: a pydantic discriminated union of the :data:`EVENT_TYPES`, tagged
    #: by ``kind``. In memory it is the typed, frozen :class:`Event` (the environment's own object
    #: is kept, not copied); in JSON and ``model_dump`` it is exactly :meth:`Event.to_dict`, and
    #: JSON read back validates each event against its kind's fields (lists become tuples again),
    #: so an unknown kind or a missing field is an error that names it.
    RecordedEvent = Annotated[
        Union[tuple(Annotated[cls, Tag(kind)] for kind, cls in EVENT_TYPES.items())],  # noqa: UP007
        Discriminator(
            _kind_of,
            custom_error_type="event_kind",
            custom_error_message=f"not an event: expected a kind of {', '.join(EVENT_TYPES)}",
        ),
        PlainSerializer(_event_out, return_type=dict[str, Any]),
    ]

_EVENT: TypeAdapter[Event] = TypeAdapter(RecordedEvent)


def event_from_dict(data: dict[str, Any]) -> Event:
    """Rebuild an event from :meth:`Event.to_dict` output, validated as :data:`RecordedEvent`
    (a ``pydantic.ValidationError``, a ``ValueError``, names an unknown kind or a bad field)."""
    return _EVENT.validate_python(data)


# --------------------------------------------------------------------------- perceived state


@dataclass(frozen=True, slots=True)
class Snapshot:
    """What an agent can perceive of one state, without the environment object.

    The reporter describes it, and planners over the agent's believed world can read it. ``cells``
    maps every non-empty cell to its :mod:`escagent.vocab` kind (the agent is not a cell);
    ``covered`` maps a crate's cell to the kind it hides (seen when the crate slid onto it).
    """

    width: int
    height: int
    cells: dict[Pos, str]
    agent_pos: Pos
    agent_dir: int  # 0 right, 1 down, 2 left, 3 up
    carrying: str | None = None  # kind of the carried object ("key") or None
    covered: dict[Pos, str] = dataclasses.field(default_factory=dict)

    def in_grid(self, pos: Pos) -> bool:
        return 0 <= pos[0] < self.width and 0 <= pos[1] < self.height


# --------------------------------------------------------------------------- run records
# Records are pydantic models: they cross process boundaries (sweep workers), go into SQLite and
# JSON, and every agent (single-shot, feedback, discovery, oracle, explorer, random) fills the same
# ones, so runs compare directly.


class LLMCall(BaseModel):
    """One model call as the backends record it."""

    backend: str
    model: str
    messages: list[dict[str, str]]
    schema_name: str | None = None
    raw: str = ""
    parsed: dict[str, Any] | None = None
    error: str | None = None
    error_kind: str | None = None  # e.g. "invalid_json", "schema", "empty", "timeout"
    input_tokens: int = 0
    output_tokens: int = 0
    latency_s: float = 0.0
    retries: int = 0
    cached: bool = False
    server: str | None = None  # the server that answered (remote backends)
    wait_s: float = 0.0  # seconds waited between attempts (backoff, Retry-After)
    throttled: int = 0  # attempts the server turned away (timeout, HTTP 429/5xx, connection)
    # The sampling settings the model was actually sent on the last attempt (temperature, seed,
    # max_tokens); a setting the backend could not send is absent, so this, not the agent's
    # call options, says what the model saw.
    sampling: dict[str, Any] = Field(default_factory=dict)


class Budgets(BaseModel):
    """Limits of one closed-loop episode; whichever runs out first ends it."""

    env_steps: int = Field(default=300, gt=0)
    llm_calls: int = Field(default=40, gt=0)
    tokens: int = Field(default=500_000, gt=0)
    chunk: int = Field(default=12, gt=0, description="most actions or skills per reply")

    def left(self, steps: int, calls: int, tokens: int) -> dict[str, int]:
        return {
            "env_steps": self.env_steps - steps,
            "llm_calls": self.llm_calls - calls,
            "tokens": self.tokens - tokens,
        }


class TurnRecord(BaseModel):
    """One planner turn of a closed-loop agent (a single-shot episode has exactly one)."""

    index: int
    call: LLMCall | None = None
    reasoning: str = ""
    requested: list[Any] = Field(default_factory=list)  # actions/skills as the planner gave them
    actions: list[int] = Field(default_factory=list)  # what the environment executed, 0/1/2
    events: list[RecordedEvent] = Field(default_factory=list)
    report: str = ""
    invalid: list[str] = Field(default_factory=list)  # what was rejected and why
    stopped_early: str | None = None


class MemoryResult(BaseModel):
    """A memory agent's world model at the end of an episode, scored against the level's gold
    rules (:meth:`escagent.memory.Memory.result`): :attr:`EpisodeRecord.memory_result`. In the
    record's JSON its fields sit in ``extra`` under these names, which sweeps, reports and the
    viewer query."""

    world_model_precision: float | None  # None when nothing about the level was discovered
    world_model_recall: float
    gold_missing: list[str]
    gold_verified_at: list[dict[str, Any]]
    world_model: str
    world_model_rules: list[str]
    memory: str
    memory_db: str


class OracleFacts(BaseModel):
    """What the oracle's record says about its plan (:attr:`EpisodeRecord.oracle`): proven
    shortest or not, the proven lower bound, the search's time and size, and why it stopped. In
    the record's JSON they sit in ``extra`` as ``oracle_<field>``."""

    optimal: bool
    lower_bound: int | None
    search_seconds: float
    configurations: int
    reason: str

    def to_extra(self) -> dict[str, Any]:
        """The flat keys of the record's JSON ``extra``."""
        return {f"oracle_{name}": value for name, value in self.model_dump().items()}

    @classmethod
    def from_extra(cls, extra: dict[str, Any]) -> OracleFacts | None:
        """Read back :meth:`to_extra`'s keys (popped from ``extra``); None when they are absent."""
        keys = [f"oracle_{name}" for name in cls.model_fields]
        if not set(keys) <= extra.keys():
            return None
        return cls.model_validate(
            {name: extra.pop(key) for name, key in zip(cls.model_fields, keys, strict=True)}
        )


#: Called after every turn of an episode (live CLI display, progress bars).
TurnObserver = Callable[[TurnRecord], None]

#: The typed fields of :class:`EpisodeRecord` that its JSON writes inside ``extra``, in the order
#: they are written there (lists of rule texts; the two result models follow them).
_LISTED_IN_EXTRA = ("stop_reason", "discoveries", "retracted", "tests")


class EpisodeRecord(BaseModel):
    """The summary every agent returns; ``escagent run --format json`` prints it.

    Besides the common fields, an agent's own results are typed fields: ``stop_reason`` (closed
    loops), ``discoveries``/``retracted`` (memory agents; ``tests``: the explorer's tests),
    ``memory_result`` (memory agents) and ``oracle`` (the oracle); None where an agent has none.
    Anything else an agent adds goes into ``extra``.

    The JSON layout predates the typed fields and is kept byte for byte: they are written inside
    ``extra`` under their flat keys (``stop_reason``, ``discoveries``, ``retracted``, ``tests``,
    the :class:`MemoryResult` fields, ``oracle_<field>``), first and in that order, followed by the
    untyped ``extra`` keys in their order. Sweeps query those keys with ``json_extract`` and
    reports read them, and every record written before still loads: validation moves the keys
    out of ``extra`` into the typed fields.
    """

    level: str
    agent: str
    seed: int | None = None
    completed: bool
    steps: int
    actions: list[int]
    plan: str = ""
    llm_calls: int = 0
    input_tokens: int = 0
    output_tokens: int = 0
    seconds: float = 0.0
    turns: list[TurnRecord] = Field(default_factory=list)
    budgets: dict[str, Any] = Field(default_factory=dict)
    config: dict[str, Any] = Field(default_factory=dict)
    interaction: dict[str, bool] = Field(default_factory=dict)
    error: str | None = None
    extra: dict[str, Any] = Field(default_factory=dict)
    stop_reason: str | None = None  # why a closed-loop episode ended
    discoveries: list[str] | None = None  # rules the memory verified during this episode
    retracted: list[str] | None = None  # rules the memory retracted during this episode
    tests: list[str] | None = None  # the explorer's tests, in the order it ran them
    memory_result: MemoryResult | None = None
    oracle: OracleFacts | None = None

    @model_validator(mode="before")
    @classmethod
    def _typed_out_of_extra(cls, data: Any) -> Any:
        """JSON (and records written before the typed fields) hold them in ``extra``."""
        if not isinstance(data, dict) or not isinstance(data.get("extra"), dict):
            return data
        extra = dict(data["extra"])
        data = {**data, "extra": extra}
        for name in _LISTED_IN_EXTRA:
            if name in extra:
                data.setdefault(name, extra.pop(name))
        if set(MemoryResult.model_fields) <= extra.keys():
            memory = {name: extra.pop(name) for name in MemoryResult.model_fields}
            data.setdefault("memory_result", memory)
        oracle = OracleFacts.from_extra(extra)
        if oracle is not None:
            data.setdefault("oracle", oracle)
        return data

    @model_serializer(mode="wrap")
    def _typed_into_extra(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """Write the typed fields inside ``extra`` (the layout in the class docstring)."""
        out: dict[str, Any] = handler(self)
        if "extra" not in out:  # dumped without ``extra`` (``include=``): the fields stay apart
            return out
        typed: dict[str, Any] = {}
        for name in _LISTED_IN_EXTRA:
            value = out.pop(name, None)
            if value is not None:
                typed[name] = value
        for name, prefix in (("memory_result", ""), ("oracle", "oracle_")):
            value = out.pop(name, None)
            if value is not None:
                typed.update({f"{prefix}{key}": item for key, item in value.items()})
        extra = out["extra"]
        clash = (typed.keys() | set(_LISTED_IN_EXTRA)) & extra.keys()
        if clash:
            raise ValueError(
                f"record.extra holds {', '.join(sorted(clash))}, typed fields of EpisodeRecord: "
                "set record.stop_reason, .discoveries, .memory_result, ... instead"
            )
        out["extra"] = {**typed, **extra}
        return out


class TrainLevel(BaseModel):
    """A generated training level as ``escagent train data`` recorded it."""

    name: str
    signature: str  # :func:`escagent.levels.generate.signature` of its grid
    mechanics: list[str]
    size: str
    optimal_steps: int | None = None
    text: str  # the level file's text (it can be written back with ``Level.to_text``)


class TrainExample(BaseModel):
    """One decision of an expert episode: the exact planner messages and the reply text that
    picks the expert's option."""

    messages: list[dict[str, str]]
    reply: str
    level: str
    signature: str
    condition: str
    expert: str
    history: int
    seed: int
    turn: int
    choice: int
    options: int
    #: The option that ran instead of the expert's (``train data --noise``); None: the expert's.
    ran: int | None = None


class TrainManifest(BaseModel):
    """The first line of a training-data file: how it was made and what it holds."""

    kind: Literal["escagent-train-data"] = "escagent-train-data"
    format: int = 1
    command: str
    escagent_version: str
    seed: int
    generator: dict[str, Any]
    conditions: dict[str, str]  # condition -> expert
    histories: list[int]
    levels: list[TrainLevel]
    #: Probability that a turn ran a random other option instead of the expert's (DART-style).
    noise: float = 0.0
    episodes: int = 0
    kept_episodes: int = 0
    dropped: dict[str, int] = Field(default_factory=dict)
    examples: int = 0
