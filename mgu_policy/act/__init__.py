"""The modified ACT baseline (Zhao et al., 2023) with the task one-hot of the paper's §V-A.

Files, in data-flow order: ``config`` (ACTConfig, every choice documented), ``backbone``
(one CNN per camera), ``tokens`` (feature maps + task one-hot -> tokens), ``cvae`` (style
encoder and KL), ``transformer`` (encoder over tokens, decoder with k queries), ``chunks``
(time steps drawn from sequences, chunk targets, masked L1), ``model`` (ACTPolicy, the shared
Policy API; its temporal ensembling is :mod:`mgu_policy.robot.ensemble`, numpy, shared with the
runtime).
"""

from mgu_policy.act.config import ACTConfig
from mgu_policy.act.model import ACTPolicy

__all__ = ["ACTConfig", "ACTPolicy"]
