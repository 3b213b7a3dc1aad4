"""``KEY=VALUE`` overrides from the command line, as nested dicts."""

from __future__ import annotations

import ast
from collections.abc import Sequence
from typing import Any


def _value(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def parse_assignments(
    items: Sequence[str], what: str, prefixes: Sequence[str] = ()
) -> list[tuple[str | None, list[str], Any]]:
    """Parse ``[ALGO:]a.b=value`` items into (algorithm, key path, value).

    Values are Python literals where they parse as one (``1e-3``, ``True``,
    ``(1, 2)``), else strings.

    Args:
        items: The command-line items.
        what: The option's name, for messages (``"--set"``).
        prefixes: Allowed ``ALGO:`` prefixes (none allowed when empty).

    Raises:
        ValueError: On an item without ``=`` or with an unknown prefix.
    """
    out = []
    for item in items:
        target, sep, value = item.partition("=")
        if not sep or not target:
            raise ValueError(f"{what} {item!r}: expected [ALGO:]KEY=VALUE")
        algorithm, colon, key = target.rpartition(":")
        if colon and algorithm not in prefixes:
            allowed = f"allowed {list(prefixes)}" if prefixes else "none allowed"
            raise ValueError(
                f"{what} {item!r}: unknown prefix {algorithm!r} ({allowed})"
            )
        out.append((algorithm or None, key.split("."), _value(value)))
    return out


def nested(path: list[str], value: Any) -> dict[str, Any]:
    """``["a", "b"], v`` → ``{"a": {"b": v}}``."""
    out: dict[str, Any] = {path[-1]: value}
    for key in reversed(path[:-1]):
        out = {key: out}
    return out


def merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """``base`` updated by ``extra``, nested dicts merged key by key."""
    merged = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def unprefixed_overrides(items: Sequence[str], what: str) -> dict[str, Any]:
    """``KEY=VALUE`` items of option ``what`` (no prefix) as one nested dict."""
    config: dict[str, Any] = {}
    for _, path, value in parse_assignments(items, what):
        config = merge(config, nested(path, value))
    return config


def env_overrides(items: Sequence[str]) -> dict[str, Any]:
    """``--env KEY=VALUE`` items (no prefix) as one nested config dict."""
    return unprefixed_overrides(items, "--env")
