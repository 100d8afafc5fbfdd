"""Committed cells of `mgu table`: each finished (row, seed) keeps its small results in a folder
that can be committed, and a later `mgu table` (on any machine) reuses them instead of training
and rolling out again, provided they were made by the same recipe on data of the same recipe. A
cell made another way is never replaced: the table refuses to start (`check_no_other_cells`).

The key pins the dataset's recipe (`mgu_policy.training.data.dataset_recipe`: the `mgu demos` settings and
the episodes per task), not its bits: the same command gives files that differ in their last
digits on another kind of CPU, and a study that outlasts one machine would otherwise redo every
cell. Each cell records the bits it was trained on (`dataset_fingerprint`) and the machine, and
a cell reused on other bits says so on stderr, as one made by other code does.

    CELLS/<variant>_seed<k>/cell.json       what the cell is (the key below), its code and agent fingerprints
                           /rollouts.json   its evaluation rollouts, without actions/latents/gates
                           /occlusion.json  with `mgu table --occlusion-rollouts N`: its rollouts under every
                                            observation condition, each with its mean gate weight per view
                           /summary.json    its training summary; metrics.jsonl, its curves
                           /best/           the evaluated weights and config, for the first committed
                                            seed of each row in WEIGHT_ROWS (~2.7 MB each; not ACT's 20 MB)

`mgu occlusion --cells CELLS` pools the occlusion rollouts of the committed cells: no checkpoint needed.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

from benchmarks.protocol.evaluation import BULKY
from benchmarks.protocol.labels import protocol_version

CELL_FILE = "cell.json"
ROLLOUTS_FILE = "rollouts.json"
OCCLUSION_FILE = "occlusion.json"
COPIED = ("summary.json", "metrics.jsonl", "config.json")  # from the run folder, when there
WEIGHTS = "best"  # the run's evaluated checkpoint (`mgu_policy.checkpoint`): config.json + model.safetensors
WEIGHT_ROWS = ("proposed", "mgu_recon", "mgu_kl_recon", "mgu_only")  # what `mgu plots` (Figs. 4, 5) needs


def cell_key(study, training) -> dict:
    """Everything a cell's results depend on besides the code and the data's last bits: the
    variant, its training seed, its whole config (`benchmarks.study.table.wanted_config`), the
    checkpoint rule, the selection schedule, the dataset's recipe, the rollouts and tasks, the
    protocol version."""
    from benchmarks.study.table import wanted_config
    from mgu_policy.training.data import dataset_recipe

    config = wanted_config(study.data, training.variant, training.epochs, study.overrides_for(training.variant))
    key = {"variant": training.variant, "seed": training.seed, "config": config, "keep": study.keep,
           "selection_rollouts": study.selection_rollouts, "eval_every": study.eval_every,
           "dataset": dataset_recipe(study.data), "rollouts_per_task": study.rollouts,
           "tasks": list(study.tasks), "protocol_version": protocol_version(study.protocol)}
    if study.occlusion_rollouts:  # only then: the cells of a table without occlusion keep their keys
        key.update(occlusion_rollouts=study.occlusion_rollouts, occlusion_conditions=occlusion_conditions())
    return key


def occlusion_conditions() -> list[str]:
    """The observation conditions a cell's occlusion rollouts cover: every one `mgu occlusion` knows."""
    from benchmarks.protocol.conditions import condition_names

    return condition_names()


def cell_dir(cells: Path, training) -> Path:
    return Path(cells) / training.name


def check_no_other_cells(cells: Path, study, trainings) -> None:
    """Refuse to run where a committed cell of one of `trainings` was made with another key: the
    table would replace it, and a study's committed results are not lost to another experiment
    that names the same --out.

    Raises:
        ValueError: naming every such cell, the fields its key differs in, and the fixes.
    """
    others = []
    for training in trainings:
        folder = cell_dir(cells, training)
        if (folder / CELL_FILE).is_file():
            recorded = json.loads((folder / CELL_FILE).read_text()).get("key") or {}
            differ = key_differences(recorded, cell_key(study, training))
            if differ:
                others.append(f"{folder} ({', '.join(differ[:4])}{', ...' if len(differ) > 4 else ''})")
    if others:
        raise ValueError(f"{len(others)} committed cell(s) were made with another recipe, data or protocol: "
                         f"{'; '.join(others)}. Give this table its own --out (or --cells), or delete those "
                         "folders to redo them")


def key_differences(recorded: dict, wanted: dict) -> list[str]:
    """The fields two cell keys differ in, one level into a field that is a dict in both (`config`,
    `dataset`: e.g. `config.crop_max_px`). Config fields added since the recorded cell was made
    count at their defaults, as when a run resumes: every new option defaults to what was trained."""
    recorded = with_config_defaults(recorded)
    differ = []
    for name in sorted(set(recorded) | set(wanted)):
        a, b = recorded.get(name), wanted.get(name)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            differ += [f"{name}.{k}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
        else:
            differ.append(name)
    return differ


def with_config_defaults(key: dict) -> dict:
    """`key` with its `config` completed by the config class's defaults for the fields it lacks
    (a key that holds no readable config comes back as it is)."""
    from mgu_policy.mgu.config import config_to_dict
    from mgu_policy.registry import config_from_dict

    config = key.get("config")
    if not isinstance(config, dict):
        return key
    try:
        return {**key, "config": json.loads(json.dumps(config_to_dict(config_from_dict(config))))}
    except (TypeError, ValueError):
        return key


def reuse(cells: Path, study, training) -> tuple[list[dict], str] | None:
    """The rollouts and agent fingerprint of a committed cell made with this key, or None (no
    cell, or another key: `check_no_other_cells` refuses those first).

    A cell made by other code (another `code_fingerprint`) or on other bits of the same dataset
    recipe (another `dataset_fingerprint`, e.g. generated on another kind of CPU) is reused with
    a warning on stderr: the key pins the recipes; code and machines change between sittings.
    """
    from benchmarks.protocol.agents import code_fingerprint
    from mgu_policy.training.data import dataset_fingerprint

    folder = cell_dir(cells, training)
    if not (folder / CELL_FILE).is_file() or not (folder / ROLLOUTS_FILE).is_file():
        return None
    recorded = json.loads((folder / CELL_FILE).read_text())
    if key_differences(recorded.get("key") or {}, cell_key(study, training)):
        return None
    if recorded.get("code") != code_fingerprint():
        print(f"mgu table: reusing {folder}, made by other code (fingerprint {recorded.get('code')}, "
              f"now {code_fingerprint()}); delete it to redo that cell", file=sys.stderr)
    data_now = dataset_fingerprint(study.data)
    if recorded.get("dataset_fingerprint") != data_now:
        print(f"mgu table: reusing {folder}, trained on other files of this dataset recipe (fingerprint "
              f"{recorded.get('dataset_fingerprint')} on {recorded.get('machine', 'an unrecorded machine')}, "
              f"now {data_now}); delete it to redo that cell", file=sys.stderr)
    return json.loads((folder / ROLLOUTS_FILE).read_text()), recorded["fingerprint"]


def commit(cells: Path, study, training, results: list[dict], occlusion: list[dict] | None = None) -> dict:
    """Write the finished cell `training` (its rollouts `results`, and its rollouts under every
    condition, `occlusion`, when given) into `cells`, atomically; returns what its cell.json records."""
    from benchmarks.protocol.agents import agent_fingerprint, code_fingerprint
    from benchmarks.protocol.host import describe
    from mgu_policy.training.data import dataset_fingerprint

    folder = cell_dir(cells, training)
    tmp = folder.with_name(f".{folder.name}.{os.getpid()}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    record = {"key": cell_key(study, training), "code": code_fingerprint(),
              "fingerprint": agent_fingerprint(training.spec),
              "dataset_fingerprint": dataset_fingerprint(study.data), "machine": describe()}
    (tmp / CELL_FILE).write_text(json.dumps(record, indent=1) + "\n")
    slim = [{k: v for k, v in r.items() if k not in BULKY} for r in results]
    (tmp / ROLLOUTS_FILE).write_text(json.dumps(slim) + "\n")
    if occlusion is not None:
        (tmp / OCCLUSION_FILE).write_text(json.dumps([slim_with_gates(r) for r in occlusion]) + "\n")
    for name in COPIED:
        if (Path(training.run) / name).is_file():
            shutil.copy2(Path(training.run) / name, tmp / name)
    if needs_weights(cells, training) and (Path(training.run) / WEIGHTS).is_dir():
        shutil.copytree(Path(training.run) / WEIGHTS, tmp / WEIGHTS)
    shutil.rmtree(folder, ignore_errors=True)
    os.replace(tmp, folder)
    return record


def row_seeds(folder: Path, variant: str) -> dict[int, Path]:
    """Training seed -> subfolder for each `<variant>_seed<k>` in `folder` (a cells or runs
    folder), lowest seed first; `proposed_seed*` does not take `proposed_literal_seed0`."""
    prefix = f"{variant}_seed"
    found = {int(f.name[len(prefix):]): f for f in Path(folder).glob(f"{prefix}*") if f.name[len(prefix):].isdigit()}
    return dict(sorted(found.items()))


def holds_weights(folder: Path) -> bool:
    """Whether a cell (or run) folder holds the evaluated weights, not only their config."""
    return (Path(folder) / WEIGHTS / "model.safetensors").is_file()


def needs_weights(cells: Path, training) -> bool:
    """Whether cell `training` commits its weights: its row is in WEIGHT_ROWS and no other seed
    of that row in `cells` holds weights yet (one model per row is enough for the figures,
    videos and export, and keeps the repository small). One `mgu table` commits its cells one
    at a time, and holds the cells folder's lock while it runs, so no other table writes there."""
    if training.variant not in WEIGHT_ROWS:
        return False
    others = [f for seed, f in row_seeds(cells, training.variant).items() if seed != training.seed]
    return not any(holds_weights(f) for f in others)


def slim_with_gates(result: dict) -> dict:
    """A rollout without its bulky arrays, but with its gate weight per view averaged over steps
    and dimensions (`gate_mean`, `C.CAMERAS` order) where it recorded gates: what the occlusion
    gate figure needs."""
    from benchmarks.figures.study import gate_mean

    slim = {k: v for k, v in result.items() if k not in BULKY}
    if result.get("gates"):
        slim["gate_mean"] = gate_mean(result).round(5).tolist()
    return slim


def committed_occlusion(cells: Path, training_name: str) -> list[dict] | None:
    """The occlusion rollouts committed in cell `training_name` (e.g. proposed_seed0), or None."""
    path = Path(cells) / training_name / OCCLUSION_FILE
    return json.loads(path.read_text()) if path.is_file() else None
