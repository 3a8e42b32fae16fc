"""Where a benchmark leaves its numbers: the rows as JSON and the table as Markdown, side by side."""

from __future__ import annotations

import json
from pathlib import Path


def write_report(out: Path | str, name: str, rows: list[dict], table: str) -> None:
    """``<out>/<name>.json`` (the measured rows) and ``<out>/<name>.md`` (the table), then the table
    printed."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps(rows, indent=2))
    (out / f"{name}.md").write_text(table + "\n")
    print(table)
