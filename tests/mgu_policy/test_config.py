"""MGUConfig: the paper's values by default, validation messages, JSON round trip."""

import json

import pytest

from mgu_policy.config import MGUConfig, config_from_dict, load_config, save_config


def test_defaults_are_the_papers_values():
    c = MGUConfig()
    assert (c.latent_dim, c.gru_hidden, c.future_offset) == (16, 64, 4)
    assert (c.lambda1, c.lambda2, c.lambda3, c.kl_clip) == (3e3, 3e3, 10.0, 1.0)
    assert (c.lr, c.batch_size) == (0.002, 20)
    assert c.camera_names == ("top", "side", "hand")
    assert c.image_shapes == {"top": (48, 48), "side": (48, 64), "hand": (48, 64)}


@pytest.mark.parametrize("field, value, match", [
    ("fusion", "attention", "fusion must be one of .* got 'attention'"),
    ("latent_dim", 0, "latent_dim must be >= 1, got 0"),
    ("kl_clip", 0.0, r"kl_clip \(alpha\) must be > 0, got 0.0"),
    ("occlusion_prob", 1.5, r"occlusion_prob must be in \[0, 1\], got 1.5"),
    ("image_shapes", {"top": (48, 48)}, "image_shapes must have one"),
    ("num_tasks", 4, "task_names must list num_tasks=4"),
    ("model", "act", "model must be 'mgu'"),
    ("brightness_range", (1.2, 0.8), "brightness_range must be"),
    ("kl_reduction", "max", "kl_reduction must be one of .* got 'max'"),
])
def test_invalid_values_raise_with_rule_and_value(field, value, match):
    with pytest.raises(ValueError, match=match):
        MGUConfig(**{field: value})


def test_renormalise_needs_a_gate():
    with pytest.raises(ValueError, match="renormalise.*needs a gate"):
        MGUConfig(fusion="concat", missing_view="renormalise")


def test_json_round_trip_is_equal(tmp_path):
    c = MGUConfig(fusion="uniform", recon=True, epochs=7, brightness_range=(0.9, 1.1))
    save_config(c, tmp_path / "config.json")
    assert json.loads((tmp_path / "config.json").read_text())["model"] == "mgu"
    assert load_config(tmp_path / "config.json") == c


def test_unknown_keys_and_bad_json_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match=r"no fields \['colour'\]"):
        config_from_dict({"model": "mgu", "colour": "red"})
    with pytest.raises(ValueError, match="'model' must be one of"):
        config_from_dict({"model": "diffusion"})
    (tmp_path / "config.json").write_text("{not json")
    with pytest.raises(ValueError, match="config.json is not valid JSON"):
        load_config(tmp_path / "config.json")
    with pytest.raises(FileNotFoundError, match="no config file"):
        load_config(tmp_path / "missing.json")
