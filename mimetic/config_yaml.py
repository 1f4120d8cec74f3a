"""Reading YAML safely: the one loader every YAML file of the project goes through.

:func:`compose_yaml` parses YAML text with ``yaml.safe_load`` semantics (``SafeLoader``) and
returns the node tree, the plain Python data and a map of key paths to lines; it refuses what
a configuration file never needs and what would make the loader hang or eat the memory:

- text longer than :data:`MAX_YAML_BYTES` (1 MiB; the default controller YAML is 2.8 kB);
- a document that expands to more than :data:`MAX_YAML_NODES` nodes (100 000) once every alias
  is counted as the whole subtree it stands for -- a "billion laughs" file of nested aliases is
  refused while it is being composed, after a few hundred nodes of work, not after gigabytes;
- an alias that refers to its own, unfinished anchor (a recursive structure);
- a key given twice in one mapping (``yaml.safe_load`` silently keeps the last one);
- several documents in one file.

:func:`read_yaml_file` adds the file checks: a regular file (a FIFO or a device would block
or never end), at most :data:`MAX_YAML_BYTES` bytes, UTF-8. Every error is a
:class:`mimetic.errors.ConfigError` naming the file, the line and the key path.
:mod:`mimetic.config` builds the typed config objects on top; :func:`mimetic.config.load_yaml`
is the schema-free entry for free-form YAML (sweeps, label maps).
"""

from __future__ import annotations

import reprlib
from pathlib import Path
from typing import Any

import yaml

from mimetic.errors import ConfigError

__all__ = ["MAX_YAML_BYTES", "MAX_YAML_NODES", "compose_yaml", "read_yaml_file", "short_repr"]

#: largest YAML file or text accepted [bytes]
MAX_YAML_BYTES = 1 << 20
#: most nodes a document may hold with every alias expanded (scalars, lists, mappings)
MAX_YAML_NODES = 100_000
_MERGE_TAG = "tag:yaml.org,2002:merge"
_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 60
_REPR.maxlevel = 3


def short_repr(value: Any) -> str:
    """``repr(value)`` cut to a few dozen characters (values quoted in error messages)."""
    return _REPR.repr(value)


class _BoundedLoader(yaml.SafeLoader):
    """``SafeLoader`` that counts the expanded size of every node while composing."""

    def __init__(self, text: str, path: str | None) -> None:
        super().__init__(text)
        self._where = path
        self._sizes: dict[int, int] = {}  # id(node) -> nodes with its aliases expanded

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            target = self.anchors.get(event.anchor)
            if target is not None and id(target) not in self._sizes:
                raise ConfigError(f"alias *{event.anchor} refers to its own anchor (a recursive "
                                  "structure): expected plain, finite values",
                                  path=self._where, line=event.start_mark.line + 1,
                                  field="<root>")
            return super().compose_node(parent, index)
        node = super().compose_node(parent, index)
        if isinstance(node, yaml.SequenceNode):
            n = 1 + sum(self._sizes[id(c)] for c in node.value)
        elif isinstance(node, yaml.MappingNode):
            n = 1 + sum(self._sizes[id(k)] + self._sizes[id(v)] for k, v in node.value)
        else:
            n = 1
        if n > MAX_YAML_NODES:
            raise ConfigError(
                f"YAML aliases expand to more than {MAX_YAML_NODES} nodes (nested aliases, a "
                "'billion laughs' file?): expected a plain configuration",
                path=self._where, line=node.start_mark.line + 1, field="<root>")
        self._sizes[id(node)] = n
        return node


def _line_map(node: yaml.Node | None, src: str | None) -> dict[str, int]:
    """Map key paths (``a.b[2].c``) to 1-based lines; a key given twice is an error."""
    out: dict[str, int] = {}
    seen: set[int] = set()  # anchored nodes are walked once
    todo: list[tuple[yaml.Node, str]] = [] if node is None else [(node, "")]
    while todo:
        nd, prefix = todo.pop()
        out.setdefault(prefix, nd.start_mark.line + 1)
        if id(nd) in seen:
            continue
        seen.add(id(nd))
        children: list[tuple[yaml.Node, str]] = []
        if isinstance(nd, yaml.MappingNode):
            first: dict[tuple[str, str], int] = {}
            for k, v in nd.value:
                scalar = isinstance(k, yaml.ScalarNode)
                key = str(k.value) if scalar else "<complex key>"
                path = f"{prefix}.{key}" if prefix else key
                line = k.start_mark.line + 1
                if scalar and k.tag != _MERGE_TAG:
                    if (k.tag, k.value) in first:
                        raise ConfigError(
                            f"duplicate key {key!r} (first at line {first[k.tag, k.value]}): "
                            "give every key once", path=src, line=line, field=path)
                    first[k.tag, k.value] = line
                out[path] = line
                children.append((v, path))
        elif isinstance(nd, yaml.SequenceNode):
            for i, v in enumerate(nd.value):
                path = f"{prefix}[{i}]"
                out[path] = v.start_mark.line + 1
                children.append((v, path))
        todo.extend(reversed(children))  # depth first, in document order
    return out


def compose_yaml(text: str, path: str | Path | None = None
                 ) -> tuple[yaml.Node | None, Any, dict[str, int]]:
    """Parse YAML ``text`` -> (node tree or None, plain data, key path -> line) (module doc).

    Raises:
        ConfigError: garbled YAML, too long a text, too many expanded nodes, a recursive
            alias, a duplicate key, several documents.
    """
    src = None if path is None else str(path)
    if len(text) > MAX_YAML_BYTES:
        raise ConfigError(f"YAML text of {len(text)} characters: at most {MAX_YAML_BYTES} "
                          "(1 MiB) accepted", path=src, field="<root>")
    loader: _BoundedLoader | None = None
    try:
        loader = _BoundedLoader(text, src)  # the reader refuses control characters here
        node = loader.get_single_node()
        lines = _line_map(node, src)  # duplicate keys before the constructor drops them
        data = None if node is None else loader.construct_document(node)
    except ConfigError:
        raise
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        line = 1 if mark is None else mark.line + 1
        raise ConfigError(f"invalid YAML: {exc}", path=src, line=line, field="<root>") from None
    except (ValueError, TypeError, AttributeError, LookupError, ArithmeticError,
            RecursionError) as exc:  # PyYAML's constructors on odd tagged scalars (``!!int``)
        raise ConfigError(f"invalid YAML: {exc}", path=src, line=1, field="<root>") from None
    finally:
        if loader is not None:
            loader.dispose()
    return node, data, lines


def read_yaml_file(path: str | Path) -> str:
    """Text of a YAML file: a regular file of at most :data:`MAX_YAML_BYTES` bytes, UTF-8.

    Raises:
        ConfigError: missing, not a regular file, too large, unreadable or not UTF-8.
    """
    p = Path(path)
    try:
        if not p.is_file():
            what = "no such file" if not p.exists() else "not a regular file"
            raise ConfigError(f"cannot read config file: {what}", path=p)
        with open(p, "rb") as fh:
            raw = fh.read(MAX_YAML_BYTES + 1)
        if len(raw) > MAX_YAML_BYTES:
            raise ConfigError(f"file larger than {MAX_YAML_BYTES} bytes (1 MiB): not a "
                              "configuration file", path=p)
        return raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read config file: {exc}", path=p) from None
