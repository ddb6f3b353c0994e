"""Adapters from models/skills/perception to the executive's ports."""

from __future__ import annotations

import numpy as np
import pytest

from executive import components
from executive.adapters.perception import PerceptionFacade
from executive.adapters.policy import ModelPolicy
from executive.adapters.skills import SkillAdapter, wrap
from executive.ports import SMOOTHED, Action, as_skill_result
from executive_fakes import clear_blackboard, make_ctx  # noqa: F401


@pytest.fixture(scope="module")
def mock_world():
    from world.backends import make_world

    w = make_world("mock", garment="towel", seed=0)
    w.connect()
    w.reset_scene(1)
    yield w
    w.close()


def test_skill_adapter_builds_the_typed_action():
    from skills import Fling, FlingAction, PlanarPose

    adapter = wrap(Fling())
    assert isinstance(adapter, SkillAdapter)
    typed = adapter.typed_action(Action("fling", (0.4, 0.2, 0.0), (0.4, -0.2, 3.1), 0.9))
    assert isinstance(typed, FlingAction) and typed.pose_2 == PlanarPose(0.4, -0.2, 3.1)
    given = FlingAction(PlanarPose(0.5, 0.1, 0.0), PlanarPose(0.5, -0.1, 0.0))
    assert adapter.typed_action(Action("fling", None, None, 1.0, details={"skill_action": given})) is given


def test_skills_result_is_normalised():
    from skills.types import Reason, SkillResult

    r = as_skill_result(SkillResult("fling", False, Reason.IK_FAILED, "no IK", phase_s={"plan": 0.5, "motion": 0.0}))
    assert (r.status, r.robot_time_s) == ("unreachable", 0.5) and "no IK" in r.reason
    g = as_skill_result(SkillResult("fling", False, Reason.GRASP_FAILED, "", holding={"left": True, "right": False}))
    assert g.status == "grasp_failed" and g.holding == (True, False)
    assert as_skill_result(SkillResult("fling", True)).ok


class _Proposal:
    def __init__(self, primitive, cands):
        self.primitive, self.cands, self.primitive_probs, self.info = primitive, iter(cands), None, {}

    def __iter__(self):
        return self.cands


def test_model_policy_converts_pixels_and_keeps_next_best(mock_world):
    from models.action import Action as PixAction
    from models.action import PixelPose, Primitive
    from skills.pixels import pose_from_pixel_pose

    obs = mock_world.camera.capture()
    cands = [PixAction(Primitive.FLING, PixelPose(100 + i, 90, 3), PixelPose(160, 95 + i, 12), 0.9 - 0.1 * i)
             for i in range(4)]

    class P:
        def propose(self, obs, reach=None):
            return _Proposal(Primitive.FLING, cands)

    a = ModelPolicy(P(), max_candidates=3).act(obs, None)
    assert a.primitive == "fling" and a.score == pytest.approx(0.9)
    assert a.pose_1 == pose_from_pixel_pose(cands[0].pose1, obs)
    assert [x.score for x in a.alternatives] == pytest.approx([0.8, 0.7])
    assert a.pixel_poses == ((100, 90, 3), (160, 95, 12))

    class Done:
        def propose(self, obs, reach=None):
            return _Proposal(Primitive.DONE, [PixAction(Primitive.DONE, None, None, 0.97)])

    d = ModelPolicy(Done()).act(obs, None)
    assert d.primitive == SMOOTHED and d.score == pytest.approx(0.97)


def test_perception_facade_on_the_mock(mock_world):
    ctx = make_ctx(world=mock_world, garment="towel")
    f = PerceptionFacade.from_world(mock_world)
    f.bind(ctx)
    obs = mock_world.camera.capture()
    mask = f.segment(obs)
    assert mask.dtype == bool and mask.shape == (192, 256) and mask.any()
    cov = f.coverage(mask, obs)
    assert 0.0 < cov <= 1.0 and f.flat_area_px > mask.sum() * 0.5
    assert isinstance(f.too_far(mask, obs), bool)


def test_bimama_without_checkpoint_loads_the_shipped_one_and_a_missing_one_is_named(monkeypatch, tmp_path):
    from executive.adapters import policy as policy_adapter
    from executive.errors import ComponentUnavailableError

    assert policy_adapter.SHIPPED_CHECKPOINT.exists()
    assert components.resolve("policy", "bimama") is not None  # the shipped CPU checkpoint
    with pytest.raises(ComponentUnavailableError, match="nope.pt: no such file"):
        components.resolve("policy", "bimama", checkpoint=str(tmp_path / "nope.pt"))
    monkeypatch.setattr(policy_adapter, "SHIPPED_CHECKPOINT", tmp_path / "absent.pt")
    with pytest.raises(ComponentUnavailableError, match="needs a trained network: pass --checkpoint"):
        components.resolve("policy", "bimama")


@pytest.mark.slow
def test_product_path_on_the_mock_runs_real_skills(mock_world):
    """Oracle policy + perception facade + real skills and motion layer, one action."""
    from executive.loader import load_tree
    from executive.runner import RunConfig, run_episodes

    policy = components.resolve("policy", "oracle", world=mock_world)
    perception = components.resolve("perception", "default", world=mock_world)
    motion = components.resolve("motion", "default", world=mock_world)
    [m] = run_episodes(load_tree("trees/smooth.yaml", {"horizon": 1}), mock_world, policy, perception,
                       RunConfig(garment="towel", seed=2), motion=motion)
    assert m.status in ("SUCCESS", "FAILURE") and m.actions  # skills ran; their outcome is the skills' business
    assert all(a.status in ("ok", "grasp_failed", "unreachable", "collision", "error") for a in m.actions)


def _flat(garment: str):
    """The mock world's flat ``garment``: (facade, observation, mask, registration of its instruction)."""
    from world.backends import make_world

    w = make_world("mock", garment=garment, seed=0)
    w.connect()  # lays the garment flat
    f = PerceptionFacade(w, garment=garment)
    obs = w.camera.capture()
    mask = f.segment(obs)
    return f, obs, mask, f.register_instruction(mask, obs, "")


def test_perception_facade_plans_typed_fold_and_move_actions():
    from skills import FoldAction, MoveAction

    f, obs, mask, reg = _flat("towel")
    assert f.coverage(mask, obs) > 0.9
    assert len(reg.fold_lines) >= 1 and reg.registration.iou > 0.8
    fold = FoldAction.from_generic(f.fold_action(reg, 0, mask, obs))
    assert fold.fold_index == 0 and fold.pick_2 is not None
    move = MoveAction.from_generic(f.move_closer_action(mask, obs))
    assert len(move.shift_xy) == 2
    # the fold line's part is recorded when first planned; all of it still lies on its side of the line
    first = reg.fold_area_px[0]
    assert first > 0 and abs(f.fold_part_area(reg, 0, mask, obs) - first) <= 0.02 * first
    # lines from index 1 on follow a move; line 0 stays; the registration itself is not changed
    moved = f.shift_fold_lines(reg, 1, (3.0, -5.0))
    assert moved.fold_lines[0] == reg.fold_lines[0]
    for a, b in zip(moved.fold_lines[1:], reg.fold_lines[1:]):
        assert np.allclose(np.subtract(a.start, b.start), (3.0, -5.0)) and np.allclose(np.subtract(a.end, b.end),
                                                                                       (3.0, -5.0))


def test_oracle_policy_flings_at_keypoint_pairs_until_covered(mock_world):
    from executive.adapters.policy import OraclePolicy

    ctx = make_ctx(world=mock_world, perception=PerceptionFacade(mock_world, garment="towel"), garment="towel")
    obs = mock_world.camera.capture()
    crumpled = OraclePolicy(mock_world, smoothed_coverage=1.01).act(obs, ctx)
    assert crumpled.primitive == "fling" and len(crumpled.alternatives) >= 1
    assert OraclePolicy(mock_world, smoothed_coverage=0.0).act(obs, ctx).primitive == SMOOTHED


def test_perception_facade_plans_the_fold_moves_along_x_only():
    from skills.geometry import PlanarPose
    from world.backends import make_world

    w = make_world("mock", garment="towel", seed=0)
    w.connect()
    f = PerceptionFacade(w, garment="towel")
    obs = w.camera.capture()
    mask = f.segment(obs)
    before = f.move_for_folding_action(mask, obs)
    assert before.primitive == "move" and before.details["shift_px"][0] == 0.0  # image v only = world x only
    # a pick beyond x = 0.52 m: 5 cm toward the robot (down the image); nothing too far or too near: no shift
    far = Action("fold", PlanarPose(0.56, 0.1, np.pi, 0.04), None, 1.0,
                 details={"place_1": PlanarPose(0.40, 0.1, np.pi, 0.04)})
    shift = f.shift_for_fold_action(far, mask, obs)
    assert shift.details["shift_xy"][0] == pytest.approx(-0.05, abs=2e-3) and shift.details["shift_px"][1] > 0
    near = Action("fold", PlanarPose(0.40, 0.1, np.pi, 0.04), None, 1.0,
                  details={"place_1": PlanarPose(0.42, 0.1, np.pi, 0.04)})
    with pytest.raises(ValueError, match="no shift helps"):
        f.shift_for_fold_action(near, mask, obs)
    w.close()


def test_oracle_policy_flings_the_unseen_tshirt_at_its_tshirt_keypoints():
    from executive.adapters.policy import OraclePolicy
    from world.backends import make_world

    w = make_world("mock", garment="tshirt_unseen", seed=0)
    w.connect()
    try:
        ctx = make_ctx(world=w, perception=PerceptionFacade(w, garment="tshirt_unseen"), garment="tshirt_unseen")
        a = OraclePolicy(w, smoothed_coverage=1.01).act(w.camera.capture(), ctx)
        assert a.primitive == "fling" and len(a.details["keypoints"]) == 2  # before: ValueError, no action at all
    finally:
        w.close()


def test_skill_adapter_tries_an_actions_fallbacks_when_it_cannot_be_planned():
    from skills import Move, MoveAction, PlanarPose, SkillContext
    from skills.testing import FakeMotion, FakeRobot

    ctx = SkillContext(robot=FakeRobot(), motion=FakeMotion())
    near, far = PlanarPose(0.3, 0.0, np.pi, 0.045), PlanarPose(0.5, 0.0, np.pi, 0.045)
    ok = MoveAction(near, far, (0.0, 0.0), -np.pi / 2, (0.4, 0.0))
    # the first turn ends with a hand outside the workspace box (a 0.6 m wide turn about x = 0.4, y = 0.45)
    bad = Action("move", near, far, 1.0, details={"shift_xy": (0.0, 0.0), "turn_rad": np.pi / 2,
                                                   "centre_xy": (0.4, 0.45), "fallbacks": [ok]})
    res = wrap(Move()).run(bad, ctx)
    assert res.ok and res.details["candidate"] == 1 and "unreachable" in res.details["rejected"][0]
    alone = Action("move", near, far, 1.0, details={"shift_xy": (0.0, 0.0), "turn_rad": np.pi / 2,
                                                     "centre_xy": (0.4, 0.45)})
    assert not wrap(Move()).run(alone, ctx).ok


def test_perception_facade_turns_a_towel_lying_along_x_with_the_other_sense_as_fallback():
    from test_skills_turn import rectangle_obs

    f = PerceptionFacade(None, garment="towel")
    seg, obs = rectangle_obs(0.42, 0.0, 0.50, 0.30, 0.1)
    a = f.turn_for_folding_action(seg.mask, obs)
    assert a.primitive == "move" and abs(a.details["turn_rad"]) == pytest.approx(np.pi / 2 - 0.1, abs=0.02)
    [other] = a.details["fallbacks"]
    assert abs(other.turn_rad - a.details["turn_rad"]) == pytest.approx(np.pi)
    seg, obs = rectangle_obs(0.42, 0.0, 0.50, 0.30, np.pi / 2)
    with pytest.raises(ValueError, match="no turn needed: .*; no centring: the centre lies at y"):
        f.turn_for_folding_action(seg.mask, obs, centre=True)
    seg, obs = rectangle_obs(0.42, -0.07, 0.50, 0.30, np.pi / 2)  # across the robot, 7 cm right: centred in y
    with pytest.raises(ValueError, match="no centring: centring before folding is off"):  # the default
        f.turn_for_folding_action(seg.mask, obs)
    a = f.turn_for_folding_action(seg.mask, obs, centre=True)
    assert a.primitive == "move" and a.details["turn_rad"] == 0.0
    assert a.details["shift_xy"][0] == 0.0 and a.details["shift_xy"][1] == pytest.approx(0.07, abs=0.01)


def test_perception_facade_moves_a_side_fold_toward_the_middle_and_not_a_fold_across_the_body():
    """The towel after its half fold (0.50 m along y, 0.15 m deep): the gate fold of its right quarter has both
    picks at y ~ -0.24 m, so the garment is first moved left (+y) by at most 0.12 m; the fold along the strip's
    long axis, picks on both sides of the body, needs no move."""
    from types import SimpleNamespace

    from perception.camera import world_to_pixel
    from perception.types import FoldLine
    from test_skills_turn import rectangle_obs

    from executive.adapters.perception import FacadeRegistration

    f = PerceptionFacade(None, garment="towel")
    seg, obs = rectangle_obs(0.45, 0.0, 0.50, 0.15, np.pi / 2)
    px = lambda x, y: tuple(map(float, world_to_pixel(np.array([[x, y, 0.0]]), obs.intrinsics,  # noqa: E731
                                                      obs.T_world_camera)[0]))
    gates = [FoldLine(px(0.30, -0.125), px(0.60, -0.125)), FoldLine(px(0.60, -0.125), px(0.30, -0.125))]
    reg = FacadeRegistration(SimpleNamespace(name="towel"), None, 0, gates + [FoldLine(px(0.45, 0.3), px(0.45, -0.3))])
    right = [i for i in (0, 1) if f.fold_action(reg, i, seg.mask, obs).pose_1.y < -0.15]
    assert len(right) == 1  # the line whose fold part is the right quarter (the other folds the rest over it)
    a = f.side_move_for_fold_action(reg, right[0], seg.mask, obs)
    assert a.primitive == "move" and a.details["shift_xy"][0] == 0.0
    assert 0.07 <= a.details["shift_xy"][1] <= 0.12
    du, dv = a.details["shift_px"]
    assert abs(dv) < 0.5 and du < -10  # +y is image-left
    with pytest.raises(ValueError, match="no side move"):
        f.side_move_for_fold_action(reg, 2, seg.mask, obs)


def test_the_shirts_long_fold_plans_in_the_long_band_with_places_kept_off_the_body():
    from skills import FoldAction
    from skills.pixels import FOLD_REACH_BOX_M, LONG_FOLD_REACH_BOX_M

    f, obs, mask, reg = _flat("tshirt")
    side, long = (FoldAction.from_generic(f.fold_action(reg, i, mask, obs)) for i in (0, 2))
    picks = lambda a: [a.pick_1.x, a.pick_2.x]  # noqa: E731
    places = lambda a: [a.place_1.x, a.place_2.x]  # noqa: E731
    assert max(picks(side)) <= FOLD_REACH_BOX_M[0][1] + 0.01
    # the third line reaches past the side folds' band toward the shoulders, within the long band (the shirt
    # instruction's own: to x 0.64 m, trees/instructions/tshirt.yaml; the default band ends at 0.60 m)
    band = f.fold_settings(reg).long_fold_band_x_m
    assert band[1] > LONG_FOLD_REACH_BOX_M[0][1]
    assert FOLD_REACH_BOX_M[0][1] < max(picks(long)) <= band[1] + 0.01
    assert min(places(long)) >= 0.24 - 1e-6  # InstructionFolder.clamp_places, as in the skills' loop


def test_the_long_fold_move_puts_the_shirts_third_line_at_the_band_middle_and_refuses_a_side_fold():
    from skills.fold_reach import line_x_at
    from skills.instruction_fold import InstructionFolder
    from skills.pixels import world_centroid

    f, obs, mask, reg = _flat("tshirt")
    seg = f._seg_of(mask, obs)
    L = line_x_at(reg.fold_lines[2], obs, world_centroid(seg, obs)[1])
    goal = f.fold_settings(reg).long_fold_line_x_m  # the shirt instruction's own 0.40 m (the default 0.375 m)
    assert goal == 0.40 and InstructionFolder().params.long_fold_line_x_m == 0.375
    assert L - goal > 0.03  # the mock lays the shirt with its line at 0.44 m
    a = f.long_fold_move_action(reg, 2, mask, obs)
    assert a.primitive == "move" and abs(a.details["shift_xy"][0] - (goal - L)) < 0.01  # toward the robot
    assert a.details["shift_px"][1] > 0  # the image shift the lines follow: down the image, toward the robot
    with pytest.raises(ValueError, match="does not run across"):
        f.long_fold_move_action(reg, 0, mask, obs)


def test_the_recording_names_where_an_action_came_from(tmp_path):
    from executive.ports import Action
    from executive.recording import RerunRecorder

    rec = RerunRecorder(str(tmp_path / "a.rrd"))
    logged = []
    rec.rec.log = lambda path, obj, **kw: logged.append((path, obj))
    for details in ({"source": "corners:short", "rank": 0}, {}):
        rec.log_action(Action("fling", (0.4, 0.1, 0.0), (0.4, -0.1, 0.0), 0.5, details=details), "act")
    texts = [o.text.as_arrow_array().to_pylist()[0] for p, o in logged if p == "events"]
    assert texts == ["act: fling score 0.500 (corners:short)", "act: fling score 0.500"]


def test_the_network_policies_act_on_reachability_masked_maps():
    """bimama / max_value_map / only_flings get the motion layer's masks (the paper's masked value maps) and run at
    their network's input size; use_reachability=False leaves every pixel reachable."""
    from executive.adapters.policy import bimama_policy, max_value_map_policy
    from executive.bench.policies import only_flings_policy
    from models.scaled import ResizedPolicy
    from skills.motion.reachability import load_or_build

    masks = load_or_build()
    assert masks.shape == (2, 20, 192, 256) and 0.3 < masks.mean() < 0.95  # neither everything nor nothing
    for factory in (bimama_policy, max_value_map_policy, only_flings_policy):
        p = factory()
        assert np.array_equal(p.reach, masks), factory.__name__
        assert isinstance(p.policy, ResizedPolicy)  # the shipped checkpoint is trained at 128x96
        assert factory(use_reachability=False).reach is None


def test_without_masks_for_this_calibration_every_pixel_counts_as_reachable(monkeypatch, caplog):
    import skills.motion.reachability as R
    from executive.adapters.policy import model_reach

    def no_masks(*a, **k):
        raise FileNotFoundError("no masks for calibration abc")

    monkeypatch.setattr(R, "load_or_build", no_masks)
    with caplog.at_level("WARNING"):
        assert model_reach() is None
    assert "no reachability masks (FileNotFoundError: no masks for calibration abc)" in caplog.text
    assert model_reach(False) is None


def test_two_second_insets_fit_the_band_only_when_needed():
    from executive.adapters.two_second import (TWO_SECOND_BAND_MARGIN_M, TWO_SECOND_INSET_MAX_M,
                                               TWO_SECOND_P1_INSET_MAX_M, TWO_SECOND_X_M, two_second_insets)

    width = TWO_SECOND_X_M[1] - TWO_SECOND_X_M[0] - TWO_SECOND_BAND_MARGIN_M
    assert two_second_insets((0.60, 0.1), (0.60 - width, 0.1)) == (0.0, 0.0)  # fits: the contour's points
    # the simulated shirt's 0.50 m line along x: p1 moves in first (at most its cap), p2 the rest
    a, b = two_second_insets((0.69, 0.1), (0.19, 0.1))
    assert a == pytest.approx(TWO_SECOND_P1_INSET_MAX_M) and a + b == pytest.approx(0.50 - width)
    # a slanted line: the inset along it is longer than the x it saves
    a, b = two_second_insets((0.69, 0.1), (0.19, -0.1))
    assert (a + b) * 0.5 / np.hypot(0.5, 0.2) == pytest.approx(0.50 - width)
    assert two_second_insets((0.70, 0.1), (0.70 - width - TWO_SECOND_INSET_MAX_M - 0.01, 0.1)) is None  # too long
