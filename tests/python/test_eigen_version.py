"""The extension module says which Eigen it was compiled with, and `flexspace --version` shows it."""

import re
from pathlib import Path

import pytest
from flexspace import __version__, _core
from flexspace.cli import main


def _header_version(include_dir: Path) -> str:
    """Eigen's version as its own headers in `include_dir` define it."""
    macros = (include_dir / "Eigen" / "src" / "Core" / "util" / "Macros.h").read_text()
    parts = [re.search(rf"#define EIGEN_{p}_VERSION (\d+)", macros).group(1) for p in ("WORLD", "MAJOR", "MINOR")]
    return ".".join(parts)


def test_eigen_version_is_the_3_4_series():
    assert isinstance(_core.eigen_version, str)
    assert re.fullmatch(r"3\.4\.\d+", _core.eigen_version), _core.eigen_version


def test_eigen_source_names_where_the_build_took_eigen_from():
    source = _core.eigen_source
    assert source == "PyPI cmeel-eigen" or source.startswith("system /"), source
    if source.startswith("system "):
        # The headers at that path are the ones compiled in: same version. (PyPI's headers lived in
        # pip's build environment, gone after the build.)
        assert _header_version(Path(source.removeprefix("system "))) == _core.eigen_version


def test_version_option_prints_the_eigen_version_and_source(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    out = capsys.readouterr().out.strip()
    assert out == f"flexspace {__version__} (Eigen {_core.eigen_version}, {_core.eigen_source})"
