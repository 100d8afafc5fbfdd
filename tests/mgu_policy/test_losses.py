"""The objective of Eq. (12): closed-form KL, the readings of the bound at alpha (value and
gradient on both sides of it), masking past the end."""

import pytest
import torch
from torch.distributions import Normal, kl_divergence

from mgu_policy.mgu.losses import (
    alignment_kl,
    bounded_kl,
    gaussian_kl,
    kl_entries,
    policy_loss,
    summed_kl,
)

WEIGHTS = {"lambda1": 3e3, "lambda2": 3e3, "lambda3": 10.0}


def test_gaussian_kl_matches_torch_distributions_on_random_inputs():
    g = torch.Generator().manual_seed(0)
    mp, mq = torch.randn(50, 16, generator=g), torch.randn(50, 16, generator=g)
    vp = torch.rand(50, 16, generator=g) * 3 + 0.01
    vq = torch.rand(50, 16, generator=g) * 3 + 0.01
    expected = kl_divergence(Normal(mp, vp.sqrt()), Normal(mq, vq.sqrt())).sum(-1)
    torch.testing.assert_close(gaussian_kl(mp, vp, mq, vq), expected)
    assert torch.equal(gaussian_kl(mp, vp, mp, vp), torch.zeros(50))


def test_alignment_kl_sums_views_and_clips_at_alpha():
    g = torch.Generator().manual_seed(1)
    fm, fv = torch.randn(8, 4, generator=g) * 0.1, torch.ones(8, 4)
    vm, vv = fm.unsqueeze(1).repeat(1, 3, 1), torch.ones(8, 3, 4)
    vm[:4] += 5.0  # far apart: sum of KLs well above alpha
    vm[4:] += 0.01  # close: far below alpha
    kl = alignment_kl(fm, fv, vm, vv, alpha=1.0)
    assert torch.equal(kl[:4], torch.ones(4))
    unclipped = sum(gaussian_kl(fm, fv, vm[:, n], vv[:, n]) for n in range(3))
    torch.testing.assert_close(kl[4:], unclipped[4:])
    assert float(kl[4:].max()) < 1.0


def test_clipped_kl_has_zero_gradient_above_alpha_and_nonzero_below():
    fm = torch.zeros(2, 4, requires_grad=True)
    vm = torch.tensor([[[3.0] * 4] * 3, [[0.05] * 4] * 3])  # (2, V=3, D=4)
    kl = alignment_kl(fm, torch.ones(2, 4), vm, torch.ones(2, 3, 4), alpha=1.0)
    kl.sum().backward()
    assert torch.equal(fm.grad[0], torch.zeros(4))
    assert float(fm.grad[1].abs().min()) > 0


def test_future_term_is_masked_past_the_end_not_wrapped():
    g = torch.Generator().manual_seed(2)
    b, t, a, f = 2, 10, 5, 4
    action = torch.randn(b, t, a, generator=g)
    pred_now, pred_future = torch.randn(b, t, a, generator=g), torch.randn(b, t, a, generator=g)
    mask = torch.ones(b, t, dtype=torch.bool)
    base, terms = policy_loss(pred_now, pred_future, action, mask, None, future_offset=f,
                              **WEIGHTS)
    changed = pred_future.clone()
    changed[:, t - f:] += 100.0  # these steps have no a_{t+F}
    same, _ = policy_loss(pred_now, changed, action, mask, None, future_offset=f, **WEIGHTS)
    assert torch.equal(base, same)
    expected = (pred_future[:, :t - f] - action[:, f:]).square().mean()
    torch.testing.assert_close(terms["future"], expected)


def test_padded_steps_do_not_count():
    g = torch.Generator().manual_seed(3)
    action = torch.randn(1, 8, 3, generator=g)
    pred = torch.randn(1, 8, 3, generator=g)
    mask = torch.tensor([[True] * 5 + [False] * 3])
    kl = torch.rand(1, 8, generator=g)
    loss, terms = policy_loss(pred, pred, action, mask, kl, future_offset=2, **WEIGHTS)
    torch.testing.assert_close(terms["action"], (pred[0, :5] - action[0, :5]).square().mean())
    torch.testing.assert_close(terms["future"], (pred[0, :3] - action[0, 2:5]).square().mean())
    torch.testing.assert_close(terms["kl"], kl[0, :5].mean())
    torch.testing.assert_close(
        loss, 3e3 * terms["action"] + 3e3 * terms["future"] + 10.0 * terms["kl"])


def test_per_dim_option_divides_the_kl_by_the_latent_size():
    g = torch.Generator().manual_seed(4)
    fm, vm = torch.randn(3, 16, generator=g) * 0.1, torch.randn(3, 2, 16, generator=g) * 0.1
    fv, vv = torch.ones(3, 16), torch.ones(3, 2, 16)
    summed = alignment_kl(fm, fv, vm, vv, alpha=100.0)
    torch.testing.assert_close(alignment_kl(fm, fv, vm, vv, alpha=100.0, per_dim=True),
                               summed / 16)


# --- the readings of Eq. (11) -------------------------------------------------------------
# One step, V = 2 views, D = 3 dims, all variances 1: KL entry (v, d) = 0.5 * (mu_f - mu_v)^2.
# Differentiating with respect to the fused mean and the view means covers every path.

ALPHA = 1.0


def _kl_inputs(offset: float):
    """Fused mean 0, view means ``offset`` everywhere: summed KL = 6 * 0.5 * offset^2."""
    fm = torch.zeros(1, 3, requires_grad=True)
    vm = torch.full((1, 2, 3), offset, requires_grad=True)
    return fm, torch.ones(1, 3), vm, torch.ones(1, 2, 3)


def _value_and_grads(reading: str, offset: float):
    fm, fv, vm, vv = _kl_inputs(offset)
    value = alignment_kl(fm, fv, vm, vv, alpha=ALPHA, reading=reading)
    value.sum().backward()
    return value.detach()[0], fm.grad.clone(), vm.grad.clone()


def _summed_and_grads(offset: float):
    fm, fv, vm, vv = _kl_inputs(offset)
    total = summed_kl(kl_entries(fm, fv, vm, vv))
    total.sum().backward()
    return total.detach()[0], fm.grad.clone(), vm.grad.clone()


ABOVE, BELOW = 0.8, 0.2  # summed KL 1.92 and 0.12 against alpha = 1


@pytest.mark.parametrize("reading", ["literal", "keep_direction", "per_entry", "free_bits"])
def test_every_reading_is_the_summed_kl_where_nothing_is_clipped(reading):
    fm, fv, vm, vv = _kl_inputs(0.0)
    vm = vm.detach() + torch.tensor([0.1, 0.2, 0.05]) * torch.tensor([[1.0], [-1.0]])
    total = summed_kl(kl_entries(fm, fv, vm, vv))
    value = alignment_kl(fm, fv, vm, vv, alpha=ALPHA if reading != "free_bits" else 1e-6,
                         reading=reading)
    assert float(total.detach()) < ALPHA / 6  # every entry below its per-entry share as well
    torch.testing.assert_close(value, total)


def _assert_is_the_plain_sum(reading: str, kl: float) -> None:
    """Where the bound is idle, a reading's value and gradients are the summed KL's."""
    value, gf, gv = _value_and_grads(reading, kl)
    total, tf, tv = _summed_and_grads(kl)
    torch.testing.assert_close(value, total)
    torch.testing.assert_close(gf, tf)
    torch.testing.assert_close(gv, tv)


def test_summed_kl_is_the_sum_over_views_and_dimensions():
    total, gf, gv = _summed_and_grads(ABOVE)
    torch.testing.assert_close(total, torch.tensor(6 * 0.5 * ABOVE**2))
    torch.testing.assert_close(gf, torch.full((1, 3), -2 * ABOVE))  # d/dmu_f sum_v 0.5 (mu_f - mu_v)^2
    torch.testing.assert_close(gv, torch.full((1, 2, 3), ABOVE))


def test_literal_reading_is_min_with_zero_gradient_above_alpha():
    value, gf, gv = _value_and_grads("literal", ABOVE)
    assert float(value) == ALPHA
    assert torch.equal(gf, torch.zeros_like(gf)) and torch.equal(gv, torch.zeros_like(gv))
    _assert_is_the_plain_sum("literal", BELOW)


def test_keep_direction_scales_the_gradient_by_alpha_over_kl_above_alpha():
    value, gf, gv = _value_and_grads("keep_direction", ABOVE)
    total, tf, tv = _summed_and_grads(ABOVE)
    assert float(total) > ALPHA
    torch.testing.assert_close(value, torch.tensor(ALPHA))  # the literal value
    torch.testing.assert_close(gf, ALPHA / total * tf)
    torch.testing.assert_close(gv, ALPHA / total * tv)
    assert float(gf.abs().min()) > 0
    _assert_is_the_plain_sum("keep_direction", BELOW)


def test_keep_direction_at_zero_kl_is_zero_and_finite():
    value, gf, gv = _value_and_grads("keep_direction", 0.0)
    assert float(value) == 0.0
    assert torch.isfinite(gf).all() and torch.isfinite(gv).all()


def test_free_bits_is_max_with_zero_gradient_below_alpha():
    value, gf, gv = _value_and_grads("free_bits", BELOW)
    assert float(value) == ALPHA
    assert torch.equal(gf, torch.zeros_like(gf)) and torch.equal(gv, torch.zeros_like(gv))
    _assert_is_the_plain_sum("free_bits", ABOVE)


def test_per_entry_clips_each_entry_at_an_even_share_of_alpha():
    share = ALPHA / 6  # V * D = 6 entries
    value, gf, gv = _value_and_grads("per_entry", ABOVE)  # every entry 0.32 > 1/6
    torch.testing.assert_close(value, torch.tensor(ALPHA))
    assert torch.equal(gf, torch.zeros_like(gf)) and torch.equal(gv, torch.zeros_like(gv))
    _assert_is_the_plain_sum("per_entry", BELOW)  # every entry 0.02 < 1/6
    # mixed: view 0 far (clipped entries), view 1 close; the sum is above alpha, yet the
    # close view still gets the gradient of its own entries, the far one none
    fm, fv, _, vv = _kl_inputs(0.0)
    vm = torch.tensor([[[1.0] * 3, [0.1] * 3]], requires_grad=True)
    value = alignment_kl(fm, fv, vm, vv, alpha=ALPHA, reading="per_entry")
    value.sum().backward()
    torch.testing.assert_close(value.detach()[0], torch.tensor(3 * share + 3 * 0.5 * 0.1**2))
    assert torch.equal(vm.grad[0, 0], torch.zeros(3))
    torch.testing.assert_close(vm.grad[0, 1], torch.full((3,), 0.1))


@pytest.mark.parametrize("reading", ["literal", "keep_direction", "per_entry", "free_bits"])
def test_per_dim_option_divides_every_reading_by_the_latent_size(reading):
    g = torch.Generator().manual_seed(5)
    fm, vm = torch.randn(4, 16, generator=g) * 0.05, torch.randn(4, 3, 16, generator=g) * 0.05
    fv, vv = torch.ones(4, 16), torch.ones(4, 3, 16)
    entries = kl_entries(fm, fv, vm, vv)
    alpha = 1e-6 if reading == "free_bits" else 100.0  # nothing bounded
    torch.testing.assert_close(bounded_kl(entries, alpha, reading, per_dim=True),
                               summed_kl(entries) / 16)


def test_an_unknown_reading_lists_the_valid_ones():
    entries = torch.zeros(2, 3, 4)
    with pytest.raises(ValueError, match="reading must be one of .*keep_direction.* got 'soft'"):
        bounded_kl(entries, 1.0, "soft")
