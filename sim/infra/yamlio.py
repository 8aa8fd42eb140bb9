"""YAML loading that remembers where every value came from.

``load_yaml(path)`` returns the plain data and a ``Locations`` map from dotted key paths
(``object.position``, ``servos.3.id``) to ``file:line``, so validation errors can name the line a user
has to fix. Duplicate keys, which plain YAML silently accepts, are an error here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError


@dataclass
class Locations:
    """Dotted key path -> ``file:line`` (1-based) for every mapping key and sequence item."""

    file: str
    lines: dict[str, int] = field(default_factory=dict)

    def where(self, key: str) -> str:
        """``file:line`` of ``key``, or of its nearest parent that has a line, or just the file."""
        probe = key
        while probe:
            if probe in self.lines:
                return f"{self.file}:{self.lines[probe]}"
            probe = probe.rpartition(".")[0]
        return self.file


def _construct(node: yaml.Node, path: str, loc: Locations, loader: yaml.SafeLoader) -> Any:
    if isinstance(node, yaml.MappingNode):
        out: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            key = loader.construct_object(key_node, deep=True)
            child = f"{path}.{key}" if path else str(key)
            if key in out:
                raise ConfigError(
                    "duplicate key", key=child, where=f"{loc.file}:{key_node.start_mark.line + 1}"
                )
            loc.lines[child] = key_node.start_mark.line + 1
            out[key] = _construct(value_node, child, loc, loader)
        return out
    if isinstance(node, yaml.SequenceNode):
        items = []
        for i, item in enumerate(node.value):
            child = f"{path}.{i}" if path else str(i)
            loc.lines[child] = item.start_mark.line + 1
            items.append(_construct(item, child, loc, loader))
        return items
    return loader.construct_object(node, deep=True)


def parse_yaml(text: str, file: str = "<string>") -> tuple[Any, Locations]:
    """Parse YAML text; return (data, locations). Syntax errors become one-line ConfigErrors."""
    loc = Locations(file)
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return {}, loc
        return _construct(node, "", loc, loader), loc
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line = f":{mark.line + 1}" if mark else ""
        problem = err.problem or err.context or "invalid YAML"
        raise ConfigError(f"YAML syntax error: {problem}", where=f"{file}{line}") from err
    except yaml.YAMLError as err:
        raise ConfigError(f"YAML error: {err}", where=file) from err
    finally:
        loader.dispose()


def load_yaml(path: str | Path) -> tuple[Any, Locations]:
    """Read and parse a YAML file; a missing or unreadable file is a ConfigError."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"cannot read file: {err.strerror or err}", where=str(path)) from err
    return parse_yaml(text, str(path))


def parse_override(text: str) -> tuple[str, Any]:
    """``key=value`` from ``--set``; the value is parsed as YAML (``[0.1,0.05,0.3]``, ``true``, ``2``)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(f"expected KEY=VALUE, got {text!r}", where="--set")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as err:
        raise ConfigError(f"cannot parse value {raw!r}", key=key, where="--set") from err
    return key, value
