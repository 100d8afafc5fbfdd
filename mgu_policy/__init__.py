"""The multi-view gating unit (MGU) policy family and its training (knows nothing of MuJoCo).

One control step t, for N camera views (Section III of the paper)::

    I^1_t ... I^N_t (uint8 HWC)          h_{t-1}
        |          |                        |
    conv x3    conv x3     (batched over all t in training)
        |          |                        |
    FC x3 [feat, h_{t-1}] -> mu^n, v^n  <---+      encoders.py
        | sample z^n (means at inference)   |
        v                                   |
    gate MLP [z^1..z^N, h_{t-1}] -> sigma^n (softmax over views)   gating.py
    mu_t = sum sigma^n * mu^n,  v_t = sum sigma^n * v^n  -> z_t
        |
    GRU([z_t, task one-hot], h_{t-1}) -> h_t                      model.py
        |--> MLP -> a_t          |--> MLP -> a_{t+F}
    loss: l1 MSE(a_t) + l2 MSE(a_{t+F}) + l3 min(sum_n KL(fused || view n), alpha)   losses.py

Table I rows are named config deltas in ``variants``; ``train.train`` trains any of them;
``checkpoint.save`` / ``checkpoint.load`` move a policy through ``config.json`` +
``model.safetensors``.
"""

from mgu_policy.config import MGUConfig, load_config, save_config
from mgu_policy.policy import Batch, Policy
from mgu_policy.variants import VARIANT_NAMES, VARIANTS, build_policy, make_config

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
