"""Per-view encoder and decoder shapes; the split first FC layer equals one on [feat, h]."""

import torch

from mgu_policy.mgu.encoders import ViewDecoder, ViewEncoder, conv_grid


def test_conv_grid_halves_three_times():
    assert conv_grid(48, 64) == [(24, 32), (12, 16), (6, 8)]


@torch.no_grad()
def test_encoder_outputs_a_16d_gaussian_with_positive_variance():
    torch.manual_seed(0)
    enc = ViewEncoder((48, 64), (16, 32, 32), (128, 64), hidden_dim=64, latent_dim=16,
                      min_variance=1e-4)
    feats = enc.features(torch.rand(6, 3, 48, 64))
    assert feats.shape == (6, 128)
    mean, var = enc.distribution(feats, torch.randn(6, 64))
    assert mean.shape == var.shape == (6, 16)
    assert bool((var >= 1e-4).all())


@torch.no_grad()
def test_first_fc_layer_is_one_linear_map_of_features_and_hidden():
    torch.manual_seed(0)
    enc = ViewEncoder((16, 20), (4, 8, 8), (32, 16), hidden_dim=10, latent_dim=16,
                      min_variance=1e-4)
    images, hidden = torch.rand(3, 3, 16, 20), torch.randn(3, 10)
    conv = enc.conv(images).permute(0, 2, 3, 1).flatten(1)
    weight = torch.cat([enc.fc1_features.weight, enc.fc1_hidden.weight], dim=1)
    joint = torch.cat([conv, hidden], dim=1) @ weight.T + enc.fc1_features.bias
    split = enc.features(images) + enc.fc1_hidden(hidden)
    torch.testing.assert_close(split, joint)


@torch.no_grad()
def test_decoder_reconstructs_the_input_shape_in_unit_range():
    dec = ViewDecoder((48, 48), (16, 32, 32), latent_dim=16)
    out = dec(torch.randn(5, 16))
    assert out.shape == (5, 3, 48, 48)
    assert bool(((out >= 0) & (out <= 1)).all())
    odd = ViewDecoder((18, 22), (4, 8, 8), latent_dim=16)(torch.randn(2, 16))
    assert odd.shape == (2, 3, 18, 22)
