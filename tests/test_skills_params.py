"""skills.params.with_overrides: a primitive's params from plain data, every mistake named by its dotted key."""

import pytest

from skills.fling import FlingParams
from skills.fold import FoldParams
from skills.params import BadParamsError, with_overrides


def test_overrides_replace_fields_nested_and_lists_as_tuples():
    p = with_overrides(FoldParams(), {"near_body_ceiling": [0.21, 0.13, 1.5], "carry_speed": {"linear_mps": 0.3},
                                      "one_arm_in_turn": True}, "fold")
    assert p.near_body_ceiling == (0.21, 0.13, 1.5) and p.carry_speed.linear_mps == 0.3 and p.one_arm_in_turn
    assert p.carry_speed.angular_radps == FoldParams().carry_speed.angular_radps and p.arc_apex_ratio == 0.3
    assert with_overrides(FoldParams(), {}, "fold") == FoldParams()


@pytest.mark.parametrize("over, match", [
    ({"grasp": {"push_inn_m": 0.02}}, r"fold\.grasp\.push_inn_m: no such field of GraspParams; valid: .*push_in_m"),
    ({"one_arm_in_turn": 1}, r"fold\.one_arm_in_turn: takes true or false \(default False\), got 1"),
    ({"grasp": 0.02}, r"fold\.grasp: expected a mapping of GraspParams fields, got 0.02"),
    ({"fallback_apex_ratios": 0.2}, r"fold\.fallback_apex_ratios: takes a list"),
    ({"arc_points": 2.5}, r"fold\.arc_points: takes an integer \(default 3\), got 2.5"),
])
def test_mistakes_name_the_key_and_what_is_valid(over, match):
    with pytest.raises(BadParamsError, match=match):
        with_overrides(FoldParams(), over, "fold")


def test_a_none_default_takes_plain_values_only():
    assert with_overrides(FoldParams(), {"fallback_approach_height_m": None}, "fold").fallback_approach_height_m is None
    with pytest.raises(BadParamsError, match="near_body_ceiling: takes"):
        with_overrides(FoldParams(), {"near_body_ceiling": {"x": 1}}, "fold")
    assert with_overrides(FlingParams(), {"tension_threshold_n": 1}, "fling").tension_threshold_n == 1  # int for float


@pytest.mark.parametrize("value", [-0.01, float("inf"), float("nan")])
def test_a_blend_radius_must_be_a_distance(value):
    with pytest.raises(BadParamsError, match=r"fling\.stroke_zone_m: a blend radius takes a distance >= 0"):
        with_overrides(FlingParams(), {"stroke_zone_m": value}, "fling")
    assert with_overrides(FoldParams(), {"carry_zone_m": 0.02}, "fold").carry_zone_m == 0.02
