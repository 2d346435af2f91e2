"""Writing the analysis commands' outputs: JSON files and self-contained HTML reports."""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from pathlib import Path

__all__ = ["write_json", "write_html"]


def write_json(path: str | Path, body: dict) -> None:
    """``body`` (already JSON-clean: see analysis/report_json.py) as indented JSON."""
    Path(path).write_text(json.dumps(body, indent=2, allow_nan=False) + "\n", encoding="utf-8")


def write_html(path: str | Path, title: str, table_text: str, figures: Sequence[dict], cdn: bool = False) -> None:
    """An HTML page: the printed table, then the Plotly figures.

    plotly.js is embedded once (about 4.5 MB, so the report opens offline) unless ``cdn``,
    which links it from the CDN instead.
    """
    import plotly.io as pio  # only when a report is asked for

    parts = []
    for k, fig in enumerate(figures):
        include = ("cdn" if cdn else True) if k == 0 else False
        parts.append(pio.to_html(fig, full_html=False, include_plotlyjs=include))
    body = "\n".join(parts)
    page = (f"<!doctype html>\n<html><head><meta charset='utf-8'><title>{html.escape(title)}</title></head>\n"
            f"<body><h1>{html.escape(title)}</h1>\n<pre>{html.escape(table_text)}</pre>\n{body}\n</body></html>\n")
    Path(path).write_text(page, encoding="utf-8")
