"""Perception on frames of our own renderer (world.render): the simulated t-shirt with a robot arm in view."""

from pathlib import Path

import numpy as np
import pytest

from perception.folding import plan_fold
from perception.instructions import load_instruction
from perception.registration import choose_alternative, register, warped_iou
from perception.segmentation import coverage, segment, segment_observation
from world.garments import FlatPose, get_garment
from world.render import ID_CLOTH, ID_ROBOT, Capsule, Noise, TriMesh, render_overhead

INSTRUCTION = Path(__file__).parent / "data" / "instructions" / "tshirt-sim.yaml"


def sim_frame(pose: FlatPose, arm: bool = True, seed: int = 0):
    g = get_garment("tshirt")
    mesh = TriMesh(g.flat_world(pose, lift_m=0.004), g.triangles, albedo=g.spec.albedo)
    capsules = [Capsule(np.array([0.10, -0.05, 0.12]), np.array([0.30, -0.02, 0.09]), 0.04, albedo=0.9)] if arm else []
    return render_overhead([mesh], capsules, noise=Noise(depth_sigma_m=0.002, gray_sigma=4.0, dropout_prob=0.3,
                                                         seed=seed))


@pytest.mark.parametrize("pose", [FlatPose(), FlatPose(x_m=0.42, y_m=0.06, yaw_rad=0.6),
                                  FlatPose(x_m=0.47, y_m=-0.02, yaw_rad=-2.5)], ids=["nominal", "yaw0.6", "yaw-2.5"])
def test_sim_frame_segment_register_fold(pose):
    frame = sim_frame(pose)
    obs = frame.to_observation(0.0)
    truth = frame.ids == ID_CLOTH
    robot = frame.ids == ID_ROBOT
    assert robot.sum() > 300  # the arm is in view (bright: albedo 0.9)
    seg = segment_observation(obs)
    iou = np.count_nonzero(seg.mask & truth) / np.count_nonzero(seg.mask | truth)
    # The arm's rim, lower than 5 cm above the mattress where it dips toward the cloth, may stay: < 10 % of it.
    assert iou > 0.98 and np.count_nonzero(seg.mask & robot) < 0.1 * robot.sum()
    ins = load_instruction(INSTRUCTION)
    assert 0.85 < coverage(seg, ins.flat_area_net_px) <= 1.0  # the arm hides some; one pose leaves the view
    reg = register(seg, ins)
    assert reg.iou > 0.88  # the arm hides part of the shirt, so the mask is smaller than any template
    whole = sim_frame(pose, arm=False).ids == ID_CLOTH  # the same shirt with nothing in front of it
    assert warped_iou(whole, ins, reg.transform) > 0.95
    _, alt = choose_alternative(ins, reg)
    for line in alt.lines:
        plan = plan_fold(seg, line)
        assert plan.ok and not plan.single_arm, plan.reason


def test_grey_alone_merges_the_touching_arm():
    frame = sim_frame(FlatPose(x_m=0.36))  # the shirt's hem reaches the arm
    obs = frame.to_observation(0.0)
    robot = frame.ids == ID_ROBOT
    grey_only = segment(obs.gray)
    with_depth = segment_observation(obs)
    assert np.count_nonzero(with_depth.mask & robot) < 0.1 * robot.sum()
    assert np.count_nonzero(grey_only.mask & robot) > 0.8 * robot.sum()
