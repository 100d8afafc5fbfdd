"""The multi-view gating unit (MGU) policy family and its training (knows nothing of MuJoCo).

One control step t, for N camera views (Section III of the paper)::

    I^1_t ... I^N_t (uint8 HWC)          h_{t-1}
        |          |                        |
    conv x3    conv x3     (batched over all t in training)
        |          |                        |
    FC x3 [feat, h_{t-1}] -> mu^n, v^n  <---+      mgu/encoders.py
        | sample z^n (means at inference)   |
        v                                   |
    gate MLP [z^1..z^N, h_{t-1}] -> sigma^n (softmax over views)   mgu/gating.py
    mu_t = sum sigma^n * mu^n,  v_t = sum sigma^n * v^n  -> z_t
        |
    GRU([z_t, task one-hot], h_{t-1}) -> h_t                      mgu/model.py
        |--> MLP -> a_t          |--> MLP -> a_{t+F}
    loss: l1 MSE(a_t) + l2 MSE(a_{t+F}) + l3 [sum_n KL(fused || view n) bounded at alpha]   mgu/losses.py

Table I rows are named config deltas in ``rows`` (re-exported by ``variants``); ``training.loop.train``
trains any of them; ``checkpoint.save`` / ``checkpoint.load`` move a policy through ``config.json`` +
``model.safetensors``.

The package's top level imports nothing heavy: the names below are resolved on first use
(PEP 562), so that the ``robot`` wing (numpy + onnxruntime only)
import on a robot computer that has no torch.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "MGUConfig": "mgu_policy.mgu.config",
    "load_config": "mgu_policy.registry",
    "save_config": "mgu_policy.mgu.config",
    "Batch": "mgu_policy.policy",
    "Policy": "mgu_policy.policy",
    "VARIANTS": "mgu_policy.variants",
    "VARIANT_NAMES": "mgu_policy.variants",
    "build_policy": "mgu_policy.variants",
    "make_config": "mgu_policy.variants",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'mgu_policy' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "VARIANTS",
    "VARIANT_NAMES",
    "Batch",
    "MGUConfig",
    "Policy",
    "build_policy",
    "load_config",
    "make_config",
    "save_config",
]
