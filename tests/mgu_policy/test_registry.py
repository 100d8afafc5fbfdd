"""The model registry: every kind's config, policy, graph and runtime resolve, and no code outside
it tells the kinds apart by name."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
import torch

from mgu_policy.registry import KINDS, config_class, graph_class, model_kind, policy_class, runtime_class

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_kind_resolves_to_its_four_parts(kind):
    config = config_class(kind)()
    assert config.model == kind and dataclasses.is_dataclass(config)
    policy = policy_class(kind)(config)
    assert isinstance(policy, torch.nn.Module) and hasattr(policy, "act")
    assert issubclass(graph_class(kind), torch.nn.Module)
    stepper = runtime_class(kind)
    assert callable(stepper.reset) and callable(stepper.step)
    assert model_kind(kind).recurrent == hasattr(config, "gru_hidden")


def test_an_unknown_kind_is_named_with_the_known_ones():
    with pytest.raises(ValueError, match=re.escape("config 'model' must be one of ['mgu', 'act'], got 'diffusion'")):
        model_kind("diffusion")


def test_no_product_code_tells_the_kinds_apart_by_name():
    """Outside the registry, each config's check of its own `model` field is the only place a kind
    is compared by name."""
    compare = re.compile(r"""(==|!=)\s*["'](mgu|act)["']|["'](mgu|act)["']\s*(==|!=)""")
    allowed = {"mgu_policy/mgu/config.py", "mgu_policy/act/config.py"}
    found = []
    for package in ("mgu_policy", "benchmarks", "kitchen_sim"):
        for path in (ROOT / package).rglob("*.py"):
            rel = path.relative_to(ROOT).as_posix()
            for number, line in enumerate(path.read_text().splitlines(), 1):
                if compare.search(line) and rel not in allowed and "variant ==" not in line:
                    found.append(f"{rel}:{number}: {line.strip()}")
    assert found == []
