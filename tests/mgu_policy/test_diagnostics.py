"""The per-epoch diagnostics against hand-computed truth: pooled statistics, per-term gradient
norms (and that they leave .grad alone), per-joint RMSE in physical units."""

import numpy as np
import pytest
import torch

from mgu_policy.training.diagnostics import SamplePool, joint_rmse, term_grad_norms


def test_pool_statistics_are_those_of_all_values_of_the_epoch():
    pool = SamplePool()
    pool.add({"kl_raw": torch.tensor([0.5, 2.0, 3.0]), "kl_below_alpha": torch.tensor([1.0, 0.0, 0.0])})
    pool.add({"kl_raw": torch.tensor([4.0, 0.1]), "kl_below_alpha": torch.tensor([0.0, 1.0]),
              "view_var": torch.tensor([0.2, 0.4, 0.9])})
    stats = pool.statistics()
    values = np.array([0.5, 2.0, 3.0, 4.0, 0.1])
    assert stats["kl_raw_median"] == pytest.approx(2.0)
    assert stats["kl_raw_p10"] == pytest.approx(np.quantile(values, 0.1))
    assert stats["kl_below_alpha_fraction"] == pytest.approx(0.4)
    assert stats["view_var_median"] == pytest.approx(0.4)
    assert SamplePool().statistics() == {}


def test_term_grad_norms_are_each_terms_gradient_norm_and_leave_grad_alone():
    w = torch.nn.Parameter(torch.tensor([1.0, -2.0]))
    other = torch.nn.Parameter(torch.tensor([3.0]))
    x = w * 2.0
    parts = {"a": (x * 3.0).sum(), "b": (x.square()).sum() * 0.5, "c": other.sum() * 4.0}
    norms = term_grad_norms(parts, [w])
    assert norms["grad_norm_encoder_a"] == pytest.approx(6.0 * np.sqrt(2))  # d/dw = [6, 6]
    assert norms["grad_norm_encoder_b"] == pytest.approx(np.linalg.norm([4.0, -8.0]))  # 4 w
    assert norms["grad_norm_encoder_c"] == 0.0  # does not reach w
    assert w.grad is None and other.grad is None
    sum(parts.values()).backward()  # the graph is still there for the step
    torch.testing.assert_close(w.grad, torch.tensor([10.0, -2.0]))


def test_joint_rmse_scales_by_the_std_of_each_joint():
    sq_err = np.array([[1.0, 0.25], [9.0, 0.25]])  # RMSE normalised: sqrt(5), 0.5
    rmse = joint_rmse(sq_err, [0.1, 0.02], ("waist", "gripper"))
    assert rmse == pytest.approx({"rmse_waist": 0.1 * np.sqrt(5), "rmse_gripper": 0.01})
    assert set(joint_rmse(sq_err, [1.0, 1.0], ())) == {"rmse_0", "rmse_1"}
