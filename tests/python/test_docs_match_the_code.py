"""docs/reproduction.md shows what the code computes: each generated block equals the table of
the same name that `flexspace paper` writes, run here afresh.

The only tolerance is for the runs that are chaotic (the paper as printed, where joint 2 is lost,
and the n = 4, 6 runs): bench/roundoff_spread.py moves their initial angles by k * 1e-13 rad and
measures relative spreads up to the values below (docs/reproduction.md, "Which figures are
round-off sensitive"). Another compiler or machine moves them by as much, so they are compared
within that measured spread; every other figure must match to the page's 3 significant digits.
"""

from pathlib import Path

from flexspace import docblocks
from flexspace.cli import main

DOC = Path(__file__).resolve().parents[2] / "docs" / "reproduction.md"
# Measured (bench/roundoff_spread.py 12): largest relative spread of any figure of the row, the
# tolerance is that spread (rounded up to one digit; 3x for the sampled row, whose 3.2e-4 is
# within a factor of a rounding boundary of the page's 3 digits).
# As printed, RBF and hybrid: up to 0.7 (tracking error th1 under hybrid, late vibration under
# RBF). n = 4 and 6: up to 1.0, i.e. not reproducible to any digit (the page says so).
CHAOTIC = {
    "comparison_as_printed": {"": 0.75},
    "schemes_as_printed": {"| RBF compensation": 0.75, "| hybrid trajectory + RBF": 0.75},
    "modes": {"| 4 |": 1.0, "| 6 |": 1.0},
    # hybrid sampled at 1 kHz (tracking lost): up to 3.2e-4, i.e. the 3rd digit can flip.
    "sampled": {"| hybrid | sampled | 1000 Hz": 1e-3},
}


# Tables of the full run that the fixture leaves out (their designs take minutes): on the page
# they are checked with `flexspace fill-docs docs/reproduction.md --from FULL_RUN --check`.
SLOW_TABLES = {"flight", "flight_hybrid_on_top"}


def test_every_generated_block_matches_a_fresh_run(paper_run):
    tables = docblocks.load_tables(paper_run)
    text = DOC.read_text()
    on_page = docblocks.blocks(text)
    assert set(on_page) - SLOW_TABLES == set(tables), "every table of the report is on the page, and only those"
    tables |= {name: body for name, body in on_page.items() if name in SLOW_TABLES}
    problems = docblocks.differences(text, tables, CHAOTIC)
    assert not problems, (
        "docs/reproduction.md is stale; run `flexspace paper --out R` and "
        "`flexspace fill-docs docs/reproduction.md --from R`:\n" + "\n".join(problems)
    )


def test_check_fails_on_a_stale_number_and_fill_repairs_it(paper_run, tmp_path):
    tables = docblocks.load_tables(paper_run)
    page = tmp_path / "page.md"
    good = (
        "intro\n<!-- begin generated: schemes_ours -->\n" + tables["schemes_ours"] + "\n<!-- end generated -->\nend\n"
    )
    row = next(line for line in tables["schemes_ours"].splitlines() if line.startswith("| computed torque"))
    number = docblocks.NUMBER.findall(row.split("|")[2])[0]
    stale = good.replace(row, row.replace(number, f"{float(number) * 1.01:.3g}", 1))
    assert stale != good
    page.write_text(stale)
    assert main(["fill-docs", str(page), "--from", str(paper_run), "--check"]) == 1
    assert main(["fill-docs", str(page), "--from", str(paper_run)]) == 0
    assert page.read_text() == good
    assert main(["fill-docs", str(page), "--from", str(paper_run), "--check"]) == 0


def test_tolerance_applies_only_to_the_rows_named():
    table = "| a | 1.00 |\n| b | 1.00 |"
    page = "<!-- begin generated: t -->\n| a | 1.50 |\n| b | 1.50 |\n<!-- end generated -->\n"
    problems = docblocks.differences(page, {"t": table}, {"t": {"| a": 0.5}})
    assert len(problems) == 1 and "line 2" in problems[0]


def test_a_block_without_a_table_is_named():
    page = "<!-- begin generated: nope -->\nx\n<!-- end generated -->\n"
    assert "nope" in docblocks.differences(page, {"t": ""})[0]
    try:
        docblocks.fill(page, {"t": ""})
    except ValueError as exc:
        assert "nope" in str(exc)
    else:
        raise AssertionError("fill accepted a block without a table")
