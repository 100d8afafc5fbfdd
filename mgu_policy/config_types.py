"""A config's values checked against its fields' kinds before it is built (from JSON or `--set`)."""

from __future__ import annotations

import dataclasses
import json
from typing import Any


def checked_config(cls: type, data: dict[str, Any]) -> Any:
    """``cls(**data)`` once :func:`check_field_types` has accepted ``data``."""
    check_field_types(cls, data)
    return cls(**data)


# a default's type -> (one, several, the value types accepted for it)
_KINDS = {bool: ("a boolean", "booleans", (bool,)), int: ("an integer", "integers", (int,)),
          float: ("a number", "numbers", (int, float)), str: ("a string", "strings", (str,)),
          tuple: ("a list", "lists", (tuple, list)), list: ("a list", "lists", (tuple, list)),
          dict: ("a mapping", "mappings", (dict,))}


def check_field_types(cls: type, data: dict[str, Any]) -> None:
    """Each value must be a field of ``cls`` with the kind of value its default has.

    Kinds are bool, int, float (an int is accepted), str, list (for tuples) and mapping, and
    the items of lists and mappings are checked the same way: ``latent_dim: 16.0``,
    ``encoder_channels: [8, "16", 32]`` and ``use_kl: 1`` are all refused.

    Raises:
        ValueError: naming the unknown fields, or the field, the kind it needs and the value.
    """
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"{cls.__name__} has no fields {unknown}; valid fields: {sorted(known)}")
    defaults = cls()
    for name, value in data.items():
        default = getattr(defaults, name)
        if type(default) in _KINDS and not _fits(default, value):
            raise ValueError(f"{cls.__name__}.{name} must be {_describe(default)} "
                             f"(default {_plain(default)!r}), got {value!r}")


def _item_template(default: Any) -> Any:
    """The value every item of a list or mapping default must be like (None: no rule)."""
    items = list(default.values()) if isinstance(default, dict) else (
        list(default) if isinstance(default, (tuple, list)) else [])
    if items and type(items[0]) in _KINDS and all(type(i) is type(items[0]) for i in items):
        return items[0]
    return None


def _fits(default: Any, value: Any) -> bool:
    accepted = _KINDS[type(default)][2]
    if not isinstance(value, accepted) or (isinstance(value, bool) and not isinstance(default, bool)):
        return False
    template = _item_template(default)
    items = value.values() if isinstance(value, dict) else value
    return template is None or all(_fits(template, item) for item in items)


def _describe(default: Any, several: bool = False) -> str:
    one, many, _ = _KINDS[type(default)]
    template = _item_template(default)
    head = many if several else one
    return head if template is None else f"{head} of {_describe(template, several=True)}"


def _plain(value: Any) -> Any:
    """A default as it reads in JSON (lists for tuples)."""
    return json.loads(json.dumps(value))
