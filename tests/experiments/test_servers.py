"""Several servers per model: per-server concurrency, adaptive allowance, a down server's episodes
moved to the others, every call recorded with its server; token cost and ``--cost-limit``."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import pytest

from escagent.experiments import EpisodeStore, expand, parse_config, run_sweep
from escagent.experiments.dispatch import CostGuard, Dispatcher
from escagent.experiments.routing import DOWN_AFTER, Router
from escagent.types import EpisodeRecord
from tests.backends.ollama_standin import Behaviour, StandIn, standin_server

from .conftest import RIGHT_14, scripted_model

REPLY = Behaviour(content=json.dumps(RIGHT_14))


def _grid(servers: list[Any], seeds: int = 3, **model: Any) -> dict[str, Any]:
    return {
        "name": "routed",
        "levels": ["lvl_1", "lvl_5"],
        "seeds": {"start": 0, "count": seeds},
        "agents": ["single-shot"],
        "axes": {
            "models": [
                {
                    "label": "tiny",
                    "backend": "ollama",
                    "model": "tiny:1b",
                    "servers": servers,
                    **model,
                }
            ]
        },
    }


@pytest.fixture
def three() -> Iterator[list[StandIn]]:
    with ExitStack() as stack:
        yield [stack.enter_context(standin_server(["tiny:1b"], default=REPLY)) for _ in range(3)]


# ----------------------------------------------------------------------------- the router


def _router(*limits: int) -> tuple[Router, list[Any]]:
    servers = [
        {"url": f"http://127.0.0.1:{9000 + i}", "max_concurrency": n} for i, n in enumerate(limits)
    ]
    config = parse_config(_grid(servers, seeds=8))
    units = [[c] for c in expand(config)]
    clock = [0.0]
    router = Router.from_config(config)
    router.clock = lambda: clock[0]
    return router, units


def test_routes_respect_max_concurrency_and_balance() -> None:
    router, units = _router(2, 1)
    routes = [router.route(u) for u in units[:4]]
    assert [r.url[-4:] if r else None for r in routes] == ["9000", "9001", "9000", None]


def test_throttling_halves_the_allowance_and_clean_episodes_raise_it() -> None:
    router, units = _router(4)
    server = router.pools["tiny"][0]
    route = router.route(units[0])
    assert route is not None
    router.release(route, "done", {"throttled": 2})
    assert server.slots == 2
    router.release(router.route(units[1]) or route, "done", {"throttled": 1})
    assert server.slots == 1
    for unit in units[2:8]:
        router.release(router.route(unit) or route, "done", {"throttled": 0})
    assert server.slots == 4  # back up to max_concurrency, never above


def test_an_unreachable_server_is_down_and_its_unit_requeued() -> None:
    router, units = _router(1, 1)
    dispatcher = Dispatcher(units[:3], {}, router)
    first, second = dispatcher.take(), dispatcher.take()
    assert first is not None and second is not None and dispatcher.take() is None
    dispatcher.finish(first, "failed", {"kind": "backend_unavailable", "reason": "refused"})
    assert [e.kind for e in dispatcher.drain_events()] == ["server_down"]
    assert dispatcher.pending[0] == first.cells  # back at the front, for the other server
    dispatcher.finish(second, "done", {})
    again = dispatcher.take()
    assert again is not None and again.route is not None and again.route.url == second.route.url


def test_repeated_failures_mark_a_server_down_and_all_down_aborts() -> None:
    router, units = _router(1)
    dispatcher = Dispatcher(units, {}, router)
    for _ in range(DOWN_AFTER):
        job = dispatcher.take()
        assert job is not None
        dispatcher.finish(job, "failed", {"kind": "backend_error", "reason": "HTTP 500"})
    kinds = [e.kind for e in dispatcher.drain_events()]
    assert kinds == ["server_down", "all_down"] and dispatcher.aborted is not None
    assert "HTTP" not in dispatcher.aborted and "episodes failed" in dispatcher.aborted


def test_a_down_server_is_tried_again_after_its_cooldown() -> None:
    router, units = _router(1, 1)
    clock = [0.0]
    router.clock = lambda: clock[0]
    dispatcher = Dispatcher(units, {}, router)
    job = dispatcher.take()
    assert job is not None and job.route is not None
    down = job.route.url
    dispatcher.finish(job, "failed", {"kind": "backend_unavailable", "reason": "refused"})
    busy = dispatcher.take()
    assert busy is not None and busy.route is not None and busy.route.url != down
    assert dispatcher.take() is None  # the other one is busy, the down one cooling off
    clock[0] = 31.0
    probe = dispatcher.take()
    assert probe is not None and probe.route is not None and probe.route.url == down
    dispatcher.finish(probe, "done", {})
    assert [e.kind for e in dispatcher.drain_events()] == ["server_down", "server_up"]


# ----------------------------------------------------------------------------- real sweeps


def test_three_servers_one_down_every_episode_done_and_its_calls_moved(
    three: list[StandIn], tmp_path: Path
) -> None:
    down, slow, throttling = three
    down.go_down()
    slow.default = Behaviour(content=REPLY.content, delay_s=0.2)
    throttling.script += [
        Behaviour(status=429, error="slow down", headers={"Retry-After": "0.05"}),
        Behaviour(status=503, error="busy", headers={"Retry-After": "0.05"}),
    ]
    servers = [{"url": s.host, "max_concurrency": 2} for s in three]
    config = parse_config(_grid(servers))
    db = tmp_path / "routed.sqlite"
    events: list[tuple[str, dict[str, Any]]] = []
    result = run_sweep(config, db, workers=3, on_event=lambda k, c, i: events.append((k, i)))
    assert result.finished == 6 and result.failed == 0 and result.aborted is None
    assert result.moved >= 1
    assert ("server_down", down.host) in [(k, i.get("url")) for k, i in events]
    store = EpisodeStore(db)
    rows = list(store.episodes())
    store.close()
    assert len(rows) == 6 and {r["server"] for r in rows} <= {slow.host, throttling.host}
    calls = [
        t.call
        for r in rows
        for t in EpisodeRecord.model_validate_json(str(r["record"])).turns
        if t.call is not None
    ]
    assert all(c.server in (slow.host, throttling.host) for c in calls)
    assert sum(c.throttled for c in calls) == 2 and sum(r["throttled"] for r in rows) == 2
    throttled = [c for c in calls if c.throttled]
    assert all(c.server == throttling.host and c.wait_s >= 0.05 for c in throttled)
    summary = {s["url"]: s for s in result.servers}
    assert summary[down.host]["down"] and summary[down.host]["moved"] == result.moved
    assert summary[slow.host]["episodes"] + summary[throttling.host]["episodes"] == 6
    assert slow.served + throttling.served == 6 and not down.requests


def test_no_server_runs_more_than_its_max_concurrency(three: list[StandIn], tmp_path: Path) -> None:
    for server in three:
        server.default = Behaviour(content=REPLY.content, delay_s=0.1)
    servers = [{"url": s.host, "max_concurrency": 1} for s in three[:2]]
    result = run_sweep(parse_config(_grid(servers)), tmp_path / "c.sqlite", workers=4)
    assert result.finished == 6
    assert [s.peak for s in three[:2]] == [1, 1] and three[0].served and three[1].served


def test_every_server_down_stops_the_sweep_with_their_reasons(tmp_path: Path) -> None:
    with standin_server(["tiny:1b"]) as a, standin_server(["tiny:1b"]) as b:
        a.go_down()
        b.go_down()
        config = parse_config(_grid([a.host, b.host]))
        result = run_sweep(config, tmp_path / "down.sqlite", workers=2)
    assert result.finished == 0 and result.aborted is not None
    assert (
        a.host in result.aborted and b.host in result.aborted and "ollama serve" in result.aborted
    )


def test_servers_are_not_part_of_the_episode_key() -> None:
    one = expand(parse_config(_grid(["http://127.0.0.1:1"])))
    other = expand(parse_config(_grid([{"url": "http://127.0.0.1:2", "max_concurrency": 3}])))
    assert [c.key for c in one] == [c.key for c in other]


def test_config_checks_servers() -> None:
    from escagent.experiments import ConfigError

    with pytest.raises(ConfigError, match="listed once"):
        parse_config(_grid(["http://127.0.0.1:1", "http://127.0.0.1:1"]))
    with pytest.raises(ConfigError, match="servers"):
        parse_config(_grid(["gpu-a:11434"]))
    with pytest.raises(ConfigError, match="keep one"):
        parse_config(_grid(["http://127.0.0.1:1"], options={"host": "http://x:1"}))


# ----------------------------------------------------------------------------- cost


def _priced(**extra: Any) -> dict[str, Any]:
    model = scripted_model()
    model["price"] = {"input_per_1k": 1.0, "output_per_1k": 2.0}
    return {
        "name": "priced",
        "levels": ["lvl_1", "lvl_5"],
        "seeds": {"start": 0, "count": 3},
        "agents": ["single-shot"],
        "axes": {"models": [model]},
        **extra,
    }


def test_cost_per_episode_is_stored(tmp_path: Path) -> None:
    db = tmp_path / "cost.sqlite"
    result = run_sweep(parse_config(_priced()), db, workers=1)
    store = EpisodeStore(db)
    rows = list(store.episodes())
    assert store.spent("priced")[0] == pytest.approx(result.spent)
    store.close()
    for row in rows:
        expected = row["input_tokens"] / 1000 * 1.0 + row["output_tokens"] / 1000 * 2.0
        assert row["cost"] == pytest.approx(expected) and row["cost"] > 0
    assert result.spent == pytest.approx(sum(r["cost"] for r in rows))


def test_cost_limit_stops_before_it_is_passed_and_resume_goes_on(tmp_path: Path) -> None:
    db = tmp_path / "cost.sqlite"
    config = parse_config(_priced())
    probe = run_sweep(config, tmp_path / "probe.sqlite", workers=1)
    each = (probe.spent or 0) / 6
    limit = each * 3.5
    result = run_sweep(config, db, workers=2, cost_limit=limit)
    assert result.stopped is not None and 1 <= result.finished < 6
    assert result.spent is not None and result.spent <= limit
    again = run_sweep(config, db, workers=2, cost_limit=limit)
    assert again.finished == 0 and again.stopped is not None  # nothing more fits
    rest = run_sweep(config, db, workers=2)
    assert rest.finished == 6 - result.finished


def test_cost_guard_runs_one_episode_before_the_first_price() -> None:
    guard = CostGuard(1.0)
    assert guard.allows(0) and not guard.allows(1)
    guard.add(0.3)
    assert guard.allows(1) and not guard.allows(3)  # 0.3 + 3 * 0.3 > 1.0


def test_report_shows_cost_per_episode_and_per_solved_episode(tmp_path: Path) -> None:
    from escagent.experiments.report.data import load_episodes
    from escagent.experiments.report.tables import efficiency_rows

    db = tmp_path / "cost.sqlite"
    result = run_sweep(parse_config(_priced()), db, workers=1)
    episodes = load_episodes(db)
    overall = next(r for r in efficiency_rows(episodes) if r["level"] == "all")
    solved = sum(e.completed for e in episodes)
    assert solved and overall["cost_per_solved"] == pytest.approx(result.spent / solved, abs=1e-4)
    assert overall["cost_per_episode"] == pytest.approx(result.spent / 6, abs=1e-4)
    for e in episodes:
        e.cost = None
    assert "cost_per_solved" not in efficiency_rows(episodes)[0]  # no price: no cost columns


def test_cli_refuses_cost_limit_without_prices_and_address_without_ray(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from escagent.cli import app

    path = tmp_path / "exp.yaml"
    path.write_text(json.dumps(_priced(axes={"models": [scripted_model()]})), encoding="utf-8")
    runner = CliRunner()
    db = str(tmp_path / "x.sqlite")
    no_price = runner.invoke(app, ["sweep", str(path), "--out", db, "--cost-limit", "1"])
    assert no_price.exit_code == 2 and "has a price" in no_price.output
    address = runner.invoke(app, ["sweep", str(path), "--out", db, "--address", "auto"])
    assert address.exit_code == 2 and "--engine ray" in address.output
    engine = runner.invoke(app, ["sweep", str(path), "--out", db, "--engine", "spark"])
    assert engine.exit_code == 2 and "local, ray" in engine.output
    assert not Path(db).exists()  # refused before anything was written
