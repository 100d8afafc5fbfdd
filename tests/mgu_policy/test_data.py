"""Episode files -> tensors: shapes, splits, padding, normaliser, and clear errors."""

import json
import shutil

import pytest
import torch

from mgu_policy.mgu.config import MGUConfig
from mgu_policy.training.data import (
    action_stats,
    batches,
    check_compatible,
    load_split,
    read_manifest,
    read_meta,
)
from tests.mgu_policy.synthetic import SMALL_SHAPES, TASKS, write_dataset


def test_meta_comes_from_the_manifest(tiny_meta):
    assert tiny_meta.camera_names == ("top", "side", "hand")
    assert tiny_meta.image_shapes == SMALL_SHAPES
    assert tiny_meta.task_names == TASKS
    assert tiny_meta.action_dim == 5


def test_load_split_uses_recorded_split_and_batch_format(tiny_dataset):
    train, val = load_split(tiny_dataset, "train"), load_split(tiny_dataset, "val")
    assert (len(train), len(val)) == (15, 5)
    assert set(train.files).isdisjoint(val.files)
    assert train.images["side"].shape == (15, 12, 16, 20, 3)
    assert train.images["side"].dtype == torch.uint8
    assert sorted(train.task.tolist()) == sorted([0, 1, 2, 3, 4] * 3)
    batch = next(batches(train, 4, generator=torch.Generator().manual_seed(0)))
    assert batch["images"]["top"].shape == (4, 12, 16, 16, 3)
    assert batch["task"].dtype == torch.int64 and batch["task"].shape == (4,)
    assert batch["action"].dtype == torch.float32 and batch["action"].shape == (4, 12, 5)
    assert batch["mask"].dtype == torch.bool and bool(batch["mask"].all())


def test_shorter_episodes_are_padded_and_masked(tmp_path):
    root = write_dataset(tmp_path / "d", lengths={0: 7}, train_per_task=1, val_per_task=0)
    data = load_split(root, "train")
    i = data.files.index("lid_opening/episode_000000.hdf5")
    assert data.mask[i].tolist() == [True] * 7 + [False] * 5
    assert torch.equal(data.images["top"][i, 7:], torch.zeros(5, 16, 16, 3, dtype=torch.uint8))
    mean, std = action_stats(data)
    normalised = data.normalised(mean, std)
    assert torch.equal(normalised.action[i, 7:], torch.zeros(5, 5))


def test_within_task_and_raw_normalisers():
    from mgu_policy.training.data import EpisodeData

    # two tasks far apart on joint 0: the global std is mostly the gap, the within-task one not
    action = torch.tensor([[[0.0, 1.0], [2.0, 3.0]], [[10.0, 1.0], [12.0, 5.0]]])  # (N=2, T=2, A=2)
    mask = torch.tensor([[True, True], [True, False]])
    data = EpisodeData({}, torch.tensor([0, 1]), action, mask, ["a", "b"])
    steps = action[mask]  # task 0: (0, 1), (2, 3); task 1: (10, 1)
    mean, std = action_stats(data, "within_task")
    torch.testing.assert_close(mean, steps.mean(0))
    # joint 0: deviations +-1 in task 0, 0 in task 1 -> sqrt(2 / 3); joint 1: +-1, 0 -> the same
    torch.testing.assert_close(std, torch.full((2,), (2 / 3) ** 0.5))
    assert float(action_stats(data, "global")[1][0]) > 4.0
    raw_mean, raw_std = action_stats(data, "raw")
    assert torch.equal(raw_mean, torch.zeros(2)) and torch.equal(raw_std, torch.ones(2))
    with pytest.raises(ValueError, match="action normalisation must be"):
        action_stats(data, "per_joint")


def test_normalised_train_actions_have_zero_mean_unit_std(tiny_dataset):
    train = load_split(tiny_dataset, "train")
    mean, std = action_stats(train)
    actions = train.normalised(mean, std).action[train.mask]
    torch.testing.assert_close(actions.mean(0), torch.zeros(5), atol=1e-5, rtol=0)
    torch.testing.assert_close(actions.std(0, correction=0), torch.ones(5), atol=1e-4, rtol=0)


def test_config_with_other_cameras_or_shapes_is_a_clear_error(tiny_meta):
    check_compatible(tiny_meta, MGUConfig(image_shapes=SMALL_SHAPES))
    with pytest.raises(ValueError, match="camera_names: data has .*'hand'.*config has"):
        check_compatible(tiny_meta, MGUConfig(camera_names=("top", "side"),
                                               image_shapes={"top": (16, 16), "side": (16, 20)}))
    with pytest.raises(ValueError, match=r"image_shapes: data has .*\(16, 16\).*\(48, 48\)"):
        check_compatible(tiny_meta, MGUConfig())


def test_corrupt_file_or_manifest_is_a_clear_error(tiny_dataset, tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(tiny_dataset, root)
    manifest = read_manifest(root)
    manifest["episodes"][0]["sha256"] = "0" * 64
    (root / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match="sha256 differs from manifest.json"):
        load_split(root, "train")
    (root / "manifest.json").unlink()
    with pytest.raises(FileNotFoundError, match="no manifest at"):
        read_meta(root)


@pytest.mark.parametrize("model", ["mgu", "act"])
def test_both_configs_take_the_normalisation_and_training_uses_it(model, tiny_dataset, tmp_path):
    from mgu_policy.act.config import ACTConfig
    from mgu_policy.training.loop import train
    from tests.mgu_policy.synthetic import SMALL_ARCH

    cls = MGUConfig if model == "mgu" else ACTConfig
    with pytest.raises(ValueError, match="action_normalisation must be one of .* got 'minmax'"):
        cls(action_normalisation="minmax")
    if model == "act":
        return  # training ACT on the tiny data is covered elsewhere; its field is the same one
    train(tiny_dataset, "proposed", tmp_path / "run", epochs=1, progress=False,
          overrides={**SMALL_ARCH, "action_normalisation": "raw"})
    from mgu_policy import checkpoint

    policy = checkpoint.load(tmp_path / "run" / "last")
    assert torch.equal(policy.action_std, torch.ones(5)) and torch.equal(policy.action_mean, torch.zeros(5))


def test_a_dataset_recipe_ignores_the_bits_and_where_a_rerendered_source_lay(tmp_path, tiny_dataset):
    from mgu_policy.training.data import dataset_fingerprint, dataset_recipe

    copy = tmp_path / "copy"
    shutil.copytree(tiny_dataset, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    manifest["episodes"][0]["sha256"] = "0" * 64  # other bits, as on another kind of CPU
    (copy / "manifest.json").write_text(json.dumps(manifest))
    assert dataset_recipe(copy) == dataset_recipe(tiny_dataset)
    assert dataset_fingerprint(copy) != dataset_fingerprint(tiny_dataset)
    counts = dataset_recipe(copy)["episodes_per_task"]
    assert sum(n for split in counts.values() for n in split.values()) == len(manifest["episodes"])

    recipes = []
    for where in ("/data/a", "/elsewhere/b"):
        manifest["rerender"] = {"source": where, "source_fingerprint": where[-1], "seed": 0, "copies": 3}
        (copy / "manifest.json").write_text(json.dumps(manifest))
        recipes.append(dataset_recipe(copy))
    assert recipes[0] == recipes[1] and recipes[0]["rerender"] == {"seed": 0, "copies": 3}
    manifest["rerender"]["copies"] = 2  # another randomisation: another recipe
    (copy / "manifest.json").write_text(json.dumps(manifest))
    assert dataset_recipe(copy) != recipes[0]
