"""The product stands on its own: no file that ships or that a user reads cites material outside
the repository (a separate specification, the paper's text file, tracker issue numbers), and
the license the package metadata declares is present."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCANNED = ("cpp", "python", "tests", "docs", "bench", "examples", "cmake", ".ci")
TOP_FILES = ("README.md", "CMakeLists.txt", "pyproject.toml", "CMakePresets.json")
SUFFIXES = {".py", ".cpp", ".hpp", ".h", ".md", ".toml", ".txt", ".cmake", ".in", ".cfg", ".json", ".sh", ".pyi", ""}
# Each pattern is a reference a user cannot follow from a clone or an installed package.
FORBIDDEN = re.compile(
    r"model-spec|paper\.md|\.\./shared|shared/model|\bissue[ -]?#?\d+|issue-\d+|spec(?:ification)? section \d"
    r"|flexspace/build\.py",
    re.IGNORECASE,
)


def _files():
    for top in TOP_FILES:
        yield ROOT / top
    for folder in SCANNED:
        for path in (ROOT / folder).rglob("*"):
            if path.is_file() and path.suffix in SUFFIXES and "__pycache__" not in path.parts:
                yield path


def test_no_reference_to_material_outside_the_project():
    this = Path(__file__).resolve()
    hits = []
    for path in _files():
        if path.resolve() == this or not path.exists():
            continue
        for lineno, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if FORBIDDEN.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{lineno}: {line.strip()}")
    assert not hits, "references a user cannot follow:\n" + "\n".join(hits)


def test_license_file_matches_the_declared_license():
    text = (ROOT / "LICENSE").read_text()
    assert "BSD 3-Clause License" in text
    assert "Copyright (c) 2026, the flexspace developers" in text
    assert 'license = { text = "BSD-3-Clause" }' in (ROOT / "pyproject.toml").read_text()


def test_code_comments_cite_labels_that_exist():
    labels = set(re.findall(r"\*\*([CEO]\d)\.", (ROOT / "docs" / "conventions.md").read_text()))
    labels |= set(re.findall(r"^\| (O\d) \|", (ROOT / "docs" / "conventions.md").read_text(), flags=re.M))
    cited = set()
    for path in _files():
        if path.exists():
            for m in re.finditer(
                r"conventions\.md,? ([CEO]\d(?:\s*-\s*[CEO]?\d)?(?:,\s*[CEO]\d)*)", path.read_text(errors="replace")
            ):
                cited |= set(re.findall(r"[CEO]\d", m.group(1)))
    assert cited, "no code cites docs/conventions.md"
    assert cited <= labels, f"cited but not defined in docs/conventions.md: {sorted(cited - labels)}"
