"""The methods table: each method's switches, read as data."""


def test_every_method_reads_its_loss_pairs_from_its_table_row():
    """The relation loss's positives, its weighting and the dist loss's pairs follow from each
    MethodSpec's relation and dist, one lookup (methods.PAIRS_OF), for every method."""
    from ria_core.method.methods import METHODS

    expected = {
        "ria": ("trajectory", True, "trajectory"),
        "no_intervention": ("trajectory", False, None),
        "true_label": ("environment", False, "environment"),
        "pets": (None, False, None),
        "cadm": (None, False, None),
        "tmcl": (None, False, None),
    }
    for name, (positives, weighted, dist) in expected.items():
        m = METHODS[name]
        assert (m.relation_positives, m.relation_weighted, m.dist_pairs) == (
            positives,
            weighted,
            dist,
        ), name


def test_a_method_with_an_unknown_switch_is_refused_at_construction():
    import pytest

    from ria_core.method.methods import MethodSpec

    with pytest.raises(ValueError, match="relation must be one of 'none', 'trajectory'"):
        MethodSpec("x", "x", True, None, "intervene", "trajectory")
    with pytest.raises(ValueError, match="head must be one of 'concat', 'symmetric', None"):
        MethodSpec("x", "x", True, None, "trajectory", "none", head="bilinear")
