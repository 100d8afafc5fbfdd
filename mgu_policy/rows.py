"""The Table I rows, and further named variants, by name: which model each builds and how its
config differs (torch-free, so the command line can list them without loading torch)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Variant:
    """A named variant (a Table I row or another): which model it builds and how its config
    differs from the default."""

    name: str
    model: str
    description: str
    delta: dict[str, Any] = field(default_factory=dict)


VARIANTS: dict[str, Variant] = {
    v.name: v
    for v in [
        Variant("proposed", "mgu", "MGU + KL alignment (the paper's model)",
                {"fusion": "mgu", "use_kl": True, "recon": False}),
        Variant("act", "act", "modified ACT baseline with a task one-hot"),
        Variant("concat_kl", "mgu", "concatenated latents into the GRU + KL alignment",
                {"fusion": "concat", "use_kl": True, "recon": False}),
        Variant("uniform_kl", "mgu", "one scalar gate weight per view + KL alignment",
                {"fusion": "uniform", "use_kl": True, "recon": False}),
        Variant("mgu_recon", "mgu", "MGU + image reconstruction, no KL",
                {"fusion": "mgu", "use_kl": False, "recon": True}),
        Variant("mgu_kl_recon", "mgu", "MGU + KL alignment + image reconstruction",
                {"fusion": "mgu", "use_kl": True, "recon": True}),
        Variant("mgu_only", "mgu", "MGU alone, neither KL nor reconstruction",
                {"fusion": "mgu", "use_kl": False, "recon": False}),
        Variant("proposed_literal", "mgu",
                "proposed with Eq. (11) as written, min(sum of KLs, alpha), whatever the default",
                {"fusion": "mgu", "use_kl": True, "recon": False, "kl_reading": "literal"}),
    ]
}
VARIANT_NAMES = tuple(VARIANTS)
# the paper's seven Table I rows, in its order: what `mgu table` and `mgu occlusion` run by default
TABLE_ROWS = ("proposed", "act", "concat_kl", "uniform_kl", "mgu_recon", "mgu_kl_recon", "mgu_only")


def get_variant(name: str) -> Variant:
    """The registry entry for ``name``; an unknown name raises a ValueError listing the valid."""
    if name not in VARIANTS:
        raise ValueError(f"unknown variant {name!r}; valid variants: {', '.join(VARIANT_NAMES)}")
    return VARIANTS[name]


# Which checkpoint of a run is the one evaluated (`mgu train --keep`): "best" = selected (by
# success on the selection rollouts, else by val loss), "final" = the last epoch's weights.
KEEP_RULES = ("best", "final")
