"""The Table I registry: names, deltas, config building and clear errors."""

import re

import pytest

from mgu_policy.mgu.config import MGUConfig
from mgu_policy.variants import (
    TABLE_ROWS,
    VARIANT_NAMES,
    VARIANTS,
    build_policy,
    get_variant,
    make_config,
)

DESIGN_NAMES = ("proposed", "act", "concat_kl", "uniform_kl", "mgu_recon", "mgu_kl_recon",
                "mgu_only")


def test_registry_holds_the_seven_table_rows_then_the_extra_variants():
    assert TABLE_ROWS == DESIGN_NAMES
    assert VARIANT_NAMES == (*DESIGN_NAMES, "proposed_literal")


def test_proposed_literal_is_proposed_with_eq_11_as_written():
    literal, proposed = make_config("proposed_literal"), make_config("proposed")
    assert VARIANTS["proposed_literal"].delta["kl_reading"] == "literal"
    assert literal.kl_reading == "literal"
    differ = {k for k, v in vars(literal).items() if getattr(proposed, k) != v}
    assert differ == {"kl_reading"} and proposed.kl_reading == "keep_direction"  # the recipe study's choice
    assert make_config("proposed_literal", kl_reading="free_bits").kl_reading == "free_bits"


@pytest.mark.parametrize("name, fusion, use_kl, recon", [
    ("proposed", "mgu", True, False),
    ("concat_kl", "concat", True, False),
    ("uniform_kl", "uniform", True, False),
    ("mgu_recon", "mgu", False, True),
    ("mgu_kl_recon", "mgu", True, True),
    ("mgu_only", "mgu", False, False),
])
def test_mgu_rows_are_the_papers_ablations(name, fusion, use_kl, recon):
    config = make_config(name)
    assert isinstance(config, MGUConfig)
    assert (config.fusion, config.use_kl, config.recon) == (fusion, use_kl, recon)
    assert VARIANTS[name].model == "mgu"


def test_make_config_takes_inputs_from_dataset_and_overrides_last(tiny_meta):
    config = make_config("uniform_kl", tiny_meta, epochs=3, fusion="mgu")
    assert config.image_shapes == tiny_meta.image_shapes
    assert config.task_names == tiny_meta.task_names
    assert (config.epochs, config.fusion) == (3, "mgu")


def test_unknown_variant_lists_valid_names():
    with pytest.raises(ValueError, match="unknown variant 'mgu_plus'.*proposed, act, concat_kl"):
        get_variant("mgu_plus")
    with pytest.raises(ValueError, match="valid variants"):
        make_config("MGU")


def test_unknown_override_lists_valid_fields():
    with pytest.raises(ValueError, match=r"MGUConfig has no fields \['learning_rate'\]"):
        make_config("proposed", learning_rate=0.1)


@pytest.mark.parametrize("variant, field, value, kind", [
    ("act", "temporal_ensemble", "False", "a boolean"),  # a non-JSON "False" would read as true
    ("act", "chunk_size", "abc", "an integer"),
    ("act", "chunk_size", 2.5, "an integer"),
    ("proposed", "lr", True, "a number"),
    ("act", "backbone_channels", 32, "a list"),
])
def test_override_of_the_wrong_kind_is_refused_with_the_fix(variant, field, value, kind):
    with pytest.raises(ValueError, match=f"{field} must be {kind} .*got {value!r}; on the command line"):
        make_config(variant, **{field: value})
    assert make_config("proposed", lr=1).lr == 1  # an integer is a number


def test_build_policy_rejects_unknown_model():
    class Other:
        model = "diffusion"

    with pytest.raises(ValueError, match=re.escape("config 'model' must be one of ['mgu', 'act']")):
        build_policy(Other())


def test_an_export_names_the_most_specific_variant_of_its_config():
    from mgu_policy.export.deploy import _variant_name

    assert _variant_name(make_config("proposed_literal")) == "proposed_literal"
    assert _variant_name(make_config("proposed")) == "proposed"
    assert _variant_name(make_config("mgu_only")) == "mgu_only" and _variant_name(make_config("act")) == "act"
