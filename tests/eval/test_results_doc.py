"""docs/results.md is generated: rendering docs/results.json again gives the committed file,
so no sentence or figure in it was typed in by hand or left behind by a code change."""

from __future__ import annotations

import json
from pathlib import Path

from flowsentry_eval.report import render_markdown

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_results_md_is_rendered_from_results_json() -> None:
    doc = json.loads((DOCS / "results.json").read_text())
    assert render_markdown(doc) == (DOCS / "results.md").read_text(), (
        "docs/results.md differs from what docs/results.json renders to: regenerate it with "
        "python -m flowsentry_eval paper --out docs (or render_markdown on the committed JSON "
        "after a change to the report's text)"
    )
