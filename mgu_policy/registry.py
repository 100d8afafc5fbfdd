"""The model kinds and their config classes: one place maps a config's `model` ("mgu", "act") to it."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from mgu_policy.act.config import ACTConfig
from mgu_policy.config_types import checked_config
from mgu_policy.mgu.config import MGUConfig

CONFIG_CLASSES: dict[str, type] = {"mgu": MGUConfig, "act": ACTConfig}


def config_class(model: str) -> type:
    """The config dataclass of a model kind (`CONFIG_CLASSES`)."""
    if model not in CONFIG_CLASSES:
        raise ValueError(f"config 'model' must be one of {list(CONFIG_CLASSES)}, got {model!r}")
    return CONFIG_CLASSES[model]


def config_from_dict(data: dict[str, Any]) -> Any:
    """Rebuild a config from its dict, dispatching on its ``model`` field.

    Raises:
        ValueError: an unknown model, keys the config class does not have, or a value of the
            wrong kind (see :func:`check_field_types`).
    """
    cls = config_class(data.get("model"))
    if hasattr(cls, "from_dict"):
        return cls.from_dict(data)
    return checked_config(cls, data)


def load_config(path: str | os.PathLike) -> Any:
    """Read a config written by :func:`save_config`.

    Raises:
        FileNotFoundError: the file is missing.
        ValueError: the file is not valid JSON or not a valid config (unknown fields, values of
            the wrong kind as :func:`check_field_types` checks them, or values out of range);
            the message names the file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no config file at {path}; save the run again or point at "
                                "the folder that holds config.json")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{path} is not valid JSON ({err}); it is corrupt: retrain or restore "
                         "it from a copy") from err
    if not isinstance(data, dict):
        raise ValueError(f"{path} must hold a JSON object, got {type(data).__name__}")
    try:
        return config_from_dict(data)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{path} is not a valid config: {err}; correct the file, or save "
                         "the run again") from err
