"""``escagent view PATH``: browse episode records, sweeps and memories in a web browser."""

from __future__ import annotations

from pathlib import Path

import typer

from escagent.cli.grammar import command_class

INSTALL_HINT = "the viewer needs the 'view' extra: pip install -e '.[view]'"
LOOPBACK = frozenset({"127.0.0.1", "localhost", "::1"})


def register(app: typer.Typer) -> None:
    app.command("view", cls=command_class("--export"))(view)


def view(
    path: Path = typer.Argument(
        ...,
        metavar="PATH",
        help="An episode record (run --out DIR), a sweep run folder or episodes.sqlite, a memory "
        "database, or a folder holding any of them.",
    ),
    port: int = typer.Option(8765, "--port", help="Port to serve on (0: any free port)."),
    host: str = typer.Option(
        "127.0.0.1", "--host", help="Interface to serve on; another than 127.0.0.1 is opt-in."
    ),
    export: Path | None = typer.Option(
        None,
        "--out",
        "-o",
        help="Write the pages as a static site into this folder and exit (instead of serving).",
    ),
) -> None:
    """Serve a local web viewer of PATH (read-only) and print its URL; Ctrl-C stops it.

    Pages: a sweep (headline table, sortable episode table, paired comparisons with McNemar's
    discordant pairs), an episode (turns, messages, replies, rejections, events, a step slider over
    frames replayed from the record) and a memory (rules, provenance links to the step that
    verified them, versions and diffs, gold rules of any level). --out DIR writes the same pages
    as files that open from disk (--out DIR).
    """
    try:
        from escagent.viewer import ViewerError, discover
        from escagent.viewer.site import Site
    except ImportError as err:
        typer.echo(f"error: {INSTALL_HINT} ({err})", err=True)
        raise typer.Exit(2) from None
    try:
        sources = discover(path)
    except ViewerError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    site = Site(sources)
    try:
        if export is not None:
            from escagent.viewer.export import export_site

            written = export_site(site, export)
            typer.echo(f"wrote {written} files; open {(export / 'index.html').resolve().as_uri()}")
            return
        serve(site, host, port)
    except ViewerError as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    finally:
        sources.close()


def serve(site: object, host: str, port: int) -> None:
    """Bind first (so the printed URL already accepts connections), then serve until Ctrl-C."""
    import socket

    import uvicorn

    from escagent.viewer.app import make_app

    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as err:
        sock.close()
        typer.echo(f"error: cannot listen on {host}:{port} ({err}); pick another --port", err=True)
        raise typer.Exit(2) from None
    sock.listen(128)
    bound = sock.getsockname()[1]
    shown = f"[{host}]" if ":" in host else host
    if host not in LOOPBACK:
        typer.echo(
            f"warning: listening on {host}: anyone who can reach this machine on port {bound} "
            "can read every page (records, prompts, memories); omit --host to keep it local",
            err=True,
        )
    typer.echo(f"escagent viewer at http://{shown}:{bound}/ (Ctrl-C stops it)", err=False)
    config = uvicorn.Config(make_app(site), log_level="warning", lifespan="off")  # type: ignore[arg-type]
    server = uvicorn.Server(config)
    server.run(sockets=[sock])
