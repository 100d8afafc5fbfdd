"""The seven rows of Table I as named config deltas, and the one model factory."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from mgu_policy.config import config_class
from mgu_policy.data import DatasetMeta
from mgu_policy.policy import Policy


@dataclass(frozen=True)
class Variant:
    """A Table I row: which model it builds and how its config differs from the default."""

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
    ]
}
VARIANT_NAMES = tuple(VARIANTS)


def get_variant(name: str) -> Variant:
    """The registry entry for ``name``; an unknown name raises a ValueError listing the valid."""
    if name not in VARIANTS:
        raise ValueError(f"unknown variant {name!r}; valid variants: {', '.join(VARIANT_NAMES)}")
    return VARIANTS[name]


def make_config(variant: str, dataset_meta: DatasetMeta | None = None, **overrides: Any) -> Any:
    """The config of a Table I row, with the inputs taken from a dataset.

    Args:
        variant: a name in :data:`VARIANT_NAMES`.
        dataset_meta: cameras, image shapes, action dim and tasks of the training data; the
            defaults (the kitchen's 3 cameras, 5 tasks, 5 actions) when None.
        **overrides: any config fields, applied last (e.g. ``epochs=10``).

    Raises:
        ValueError: an unknown variant or an override that is not a config field.
    """
    spec = get_variant(variant)
    cls = config_class(spec.model)
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"{cls.__name__} has no fields {unknown}; valid fields: {sorted(known)}")
    _check_override_types(cls, overrides)
    fields = {}
    if dataset_meta is not None:
        fields.update({k: v for k, v in dataset_meta.config_fields().items() if k in known})
    fields.update(spec.delta)
    fields.update(overrides)
    return cls(**fields)


# default's type -> (what to call it, the value types accepted for it)
_KINDS = {bool: ("a boolean", (bool,)), int: ("an integer", (int,)), float: ("a number", (int, float)),
          str: ("a string", (str,)), tuple: ("a list", (tuple, list)), list: ("a list", (tuple, list)),
          dict: ("a mapping", (dict,))}


def _check_override_types(cls: type, overrides: dict[str, Any]) -> None:
    """Each override must have the kind of value its field's default has (bool, int, ...)."""
    defaults = cls()
    for name, value in overrides.items():
        default = getattr(defaults, name)
        if type(default) not in _KINDS:
            continue
        kind, accepted = _KINDS[type(default)]
        is_bool_for_number = isinstance(value, bool) and not isinstance(default, bool)
        if not isinstance(value, accepted) or is_bool_for_number:
            raise ValueError(f"{cls.__name__}.{name} must be {kind} (default {default!r}), got {value!r}; "
                             f'on the command line values are JSON: 20, 0.5, true, "text", [1, 2]')


def build_policy(config: Any) -> Policy:
    """A freshly initialised policy for ``config``, dispatching on ``config.model``."""
    model = getattr(config, "model", None)
    if model == "mgu":
        from mgu_policy.model import MGUPolicy

        return MGUPolicy(config)
    if model == "act":
        from mgu_policy.act.model import ACTPolicy

        return ACTPolicy(config)
    raise ValueError(f"config.model must be 'mgu' or 'act', got {model!r}")
