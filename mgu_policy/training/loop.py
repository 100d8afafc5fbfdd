"""One training loop for every Table I variant: checkpoints, metrics, selection and resume."""

from __future__ import annotations

import json
import math
import os
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from tqdm.auto import tqdm

from mgu_policy import checkpoint
from mgu_policy.files import atomic_write
from mgu_policy.mgu.baseline import task_step_layout_fit, task_step_means
from mgu_policy.mgu.config import config_to_dict, save_config
from mgu_policy.policy import Policy
from mgu_policy.rows import KEEP_RULES
from mgu_policy.training.augment import AugmentParams, augment_batch
from mgu_policy.training.cached_features import (
    build_cache,
    check_compiler,
    compile_recurrence,
    feature_batches,
    freeze_image_encoders,
)
from mgu_policy.training.data import (
    LayoutFn,
    batches,
    check_compatible,
    crop_windows,
    dataset_fingerprint,
    hidden_resets,
    read_manifest,
    read_meta,
)
from mgu_policy.training.diagnostics import SamplePool, term_grad_norms
from mgu_policy.training.pretrain import PretrainFn, pretrain_run
from mgu_policy.training.schedule import make_scheduler
from mgu_policy.training.splits import prepared_splits
from mgu_policy.training.state import (
    STATE_FILE,
    preserved_rng,
    remove_stale_temporaries,
    resume,
    save_state,
    seed_everything,
)
from mgu_policy.training.validation import validate
from mgu_policy.training.weight_average import WeightAverage, averaged
from mgu_policy.variants import build_policy, make_config

EvalFn = Callable[[Policy], float]


class TrainingDivergedError(RuntimeError):
    """The loss became NaN or infinite; the run's ``last/`` still holds the last good epoch."""


def resolve_device(device: str | torch.device) -> torch.device:
    """``torch.device`` for ``device``; a clear error when CUDA is asked for but absent."""
    try:
        device = torch.device(device)
    except RuntimeError as err:
        raise ValueError(f"device must be 'cpu' or 'cuda[:N]', got {str(device)!r}") from err
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise RuntimeError("--device cuda was asked for, but torch sees no CUDA device "
                               f"(torch {torch.__version__}); train with --device cpu")
        if (device.index or 0) >= torch.cuda.device_count():
            raise RuntimeError(f"--device {device} does not exist: torch sees "
                               f"{torch.cuda.device_count()} CUDA device(s)")
    elif device.type != "cpu":
        raise ValueError(f"device must be 'cpu' or 'cuda[:N]', got {str(device)!r}")
    return device


def make_optimizer(policy: Policy, config: Any) -> torch.optim.Optimizer:
    """AdamW with the config's lr and weight decay; the fused kernel (one pass over all
    parameters instead of a Python loop over them; most of ACT's 1.22x in
    results/speed/train_speed.md) where torch has it."""
    params = list(policy.parameters())
    try:
        return torch.optim.AdamW(params, lr=config.lr, weight_decay=config.weight_decay, fused=True)
    except (RuntimeError, TypeError, ValueError):  # no fused kernel for this device or dtype
        return torch.optim.AdamW(params, lr=config.lr, weight_decay=config.weight_decay)


FEATURE_SAVE_EVERY = 25  # on cached features an epoch takes a second: the run is saved every 25
# epochs there, not after each (a kill loses at most that much, and the resume is still exact)


def train(
    data_dir: str | os.PathLike,
    variant: str,
    out_dir: str | os.PathLike,
    *,
    epochs: int | None = None,
    seed: int = 0,
    device: str = "cpu",
    eval_fn: EvalFn | None = None,
    eval_every: int = 25,
    overrides: dict[str, Any] | None = None,
    progress: bool | Callable[[int, str, str], Any] = True,
    keep: str = "best",
    layout_fn: LayoutFn | None = None,
    pretrain_fn: PretrainFn | None = None,
) -> dict[str, Any]:
    """Train one variant on a dataset, resuming from ``out_dir/training_state`` if present.

    Writes into ``out_dir``: ``config.json``; ``last/`` and ``best/`` checkpoints (``best`` is
    the one evaluated later: with ``keep="best"`` selected by ``eval_fn`` success with ties
    broken by val loss when given, else by val loss; with ``keep="final"`` the last epoch's
    weights, written when training ends, ``eval_fn`` then only recording the success curve; with
    the config's ``ema_decay`` both hold the weight average, which validation and ``eval_fn`` see too);
    ``metrics.jsonl`` (one line per epoch); ``summary.json``; ``training_state/``.

    A line of ``metrics.jsonl`` holds ``epoch``, ``lr`` (of the epoch's last step), the mean
    loss terms ``train_*`` and ``val_*``, ``val_rmse_<action name>`` (per joint, in the data's
    units; the kitchen's are radians, metres for the gripper), and what the model's
    :meth:`~mgu_policy.policy.Policy.objective` exposes (MGU rows): over the real
    (sequence, step) pairs of the epoch's training batches ``kl_raw_median`` and
    ``kl_raw_p10`` (the summed KL before the bound), ``kl_below_alpha_fraction`` and
    ``view_var_median`` (over every view and dimension too); and, on the epoch's first
    batch, ``grad_norm_encoder_<term>``: the norm of the gradient that each weighted loss
    term (``action``, ``future``, ``kl``, ``recon``, those in the loss) puts on the view
    encoders' parameters, measured on the same graph as the step (no extra forward pass).

    Args:
        data_dir: dataset folder (manifest.json + episode files).
        variant: a variant name, see :data:`mgu_policy.variants.VARIANT_NAMES`.
        out_dir: the run folder.
        epochs: total epochs (the config default when None); may be raised on resume.
        seed: seeds initialisation, batch order, augmentation and latent sampling.
        device: "cpu" or "cuda".
        eval_fn: optional closed-loop evaluation, policy -> success rate in [0, 1]; it runs
            every ``eval_every`` epochs and after the last, with the RNGs left untouched.
        eval_every: epochs between evaluations.
        overrides: config fields to change (e.g. ``{"lr": 1e-3}``).
        progress: show a tqdm bar; or a callable ``(total, desc, unit) -> tqdm`` that makes
            the bar (the command line passes one that writes plain lines into a log).
        keep: which checkpoint becomes ``best``: "best" (selected, see above) or "final".
        layout_fn: episode file -> privileged layout targets ``(T, layout_dim)``, read only
            when the config's ``layout_weight`` is above 0 (the auxiliary layout loss).
        pretrain_fn: ``n`` -> ``n`` rendered frames and their layout targets, called once at
            the start of a new run when the config's ``pretrain_steps`` is above 0 (perception
            pre-training, :mod:`mgu_policy.training.pretrain`); its losses go to ``pretrain.json``.

    Returns:
        The summary (also written to ``summary.json``).

    Raises:
        ValueError: ``eval_every`` or the config's ``epochs`` below 1, a warm-up as long as the
            run, or bad data or config.
        RuntimeError: ``device`` is CUDA and torch sees none.
        TrainingDivergedError: the loss stopped being finite.
    """
    # Long: the docstring documents every metric the loop logs; the body is the loop itself.
    if eval_every < 1:
        raise ValueError(f"eval_every must be >= 1 (epochs between closed-loop checks), got {eval_every}")
    if keep not in KEEP_RULES:
        raise ValueError(f"keep must be one of {KEEP_RULES}, got {keep!r}")
    dev = resolve_device(device)
    out = Path(out_dir)
    remove_stale_temporaries(out)
    fields = dict(overrides or {})
    if epochs is not None:
        fields["epochs"] = epochs
    meta = read_meta(data_dir)
    config = make_config(variant, meta, **fields)
    if config.epochs < 1:
        raise ValueError(f"epochs must be >= 1 to train a model, got {config.epochs}; "
                         "give --epochs 1 or more")
    check_compatible(meta, config)
    train_data, val_data, mean, std = prepared_splits(data_dir, config, layout_fn)

    if getattr(config, "compile_recurrence", False):
        check_compiler()  # now, not epochs later when the encoders freeze
    policy, optimizer, scheduler, generators, run, average = _start_run(config, train_data, mean, std, seed, dev,
                                                                        out, data_dir, pretrain_fn)
    steps_per_epoch = math.ceil(len(train_data) / config.batch_size)
    save_config(config, out / "config.json")
    aug = AugmentParams.from_config(config)

    total = (config.epochs - run["epoch"]) * steps_per_epoch
    if callable(progress):
        bar = progress(total, f"train {variant}", "batch")
    else:
        bar = tqdm(total=total, disable=not progress, desc=f"train {variant}", unit="batch")
    cache = None  # the frozen image features, from frozen_encoder_epoch on (cached_features)
    for epoch in range(run["epoch"], config.epochs):
        started = time.perf_counter()
        if cache is None and 0 < getattr(config, "frozen_encoder_epoch", 0) <= epoch:
            freeze_image_encoders(policy)
            if average is not None:
                average.adopt_frozen(policy)
            cache = build_cache(policy, train_data, val_data, aug, config.feature_copies, seed, config.batch_size)
            if getattr(config, "compile_recurrence", False):
                compile_recurrence(policy)
        policy.train()
        source = (batches(train_data, config.batch_size, generator=generators["data"], device=dev) if cache is None
                  else feature_batches(train_data, cache.train, config.batch_size, params=aug, blank=cache.blank,
                                       data_generator=generators["data"], augment_generator=generators["augment"]))
        def diverged(step: int, terms: dict, epoch: int = epoch) -> None:
            _diverged(out, run, epoch, step, terms)

        sums, pool, grad_norms, lr = _epoch_steps(policy, optimizer, scheduler, source, config, aug, generators,
                                                  frozen=cache is not None, bar=bar, diverged=diverged,
                                                  steps_per_epoch=steps_per_epoch, average=average)
        run["seconds"] += time.perf_counter() - started

        record = {"epoch": epoch + 1, "lr": lr, **{f"train_{k}": v for k, v in sums.items()},
                  **pool.statistics(), **grad_norms}
        with averaged(average, policy):  # with ema_decay, what is validated, scored and saved is the average
            record.update({f"val_{k}": v for k, v in validate(policy, val_data, config.batch_size, dev,
                                                              meta.action_names,
                                                              None if cache is None else cache.val).items()})
            if eval_fn is not None and ((epoch + 1) % eval_every == 0 or epoch + 1 == config.epochs):
                record["success_rate"] = _evaluate(eval_fn, policy)
        bad = [name for name, p in policy.named_parameters() if not bool(torch.isfinite(p).all())]
        if bad:
            _diverged(out, run, epoch, steps_per_epoch - 1, {"non-finite weights": bad[:5]}, what="the weights are")
        _append_jsonl(out / "metrics.jsonl", record)
        saving = cache is None or (epoch + 1) % FEATURE_SAVE_EVERY == 0 or epoch + 1 == config.epochs
        with averaged(average, policy):
            _update_best(out, run, record, policy, selecting=None if keep == "final" else
                         ("success" if eval_fn is not None else "val_loss"))
            if saving:
                checkpoint.save(policy, out / "last")
        run["epoch"] = epoch + 1
        if saving:
            save_state(out, policy, optimizer, scheduler, generators, run, average)
        bar.set_description(f"train {variant} epoch {epoch + 1}/{config.epochs}", refresh=False)
    bar.close()
    if keep == "final":
        with averaged(average, policy):
            checkpoint.save(policy, out / "best")

    selected_by = "final" if keep == "final" else ("success_rate" if eval_fn is not None else "val_loss")
    summary = _summary(run, config, variant, seed, dev, selected_by, len(train_data))
    protocol = read_manifest(data_dir).get("protocol", 1)  # the benchmark protocol its episodes were drawn under
    if protocol != 1:  # absent for protocol 1, whose summaries stay as they were
        summary["protocol"] = protocol
    _write_json(out / "summary.json", summary)
    return summary


def _start_run(config: Any, train_data, mean, std, seed: int, dev: torch.device, out: Path, data_dir,
               pretrain_fn: PretrainFn | None):
    """A new run's policy, optimiser, schedule, generators, record and weight average (None without
    ``ema_decay``), or a saved run's, resumed exactly (the policy seeded and built first either
    way, so a resume replays the same draws)."""
    seed_everything(seed)
    policy = build_policy(config)
    policy.set_action_stats(mean, std)
    baseline = getattr(config, "action_baseline", "none")
    if baseline == "task_step_mean":
        policy.set_action_baseline(task_step_means(train_data, config.num_tasks))
    elif baseline == "task_step_layout":
        policy.set_action_baseline(*task_step_layout_fit(train_data, config.num_tasks))
    policy.to(dev)
    optimizer = make_optimizer(policy, config)
    steps_per_epoch = math.ceil(len(train_data) / config.batch_size)
    scheduler = make_scheduler(optimizer, config.epochs * steps_per_epoch, config)
    generators = {"data": torch.Generator().manual_seed(seed),
                  "augment": torch.Generator().manual_seed(seed + 1)}
    data_print = dataset_fingerprint(data_dir)
    run = {"epoch": 0, "best_val": None, "best_success": None, "seconds": 0.0, "dataset": data_print}
    decay = getattr(config, "ema_decay", 0.0)
    average = None
    if (out / STATE_FILE).is_file():
        average = WeightAverage(policy, decay) if decay > 0 else None
        run = resume(out, config, policy, optimizer, scheduler, generators, average)
        if run.setdefault("dataset", data_print) != data_print:
            raise ValueError(f"{out} holds a run trained on another dataset (fingerprint {run['dataset']}, "
                             f"{data_dir} is {data_print}); resume on the same data, or use a new --out")
    else:
        out.mkdir(parents=True, exist_ok=True)
        (out / "metrics.jsonl").write_text("")
        if getattr(config, "pretrain_steps", 0) > 0:
            run["seconds"] += pretrain_run(policy, config, pretrain_fn, seed, out, dev)
        average = WeightAverage(policy, decay) if decay > 0 else None  # from the pre-trained weights
    return policy, optimizer, scheduler, generators, run, average


def _epoch_steps(policy: Policy, optimizer, scheduler, source, config: Any, aug: AugmentParams,
                 generators: dict[str, torch.Generator], frozen: bool, bar, diverged: Callable[[int, dict], Any],
                 steps_per_epoch: int, average: WeightAverage | None = None):
    """One epoch's optimiser steps over the batches of `source`: (the mean loss terms, the
    pooled samples, the encoder gradient norms of the first batch, the last step's lr), the
    weight `average` (``ema_decay``) updated after each step.
    `diverged(step, terms)` is called (and raises) when the loss stops being finite."""
    sums: dict[str, float] = defaultdict(float)
    pool, grad_norms, lr = SamplePool(), {}, optimizer.param_groups[0]["lr"]
    for step, batch in enumerate(source):
        if getattr(config, "train_window", 0) > 0:
            batch = crop_windows(batch, config.train_window, config.window_warmup, generators["data"])
        if getattr(config, "hidden_reset_prob", 0.0) > 0:
            keep = hidden_resets(batch["mask"], config.hidden_reset_prob, generators["data"])
            batch = {**batch, "hidden_keep": keep.to(batch["mask"].device)}
        if not frozen:  # cached features were augmented when the cache was built (cached_features)
            batch, generator = policy.training_view(batch, generators["augment"])
            batch = augment_batch(batch, aug, generator)
        objective = policy.objective(batch)
        loss, terms = objective.loss, objective.metrics
        if not torch.isfinite(loss):
            diverged(step, terms)
        if step == 0 and objective.parts and policy.encoder_parameters() and not frozen:
            grad_norms = term_grad_norms(objective.parts, policy.encoder_parameters())
        pool.add(objective.samples)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        lr = optimizer.param_groups[0]["lr"]
        optimizer.step()
        scheduler.step()
        if average is not None:
            average.update(policy)
        for name, value in {"loss": float(loss.detach()), **terms}.items():
            sums[name] += value / steps_per_epoch
        bar.update()
        bar.set_postfix({k: f"{v:.3g}" for k, v in terms.items()}, refresh=False)
    return sums, pool, grad_norms, lr


def _evaluate(eval_fn: EvalFn, policy: Policy) -> float:
    policy.eval()
    with preserved_rng():
        rate = float(eval_fn(policy))
    policy.reset()
    return rate


def _update_best(out: Path, run: dict, record: dict, policy: Policy, selecting: str | None) -> None:
    """Track the best epoch by val loss and by success; save it as ``best`` when ``selecting``
    by that ("val_loss" or "success"; None: the final checkpoint is kept instead)."""
    val = record.get("val_loss", record["train_loss"])
    if run["best_val"] is None or val < run["best_val"]["loss"]:
        run["best_val"] = {"epoch": record["epoch"], "loss": val}
        if selecting == "val_loss":
            checkpoint.save(policy, out / "best")
    if "success_rate" in record:
        key = (record["success_rate"], -val)
        best = run["best_success"]
        if best is None or key > (best["success_rate"], -best["val_loss"]):
            run["best_success"] = {"epoch": record["epoch"],
                                   "success_rate": record["success_rate"], "val_loss": val}
            if selecting == "success":
                checkpoint.save(policy, out / "best")


def _summary(run: dict, config: Any, variant: str, seed: int, device: torch.device,
             selected_by: str, num_train: int) -> dict[str, Any]:
    epochs_done = run["epoch"]
    best_val, best_success = run["best_val"] or {}, run["best_success"] or {}
    return {
        "status": "completed",
        "variant": variant,
        "model": config.model,
        "epochs": epochs_done,
        "seed": seed,
        "device": str(device),
        "selected_by": selected_by,
        "best_val_epoch": best_val.get("epoch"),
        "best_val_loss": best_val.get("loss"),
        "best_success_epoch": best_success.get("epoch"),
        "best_success_rate": best_success.get("success_rate"),
        "dataset_fingerprint": run.get("dataset"),
        "train_seconds": run["seconds"],
        "sequences_per_second": epochs_done * num_train / max(run["seconds"], 1e-9),
        "config": config_to_dict(config),
    }


def _diverged(out: Path, run: dict, epoch: int, step: int, terms: dict, what: str = "loss is") -> None:
    last = f"{out / 'last'} (epoch {run['epoch']})" if run["epoch"] else "none (first epoch)"
    message = (f"{what} not finite at epoch {epoch + 1}, batch {step + 1} ({terms}); "
               f"training stopped. Last good checkpoint: {last}. Lower the learning rate "
               "(config field lr) and train into a new run folder.")
    _write_json(out / "summary.json", {"status": "diverged", "message": message,
                                       "epochs": run["epoch"]})
    raise TrainingDivergedError(message)


def _append_jsonl(path: Path, record: dict) -> None:
    with path.open("a") as f:
        f.write(json.dumps(record) + "\n")


def _write_json(path: Path, data: dict) -> None:
    atomic_write(path, lambda f: json.dump(data, f, indent=2))
