"""The torch-free runtime: parity with torch over whole rollouts, input checks, safety."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from mgu_policy import checkpoint
from mgu_policy.robot.ensemble import TemporalEnsembler
from mgu_policy.robot.runtime import (
    ExportError,
    NonFiniteOutputError,
    PolicyRuntime,
    prepare_frame,
)
from tests.mgu_policy.export_helpers import SMALL_ACT, SMALL_MGU, random_images

REPO = Path(__file__).resolve().parents[2]
STEPS = 60
TOL = 1e-4


def rollout_parity(ckpt: Path, out: Path, drop: str | None = None, seed: int = 0,
                   blank_missing: bool = False) -> tuple[float, float]:
    """Max |runtime - torch act()| over a 60-step rollout (state fed back on both sides), on
    the commands and on the telemetry each side exposes."""
    policy = checkpoint.load(ckpt)
    runtime = PolicyRuntime(out, blank_missing=blank_missing)
    shapes = policy.config.image_shapes
    rng = np.random.default_rng(seed)
    policy.reset()
    runtime.reset()
    worst = worst_telemetry = 0.0
    for t in range(STEPS):
        images = random_images(shapes, rng)
        if drop is not None:
            images[drop] = None
        task = t % len(runtime.task_names)
        expected = policy.act(images, task)
        got = runtime.step(images, runtime.task_names[task])
        tel, ref = runtime.telemetry(), policy.telemetry()
        assert not tel["clipped"].any(), "stats were chosen to stay within the joint limits"
        worst = max(worst, float(np.abs(got - expected).max()))
        for key in ("gate_weights", "ensemble_spread", "ensemble_count"):
            if key in ref:
                worst_telemetry = max(worst_telemetry, float(np.abs(tel[key] - ref[key]).max()))
    return worst, worst_telemetry


@pytest.mark.parametrize("variant", ["proposed", "act", "uniform_kl", "concat_kl"])
def test_rollout_parity_with_torch(exported, variant):
    ckpt, out = exported(variant)
    worst, worst_telemetry = rollout_parity(ckpt, out)
    print(f"{variant}: max |runtime - torch| = {worst:.2e} (telemetry {worst_telemetry:.2e})")
    assert worst <= TOL
    assert worst_telemetry <= TOL


def test_parity_act_open_loop_chunks(exported):
    ckpt, out = exported("act", temporal_ensemble=False, **SMALL_ACT)
    worst, _ = rollout_parity(ckpt, out)
    assert worst <= TOL


def test_blanked_camera_parity(exported):
    """blank_missing=True feeds the all-zero frame torch's act() feeds for a missing view."""
    ckpt, out = exported("proposed", **SMALL_MGU)
    worst, _ = rollout_parity(ckpt, out, drop="side", blank_missing=True)
    assert worst <= TOL


def test_renormalised_missing_view_parity(exported):
    """missing_view='renormalise': the graph takes a `present` mask, as torch zeroes the
    missing view's gate weight."""
    ckpt, out = exported("proposed", missing_view="renormalise", **SMALL_MGU)
    assert "present" in [i["name"] for i in PolicyRuntime(out).deploy["onnx"]["inputs"]]
    worst, _ = rollout_parity(ckpt, out, drop="top", blank_missing=True)
    assert worst <= TOL
    runtime = PolicyRuntime(out, blank_missing=True)
    shapes = {c: s[:2] for c, s in runtime.image_shapes.items()}
    runtime.step({**random_images(shapes, np.random.default_rng(0)), "top": None}, 0)
    gates = runtime.telemetry()["gate_weights"]
    np.testing.assert_allclose(gates[0], 0.0, atol=1e-7)
    np.testing.assert_allclose(gates.sum(0), 1.0, atol=1e-5)


def test_runtime_and_torch_policy_share_one_ensembler(exported):
    """One implementation: the runtime and ACTPolicy both hold mgu_policy.robot.ensemble's class."""
    ckpt, out = exported("act")
    assert isinstance(PolicyRuntime(out).stepper.ensembler, TemporalEnsembler)
    assert type(checkpoint.load(ckpt).ensembler) is TemporalEnsembler


def test_runtime_imports_and_runs_without_torch(exported):
    _, out = exported("proposed")
    script = textwrap.dedent(f"""
        import json, sys
        import numpy as np

        class BlockTorch:
            def find_spec(self, name, path=None, target=None):
                if name == "torch" or name.startswith("torch."):
                    raise ImportError("torch is blocked in this test")
                return None

        sys.meta_path.insert(0, BlockTorch())
        try:
            import torch  # noqa: F401
        except ImportError:
            pass
        else:
            raise SystemExit("the blocker failed")
        from mgu_policy.robot.interbotix import InterbotixAdapter  # noqa: F401
        from mgu_policy.robot.runtime import PolicyRuntime

        rt = PolicyRuntime({str(out)!r})
        rng = np.random.default_rng(5)
        commands = []
        for t in range(3):
            images = {{c: rng.integers(0, 256, size=s, dtype=np.uint8)
                       for c, s in rt.image_shapes.items()}}
            commands.append(rt.step(images, "lid_opening").tolist())
        assert "torch" not in sys.modules
        print(json.dumps(commands))
    """)
    result = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True,
                            text=True, timeout=60, env={"PYTHONPATH": str(REPO), "PATH": ""})
    assert result.returncode == 0, result.stderr
    commands = json.loads(result.stdout.strip().splitlines()[-1])
    rt = PolicyRuntime(out)
    rng = np.random.default_rng(5)
    for expected in commands:
        images = {c: rng.integers(0, 256, size=s, dtype=np.uint8)
                  for c, s in rt.image_shapes.items()}
        np.testing.assert_allclose(rt.step(images, 0), expected, atol=1e-6)


# ---------------------------------------------------------------- tampering
@pytest.fixture
def export_copy(exported, tmp_path):
    _, out = exported("proposed", **SMALL_MGU)
    return Path(shutil.copytree(out, tmp_path / "export"))


def test_tampered_onnx_is_refused(export_copy):
    path = export_copy / "policy.onnx"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))
    with pytest.raises(ExportError, match="policy.onnx .*fails its checksum"):
        PolicyRuntime(export_copy)


def test_a_corrupt_graph_with_regenerated_checksums_is_an_export_error(export_copy):
    import hashlib

    (export_copy / "policy.onnx").write_bytes(b"not a protobuf")
    listing = export_copy / "checksums.sha256"
    lines = []
    for line in listing.read_text().splitlines():
        digest, name = line.split(maxsplit=1)
        name = name.strip().lstrip("*")
        lines.append(f"{hashlib.sha256((export_copy / name).read_bytes()).hexdigest()}  {name}")
    listing.write_text("\n".join(lines) + "\n")  # the checksums now agree with the corrupt file
    with pytest.raises(ExportError, match="policy.onnx is not a graph onnxruntime can load"):
        PolicyRuntime(export_copy)


@pytest.mark.parametrize("name", ["deploy.json", "model.safetensors", "checksums.sha256"])
def test_missing_or_edited_files_are_refused(export_copy, name):
    if name == "deploy.json":
        d = json.loads((export_copy / name).read_text())
        d["action"]["high"][0] = 10.0  # a widened joint limit
        (export_copy / name).write_text(json.dumps(d))
        match = "deploy.json .*fails its checksum"
    else:
        (export_copy / name).unlink()
        match = name
    with pytest.raises(ExportError, match=match):
        PolicyRuntime(export_copy)


# ---------------------------------------------------------------- input checks
@pytest.fixture
def small(exported):
    ckpt, out = exported("proposed", **SMALL_MGU)
    runtime = PolicyRuntime(out)
    shapes = {c: s[:2] for c, s in runtime.image_shapes.items()}
    return runtime, random_images(shapes, np.random.default_rng(0))


def test_wrong_shape_names_camera_and_both_shapes(small):
    runtime, images = small
    images["side"] = np.zeros((20, 16, 3), np.uint8)
    with pytest.raises(ValueError, match=r"'side'.*\(20, 16, 3\).*expected \(16, 20, 3\)"):
        runtime.step(images, 0)


def test_wrong_dtype_and_unknown_camera(small):
    runtime, images = small
    with pytest.raises(ValueError, match="'top'.*dtype float32.*uint8"):
        runtime.step({**images, "top": images["top"].astype(np.float32)}, 0)
    with pytest.raises(ValueError, match="unknown cameras \\['wrist'\\]"):
        runtime.step({**images, "wrist": images["top"]}, 0)


def test_missing_camera_is_an_error_unless_blanked(small, exported):
    runtime, images = small
    partial = {k: v for k, v in images.items() if k != "hand"}
    with pytest.raises(ValueError, match="'hand' is missing.*blank_missing=True"):
        runtime.step(partial, 0)
    blanking = PolicyRuntime(runtime.export_dir, blank_missing=True)
    a = blanking.step(partial, 0)
    blanking.reset()
    b = blanking.step({**images, "hand": np.zeros_like(images["hand"])}, 0)
    np.testing.assert_array_equal(a, b)


def test_task_by_name_or_index(small):
    runtime, images = small
    a = runtime.step(images, "ball_transport")
    runtime.reset()
    assert np.array_equal(runtime.step(images, 2), a)
    with pytest.raises(ValueError, match="unknown task 'cooking'"):
        runtime.step(images, "cooking")
    with pytest.raises(ValueError, match="index must be in"):
        runtime.step(images, 5)


def test_non_finite_output_raises_and_keeps_the_state(small):
    runtime, images = small
    runtime.step(images, 0)
    hidden = runtime.stepper.hidden.copy()
    real = runtime._session

    class NaNSession:
        def run(self, names, feeds):
            out = real.run(names, feeds)
            out[0] = np.full_like(out[0], np.nan)
            return out

    runtime._session = NaNSession()
    with pytest.raises(NonFiniteOutputError, match="'command' is not finite"):
        runtime.step(images, 0)
    np.testing.assert_array_equal(runtime.stepper.hidden, hidden)


def test_commands_are_clipped_to_the_joint_limits(tmp_path):
    from tests.mgu_policy.export_helpers import make_export

    mean = np.array([0.0, 5.0, 0.0, 0.0, 0.0], np.float32)  # shoulder and gripper out of range
    _, out = make_export("proposed", tmp_path, mean=mean, std=np.full(5, 1e-3, np.float32),
                         **SMALL_MGU)
    runtime = PolicyRuntime(out)
    shapes = {c: s[:2] for c, s in runtime.image_shapes.items()}
    command = runtime.step(random_images(shapes, np.random.default_rng(0)), 0)
    assert command[1] == pytest.approx(1.98968) and command[4] == pytest.approx(0.015)
    tel = runtime.telemetry()
    assert tel["clipped"].tolist() == [False, True, False, False, True]
    assert tel["command_raw"][1] > 4.9


def test_single_thread_session(small):
    runtime, _ = small
    options = runtime._session.get_session_options()
    assert options.intra_op_num_threads == 1 and options.inter_op_num_threads == 1


def test_gate_weights_telemetry(exported):
    _, out = exported("proposed")
    runtime = PolicyRuntime(out)
    assert runtime.telemetry() == {}
    shapes = {c: s[:2] for c, s in runtime.image_shapes.items()}
    runtime.step(random_images(shapes, np.random.default_rng(0)), "lid_opening")
    gates = runtime.telemetry()["gate_weights"]
    assert gates.shape == (3, 16)
    np.testing.assert_allclose(gates.sum(0), 1.0, atol=1e-5)


# ---------------------------------------------------------------- camera frames
def test_prepare_frame_crops_top_and_resizes(exported):
    _, out = exported("proposed")
    runtime = PolicyRuntime(out)
    frame = np.zeros((480, 640, 3), np.uint8)
    frame[:, :80] = 255  # outside the centred square
    frame[:, 560:] = 255
    frame[:240, 80:560, 0] = 100  # top half of the square, red
    top = prepare_frame(frame, runtime.camera("top"))
    assert top.shape == (48, 48, 3) and top.dtype == np.uint8
    assert (top[:24, :, 0] == 100).all() and (top[24:] == 0).all() and (top[..., 1:] == 0).all()
    side = prepare_frame(frame, runtime.camera("side"))
    assert side.shape == (48, 64, 3)
    assert (side[:, :8] == 255).all() and (side[:, 56:] == 255).all()  # no crop
    with pytest.raises(ValueError, match="does not fit"):
        prepare_frame(np.zeros((240, 320, 3), np.uint8), runtime.camera("top"))
