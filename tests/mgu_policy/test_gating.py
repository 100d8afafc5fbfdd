"""Gate weights are distributions over views; fusion matches Eqs. (8)-(9) by hand."""

import pytest
import torch

from mgu_policy.mgu.gating import ConcatFusion, MGUGate, UniformGate, fuse, make_gate, renormalise

V, D, H, B = 3, 16, 64, 7


@pytest.mark.parametrize("fusion", ["mgu", "uniform", "concat"])
@torch.no_grad()
def test_gate_weights_are_nonnegative_and_sum_to_one_over_views_per_dim(fusion):
    torch.manual_seed(0)
    gate = make_gate(fusion, V, D, H, 32)
    w = gate(torch.randn(B, V, D) * 5, torch.randn(B, H) * 5)
    assert w.shape == (B, V, D)
    assert bool((w >= 0).all())
    torch.testing.assert_close(w.sum(dim=1), torch.ones(B, D))


@torch.no_grad()
def test_mgu_gate_weights_differ_across_dimensions():
    torch.manual_seed(0)
    w = MGUGate(V, D, H, 32)(torch.randn(B, V, D), torch.randn(B, H))
    assert float((w - w[:, :, :1]).abs().max()) > 1e-4


@torch.no_grad()
def test_uniform_gate_gives_one_weight_per_view():
    torch.manual_seed(0)
    gate = UniformGate(V, D, H, 32)
    assert gate.mlp[-1].out_features == V
    w = gate(torch.randn(B, V, D), torch.randn(B, H))
    assert torch.equal(w, w[:, :, :1].expand(-1, -1, D))
    assert float((w[:, 0, 0] - w[:, 1, 0]).abs().max()) > 1e-6


def test_concat_fusion_weights_are_equal_average():
    w = ConcatFusion(V, D, H, 32)(torch.randn(B, V, D), torch.randn(B, H))
    assert torch.equal(w, torch.full((B, V, D), 1.0 / V))


def test_fused_mean_and_variance_match_hand_computation():
    weights = torch.tensor([[[0.2, 0.5], [0.3, 0.25], [0.5, 0.25]]])  # (1, V=3, D=2)
    means = torch.tensor([[[1.0, -2.0], [3.0, 0.0], [-1.0, 4.0]]])
    variances = torch.tensor([[[0.5, 1.0], [2.0, 0.1], [1.0, 3.0]]])
    mean, var = fuse(weights, means, variances)
    expected_mean = [0.2 * 1 + 0.3 * 3 + 0.5 * -1, 0.5 * -2 + 0.25 * 0 + 0.25 * 4]
    expected_var = [0.2 * 0.5 + 0.3 * 2 + 0.5 * 1, 0.5 * 1 + 0.25 * 0.1 + 0.25 * 3]
    torch.testing.assert_close(mean, torch.tensor([expected_mean]))
    torch.testing.assert_close(var, torch.tensor([expected_var]))


def test_renormalise_zeroes_missing_views_and_sums_to_one():
    w = torch.softmax(torch.randn(2, V, D), dim=1)
    present = torch.tensor([[True, False, True], [False, False, False]])
    out = renormalise(w, present)
    assert torch.equal(out[0, 1], torch.zeros(D))
    torch.testing.assert_close(out[0].sum(dim=0), torch.ones(D))
    torch.testing.assert_close(out[0, 0] / out[0, 2], w[0, 0] / w[0, 2])
    assert torch.equal(out[1], w[1])


def test_unknown_fusion_lists_valid_names():
    with pytest.raises(ValueError, match="concat.*mgu.*uniform"):
        make_gate("attention", V, D, H, 32)
