"""The sim annotator's rule, resumable collection, and the shipped checkpoint."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from models.action import PRIMITIVES, Primitive
from models.collect import SimAnnotator, smoothness
from perception.camera import world_to_pixel
from grid_truth import GridTruth
from world.types import PHOXI_T_WORLD_CAMERA, Observation, network_intrinsics

torch.set_num_threads(1)
K = network_intrinsics()
CHECKPOINT = Path(__file__).resolve().parents[1] / "models" / "checkpoints" / "bimama_cpu.pt"


def ShirtishTruth(deform=lambda p: p, n=11):
    """The cloth grid with 'shoulder' keypoints at its far corners."""
    return GridTruth(deform, n, corner_keypoints=True)


def _obs(depth=2.0):
    d = np.full((192, 256), depth, np.float32) if np.isscalar(depth) else depth
    return Observation(np.zeros((192, 256), np.uint8), d, K, PHOXI_T_WORLD_CAMERA, 0.0)


def _px(p):
    return world_to_pixel(np.asarray(p, float)[None], K, PHOXI_T_WORLD_CAMERA)[0]


CENTRE = np.array([0.40, 0.05, 0.04])


def _crumple(p):
    return CENTRE + 0.5 * (p - CENTRE)


def test_flat_single_layer_is_done_face_up_or_face_down():
    assert SimAnnotator().annotate(_obs(), ShirtishTruth()).primitive == Primitive.DONE
    face_down = ShirtishTruth(lambda p: p * np.array([1.0, -1.0, 1.0]) + np.array([0.0, 0.1, 0.0]))
    assert smoothness(face_down) == pytest.approx(1.0)
    assert SimAnnotator().annotate(_obs(), face_down).primitive == Primitive.DONE


def test_crumpled_is_a_fling_at_the_shoulders_pushing_inwards():
    truth = ShirtishTruth(_crumple)
    assert smoothness(truth) == pytest.approx(0.25, abs=1e-6)
    a = SimAnnotator().annotate(_obs(), truth)
    assert a.primitive == Primitive.FLING and a.arms == ("left", "right")
    assert a.pose1.u < a.pose2.u  # the left arm takes the image-left point
    kp = truth.keypoints()
    shoulders = [_px(kp["shoulder_left"]), _px(kp["shoulder_right"])]
    c = _px(CENTRE)
    for p in (a.pose1, a.pose2):
        assert min(np.hypot(p.u - s[0], p.v - s[1]) for s in shoulders) < 5
        push = np.array([math.sin(p.theta), -math.cos(p.theta)])
        to_c = c - np.array([p.u, p.v])
        assert push @ to_c / np.linalg.norm(to_c) > 0.85


def test_hidden_shoulders_give_another_pair():
    truth = ShirtishTruth(_crumple)
    depth = np.full((192, 256), 2.0, np.float32)
    for name in ("shoulder_left", "shoulder_right"):  # something 5 cm above each shoulder in the depth image
        u, v = np.rint(_px(truth.keypoints()[name])).astype(int)
        depth[v - 3:v + 4, u - 3:u + 4] = 0.5
    a = SimAnnotator().annotate(_obs(depth), truth)
    assert a.primitive == Primitive.FLING
    bottoms = [_px(truth.keypoints()[n]) for n in ("bottom_left", "bottom_right")]
    for p in (a.pose1, a.pose2):
        assert min(np.hypot(p.u - b[0], p.v - b[1]) for b in bottoms) < 5


def test_unreachable_everywhere_gives_no_label():
    reach = np.zeros((2, 20, 192, 256), bool)
    assert SimAnnotator(reach=reach).annotate(_obs(), ShirtishTruth(_crumple)) is None


def test_folded_corner_is_pick_and_place_outwards():
    def fold_corner(p):  # the x > 0.47, y > 0.10 corner folded back over x = 0.47
        sel = (p[:, 0] > 0.47) & (p[:, 1] > 0.10)
        p[sel, 0] = 0.94 - p[sel, 0]
        p[sel, 2] += 0.005
        return p
    truth = ShirtishTruth(fold_corner)
    assert 0.6 < smoothness(truth) < 0.9
    a = SimAnnotator().annotate(_obs(), truth)
    assert a.primitive == Primitive.PICK_AND_PLACE
    cur = world_to_pixel(truth.cur, K, PHOXI_T_WORLD_CAMERA)
    k = int(np.argmin(np.hypot(cur[:, 0] - a.pose1.u, cur[:, 1] - a.pose1.v)))
    assert truth.flat[k, 0] > 0.47 and truth.flat[k, 1] > 0.10
    flat_px = _px(truth.flat[k])
    assert np.hypot(a.pose2.u - flat_px[0], a.pose2.v - flat_px[1]) < 15


def _committed(root: Path) -> list[dict]:
    return [json.loads(line) for line in (root / "index.jsonl").read_text().splitlines() if line.strip()]


def test_collector_resumes_after_a_crash(tmp_path):
    from models.collect import Collector, scene_kind

    flat = [i for i in range(20) if scene_kind(i) == "flat"][:2]
    col = Collector("tshirt", 0, tmp_path, log=lambda *a, **k: None)
    try:
        for i in flat:
            assert col.scene(i) == "sufficiently_smoothed"
    finally:
        col.close()
    rows = _committed(tmp_path)
    assert [r["primitive"] for r in rows] == ["sufficiently_smoothed"] * 2
    # crash: the second action renamed but its index line torn, plus a half-written temp dir
    text = (tmp_path / "index.jsonl").read_text().splitlines()
    (tmp_path / "index.jsonl").write_text(text[0] + "\n" + text[1][:10])
    (tmp_path / "actions" / ".tmp-000002").mkdir()
    col = Collector("tshirt", 0, tmp_path, log=lambda *a, **k: None)
    try:
        assert all(col.scene(i) == "already collected" for i in flat)
    finally:
        col.close()
    assert len(_committed(tmp_path)) == 2 and not (tmp_path / "actions" / ".tmp-000002").exists()


@pytest.mark.slow
def test_collect_cli_two_crumpled_scenes_then_resume(tmp_path, capsys):
    from models.collect import main
    from models.dataset import ActionDataset

    assert main(["--garment", "tshirt", "--scenes", "2", "--seed", "3", "--out", str(tmp_path)]) == 0
    first = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert first["records"] == 2 and first["total_records"] == 2
    ds = ActionDataset(tmp_path)
    assert all(r.primitive == Primitive.FLING and len(r.poses) == 2 for r in ds)
    assert main(["--garment", "tshirt", "--scenes", "2", "--seed", "3", "--out", str(tmp_path)]) == 0
    again = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert again["skipped"] == 2 and again["total_records"] == 2


def test_collect_cli_rejects_bad_input(capsys):
    from models.collect import main

    assert main(["--garment", "sock", "--scenes", "2", "--out", "/tmp/x"]) == 2
    assert "valid choices" in capsys.readouterr().err


def test_shipped_checkpoint_loads_and_acts_on_a_sim_observation():
    from models.checkpoint import load_checkpoint
    from models.policy import BiMaMaPolicy
    from models.scaled import at_network_size
    from skills.motion.reachability import load_or_build
    from world.sim import make_sim_world

    assert CHECKPOINT.exists(), f"{CHECKPOINT} missing"
    assert CHECKPOINT.stat().st_size <= 20e6
    net, info = load_checkpoint(CHECKPOINT, expect_config="cpu")
    assert info["config"]["name"] == "cpu"
    world = make_sim_world("tshirt", seed=0)
    try:
        obs = world.camera.capture()
    finally:
        world.close()
    reach = load_or_build()
    a = at_network_size(BiMaMaPolicy(net, seed=0), net).act(obs, reach)
    assert a.primitive in PRIMITIVES
    if a.primitive != Primitive.DONE:
        for p, arm in zip((a.pose1, a.pose2), a.arms):
            assert 0 <= p.u < 256 and 0 <= p.v < 192 and 0 <= p.h < 20
            near = reach[0 if arm == "left" else 1, p.h, max(p.v - 2, 0):p.v + 3, max(p.u - 2, 0):p.u + 3]
            assert near.any()  # reachable up to the 2x resize of a 128x96 network
        assert 0.0 <= a.score <= 1.0


def test_resized_policy_maps_poses_and_masks_to_full_size():
    from models.action import Action, PixelPose
    from models.policy import Policy, Proposal
    from models.scaled import ResizedPolicy

    class Spy(Policy):
        def propose(self, obs, reach=None, *, primitive=None):
            self.shape, self.reach = np.asarray(obs).shape, reach
            a = Action(Primitive.FLING, PixelPose(0, 0, 3), PixelPose(127, 95, 7), 0.5, ("left", "right"))
            return Proposal(Primitive.FLING, None, iter([a]), 1)

    spy = Spy()
    reach = np.zeros((2, 20, 192, 256), bool)
    reach[0, :, :96, :] = True  # left arm: top half
    a = ResizedPolicy(spy, 96, 128).act(_obs(), reach)
    assert spy.shape == (2, 96, 128) and spy.reach.shape == (2, 20, 96, 128)
    assert spy.reach[0, :, :48].all() and not spy.reach[0, :, 48:].any() and not spy.reach[1].any()
    # pixel centres: small pixel k covers full pixels 2k and 2k + 1 (centre 2k + 0.5)
    assert a.pose1.u in (0, 1) and a.pose1.v in (0, 1) and a.pose1.h == 3
    assert a.pose2.u in (254, 255) and a.pose2.v in (190, 191) and a.pose2.h == 7
