"""SimRobot executing trajectories planned by the motion layer: reach, grasp two corners, lift."""

import numpy as np
import pytest

from world.sim import make_sim_world

motion = pytest.importorskip("skills.motion")


def test_planned_two_arm_grasp_lifts_the_towel():
    w = make_sim_world("towel", garment_grid=(14, 9))
    try:
        r = w.robot
        mp = motion.MotionPlanner(dt_s=r.control_dt_s)
        kp = w.ground_truth.keypoints()
        pts = {"left": kp["corner_bottom_left"], "right": kp["corner_bottom_right"]}
        pose = {a: (lambda z, p=p: motion.planar_pose(p[0], p[1], z, np.pi)) for a, p in pts.items()}
        z = pts["left"][2]
        traj = mp.plan_cartesian([motion.Waypoint(left=pose["left"](z + 0.05), right=pose["right"](z + 0.05)),
                                  motion.Waypoint(left=pose["left"](z), right=pose["right"](z),
                                                  speed=motion.HALF_SPEED)], q_start=r.joint_positions())
        t0 = r.now()
        res = r.execute(traj)
        assert res.ok and r.now() - t0 == pytest.approx(traj.duration_s, abs=0.005)
        for a, p in pts.items():
            assert np.linalg.norm(w.scene.tcp_pose(a)[0] - p) < 1e-3
            assert r.set_gripper(a, True)
        traj = mp.plan_cartesian([motion.Waypoint(left=pose["left"](0.45), right=pose["right"](0.45))],
                                 q_start=r.joint_positions())
        assert r.execute(traj).ok
        X = w.ground_truth.node_positions()
        assert X[:, 2].min() > 0.1 and X[:, 2].max() > 0.4
        # stretch the hands apart until taut: execution stops early on the tension threshold
        d = (pts["right"] - pts["left"]) / np.linalg.norm(pts["right"] - pts["left"])
        wide = {a: motion.planar_pose(*(pts[a][:2] + s * 0.15 * d[:2]), 0.45, np.pi)
                for a, s in (("left", -1), ("right", 1))}
        traj = mp.plan_cartesian([motion.Waypoint(left=wide["left"], right=wide["right"],
                                                  speed=motion.STRETCH_SPEED)], q_start=r.joint_positions())
        res = r.execute(traj, stop_on_tension_n=0.6)
        assert res.ok and res.details.get("stopped_on_tension") and res.duration_s < traj.duration_s
        assert r.tension() > 0.6
        np.testing.assert_array_equal(res.q_final, r.joint_positions())
        assert r.set_gripper("left", False) is False and r.set_gripper("right", False) is False
        w.robot.wait(2.0)
        assert w.ground_truth.node_positions()[:, 2].max() < 0.12
    finally:
        w.close()
