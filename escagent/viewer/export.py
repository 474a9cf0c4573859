"""``escagent view PATH --out DIR``: every page of the site as files that open from disk."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .site import Site
from .sources import ViewerError


def export_site(site: Site, out: Path, progress: Callable[[int, int], None] | None = None) -> int:
    """Write every page under ``out`` (created if missing); returns how many were written."""
    if out.exists() and not out.is_dir():
        raise ViewerError(f"{out}: exists and is not a folder; pass a folder for --out")
    pages = site.pages()
    for i, path in enumerate(pages, start=1):
        page = site.render(path)
        if page is None:  # pages() lists only what render() answers
            raise ViewerError(f"internal: page {path} listed but not rendered")
        target = out / path
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(page.body)
        if progress is not None:
            progress(i, len(pages))
    return len(pages)
