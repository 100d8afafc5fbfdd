"""`mgu report`: the training curves of one run from its metrics.jsonl (losses, lr, the KL
before its bound, the gradient each loss term puts on the encoders, view variances, the gap
between view and fused latents, per-joint validation RMSE) as one figure, and its last epoch
as a table."""

from __future__ import annotations

import json
import math
from pathlib import Path

# panel title -> (y label, log scale, the metrics.jsonl keys it plots, a key prefix it plots)
PANELS = (
    ("loss", ("Eq. (12) loss", True, ("train_loss", "val_loss"), None)),
    ("learning rate", ("lr", True, ("lr",), None)),
    ("summed KL before the bound", ("KL (nats)", True, ("kl_raw_median", "kl_raw_p10"), None)),
    ("steps with summed KL < alpha", ("fraction", False, ("kl_below_alpha_fraction",), None)),
    ("gradient norm on the encoders", ("L2 norm", True, (), "grad_norm_encoder_")),
    ("view variance", ("median", True, ("view_var_median",), None)),
    ("view latent mean - fused mean", ("median distance", True,
                                        ("view_gap_median", "view_gap_relative_median"), None)),
    ("validation RMSE per joint", ("rad (gripper: m)", True, (), "val_rmse_")),
    ("closed-loop success", ("rate", False, ("success_rate",), None)),
)
TABLE_KEYS = ("lr", "train_loss", "val_loss", "kl_raw_median", "kl_raw_p10",
              "kl_below_alpha_fraction", "view_var_median", "view_gap_median", "view_gap_relative_median")
TABLE_PREFIXES = ("grad_norm_encoder_", "val_rmse_")


def read_metrics(run: Path) -> list[dict]:
    """The records of ``RUN/metrics.jsonl``, one per epoch.

    Raises:
        FileNotFoundError: no metrics.jsonl in ``run``.
        ValueError: it is empty or a line is not JSON.
    """
    path = Path(run) / "metrics.jsonl"
    if not path.is_file():
        raise FileNotFoundError(f"no metrics.jsonl in {run}; give a run folder written by "
                                "`mgu train --out RUN`")
    records = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        if line.strip():
            try:
                record = json.loads(line)
            except json.JSONDecodeError as err:
                raise ValueError(f"{path} line {number} is not JSON ({err})") from err
            if not isinstance(record, dict) or not isinstance(record.get("epoch"), int):
                raise ValueError(f"{path} line {number} is not an epoch's record (a JSON object with an integer "
                                 f"'epoch'); give a run folder written by `mgu train --out RUN`")
            records.append(record)
    if not records:
        raise ValueError(f"{path} has no epochs yet; train for at least one")
    return records


def _keys(records: list[dict], keys: tuple[str, ...], prefix: str | None) -> list[str]:
    found = [k for k in keys if any(k in r for r in records)]
    if prefix:
        found += list(dict.fromkeys(k for r in records for k in r if k.startswith(prefix)))
    return found


def plot_metrics(records: list[dict], path: Path, title: str, alpha: float | None = None) -> None:
    """Write the :data:`PANELS` of ``records`` to ``path`` (any matplotlib format)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 3, figsize=(15, 11))
    for ax, (name, (ylabel, log, keys, prefix)) in zip(axes.flat, PANELS, strict=True):
        ax.set_title(name)
        ax.set_xlabel("epoch")
        ax.set_ylabel(ylabel)
        found = _keys(records, keys, prefix)
        if not found:
            ax.text(0.5, 0.5, "not recorded", ha="center", va="center", transform=ax.transAxes)
            continue
        for key in found:
            points = [(r["epoch"], r[key]) for r in records if _finite(r.get(key))]
            ax.plot(*zip(*points, strict=True), label=key.removeprefix(prefix or ""),
                    marker="." if len(points) < 30 else None)
        if alpha is not None and name.startswith("summed KL"):
            ax.axhline(alpha, color="grey", linestyle="--", label=f"alpha = {alpha:g}")
        if log and all(r[k] > 0 for r in records for k in found if _finite(r.get(k))):
            ax.set_yscale("log")
        if ylabel in ("fraction", "rate"):
            ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize="small")
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def last_epoch_table(records: list[dict]) -> str:
    """The last record's losses and diagnostics as a two-column markdown table."""
    last = records[-1]
    keys = [k for k in TABLE_KEYS if k in last]
    keys += [k for prefix in TABLE_PREFIXES for k in last if k.startswith(prefix)]
    lines = [f"| metric (epoch {last['epoch']}) | value |", "|---|---|"]
    lines += [f"| {k} | {last[k]:.4g} |" for k in keys]
    return "\n".join(lines)


def run_report(run: Path, out: Path) -> int:
    """Print the last epoch's table of ``run`` and write its curves to ``out``."""
    records = read_metrics(run)
    config_path = Path(run) / "config.json"
    config = json.loads(config_path.read_text()) if config_path.is_file() else {}
    summary_path = Path(run) / "summary.json"
    variant = json.loads(summary_path.read_text()).get("variant") if summary_path.is_file() else None
    title = f"{run}" + (f" ({variant})" if variant else "")
    if config.get("kl_reading"):
        title += f", kl_reading {config['kl_reading']}"
    plot_metrics(records, Path(out), title, alpha=config.get("kl_clip"))
    print(last_epoch_table(records))
    print(f"wrote {out}")
    return 0
