"""Config trees as nested dicts, before validation: how presets, config files, `hne evolve`'s
flags, `hne runs submit --set`, a sweep's fields and the API's overrides combine."""

from __future__ import annotations

from typing import Any


def deep_merge(base: dict, overrides: dict) -> dict:
    """``base`` with ``overrides`` merged in, nested dicts key by key (env options, a free-form
    dict, are replaced whole): how presets, config files, flags and API overrides combine."""
    merged = dict(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict) and key != "options":
            merged[key] = deep_merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def set_dotted(tree: dict[str, Any], key: str, value: Any) -> None:
    """``tree`` with ``value`` at the dotted ``key`` ("env.id"), nested dicts made on the way:
    how `hne evolve`'s flags, `hne runs submit --set` and a sweep's fields name config fields."""
    *parents, leaf = key.split(".")
    for i, part in enumerate(parents):
        tree = tree.setdefault(part, {})
        if not isinstance(tree, dict):
            raise ValueError(f"{'.'.join(parents[:i + 1])} holds a value, not fields: "
                             f"{key} names nothing inside it")
    tree[leaf] = value
