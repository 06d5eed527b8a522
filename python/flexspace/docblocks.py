"""Generated blocks in markdown pages, filled from the tables ``flexspace paper`` writes.

A page marks each block as ::

    <!-- begin generated: NAME -->
    ...                                   (replaced by table NAME of tables.json)
    <!-- end generated -->

``fill`` replaces every block's body; ``differences`` lists where a page's blocks differ from the
tables (``flexspace fill-docs DOC --from DIR --check``; the test suite runs it for
docs/reproduction.md). Numbers are compared as numbers: a cell matches when its values agree to
the page's 3 significant digits, or within a relative tolerance for the rows whose figures are
known to move with round-off (docs/reproduction.md says which and by how much).
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from pathlib import Path

BLOCK = re.compile(r"(<!-- begin generated: (?P<name>[\w.-]+) -->\n)(?P<body>.*?)(<!-- end generated -->)", re.S)
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def load_tables(results_dir: Path) -> dict[str, str]:
    """The tables of a ``flexspace paper`` run (``DIR/tables.json``)."""
    path = Path(results_dir) / "tables.json"
    if not path.is_file():
        raise ValueError(f"{path} not found: run `flexspace paper --out {results_dir}` first")
    from .guards import read_regular_text

    return json.loads(read_regular_text(path, "tables.json", limit=256 << 20))


def blocks(text: str) -> dict[str, str]:
    """name -> body of every generated block of a page."""
    return {m["name"]: m["body"] for m in BLOCK.finditer(text)}


def fill(text: str, tables: Mapping[str, str]) -> str:
    """The page with every generated block's body replaced by its table; ValueError naming a
    block whose table is missing."""
    missing = sorted(set(blocks(text)) - set(tables))
    if missing:
        raise ValueError(f"no table for generated block(s) {', '.join(missing)}; tables: {', '.join(sorted(tables))}")
    return BLOCK.sub(lambda m: m.group(1) + tables[m["name"]].rstrip("\n") + "\n" + m.group(4), text)


def _cells_match(a: str, b: str, rtol: float) -> bool:
    if a == b:
        return True
    na, nb = NUMBER.findall(a), NUMBER.findall(b)
    if len(na) != len(nb) or NUMBER.sub("#", a) != NUMBER.sub("#", b):
        return False
    for x, y in zip(map(float, na), map(float, nb)):
        if abs(x - y) > rtol * max(abs(x), abs(y)) and f"{x:.3g}" != f"{y:.3g}":
            return False
    return True


def differences(
    text: str, tables: Mapping[str, str], tolerance: Mapping[str, Mapping[str, float]] | None = None
) -> list[str]:
    """Human-readable differences between a page's generated blocks and ``tables`` (empty: match).

    ``tolerance[NAME][PREFIX]``: relative tolerance for the lines of block NAME that start with
    PREFIX ("" for every line); any other line must match to 3 significant digits."""
    tolerance = tolerance or {}
    out = []
    found = blocks(text)
    if not found:
        out.append("the page has no generated block")
    for name, body in found.items():
        if name not in tables:
            out.append(f"block {name}: no such table (tables: {', '.join(sorted(tables))})")
            continue
        have, want = body.rstrip("\n").splitlines(), tables[name].rstrip("\n").splitlines()
        if len(have) != len(want):
            out.append(f"block {name}: {len(have)} lines on the page, {len(want)} generated")
            continue
        for i, (h, w) in enumerate(zip(have, want), 1):
            rtol = max([r for prefix, r in tolerance.get(name, {}).items() if w.startswith(prefix)], default=0.0)
            if not _cells_match(h, w, rtol):
                out.append(f"block {name}, line {i}:\n  page:      {h}\n  generated: {w}")
    return out
