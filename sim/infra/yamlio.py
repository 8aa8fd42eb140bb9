"""YAML loading that remembers where every value came from, with bounded work and memory.

``load_yaml(path)`` returns the plain data and a ``Locations`` map from dotted key paths
(``object.position``, ``servos.3.id``) to ``file:line``, so validation errors can name the line a user
has to fix. Duplicate keys, which plain YAML silently accepts, are an error here.

What a file can cost is bounded by its size, whatever it holds; each limit is one ``ConfigError``
naming the file (and the line, where there is one):

- ``MAX_BYTES``: files larger than this are refused before they are parsed;
- text must be UTF-8 (a byte-order mark is accepted) with no NUL byte or other control character;
- ``MAX_DEPTH``: mappings and sequences nested deeper than this are refused (the YAML composer is
  recursive: 3000 levels would otherwise be a RecursionError);
- ``MAX_VALUES``: aliases are expanded into plain data, and a document whose expansion needs more
  values than this (an "alias bomb", nine aliases of nine aliases ...) is refused as it is built.

Numbers: plain YAML 1.1 reads ``1e-12`` (no dot, unsigned exponent) as a *string*; here every plain
scientific form people write (``1e-12``, ``2E6``, ``.5e3``, ``-1e+3``) is a float, as in YAML 1.2.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError

MAX_BYTES = 1 << 20  # 1 MiB: a hand file of 253 servos is about 60 KiB
MAX_DEPTH = 64
MAX_VALUES = 200_000  # mapping entries, sequence items and scalars after alias expansion


class _Loader(yaml.SafeLoader):
    """SafeLoader plus YAML 1.2's plain scientific notation for floats."""


_SCIENTIFIC = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _SCIENTIFIC, list("-+0123456789."))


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


class _Builder:
    """Turns a composed node tree into plain data, counting every value it makes (aliases are
    walked again for each use, so the count is the size of the expanded document)."""

    def __init__(self, loc: Locations, loader: yaml.SafeLoader):
        self.loc = loc
        self.loader = loader
        self.values = 0

    def _count(self, node: yaml.Node) -> None:
        self.values += 1
        if self.values > MAX_VALUES:
            raise ConfigError(
                f"the document expands to more than {MAX_VALUES} values (aliases of aliases?); refused",
                where=f"{self.loc.file}:{node.start_mark.line + 1}",
            )

    def scalar(self, node: yaml.Node) -> Any:
        try:
            return self.loader.construct_object(node, deep=True)
        except yaml.YAMLError:
            raise
        except (ValueError, TypeError, OverflowError, ArithmeticError) as err:  # e.g. a bad !!timestamp
            raise ConfigError(
                f"cannot read value {getattr(node, 'value', '')!r}: {err}",
                where=f"{self.loc.file}:{node.start_mark.line + 1}",
            ) from None

    def build(self, node: yaml.Node, path: str) -> Any:
        self._count(node)
        loc = self.loc
        if isinstance(node, yaml.MappingNode):
            out: dict[Any, Any] = {}
            for key_node, value_node in node.value:
                line = key_node.start_mark.line + 1
                if not isinstance(key_node, yaml.ScalarNode):
                    raise ConfigError(
                        "a key must be a plain value, not a list or mapping", where=f"{loc.file}:{line}"
                    )
                key = self.scalar(key_node)
                child = f"{path}.{key}" if path else str(key)
                try:
                    duplicate = key in out
                except TypeError:  # an unhashable key
                    raise ConfigError("a key must be a plain value", where=f"{loc.file}:{line}") from None
                if duplicate:
                    raise ConfigError("duplicate key", key=child, where=f"{loc.file}:{line}")
                loc.lines[child] = line
                out[key] = self.build(value_node, child)
            return out
        if isinstance(node, yaml.SequenceNode):
            items = []
            for i, item in enumerate(node.value):
                child = f"{path}.{i}" if path else str(i)
                loc.lines[child] = item.start_mark.line + 1
                items.append(self.build(item, child))
            return items
        return self.scalar(node)


def _check_depth(text: str, file: str) -> None:
    """Walk the parser's events (iterative, no recursion) and refuse nesting deeper than MAX_DEPTH."""
    depth = 0
    for event in yaml.parse(text, Loader=_Loader):
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            depth += 1
            if depth > MAX_DEPTH:
                raise ConfigError(
                    f"nested more than {MAX_DEPTH} levels deep; refused",
                    where=f"{file}:{event.start_mark.line + 1}",
                )
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1


def _line_of(text: str, position: int) -> int:
    return text.count("\n", 0, max(0, position)) + 1


def _check_text(text: str, file: str) -> str:
    """A BOM is dropped; NUL bytes (a binary file) are refused with their line."""
    if text.startswith("\ufeff"):
        text = text[1:]
    nul = text.find("\x00")
    if nul >= 0:
        raise ConfigError(
            "contains a NUL byte: this is not a text file", where=f"{file}:{_line_of(text, nul)}"
        )
    if len(text) > MAX_BYTES:
        raise ConfigError(f"larger than {MAX_BYTES} bytes; refused", where=file)
    return text


def parse_yaml(text: str, file: str = "<string>") -> tuple[Any, Locations]:
    """Parse YAML text; return (data, locations). Every problem is a one-line ConfigError."""
    text = _check_text(text, file)
    loc = Locations(file)
    loader = None
    try:
        loader = _Loader(text)  # the reader checks every character here
        _check_depth(text, file)
        node = loader.get_single_node()
        if node is None:
            return {}, loc
        return _Builder(loc, loader).build(node, ""), loc
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line = f":{mark.line + 1}" if mark else ""
        problem = (err.problem or err.context or "invalid YAML").replace("\n", " ")
        raise ConfigError(f"YAML syntax error: {problem}", where=f"{file}{line}") from None
    except yaml.reader.ReaderError as err:  # a control character the YAML reader does not accept
        line = _line_of(text, err.position)
        raise ConfigError(
            f"contains the control character U+{int(err.character):04X}: this is not a YAML text file",
            where=f"{file}:{line}",
        ) from None
    except yaml.YAMLError as err:
        raise ConfigError(f"YAML error: {' '.join(str(err).split())}", where=file) from None
    except RecursionError:  # belt and braces: the depth check should make this unreachable
        raise ConfigError("nested too deeply; refused", where=file) from None
    finally:
        if loader is not None:
            loader.dispose()


def decode_text(raw: bytes, file: str) -> str:
    """Bytes of a config file -> text: UTF-8 (a byte-order mark is dropped), at most MAX_BYTES.
    Anything else is a one-line ConfigError naming the line of the first bad byte."""
    if len(raw) > MAX_BYTES:
        raise ConfigError(f"larger than {MAX_BYTES} bytes ({len(raw)}); refused", where=file)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = raw.count(b"\n", 0, err.start) + 1
        raise ConfigError(
            f"not UTF-8 text (byte 0x{raw[err.start]:02x} cannot be decoded)", where=f"{file}:{line}"
        ) from None
    return _check_text(text, file)


def read_config_bytes(path: str | Path, what: str = "file") -> bytes:
    """The bytes of a config file (at most MAX_BYTES + 1 are read); an unreadable one is a ConfigError."""
    path = Path(path)
    try:
        if path.is_dir():
            raise ConfigError(f"cannot read {what}: it is a directory", where=str(path))
        with path.open("rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except OSError as err:
        raise ConfigError(f"cannot read {what}: {err.strerror or err}", where=str(path)) from None
    if len(raw) > MAX_BYTES:
        raise ConfigError(f"larger than {MAX_BYTES} bytes; refused", where=str(path))
    return raw


def load_yaml(path: str | Path) -> tuple[Any, Locations]:
    """Read and parse a YAML file; a missing, unreadable, oversized or non-UTF-8 file is a ConfigError."""
    raw = read_config_bytes(path)
    return parse_yaml(decode_text(raw, str(path)), str(path))


def parse_value(text: str, *, key: str | None = None, where: str = "--set") -> Any:
    """One value written on the command line, parsed as YAML (bounded like a file):
    ``[0.1,0.05,0.3]``, ``true``, ``2``, ``1e-12``. An empty text is None."""
    if not text.strip():
        return None
    try:
        data, _ = parse_yaml(text, where)
    except ConfigError as err:
        problem = str(err).split(": ", 1)[-1] if str(err).startswith(where) else str(err)
        raise ConfigError(f"cannot parse value {text!r}: {problem}", key=key, where=where) from None
    return data


def parse_override(text: str) -> tuple[str, Any]:
    """``key=value`` from ``--set``; the value is parsed as YAML (``[0.1,0.05,0.3]``, ``true``, ``2``)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ConfigError(f"expected KEY=VALUE, got {text!r}", where="--set")
    return key, parse_value(raw, key=key, where="--set")
