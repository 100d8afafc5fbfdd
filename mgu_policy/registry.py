"""The model kinds: one place maps a config's `model` ("mgu", "act") to everything of that kind.

Each kind names its config class, policy class, exported graph and the torch-free runtime's
stepper as ``module:Class`` strings, imported on first use, so that this module imports nothing
heavy: the robot wing (numpy and onnxruntime only) reads it as the training side does.
"""

from __future__ import annotations

import importlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mgu_policy.config_base import renamed_fields
from mgu_policy.config_types import checked_config


@dataclass(frozen=True)
class ModelKind:
    """What one model kind is made of, each a ``module:Class`` import path."""

    name: str
    config: str  # the config dataclass
    policy: str  # the torch module behind the `Policy` API
    graph: str  # the ONNX graph of one control step (`mgu_policy.export.graphs`)
    runtime: str  # how the torch-free runtime drives that graph (`mgu_policy.robot.steppers`)
    recurrent: bool  # one step per call with a state fed back (else a chunk of actions per call)


KINDS: dict[str, ModelKind] = {
    "mgu": ModelKind("mgu", "mgu_policy.mgu.config:MGUConfig", "mgu_policy.mgu.model:MGUPolicy",
                     "mgu_policy.export.graphs:MGUStepGraph", "mgu_policy.robot.steppers:RecurrentStepper",
                     recurrent=True),
    "act": ModelKind("act", "mgu_policy.act.config:ACTConfig", "mgu_policy.act.model:ACTPolicy",
                     "mgu_policy.export.graphs:ACTChunkGraph", "mgu_policy.robot.steppers:ChunkStepper",
                     recurrent=False),
}


def model_kind(name: Any) -> ModelKind:
    """The kind called `name`.

    Raises:
        ValueError: no kind has that name (the message lists them).
    """
    if name not in KINDS:
        raise ValueError(f"config 'model' must be one of {list(KINDS)}, got {name!r}")
    return KINDS[name]


def resolve(path: str) -> Any:
    """The object a ``module:Class`` path names, imported now."""
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


def config_class(model: str) -> type:
    """The config dataclass of a model kind."""
    return resolve(model_kind(model).config)


def policy_class(model: str) -> type:
    """The policy class of a model kind (imports torch)."""
    return resolve(model_kind(model).policy)


def graph_class(model: str) -> type:
    """The exported graph of a model kind's control step (imports torch)."""
    return resolve(model_kind(model).graph)


def runtime_class(model: str) -> type:
    """How the torch-free runtime drives a model kind's graph (numpy only)."""
    return resolve(model_kind(model).runtime)


def config_from_dict(data: dict[str, Any]) -> Any:
    """Rebuild a config from its dict, dispatching on its ``model`` field.

    Raises:
        ValueError: an unknown model, keys the config class does not have, or a value of the
            wrong kind (see :func:`check_field_types`).
    """
    data = renamed_fields(data)  # a checkpoint written before a field was renamed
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
