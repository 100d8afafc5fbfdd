"""The objective of Eq. (12): closed-form KL, clipping at alpha, masking past the end."""

import torch
from torch.distributions import Normal, kl_divergence

from mgu_policy.losses import alignment_kl, gaussian_kl, policy_loss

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
