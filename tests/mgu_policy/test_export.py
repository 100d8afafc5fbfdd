"""The export folder: contents, deploy.json, graph checks, atomic writes, refused inputs."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import onnx
import pytest
import torch

from mgu_policy import checkpoint
from mgu_policy.export import deploy as deploy_module
from mgu_policy.export import writer as export_module
from mgu_policy.export.graphs import MatmulGRUCell
from mgu_policy.export.writer import FORBIDDEN_OPS, export
from tests.mgu_policy.export_helpers import SMALL_MGU, make_export


def test_folder_holds_the_five_files_with_valid_checksums(exported):
    ckpt, out = exported("proposed")
    assert sorted(p.name for p in out.iterdir()) == [
        "checksums.sha256", "config.json", "deploy.json", "model.safetensors", "policy.onnx"]
    listed = dict(reversed(line.split("  ")) for line in
                  (out / "checksums.sha256").read_text().splitlines())
    assert sorted(listed) == ["config.json", "deploy.json", "model.safetensors", "policy.onnx"]
    for name, digest in listed.items():
        assert hashlib.sha256((out / name).read_bytes()).hexdigest() == digest, name
    for name in ("config.json", "model.safetensors"):
        assert (out / name).read_bytes() == (ckpt / name).read_bytes()
    # no temporary folder left beside it
    assert [p.name for p in out.parent.iterdir() if p.name.startswith(".")] == []


def test_export_rebuilds_in_torch(exported):
    ckpt, out = exported("proposed")
    a, b = checkpoint.load(ckpt), checkpoint.load(out)
    for (name, x), y in zip(a.state_dict().items(), b.state_dict().values(), strict=True):
        assert torch.equal(x, y), name


def test_deploy_json_mgu(exported):
    ckpt, out = exported("proposed")
    d = json.loads((out / "deploy.json").read_text())
    config = checkpoint.load(ckpt).config
    assert d["robot"]["model"] == "wx250s"
    assert d["robot"]["joint_names"] == ["waist", "shoulder", "elbow", "forearm_roll",
                                         "wrist_angle", "wrist_rotate"]
    assert d["robot"]["policy_joints"] == ["waist", "shoulder", "elbow", "wrist_angle"]
    assert d["robot"]["fixed_joints"] == {"forearm_roll": 0.0, "wrist_rotate": 0.0}
    assert d["robot"]["joint_limits"]["shoulder"] == [-1.88496, 1.98968]
    assert d["action"]["names"][-1] == "gripper" and d["action"]["units"][-1] == "m"
    assert d["action"]["low"][-1] == 0.015 and d["action"]["high"][-1] == 0.037
    assert d["control"]["period_s"] == 0.1 and d["control"]["blocking"] is False
    g = d["gripper"]
    assert 0.015 < g["close_below_m"] < g["open_above_m"] < 0.037
    cams = {c["name"]: c for c in d["cameras"]}
    assert list(cams) == list(config.camera_names)
    assert (cams["top"]["height"], cams["top"]["width"]) == (48, 48)
    assert (cams["side"]["height"], cams["side"]["width"]) == (48, 64)
    assert cams["top"]["crop"] == {**cams["top"]["crop"], "y0": 0, "x0": 80, "height": 480,
                                   "width": 480}
    assert cams["side"]["crop"] is None and cams["hand"]["crop"] is None
    assert all(c["fovy_deg"] == 42.5 for c in cams.values())
    assert d["tasks"] == list(config.task_names)
    assert d["model"]["kind"] == "mgu" and d["model"]["variant"] == "proposed"
    assert d["model"]["state_size"] == config.gru_hidden
    assert d["onnx"]["parity_max_abs"] <= 1e-4
    assert [i["name"] for i in d["onnx"]["inputs"]] == ["top", "side", "hand", "task", "h"]
    assert [o["name"] for o in d["onnx"]["outputs"]] == ["command", "h_next", "gate_weights"]


def test_deploy_json_act(exported):
    _, out = exported("act")
    d = json.loads((out / "deploy.json").read_text())
    assert d["model"]["kind"] == "act" and d["model"]["variant"] == "act"
    assert d["model"]["chunk_size"] == 15
    assert d["model"]["ensemble_decay"] == 0.01 and d["model"]["temporal_ensemble"] is True
    assert d["onnx"]["outputs"] == [{"name": "chunk", "dtype": "float32", "shape": [15, 5]}]


def test_robot_table_matches_the_simulator():
    """deploy.py copies the sim's constants (mgu_policy never imports kitchen_sim)."""
    C = pytest.importorskip("kitchen_sim.constants")
    E = deploy_module
    assert E.ARM_JOINTS == C.ARM_JOINTS
    assert E.ACTION_NAMES == C.ACTION_NAMES
    assert E.FIXED_JOINTS == C.FIXED_JOINTS
    assert (E.GRIPPER_CLOSED, E.GRIPPER_OPEN) == (C.GRIPPER_CLOSED, C.GRIPPER_OPEN)
    assert E.CONTROL_PERIOD == C.CONTROL_PERIOD and E.EPISODE_STEPS == C.EPISODE_STEPS
    assert E.CAMERA_FOVY == C.CAMERA_FOVY
    low = [E.JOINT_LIMITS[j][0] for j in E.ACTION_NAMES[:4]] + [E.GRIPPER_CLOSED]
    high = [E.JOINT_LIMITS[j][1] for j in E.ACTION_NAMES[:4]] + [E.GRIPPER_OPEN]
    np.testing.assert_allclose(low, C.ACTION_LOW, atol=1e-6)
    np.testing.assert_allclose(high, C.ACTION_HIGH, atol=1e-6)


@pytest.mark.parametrize("variant", ["proposed", "act"])
def test_graph_has_no_recurrent_or_control_flow_nodes(exported, variant):
    _, out = exported(variant)
    ops = {n.op_type for n in onnx.load(str(out / "policy.onnx")).graph.node}
    assert ops and not ops & FORBIDDEN_OPS
    assert "Conv" in ops and "Cast" in ops  # uint8 -> float inside the graph


def test_bounded_latents_export_with_parity(exported):
    ckpt, out = exported("proposed", latent_mean_bound=0.5, min_variance=0.01)
    policy = checkpoint.load(ckpt)
    assert (policy.config.latent_mean_bound, policy.config.min_variance) == (0.5, 0.01)
    def tanh_nodes(folder):
        return sum(n.op_type == "Tanh" for n in onnx.load(str(folder / "policy.onnx")).graph.node)

    assert tanh_nodes(out) > tanh_nodes(exported("proposed")[1])  # the GRU has its own
    assert export_module.verify_parity(policy, out / "policy.onnx") <= export_module.PARITY_TOL


def test_matmul_gru_cell_is_pytorchs_gru_cell():
    torch.manual_seed(0)
    cell = torch.nn.GRUCell(7, 5)
    x, h = torch.randn(3, 7), torch.randn(3, 5)
    mine = MatmulGRUCell(cell)
    with torch.no_grad():
        assert torch.allclose(mine(x, h), cell(x, h), atol=1e-6)
        # the bug class this guards against: the reset gate before the hidden linear map
        # (ONNX linear_before_reset=0) gives a different cell
        i_r, i_z, i_n = torch.nn.functional.linear(x, cell.weight_ih, cell.bias_ih).chunk(3, -1)
        w_r, w_z, w_n = cell.weight_hh.chunk(3, 0)
        b_r, b_z, b_n = cell.bias_hh.chunk(3, 0)
        r = torch.sigmoid(i_r + h @ w_r.T + b_r)
        z = torch.sigmoid(i_z + h @ w_z.T + b_z)
        n = torch.tanh(i_n + (r * h) @ w_n.T + b_n)
        wrong = (1 - z) * n + z * h
        assert (wrong - cell(x, h)).abs().max() > 1e-3


def test_reexport_replaces_and_a_foreign_folder_is_refused(exported, tmp_path):
    ckpt, _ = exported("proposed")
    out = tmp_path / "export"
    export(ckpt, out)
    first = (out / "policy.onnx").stat().st_ino
    export(ckpt, out)
    assert (out / "policy.onnx").stat().st_ino != first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["export"]
    foreign = tmp_path / "results"
    foreign.mkdir()
    (foreign / "table.csv").write_text("keep me")
    with pytest.raises(FileExistsError, match="not an earlier export"):
        export(ckpt, foreign)
    assert (foreign / "table.csv").read_text() == "keep me"


def test_failed_parity_writes_nothing(exported, tmp_path, monkeypatch):
    ckpt, _ = exported("proposed")
    monkeypatch.setattr(export_module, "verify_parity", lambda *a, **k: 0.5)
    with pytest.raises(RuntimeError, match="differs from torch by 0.5"):
        export(ckpt, tmp_path / "export")
    assert list(tmp_path.iterdir()) == []


def test_non_finite_weights_are_refused(tmp_path):
    mean = np.array([np.nan, 0, 0, 0, 0.026], np.float32)
    with pytest.raises(ValueError, match="non-finite values in .*action_mean"):
        make_export("proposed", tmp_path, mean=mean, **SMALL_MGU)
    assert not (tmp_path / "export").exists()


def test_a_non_five_action_policy_is_refused(tmp_path):
    from mgu_policy.variants import build_policy, make_config

    policy = build_policy(make_config("proposed", action_dim=3, **SMALL_MGU))
    ckpt = checkpoint.save(policy, tmp_path / "ckpt")
    with pytest.raises(ValueError, match="action_dim 5"):
        export(ckpt, tmp_path / "export")
