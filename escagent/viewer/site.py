"""The viewer's pages: one registry of page kinds, rendered the same way for the live server and
for ``view --out`` (relative links, ``.html`` names, all data in the page), so an exported folder
opens from disk.

Page paths are ``index.html``, ``sweep/<sweep id>.html``, ``episode/<episode id>.html``,
``memory/<memory id>.html`` and ``static/<file>``. Every id is looked up in tables built from the
sources found under PATH; nothing in a request is ever used as a file name, so no path outside
PATH (or the package's own static files) can be served. Templates autoescape everything, and data
for the scripts goes through Jinja's ``tojson`` (which escapes ``<``, ``>``, ``&`` and quotes) and
is written into pages by the scripts with ``textContent`` only.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from typing import Any

import jinja2

from . import episode as ep
from . import memory_view as mv
from . import tiles
from .sources import MemorySource, RecordSource, Sources, SweepSource, ViewerError
from .sweep import SweepView, episode_record, load_sweep, run_ids

_NAME = re.compile(r"^[A-Za-z0-9_-]{1,200}\.html$")
#: The package's static files, by name (the only files the server reads from disk on request).
STATIC: dict[str, str] = {
    "viewer.css": "text/css",
    "viewer.js": "text/javascript",
    "tiles.png": "image/png",  # the frames' tiles (escagent.viewer.tiles)
}
ATLAS = "../static/tiles.png"  # from an episode page


@dataclass
class Page:
    """A rendered page or file."""

    body: bytes
    media_type: str


class Site:
    """Pages over the sources found under PATH (views are computed once, on first use)."""

    def __init__(self, sources: Sources) -> None:
        self.sources = sources
        self.env = jinja2.Environment(
            loader=jinja2.PackageLoader("escagent.viewer", "templates"),
            autoescape=True,
            undefined=jinja2.StrictUndefined,
            trim_blocks=True,
            lstrip_blocks=True,
        )
        self.env.filters["pct"] = lambda v: "" if v is None else f"{v:.0%}"
        self.env.filters["num"] = lambda v, d=2: "" if v is None else f"{v:.{d}f}"
        self._sweeps: dict[str, SweepView] = {}
        self.kinds: dict[str, Callable[[str], Page | None]] = {
            "sweep": self._sweep_page,
            "episode": self._episode_page,
            "memory": self._memory_page,
            "static": self._static,
        }

    # ------------------------------------------------------------------ lookup tables
    def sweep(self, source: SweepSource) -> SweepView:
        if source.id not in self._sweeps:
            self._sweeps[source.id] = load_sweep(source)
        return self._sweeps[source.id]

    @cached_property
    def by_id(self) -> dict[str, SweepSource | MemorySource | RecordSource]:
        s = self.sources
        out: dict[str, SweepSource | MemorySource | RecordSource] = {}
        out.update({x.id: x for x in s.sweeps})
        out.update({x.id: x for x in s.memories})
        out.update({x.id: x for x in s.records})
        return out

    @cached_property
    def memory_pages(self) -> dict[str, tuple[MemorySource, str]]:
        out = {}
        for source in self.sources.memories:
            for i, name in enumerate(mv.memory_names(source)):
                out[f"{source.id}-{i}"] = (source, name)
        return out

    @cached_property
    def run_episodes(self) -> dict[str, str]:
        """Memory provenance run id -> episode id, for provenance links."""
        out: dict[str, str] = {}
        if not self.sources.memories:
            return out
        for sweep in self.sources.sweeps:
            for run_id, key in run_ids(sweep).items():
                out[run_id] = f"{sweep.id}-{key}"
        for record in self.sources.records:
            rid = ep.run_id(ep.typed(record.data))
            if rid:
                out[rid] = record.id
        return out

    @cached_property
    def run_memories(self) -> dict[str, MemorySource]:
        """Provenance run id -> the memory database holding that run's evidence."""
        out: dict[str, MemorySource] = {}
        for source in self.sources.memories:
            for (run_id,) in source.conn.execute("SELECT DISTINCT run_id FROM evidence"):
                out.setdefault(str(run_id), source)
        return out

    def episode_ids(self) -> Iterator[str]:
        for sweep in self.sources.sweeps:
            for e in self.sweep(sweep).episodes:
                yield f"{sweep.id}-{e.key}"
        for record in self.sources.records:
            yield record.id

    def pages(self) -> list[str]:
        """Every page path of the site (what ``view --out`` writes)."""
        out = ["index.html", *(f"static/{name}" for name in STATIC)]
        out += [f"sweep/{s.id}.html" for s in self.sources.sweeps]
        out += [f"memory/{m}.html" for m in self.memory_pages]
        out += [f"episode/{e}.html" for e in self.episode_ids()]
        return out

    # ------------------------------------------------------------------ rendering
    def render(self, path: str) -> Page | None:
        """The page at ``path`` (``None``: there is none, the server answers 404)."""
        path = path.strip("/") or "index.html"
        if path == "index.html":
            return self._html(
                "index.html",
                0,
                sources=self.sources,
                site_memories=lambda s: [(m, v) for m, v in self.memory_pages.items() if v[0] is s],
            )
        kind, sep, name = path.partition("/")
        handler = self.kinds.get(kind)
        if not sep or handler is None or "/" in name:
            return None
        return handler(name)

    def _html(self, template: str, depth: int, **context: Any) -> Page:
        root = "../" * depth
        text = self.env.get_template(template).render(root=root, **context)
        return Page(text.encode("utf-8"), "text/html; charset=utf-8")

    def _static(self, name: str) -> Page | None:
        if name not in STATIC:
            return None
        body = resources.files("escagent.viewer").joinpath("static", name).read_bytes()
        return Page(body, STATIC[name])

    def _id(self, name: str) -> str | None:
        return name[: -len(".html")] if _NAME.match(name) else None

    def _sweep_page(self, name: str) -> Page | None:
        sid = self._id(name)
        source = self.by_id.get(sid or "")
        if not isinstance(source, SweepSource):
            return None
        view = self.sweep(source)
        rows = {"sid": source.id, "rows": [self._row(e, view) for e in view.episodes]}
        return self._html("sweep.html", 1, view=view, sid=source.id, rows=rows)

    @staticmethod
    def _row(e: Any, view: SweepView) -> list[Any]:
        """One row of the sweep page's episode table (the order its script reads)."""
        return [
            e.label, e.model or "", e.level, e.condition(), e.seed, e.completed, e.steps,
            e.step_ratio, e.llm_calls, e.tokens, e.key, bool(view.errors.get(e.key)),
        ]  # fmt: skip

    def _memory_page(self, name: str) -> Page | None:
        mid = self._id(name)
        if mid not in self.memory_pages:
            return None
        source, memory = self.memory_pages[mid]
        records = mv.rules(source, memory)
        found = mv.discoveries(source, memory)
        evidence = mv.evidence(source, memory)
        history = mv.versions(source, memory)
        by_rule: dict[str, list[Any]] = {}
        for item in evidence:
            by_rule.setdefault(item.rule, []).append(item)
        levels = [e.level for e in evidence if e.level]
        data = {
            "level": max(set(levels), key=levels.count) if levels else None,
            "versions": [v.model_dump(mode="json") for v in history],
            "gold": mv.gold_table(records, found),
            "model": mv.model_rules(records),
        }
        return self._html(
            "memory.html",
            1,
            source=source,
            memory=memory,
            records=records,
            found=found,
            evidence=by_rule,
            history=history,
            data=data,
            link=self.provenance_link,
            trace=mv.TRACE,
        )

    def provenance_link(self, run_id: str | None, step: int | None) -> str | None:
        """The episode page (at ``step``) of a memory provenance entry, if that episode is here."""
        eid = self.run_episodes.get(run_id or "")
        if eid is None:
            return None
        return f"../episode/{eid}.html" + (f"#step={step}" if step is not None else "")

    def _episode_page(self, name: str) -> Page | None:
        eid = self._id(name)
        if eid is None:
            return None
        sid, _, key = eid.partition("-")
        source = self.by_id.get(sid)
        row = None
        if isinstance(source, RecordSource) and not key:
            record = source.data
            where = source.label
        elif isinstance(source, SweepSource) and key:
            row = self.sweep(source).episode(key)
            if row is None:
                return None
            try:
                record = episode_record(source, key)
            except ViewerError:
                return None
            where = f"{source.label}, episode {key}"
        else:
            return None
        return self._html("episode.html", 1, **self.episode_context(record, where, row, sid))

    def episode_context(
        self, record: dict[str, Any], where: str, row: Any, sid: str
    ) -> dict[str, Any]:
        replay = ep.replay(record)
        facts = ep.typed(record)
        rid = ep.run_id(facts)
        states: list[dict[str, Any]] = []
        evidence: list[dict[str, Any]] = []
        memory_note = ""
        memory_link = None
        holder = self.run_memories.get(rid or "")
        timeline = mv.timeline(holder, rid or "") if holder is not None else None
        if timeline is not None:
            index = [m for m, (s, n) in self.memory_pages.items()
                     if s is timeline.source and n == timeline.memory]  # fmt: skip
            memory_link = f"../memory/{index[0]}.html" if index else None
            memory_note = f"memory {timeline.memory!r} of {timeline.source.label}"
            states.append(self._state(0, timeline.start_rules, "at the start of the episode"))
            for step, rules, cause in timeline.changes:
                states.append(self._state(step, rules, cause))
            evidence = [e.model_dump(mode="json") for e in timeline.evidence]
        else:
            rules, origin = ep.given_rules(facts)
            if rules:
                states.append(self._state(0, rules, origin))
                memory_note = origin
        data = {
            "atlas": {"tile": tiles.TILE, "index": tiles.tile_index(), "src": ATLAS},
            "replay": replay.__dict__,
            "states": states,
            "evidence": evidence,
            "actions": ep.ACTION_NAMES,
            "executed": [int(a) for a in record.get("actions") or []],
        }
        return {
            "record": record,
            "stop_reason": facts.stop_reason if facts is not None else None,
            "where": where,
            "row": row,
            "sid": sid,
            "turns": ep.turns(record),
            "replay": replay,
            "memory_note": memory_note,
            "memory_link": memory_link,
            "data": data,
        }

    @staticmethod
    def _state(step: int, rules: list[str], cause: str) -> dict[str, Any]:
        return {"step": step, "rules": rules, "cause": cause, "believed": ep.believed(rules)}
