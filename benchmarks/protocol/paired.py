"""Paired comparison of two rows scored on the same evaluation seeds: a two-level bootstrap
over training seeds and evaluation episodes, for the difference in success rate."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

Outcomes = Mapping[int, Mapping[tuple[str, int], bool]]  # training seed -> (task, eval seed) -> success


def outcome_matrix(outcomes: Outcomes, episodes: Sequence[tuple[str, int]]) -> np.ndarray:
    """``(training seeds, episodes)`` 0/1 array of one row, episodes in the order given.

    Raises:
        ValueError: a training seed lacks one of the episodes (the rows are then not paired).
    """
    rows = []
    for seed, by_episode in sorted(outcomes.items()):
        missing = [e for e in episodes if e not in by_episode]
        if missing:
            raise ValueError(f"training seed {seed} has no rollout for {len(missing)} of the paired "
                             f"episodes (first: {missing[0]}); score every model on the same seeds")
        rows.append([float(by_episode[e]) for e in episodes])
    return np.asarray(rows)


def paired_bootstrap(row: Outcomes, reference: Outcomes, draws: int = 10_000,
                     seed: int = 0) -> dict[str, float]:
    """The difference in success rate ``row - reference`` with a 95 % interval and a p-value.

    Each draw resamples, with replacement, the training seeds of each row (independently: they
    are different models) and the evaluation episodes (the same resample for both rows: that is
    the pairing, it removes the episodes' own difficulty from the noise), then takes the
    difference of the mean success. Both sources of noise, the training run and the episode,
    are thereby in the interval. The p-value is two-sided: twice the smaller share of draws on
    either side of zero (at least 1 / draws).

    Args:
        row, reference: per training seed, the success of every (task, evaluation seed).
        draws: bootstrap draws.
        seed: seeds the resampling (the result is a pure function of the inputs and this).

    Returns:
        ``{"difference", "low", "high", "p_value", "train_seeds_row", "train_seeds_reference",
        "episodes"}``.

    Raises:
        ValueError: no shared episodes, an empty row, or a training seed missing an episode.
    """
    if not row or not reference:
        raise ValueError("both rows need at least one training seed")
    seen = [set(v) for v in (*row.values(), *reference.values())]
    if not set.intersection(*seen):
        raise ValueError("the two rows share no (task, evaluation seed) episode; score them on the same seeds")
    episodes = sorted(set.union(*seen))
    a, b = outcome_matrix(row, episodes), outcome_matrix(reference, episodes)
    rng = np.random.default_rng(seed)
    n = len(episodes)
    diffs = np.empty(draws)
    for i in range(draws):
        cols = rng.integers(0, n, n)
        ra = a[rng.integers(0, len(a), len(a))][:, cols]
        rb = b[rng.integers(0, len(b), len(b))][:, cols]
        diffs[i] = ra.mean() - rb.mean()
    low, high = np.quantile(diffs, [0.025, 0.975])
    share = min((diffs <= 0).mean(), (diffs >= 0).mean())
    return {"difference": float(a.mean() - b.mean()), "low": float(low), "high": float(high),
            "p_value": float(min(1.0, max(2 * share, 1 / draws))),
            "train_seeds_row": len(a), "train_seeds_reference": len(b), "episodes": n}


def outcomes_of(results_per_seed: Mapping[int, list[dict]]) -> dict[int, dict[tuple[str, int], bool]]:
    """Rollout results (each with `task`, `seed`, `success`) per training seed -> `Outcomes`."""
    return {s: {(r["task"], int(r["seed"])): bool(r["success"]) for r in results}
            for s, results in results_per_seed.items()}
