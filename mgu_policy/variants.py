"""A variant's config from its name (`mgu_policy.rows`), and the one model factory."""

from __future__ import annotations

import dataclasses
from typing import Any

from mgu_policy.config_types import check_field_types
from mgu_policy.policy import Policy
from mgu_policy.registry import config_class, policy_class
from mgu_policy.rows import TABLE_ROWS, VARIANT_NAMES, VARIANTS, Variant, get_variant
from mgu_policy.training.data import DatasetMeta

__all__ = ["TABLE_ROWS", "VARIANTS", "VARIANT_NAMES", "Variant", "build_policy", "get_variant",
           "make_config"]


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
    try:
        check_field_types(cls, overrides)
    except ValueError as err:
        raise ValueError(f'{err}; on the command line values are JSON: 20, 0.5, true, "text", [1, 2]') from None
    known = {f.name for f in dataclasses.fields(cls)}
    fields = {}
    if dataset_meta is not None:
        fields.update({k: v for k, v in dataset_meta.config_fields().items() if k in known})
    fields.update(spec.delta)
    fields.update(overrides)
    return cls(**fields)


def build_policy(config: Any) -> Policy:
    """A freshly initialised policy for ``config``, dispatching on ``config.model``."""
    return policy_class(getattr(config, "model", None))(config)
