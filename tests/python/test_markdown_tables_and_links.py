"""Every Markdown table the package writes or the docs hold has as many cells in each row as in
its header: a status such as "tracking_lost: max |e| ..." is escaped, never a cell boundary."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from flexspace import flight_report, load_scenario, report

ROOT = Path(__file__).resolve().parents[2]
PIPED = "tracking_lost: max |e| after settling = 0.3 rad on joint 2 > 0.05 rad; max |tau| = 2e3 N m"


def tables(markdown: str) -> list[list[str]]:
    """The tables of a Markdown text, each as its lines (outside fenced code blocks)."""
    found, current, fenced = [], [], False
    for line in markdown.splitlines():
        if line.startswith("```"):
            fenced = not fenced
        if not fenced and line.startswith("|"):
            current.append(line)
            continue
        if current:
            found.append(current)
        current = []
    return found + ([current] if current else [])


def cells(row: str) -> int:
    """Cells of a table row: '|' separates them unless escaped as '\\|'."""
    return len(re.split(r"(?<!\\)\|", row.strip().strip("|")))


def assert_well_formed(markdown: str, where: str) -> int:
    count = 0
    for table in tables(markdown):
        width = cells(table[0])
        bad = [row for row in table[1:] if cells(row) != width]
        assert not bad, f"{where}: rows with another cell count than the header's {width}: {bad[:2]}"
        count += 1
    return count


def test_cells_counts_escaped_pipes_as_text():
    assert cells("| a | b \\| c | d |") == 3 and cells("| a | b | c | d |") == 4
    with pytest.raises(AssertionError):
        assert_well_formed("| a | b |\n|---|---|\n| x | max |e| |", "sample")


@pytest.mark.parametrize("page", sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md")))
def test_docs_tables_are_well_formed(page):
    assert_well_formed((ROOT / page).read_text(), page)


def test_readme_and_bench_tables_are_well_formed():
    for page in ("README.md", "bench/README.md"):
        assert_well_formed((ROOT / page).read_text(), page)


def _metrics(n: int = 2) -> dict:
    v3, vn = np.array([1e-3, 2e-3, 0.3]), np.full(n, 1e-4)
    return {
        "tracking_error_after": v3,
        "deflection_late": vn,
        "vibration_late": vn,
        "vibration_early": vn,
        "peak_torque": v3,
        "tip_deflection_max": 1e-3,
    }


def test_tables_with_a_status_holding_pipes_keep_their_columns():
    m = _metrics()
    rows = [
        {"n": 2, "scheme": "observer_lqr", "period": 1e-3, "dt": 1e-3, "metrics": m, "status": PIPED},
        {"n": 6, "scheme": "observer_lqr", "period": 2e-2, "metrics": None, "status": "design refused: |x|"},
    ]
    assert_well_formed(flight_report.flight_table(rows), "flight table")
    assert_well_formed(report.scheme_table({"hybrid": m}, {"hybrid": PIPED}), "scheme table")
    assert_well_formed(report.paper_comparison({"rbf": m, "hybrid": m}), "paper comparison")


@pytest.mark.parametrize("scheme", [None, *report._USES])
def test_choices_tables_are_well_formed(scheme):
    name = "flight" if scheme in ("observer_lqr", "hybrid_observer_lqr", "rbf_normalized") else "paper"
    design = {"flight": {"bandwidth_rad_s": 100.0, "observer_gain": 1.0, "design_radius_max": 0.99}}
    assert_well_formed(report.choices_table(load_scenario(f"bundled:{name}"), scheme, design), str(scheme))


def test_readme_links_every_doc_page():
    readme = (ROOT / "README.md").read_text()
    unlinked = [p.name for p in sorted((ROOT / "docs").glob("*.md")) if f"(docs/{p.name})" not in readme]
    assert not unlinked, f"README.md links no {unlinked}"
