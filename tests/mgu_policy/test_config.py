"""MGUConfig: the paper's values by default, validation messages, JSON round trip, and the
kind check of config files (MGU and ACT)."""

import json

import pytest

from mgu_policy.act.config import ACTConfig
from mgu_policy.config_types import check_field_types
from mgu_policy.mgu.config import MGUConfig, save_config
from mgu_policy.registry import config_from_dict, load_config


def test_defaults_are_the_papers_values():
    c = MGUConfig()
    assert (c.latent_dim, c.gru_hidden, c.future_offset) == (16, 64, 4)
    assert (c.lambda1, c.lambda2, c.lambda3, c.kl_clip) == (3e3, 3e3, 10.0, 1.0)
    assert (c.lr, c.batch_size) == (0.002, 20)
    assert c.camera_names == ("top", "side", "hand")
    assert c.image_shapes == {"top": (48, 48), "side": (48, 64), "hand": (48, 64)}
    # the recipe study's choices (results/recipe.md): the KL reading, free latents, the schedule
    assert (c.kl_reading, c.latent_mean_bound, c.min_variance) == ("keep_direction", 0.0, 1e-4)
    assert (c.lr_schedule, c.warmup_steps, c.epochs) == ("cosine", 50, 150)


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
    ("kl_reading", "softclip", "kl_reading must be one of .*'free_bits'.* got 'softclip'"),
    ("latent_mean_bound", -1.0, "latent_mean_bound must be >= 0, got -1.0"),
    ("lr_schedule", "linear", "lr_schedule must be one of .* got 'linear'"),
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


def _config_file(tmp_path, config, **changes):
    save_config(config, tmp_path / "config.json")
    data = {**json.loads((tmp_path / "config.json").read_text()), **changes}
    (tmp_path / "config.json").write_text(json.dumps(data))
    return tmp_path / "config.json"


SHAPES_WITH_A_FLOAT = {"top": [48.0, 48], "side": [48, 64], "hand": [48, 64]}


@pytest.mark.parametrize("config, field, value, kind", [
    (MGUConfig(), "latent_dim", 16.0, "an integer"),
    (MGUConfig(), "epochs", "300", "an integer"),
    (MGUConfig(), "lr", "0.002", "a number"),
    (MGUConfig(), "use_kl", 1, "a boolean"),
    (MGUConfig(), "camera_names", "top", "a list of strings"),
    (MGUConfig(), "image_shapes", SHAPES_WITH_A_FLOAT, "a mapping of lists of integers"),
    (ACTConfig(), "latent_dim", 32.0, "an integer"),
    (ACTConfig(), "temporal_ensemble", 1, "a boolean"),
    (ACTConfig(), "backbone_channels", [32, 64, 128.5, 128], "a list of integers"),
    (ACTConfig(), "image_shapes", SHAPES_WITH_A_FLOAT, "a mapping of lists of integers"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_load_config_refuses_a_value_of_the_wrong_kind(tmp_path, config, field, value, kind):
    path = _config_file(tmp_path, config, **{field: value})
    with pytest.raises(ValueError) as err:
        load_config(path)
    message = str(err.value)
    assert str(path) in message
    assert f"{type(config).__name__}.{field} must be {kind}" in message
    assert repr(value) in message


@pytest.mark.parametrize("config", [MGUConfig(), ACTConfig()], ids=["mgu", "act"])
def test_load_config_refuses_unknown_fields_naming_the_file(tmp_path, config):
    path = _config_file(tmp_path, config, colour="red")
    with pytest.raises(ValueError, match=r"config.json is not a valid config: \w+Config has no fields \['colour'\]"):
        load_config(path)


def test_an_integer_is_a_number_but_a_boolean_is_not():
    check_field_types(MGUConfig, {"lr": 1, "brightness_range": [1, 1.1], "latent_dim": 8})
    with pytest.raises(ValueError, match="lr must be a number"):
        check_field_types(MGUConfig, {"lr": True})
    with pytest.raises(ValueError, match=r"encoder_channels must be a list of integers \(default \[8, 16, 32\]\)"):
        check_field_types(MGUConfig, {"encoder_channels": [8, "16", 32]})


def test_configs_written_before_the_renames_load_under_the_names_now(tmp_path):
    """`action_noise_std` (an MGU config's target noise, not a dataset's recovery noise) became
    `target_noise_std`; ACT's `aug_*` fields became the shared names."""
    import json

    from mgu_policy.act.config import ACTConfig
    from mgu_policy.config_base import config_to_dict
    from mgu_policy.registry import load_config

    old_mgu = {k: v for k, v in config_to_dict(MGUConfig()).items() if k != "target_noise_std"}
    old_mgu["action_noise_std"] = 0.02
    (tmp_path / "mgu.json").write_text(json.dumps(old_mgu))
    assert load_config(tmp_path / "mgu.json").target_noise_std == 0.02
    old_act = config_to_dict(ACTConfig())
    for name in ("crop_max_px", "brightness_range", "occlusion_prob", "target_noise_std", "shift_max_px"):
        old_act.pop(name)
    old_act.update(aug_crop_max_px=1, aug_brightness_range=[0.9, 1.1], aug_occlusion_prob=0.1, aug_action_noise_std=0.0)
    (tmp_path / "act.json").write_text(json.dumps(old_act))
    act = load_config(tmp_path / "act.json")
    assert (act.crop_max_px, act.brightness_range, act.occlusion_prob, act.target_noise_std) == (1, (0.9, 1.1), 0.1, 0.0)
    assert act.shift_max_px == 0  # a field ACT did not have: its default, off
