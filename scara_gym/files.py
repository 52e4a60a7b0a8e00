"""Reading the files users hand over, defensively (issue 28): a size cap before anything is parsed, UTF-8, a cap on
nesting, and for YAML no aliases (an alias bomb expands a few hundred bytes into gigabytes) and no duplicate keys
(TOML refuses them; YAML would keep the last silently). Every reader of a config, search-space, path, policy,
model or run-state file goes through here; each raises ``ValueError`` naming the file (``where``)."""

from __future__ import annotations

import json
import struct
import tomllib
from pathlib import Path
from typing import Any

MAX_FILE_BYTES = 1 << 20  #: a config, space, path, policy.json or state file: 1 MiB (each is a few kB)
MAX_DEPTH = 32  #: nesting of tables and lists (the project's files nest three or four deep)
MAX_WEIGHTS_BYTES = 64 << 20  #: a policy's tensors (a 64 × 64 actor is 30 kB)


def read_text(path: str | Path, where: str, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of ``path``, read at most ``max_bytes`` + 1 bytes (a huge or endless file, /dev/zero, is
    not read whole)."""
    try:
        with Path(path).open("rb") as f:
            raw = f.read(max_bytes + 1)
    except (OSError, ValueError) as exc:  # ValueError: an embedded NUL in the name
        raise ValueError(f"{where}: cannot be read: {getattr(exc, 'strerror', None) or exc}") from None
    if len(raw) > max_bytes:
        raise ValueError(f"{where}: larger than {max_bytes} bytes")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{where}: not UTF-8 text: {exc}") from None


def check_depth(data: Any, where: str, max_depth: int = MAX_DEPTH) -> Any:
    """``data`` itself if its dicts and lists nest at most ``max_depth`` deep (walked without recursion)."""
    stack = [(data, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict | list | tuple):
            if depth > max_depth:
                raise ValueError(f"{where}: nests deeper than {max_depth} levels")
            stack.extend((v, depth + 1) for v in (item.values() if isinstance(item, dict) else item))
    return data


def _parse(loads: Any, errors: Any, kind: str, text: str, where: str) -> Any:
    """``loads(text)`` with its ``errors`` and a parser's recursion as ValueErrors naming ``where``, then
    :func:`check_depth`."""
    try:
        data = loads(text)
    except RecursionError:
        raise ValueError(f"{where}: nests deeper than {MAX_DEPTH} levels") from None
    except errors as exc:
        raise ValueError(f"{where}: not valid {kind}: {exc}") from None
    return check_depth(data, where)


def parse_json(text: str, where: str) -> Any:
    return _parse(json.loads, json.JSONDecodeError, "JSON", text, where)


def parse_toml(text: str, where: str) -> dict[str, Any]:
    return _parse(tomllib.loads, tomllib.TOMLDecodeError, "TOML", text, where)


def load_json(path: str | Path, where: str, max_bytes: int = MAX_FILE_BYTES) -> Any:
    """The JSON data of ``path`` (size and nesting capped)."""
    return parse_json(read_text(path, where, max_bytes), where)


def load_toml(path: str | Path, where: str, max_bytes: int = MAX_FILE_BYTES) -> dict[str, Any]:
    """The TOML table of ``path`` (size and nesting capped)."""
    return parse_toml(read_text(path, where, max_bytes), where)


def strict_yaml_loader(base: Any = None) -> Any:
    """A subclass of ``base`` (default ``yaml.SafeLoader``) that refuses aliases and duplicate mapping keys."""
    import yaml

    class Strict(base or yaml.SafeLoader):  # type: ignore[misc]  # (a base chosen at run time)
        def compose_node(self, parent, index):
            if self.check_event(yaml.AliasEvent):
                mark = self.peek_event().start_mark
                raise yaml.composer.ComposerError(None, None, "aliases (*name) are refused", mark)
            return super().compose_node(parent, index)

        def construct_mapping(self, node, deep=False):
            seen = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                except TypeError:  # an unhashable key: the base constructor says so
                    break
                if duplicate:
                    raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}",
                                                            key_node.start_mark)
                seen.add(key)
            return super().construct_mapping(node, deep=deep)

    return Strict


def parse_yaml(text: str, where: str, loader: Any = None) -> Any:
    """YAML ``text`` through a :func:`strict_yaml_loader` (of ``loader`` if given), nesting capped."""
    import yaml

    strict = loader or strict_yaml_loader()
    # (a tag's constructor may raise ValueError or TypeError)
    return _parse(lambda t: yaml.load(t, Loader=strict), (yaml.YAMLError, ValueError, TypeError), "YAML", text,  # noqa: S506
                  where)


def safetensors_header(path: str | Path, where: str, max_bytes: int = MAX_WEIGHTS_BYTES) -> dict[str, Any]:
    """The header of a safetensors file, checked before any tensor is read: a bounded JSON header whose tensors'
    byte ranges lie within the file and add up to at most ``max_bytes`` (a sparse file may declare gigabytes)."""
    path = Path(path)
    try:
        size = path.stat().st_size
        with path.open("rb") as f:
            head = f.read(8)
            if len(head) < 8:
                raise ValueError("shorter than its header")
            (n,) = struct.unpack("<Q", head)
            if n > MAX_FILE_BYTES or 8 + n > size:
                raise ValueError(f"a header of {n} bytes")
            header = parse_json(f.read(n).decode("utf-8"), where)
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"{where} is not a readable safetensors file ({exc})") from None
    if not isinstance(header, dict):
        raise ValueError(f"{where} is not a readable safetensors file (its header is not a table)")
    total = 0
    for name, spec in header.items():
        if name == "__metadata__":
            continue
        try:
            start, end = (int(v) for v in spec["data_offsets"])
        except (TypeError, KeyError, ValueError):
            raise ValueError(f"{where}: tensor {name!r} has no data_offsets") from None
        if not 0 <= start <= end <= size - 8 - n:
            raise ValueError(f"{where}: tensor {name!r} lies outside the file")
        total += end - start
    if total > max_bytes:
        raise ValueError(f"{where}: its tensors hold {total} bytes, more than {max_bytes}")
    return header
