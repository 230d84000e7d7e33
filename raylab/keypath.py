"""Key paths into a scene dict: ``objects[0].shape.subdivisions`` -> keys and indices.

Experiments override a base scene by key path (``[variants]``, ``[grid]``, ``[common]``) and
``raylab render --set KEY=VALUE`` does the same on the command line; both go through these two
functions, so a path means the same thing everywhere and is refused with the same message.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

__all__ = ["apply_override", "deepcopy", "format_parts", "get_value", "parse_key_path"]

_SEGMENT_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def parse_key_path(path: str) -> list[str | int]:
    """Split a key path such as ``objects[0].shape.subdivisions`` into keys and indices.

    Parameters
    ----------
    path : str
        Dot-separated names, each optionally followed by ``[index]`` parts.

    Returns
    -------
    list of str and int
        ``["objects", 0, "shape", "subdivisions"]``.

    Raises
    ------
    ValueError
        The path is not of that form.
    """
    if not isinstance(path, str) or not path:
        raise ValueError("a key path must be a non-empty string like 'objects[0].shading'")
    parts: list[str | int] = []
    for segment in path.split("."):
        match = _SEGMENT_RE.match(segment)
        if match is None:
            raise ValueError(f"malformed key path segment {segment!r} (expected name or name[i])")
        parts.append(match.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", match.group(2)))
    return parts


def apply_override(data: dict[str, Any], path: str, value: Any) -> None:
    """Set ``value`` at key path ``path`` inside the nested dict ``data``, in place.

    Parameters
    ----------
    data : dict
        A scene dict (tables are dicts, arrays of tables are lists).
    path : str
        Key path, see :func:`parse_key_path`.
    value : object
        The new value (a TOML value: scalar, list or table). Copied.

    Raises
    ------
    ValueError
        Malformed path, an index out of range, or a path through a non-table value.

    Notes
    -----
    Missing tables along the path are created (``render.spp`` works on a scene without
    ``[render]``); list indices must exist. Whether the value is valid is left to the
    scene's own validation.
    """
    parts = parse_key_path(path)
    node: Any = data
    for i, (key, nxt) in enumerate(zip(parts[:-1], parts[1:])):
        where = format_parts(parts[: i + 1])
        if isinstance(key, int):
            if not isinstance(node, list):
                raise ValueError(f"{format_parts(parts[:i])} is not an array")
            if key >= len(node):
                raise ValueError(f"index {key} out of range: {format_parts(parts[:i])} has {len(node)} entries")
            node = node[key]
        else:
            if not isinstance(node, dict):
                raise ValueError(f"{format_parts(parts[:i]) or 'the scene'} is not a table")
            if key not in node:
                if isinstance(nxt, int):
                    raise ValueError(f"{where} does not exist in the base scene")
                node[key] = {}
            node = node[key]
        if not isinstance(node, (dict, list)):
            raise ValueError(f"{where} is a {type(node).__name__}, not a table or array")
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list):
            raise ValueError(f"{format_parts(parts[:-1])} is not an array")
        if last >= len(node):
            raise ValueError(f"index {last} out of range: {format_parts(parts[:-1])} has {len(node)} entries")
    elif not isinstance(node, dict):
        raise ValueError(f"{format_parts(parts[:-1]) or 'the scene'} is not a table")
    node[last] = deepcopy(value)


def format_parts(parts: Sequence[str | int]) -> str:
    """``["objects", 0, "shape"]`` -> ``"objects[0].shape"``."""
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def deepcopy(value: Any) -> Any:
    """A copy of a TOML value (nested dicts and lists; scalars are immutable)."""
    if isinstance(value, dict):
        return {k: deepcopy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [deepcopy(v) for v in value]
    return value


def get_value(data: dict[str, Any], path: str) -> Any:
    """The value at key path ``path`` of ``data``; ValueError if it does not exist."""
    node: Any = data
    parts = parse_key_path(path)
    for i, key in enumerate(parts):
        ok = (isinstance(key, int) and isinstance(node, list) and key < len(node)) or (
            isinstance(key, str) and isinstance(node, dict) and key in node)
        if not ok:
            raise ValueError(f"a computed value needs an input: {format_parts(parts[: i + 1])} is not set "
                             "(set it in the scene, [common] or an earlier grid axis)")
        node = node[key]
    return node
