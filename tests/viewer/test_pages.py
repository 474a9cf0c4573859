"""The viewer's pages without a browser: sources and their errors, read-only access, escaping,
no path outside PATH, the sweep tables against the report, replay, export and the command."""

from __future__ import annotations

import hashlib
import json
import re
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest
from starlette.testclient import TestClient
from typer.testing import CliRunner

from escagent.cli import app as cli_app
from escagent.experiments.report.data import load_episodes
from escagent.experiments.report.tables import headline
from escagent.viewer import ViewerError, discover
from escagent.viewer.app import make_app
from escagent.viewer.export import export_site
from escagent.viewer.site import Site

from .sample import HOSTILE


def digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


# ------------------------------------------------------------------ sources


def test_missing_and_foreign_files_give_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(ViewerError, match="no such file or folder"):
        discover(tmp_path / "nope.sqlite")
    text = tmp_path / "notes.sqlite"
    text.write_text("not a database")
    with pytest.raises(ViewerError, match="cannot read it as SQLite"):
        discover(text)
    other = tmp_path / "other.db"
    with sqlite3.connect(other) as conn:
        conn.execute("create table things (x)")
    with pytest.raises(ViewerError, match="neither a sweep database"):
        discover(other)
    stray = tmp_path / "stray.json"
    stray.write_text('{"hello": 1}')
    with pytest.raises(ViewerError, match="not an escagent episode record"):
        discover(stray)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ViewerError, match="no episode record, sweep database or memory"):
        discover(empty)


def test_folder_scan_finds_everything_and_skips_foreign_files(sample: Path, tmp_path: Path) -> None:
    sources = discover(sample)
    try:
        assert [s.label for s in sources.sweeps] == ["run/episodes.sqlite"]
        assert len(sources.memories) == 4  # one per explorer episode
        assert [r.label for r in sources.records] == ["episode/record.json"]
    finally:
        sources.close()


def test_nothing_is_written_to_the_sources(sample: Path) -> None:
    before = digest(sample)
    sources = discover(sample)
    site = Site(sources)
    for path in site.pages():
        assert site.render(path) is not None, path
    with pytest.raises(sqlite3.OperationalError, match=r"readonly|read-only|query_only"):
        sources.sweeps[0].conn.execute("delete from episodes")
    sources.close()
    after = {k: v for k, v in digest(sample).items() if not k.endswith(("-shm", "-wal"))}
    assert after == {k: v for k, v in before.items() if not k.endswith(("-shm", "-wal"))}


# ------------------------------------------------------------------ safety


def test_model_text_is_escaped_everywhere(site: Site) -> None:
    for path in site.pages():
        if not path.endswith(".html"):
            continue
        body = site.render(path).body.decode()  # type: ignore[union-attr]
        assert "<script>window.__pwned" not in body, path
        assert "<img src=x" not in body, path
        assert 'onerror="window' not in body, path
    episode = site.render("episode/r0.html").body.decode()  # type: ignore[union-attr]
    assert "&lt;script&gt;window.__pwned = 1&lt;/script&gt;" in episode
    assert HOSTILE not in episode


@pytest.mark.parametrize(
    "path",
    [
        "/../../../../etc/passwd",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/static/../sources.py",
        "/static/%2e%2e%2fsources.py",
        "/static/..%2f..%2f..%2fpyproject.toml",
        "/static/__init__.py",
        "/episode/..%2f..%2fetc%2fpasswd.html",
        "/episode/r0.html/../../run/episodes.sqlite",
        "/run/episodes.sqlite",
        "/episode/record.json",
        "/sweep/s0",
        "/sweep/s9.html",
        "/memory/m0.html",
        "/episode/s0-nokey.html",
        "/templates/base.html",
        "//etc/passwd",
    ],
)
def test_no_path_outside_the_site_is_served(site: Site, path: str) -> None:
    client = TestClient(make_app(site))
    response = client.get(path)
    assert response.status_code == 404, path
    assert "root:" not in response.text and "SQLite format" not in response.text


def test_pages_are_served_with_a_strict_content_security_policy(site: Site) -> None:
    client = TestClient(make_app(site))
    response = client.get("/sweep/s0.html")
    assert response.status_code == 200
    assert "script-src 'self'" in response.headers["content-security-policy"]
    assert client.post("/sweep/s0.html").status_code == 405
    assert client.get("/", follow_redirects=False).headers["location"] == "/index.html"


# ------------------------------------------------------------------ content


def test_sweep_page_matches_the_report(site: Site, sample: Path) -> None:
    view = site.sweep(site.sources.sweeps[0])
    assert (view.headline_headers, view.headline_rows) == headline(
        load_episodes(sample / "run" / "episodes.sqlite")
    )
    models = [c for c in view.comparisons if c.axis == "model"]
    assert len(models) == 1
    walker = models[0]
    assert (walker.a, walker.b, walker.pairs) == ("walker", "stuck", 4)
    assert len(walker.a_only) == 4 and walker.b_only == []
    assert walker.p_value == pytest.approx(0.125)
    body = site.render("sweep/s0.html").body.decode()  # type: ignore[union-attr]
    data = json.loads(re.search(r'id="sweep-data">(.*?)</script>', body).group(1))  # type: ignore[union-attr]
    assert data["sid"] == "s0"
    assert [r[10] for r in data["rows"]] == [e.key for e in view.episodes]
    for e in view.episodes:  # the page links every row to its episode page
        assert site.render(f"episode/s0-{e.key}.html") is not None


def test_replay_rebuilds_every_step(site: Site) -> None:
    from escagent.viewer.episode import replay

    data = site.sources.records[0].data
    result = replay(data)
    assert result.error is None and result.completed
    assert len(result.changes) == len(data["actions"]) == 14
    assert len(result.poses) == 15 and result.poses[-1][:2] == [19, 8]
    assert result.turn_of_step == [1, 1, 1] + [2] * 11
    assert result.events[-1][-1]["kind"] == "goal_reached"


def test_provenance_links_point_at_the_verifying_step(site: Site) -> None:
    from escagent.viewer import memory_view as mv

    mid, (source, memory) = next(iter(site.memory_pages.items()))
    body = site.render(f"memory/{mid}.html").body.decode()  # type: ignore[union-attr]
    for rule, found in mv.discoveries(source, memory).items():
        link = site.provenance_link(found.run_id, found.step)
        assert link is not None and f'href="{link}"' in body
        eid = re.search(r"episode/(.+)\.html", link).group(1)  # type: ignore[union-attr]
        episode = site.render(f"episode/{eid}.html").body.decode()  # type: ignore[union-attr]
        assert rule in episode  # the memory timeline of that episode holds the rule


def test_export_writes_every_page_with_working_relative_links(site: Site, tmp_path: Path) -> None:
    out = tmp_path / "site"
    written = export_site(site, out)
    assert written == len(site.pages())
    for page in out.rglob("*.html"):
        for href in re.findall(r'(?:href|src)="([^"#]+)', page.read_text()):
            assert (page.parent / href).resolve().is_file(), (page, href)


# ------------------------------------------------------------------ the command


def test_view_command_exports_and_reports_bad_paths(sample: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    result = runner.invoke(cli_app, ["view", str(sample / "episode"), "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "episode" / "r0.html").is_file() and "file://" in result.output
    missing = runner.invoke(cli_app, ["view", str(tmp_path / "missing.sqlite")])
    assert missing.exit_code == 2 and "no such file or folder" in missing.output


def test_view_command_serves_and_prints_its_url(sample: Path) -> None:
    import httpx

    escagent = str(Path(sys.executable).with_name("escagent"))
    command = [escagent, "view", str(sample), "--port", "0"]
    with subprocess.Popen(command, stdout=subprocess.PIPE, text=True) as proc:
        try:
            assert proc.stdout is not None
            line = proc.stdout.readline()  # printed once the socket listens
            url = re.search(r"http://127\.0\.0\.1:\d+/", line)
            assert url is not None, line
            response = httpx.get(url.group(0) + "index.html", timeout=60)
            assert response.status_code == 200 and "run/episodes.sqlite" in response.text
        finally:
            proc.terminate()
            proc.wait()


def test_shipped_tiles_are_what_the_environment_draws() -> None:
    import io

    import numpy as np
    from PIL import Image

    from escagent.viewer import tiles

    def pixels(png: bytes) -> np.ndarray:
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))

    shipped, drawn = pixels(tiles.shipped_strip()), pixels(tiles.draw_strip())
    assert shipped.shape == (tiles.TILE, tiles.TILE * len(tiles.tile_index()), 3)
    assert np.array_equal(shipped, drawn), "regenerate: python -m escagent.viewer.tiles"


def test_memory_page_scores_next_step_prediction_per_level(site: Site) -> None:
    from escagent.memory.predict import score_steps

    from escagent.viewer import memory_view as mv

    source, memory = next(iter(site.memory_pages.values()))
    records = mv.rules(source, memory)
    table = mv.gold_table(records, mv.discoveries(source, memory))
    rules = mv.model_rules(records)
    assert table["lvl_1"]["prediction"] == score_steps(rules, mv.traces("lvl_1")).model_dump()
    assert 0 < table["lvl_1"]["prediction"]["steps"] <= mv.TRACE["steps"]
    empty = score_steps([], mv.traces("lvl_1"))
    assert table["lvl_1"]["prediction"]["correct"] >= empty.correct


def test_view_command_warns_when_serving_beyond_this_machine(sample: Path) -> None:
    escagent = str(Path(sys.executable).with_name("escagent"))
    command = [escagent, "view", str(sample), "--host", "0.0.0.0", "--port", "0"]
    with subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    ) as proc:
        try:
            assert proc.stdout is not None and proc.stderr is not None
            line = proc.stdout.readline()  # the warning is written to stderr before this line
            assert "http://0.0.0.0:" in line, line
            assert "warning: listening on 0.0.0.0" in proc.stderr.readline()
        finally:
            proc.terminate()
            proc.wait()


def test_episode_facts_come_from_the_typed_record(site: Site) -> None:
    """The page's world model, provenance id and stop reason are read from the typed
    EpisodeRecord, not from the raw ``extra`` keys its JSON keeps them under."""
    from escagent.agents import make_agent
    from escagent.viewer import episode as ep

    record = make_agent("explorer").run("lvl_3", seed=0)
    record.stop_reason = "step budget spent"
    data = json.loads(record.model_dump_json())
    assert "world_model_rules" in data["extra"] and "memory_result" not in data  # the JSON layout
    facts = ep.typed(data)
    assert facts is not None and facts.memory_result is not None
    rules, origin = ep.given_rules(facts)
    assert rules == record.memory_result.world_model_rules and rules
    assert origin == "the world model at the end of the episode"
    assert ep.run_id(facts) == record.config["run_id"]
    context = site.episode_context(data, "a record", None, "")
    assert context["stop_reason"] == "step budget spent"
    assert [s["rules"] for s in context["data"]["states"]] == [rules]
    html = site._html("episode.html", 1, **context).body.decode()
    assert '<th>stopped because</th><td colspan="9">step budget spent</td>' in html
    broken = {**data, "steps": "many"}  # no valid record: the page shows it without typed facts
    assert ep.typed(broken) is None and ep.given_rules(None) == ([], "")
