"""`--set SECTION.KEY=VALUE` overrides of a scenario, applied to the TOML document before it is
validated, so that everything derived from the overridden value (the plant step chosen by
``dt = "auto"``, sizes that follow ``n_modes``) is derived again. Also a small TOML writer for the
scenario files ``flexspace design`` writes."""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

from .config import ConfigError, Scenario


def parse_override(text: str) -> tuple[list[str], Any]:
    """'simulation.control_period=0.002' -> (['simulation', 'control_period'], 0.002). The value
    is read as a TOML value (numbers, booleans, quoted strings, lists); anything that is not
    valid TOML is taken as a bare string (``controller.scheme=hybrid``)."""
    key, sep, raw = text.partition("=")
    path = [part.strip() for part in key.split(".")]
    if not sep or not all(path) or len(path) < 1:
        raise ConfigError(f"--set {text!r}: expected SECTION.KEY=VALUE (e.g. simulation.control_period=0.002)")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return path, value


def apply_overrides(document: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """A copy of the TOML document with each SECTION.KEY=VALUE set (tables created as needed)."""
    doc = copy.deepcopy(dict(document))
    for text in overrides:
        path, value = parse_override(text)
        table = doc
        for part in path[:-1]:
            nxt = table.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise ConfigError(f"--set {text!r}: {part!r} is not a table")
            table = nxt
        table[path[-1]] = value
    return doc


def load_with_overrides(path: str | Path, overrides: Sequence[str] = ()) -> tuple[Scenario, dict[str, Any]]:
    """(validated scenario, the document it came from) with the overrides applied."""
    from .config import scenario_and_document

    return scenario_and_document(path, overrides)


# ---------------------------------------------------------------------------------------------
# Writing TOML (the subset scenarios use: tables of scalars, lists and inline tables)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if math.isnan(v):
            return "nan"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dumps_toml(document: Mapping[str, Any], header: str = "") -> str:
    lines = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    tables = {k: v for k, v in document.items() if isinstance(v, Mapping)}
    for k, v in document.items():
        if k not in tables:
            lines.append(f"{k} = {_toml_value(v)}")
    for name, table in tables.items():
        lines.append("")
        lines.append(f"[{name}]")
        for k, v in table.items():
            if isinstance(v, Mapping) and name == "nominal" and k == "params":
                continue
            lines.append(f"{k} = {_toml_value(v)}")
        if name == "nominal" and isinstance(table.get("params"), Mapping):
            lines.append("")
            lines.append("[nominal.params]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in table["params"].items())
    return "\n".join(lines) + "\n"
