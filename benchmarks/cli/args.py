"""Argument types of the `mgu` command: each checks one kind of value at parse time."""

from __future__ import annotations

import argparse
import json
import os
import re
from collections.abc import Callable
from pathlib import Path

MAX_WORKERS = 64  # processes; more only queue up (each rollout worker holds a renderer and a policy)
MAX_SEED = 2**31 - 1  # training seeds: numpy takes < 2**32, and seed + 1 seeds the augmentation


def int_in(low: int, high: int | None = None) -> Callable[[str], int]:
    """An argparse ``type=``: an integer in [low, high] (no upper bound when high is None)."""
    rule = f"an integer >= {low}" if high is None else f"an integer from {low} to {high}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {rule}, got {text!r}") from None
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"must be {rule}, got {value}")
        return value

    return parse


positive_int, nonneg_int = int_in(1), int_in(0)
workers_int, seed_int = int_in(1, MAX_WORKERS), int_in(0, MAX_SEED)


def float_in(low: float, high: float, unit: str = "") -> Callable[[str], float]:
    """An argparse ``type=``: a number in [low, high] (nan refused); `unit`, e.g. " rad", ends the messages."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number{' in' + unit if unit else ''}, got {text!r}") from None
        if not low <= value <= high:  # also refuses nan
            raise argparse.ArgumentTypeError(f"must be from {low:g} to {high:g}{unit}, got {text}")
        return value

    return parse


def noise_std(text: str) -> float:
    """An argparse ``type=``: a recovery-demo noise std in radians, 0 to MAX_NOISE_STD."""
    from kitchen_sim.recording_settings import MAX_NOISE_STD

    return float_in(0.0, MAX_NOISE_STD, " rad")(text)


def noise_corr(text: str) -> float:
    """An argparse ``type=``: a recovery-demo noise correlation time, 0 to MAX_NOISE_CORR_STEPS steps."""
    from kitchen_sim.recording_settings import MAX_NOISE_CORR_STEPS

    return float_in(0.0, MAX_NOISE_CORR_STEPS, " control steps")(text)


def layout_spread(text: str) -> float:
    """An argparse ``type=``: a demonstrations' layout spread, 0 to MAX_LAYOUT_SPREAD."""
    from kitchen_sim.layout import MAX_LAYOUT_SPREAD

    return float_in(0.0, MAX_LAYOUT_SPREAD, " (times the benchmark's position range)")(text) + 0.0  # -0 is 0


def grasp_miss_rate(text: str) -> float:
    """An argparse ``type=``: a demonstrations' grasp miss rate, 0 to MAX_MISS_RATE."""
    from kitchen_sim.grasp_miss import MAX_MISS_RATE

    return float_in(0.0, MAX_MISS_RATE, " (a fraction of the episodes)")(text)


def protocol_arg(text: str) -> int:
    """An argparse ``type=``: a benchmark protocol (`kitchen_sim.protocols`), 1 or 2."""
    from kitchen_sim.protocols import PROTOCOLS, check_protocol

    try:
        return check_protocol(int(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"unknown protocol {text!r}; valid: {', '.join(map(str, PROTOCOLS))} "
                                         "(1: the paper's layouts, 2: layouts a blind policy cannot guess)") from None


PROTOCOL_HELP = ("which starting layouts: 1, the paper's (default; reproduces every committed result), or 2, "
                 "layouts a blind policy cannot guess (docs/benchmark_protocol.md)")


def image_scale(text: str) -> float:
    """An argparse ``type=``: a demonstrations' image scale (`kitchen_sim.image_scale.camera_shapes`)."""
    from kitchen_sim.image_scale import camera_shapes

    try:
        value = float(text)
        camera_shapes(value)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err) if "scale" in str(err) else f"not a number: {text!r}") from None
    return value


def named_values(fields: dict) -> dict:
    """`--set` fields with their named values spelled out: ``layout_columns=task_own`` -> each
    task's own target columns (`kitchen_sim.layout_targets.task_own_columns`).

    Raises:
        ValueError: ``layout_columns`` given as text other than ``task_own``.
    """
    value = fields.get("layout_columns")
    if not isinstance(value, str):
        return fields
    if value != "task_own":
        raise ValueError(f'--set layout_columns={value}: the named value is "task_own"; or give a '
                         'mapping of task names to column lists, e.g. {"ball_transport": [10, 11]}')
    from kitchen_sim.layout_targets import task_own_columns

    return dict(fields, layout_columns={task: list(c) for task, c in task_own_columns().items()})


def check_overrides(variant: str, fields: dict) -> None:
    """`--set` values have the kinds of their config fields, list items included."""
    from mgu_policy.config_types import check_field_types
    from mgu_policy.registry import config_class
    from mgu_policy.rows import get_variant

    try:
        check_field_types(config_class(get_variant(variant).model), fields)
    except ValueError as err:
        raise ValueError(f'--set {err}; values are JSON: 20, 0.5, true, "text", [1, 2]') from err


def device_arg(text: str) -> str:
    """An argparse ``type=``: "cpu", or a CUDA device that torch sees ("cuda", "cuda:N")."""
    match = re.fullmatch(r"cpu|cuda(?::(\d+))?", text)
    if match is None:
        raise argparse.ArgumentTypeError(f"unknown device {text!r}; use cpu, cuda or cuda:N")
    if text != "cpu":
        import torch

        if not torch.cuda.is_available():
            raise argparse.ArgumentTypeError(f"{text} asked for, but torch {torch.__version__} sees no CUDA "
                                             "device; use --device cpu")
        count = torch.cuda.device_count()
        if int(match.group(1) or 0) >= count:
            raise argparse.ArgumentTypeError(f"{text} does not exist: torch sees {count} CUDA device(s); "
                                             f"use cuda:0 .. cuda:{count - 1}, or --device cpu")
    return text


def dask_arg(text: str) -> str:
    """An argparse ``type=``: "local" (a cluster on this machine) or a scheduler's tcp://HOST:PORT."""
    if text != "local" and re.fullmatch(r"(tcp|tls)://[^\s/:]+:\d{1,5}", text) is None:
        raise argparse.ArgumentTypeError(f"must be local or a scheduler address tcp://HOST:PORT "
                                         f"(e.g. tcp://127.0.0.1:8786), got {text!r}")
    return text


def _usable_path(text: str) -> Path:
    """``Path(text)``, once the file system accepts its form (each name within its length limit)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty path names no file or folder (it would be the current folder); "
                                         "give one, e.g. runs/my_run")
    path = Path(text)
    try:
        path.exists()
    except OSError as err:  # ENAMETOOLONG and the like: the path cannot even be looked up
        raise argparse.ArgumentTypeError(f"{text[:60]}...: {err.strerror}; give a shorter path (each name in it "
                                         f"at most {os.pathconf('/', 'PC_NAME_MAX')} bytes)") from None
    return path


def folder_arg(text: str) -> Path:
    """An argparse ``type=``: a folder to write into; it may not exist yet, but it may not be a file."""
    path = _usable_path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is an existing file; give a folder (an existing or a new one)")
    return path


def file_arg(text: str) -> Path:
    """An argparse ``type=``: a file to write; it may not be an existing folder."""
    path = _usable_path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{path} is a folder; give a file path (e.g. {path / 'results.json'})")
    return path


def key_texts(pairs: list[str] | None, option: str, form: str, example: str) -> dict[str, str]:
    """`["a=1", "b=x"]` -> {"a": "1", "b": "x"}: the KEY=VALUE pairs of a repeatable option.

    Raises:
        ValueError: a pair is not `form` (the message names `option` and shows `example`), or a
            key is given twice.
    """
    texts: dict[str, str] = {}
    for pair in pairs or []:
        key, sep, text = pair.partition("=")
        if not sep or not key or not text:
            raise ValueError(f"{option} takes {form} (e.g. {example}), got {pair!r}")
        if key in texts:
            raise ValueError(f"{option} {key} given twice; give each once")
        texts[key] = text
    return texts


def key_values(pairs: list[str] | None, option: str, form: str, example: str) -> dict:
    """As `key_texts`, each value read as JSON if it is JSON, else kept as text:
    `["chunk_size=20", "lr=3e-4", "mode=concat"]` -> {"chunk_size": 20, "lr": 0.0003, "mode": "concat"}."""
    values = {}
    for key, text in key_texts(pairs, option, form, example).items():
        try:
            values[key] = json.loads(text)
        except json.JSONDecodeError:
            values[key] = text
    return values
