"""`mgu plots`: the paper's Fig. 4 and Fig. 5, from rollouts of the trained MGU-family rows.

Fig. 4 shows the gate weights of `proposed` over one rollout, Fig. 5 a PCA of the per-view and
fused latents of each row in FIG5_VARIANTS that has a trained model. Each row's model is that
of its lowest training seed with one (`RUNS/<row>_seed<k>/best`): a `mgu table` run folder, or
the committed cells (`results/table1_cells`), which keep one seed's weights per Fig. 5 row.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks.protocol.agents import make_agent
from benchmarks.protocol.rollout import run_rollout
from benchmarks.study.cells import holds_weights, row_seeds
from kitchen_sim import constants as C
from kitchen_sim.env import KitchenEnv

FIG5_VARIANTS = ("proposed", "mgu_recon", "mgu_kl_recon", "mgu_only")
VIEW_COLOURS = ("tab:blue", "tab:orange", "tab:green")


def trained_run(runs: Path, variant: str) -> Path | None:
    """The run folder of `variant`'s lowest training seed in `runs` whose training finished
    (summary.json) and whose weights are there (best/model.safetensors), or None."""
    done = [f for f in row_seeds(runs, variant).values() if holds_weights(f) and (f / "summary.json").is_file()]
    return done[0] if done else None


def _rollout(runs: Path, variant: str, task: str, seed: int) -> dict | None:
    run = trained_run(runs, variant)
    if run is None:
        print(f"skipping {variant}: no trained model in {runs}")
        return None
    agent = make_agent(f"run:{run}")
    with KitchenEnv(task, image_scale=agent.image_scale) as env:  # at the size the model was trained at
        result = run_rollout(agent, env, seed)
    result["run"] = run.name
    return result


def fig4(result: dict, path: Path, title: str) -> None:
    """Heat maps of each view's gate weights over time and dimension, and their means, to `path`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gates = np.asarray(result["gates"])  # (T, V, D)
    fig, axes = plt.subplots(1, len(C.CAMERAS) + 1, figsize=(14, 3.2))
    for v, cam in enumerate(C.CAMERAS):
        im = axes[v].imshow(gates[:, v, :].T, aspect="auto", vmin=0, vmax=1, cmap="viridis", origin="lower")
        axes[v].set_title(f"sigma_{cam}")
        axes[v].set_xlabel("time step")
        axes[v].set_ylabel("latent dimension")
    fig.colorbar(im, ax=axes[len(C.CAMERAS) - 1])
    for v, cam in enumerate(C.CAMERAS):
        axes[-1].plot(gates[:, v, :].mean(axis=1), color=VIEW_COLOURS[v], label=cam)
    axes[-1].set_title("mean over dimensions")
    axes[-1].set_xlabel("time step")
    axes[-1].set_ylim(0, 1)
    axes[-1].legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fig5(results: dict[str, dict], path: Path, task: str) -> None:
    """One panel per row: its per-view and fused latents of steps 6 to T-10 on two PCs, to `path`.

    Args:
        results: row name -> its rollout result, with the latents recorded.
        task: the rollout's task, for the title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(4 * len(results), 4), squeeze=False)
    for ax, (variant, result) in zip(axes[0], results.items(), strict=True):
        views = np.asarray([s["views"] for s in result["latents"]])[5:-10]  # (T, V, D), as the paper
        fused = np.asarray([s["fused"] for s in result["latents"]])[5:-10]  # (T, D)
        stacked = np.concatenate([views.reshape(-1, views.shape[-1]), fused])
        centred = stacked - stacked.mean(axis=0)
        _, s, vt = np.linalg.svd(centred, full_matrices=False)
        ratio = s**2 / np.sum(s**2)
        proj = centred @ vt[:2].T
        t = views.shape[0]
        for v, cam in enumerate(C.CAMERAS):
            pts = proj[: t * views.shape[1]].reshape(t, views.shape[1], 2)[:, v]
            ax.scatter(pts[:, 0], pts[:, 1], s=8, color=VIEW_COLOURS[v], label=f"z_{cam}")
        ax.scatter(proj[-t:, 0], proj[-t:, 1], s=8, color="tab:red", label="fused z")
        ax.set_xlabel(f"PC1 ({100 * ratio[0]:.0f} %)")
        ax.set_ylabel(f"PC2 ({100 * ratio[1]:.0f} %)")
        ax.set_title(result.get("run", variant))
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"Latents during {task} (steps 6 to T-10)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_plots(args) -> int:
    """Write both figures into `args.out` from rollouts of `args.task`, seed `args.rollout_seed`.

    Returns the exit code, 0.

    Raises:
        FileNotFoundError: `args.runs` holds no trained `proposed` model.
    """
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    proposed = _rollout(args.runs, "proposed", args.task, args.rollout_seed)
    if proposed is None:
        raise FileNotFoundError(f"no trained `proposed` model under {args.runs}; run `mgu table` first")
    outcome = "success" if proposed["success"] else "failure"
    fig4(proposed, out / "fig4_gates.png", f"{proposed['run']}, {args.task}, seed {args.rollout_seed} ({outcome})")
    results = {"proposed": proposed}
    for v in FIG5_VARIANTS[1:]:
        r = _rollout(args.runs, v, args.task, args.rollout_seed)
        if r is not None:
            results[v] = r
    fig5(results, out / "fig5_latents_pca.png", args.task)
    print(f"wrote {out / 'fig4_gates.png'} and {out / 'fig5_latents_pca.png'}")
    return 0
