"""The 2-second fold of a t-shirt (code facts 4.7), in world coordinates.

Perception gives the template's '2s' line as where it enters (p1) and leaves (p2) the garment contour. The left arm
grasps p1, the right arm pinches the middle of the line and rolls its wrist; the left arm carries p1 over to p2,
releases and regrasps both layers there; both arms lift the shirt to hang it, shake it (10 short cycles), and lay it
down in one sweep away from the robot. The numbers are the reference's except where a field's comment says why our
arm model (fatter links than the real YuMi's) needs another (measured with results/sim-2026-12-25-s22-2s-alone).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skills.arms import require_in_workspace
from skills.base import Skill, SkillContext
from skills.fling import MIN_HAND_X_M, hand_pose
from skills.geometry import as_planar, PlanarPose, top_down, tool, transform
from skills.grasp import GraspParams, grasp_waypoints, gripper_yaw
from world.types import WORKSPACE_M
from skills.types import FLING_SPEED, FULL_SPEED, MOVE_CLOTHES_SPEED, MotionPlan


@dataclass(frozen=True)
class TwoSecondFoldAction:
    p1: PlanarPose  # the line's entry into the contour (grasped by the left arm); yaw ignored
    p2: PlanarPose  # its exit (where p1 is laid and regrasped); yaw ignored

    @classmethod
    def from_generic(cls, a) -> "TwoSecondFoldAction":
        return cls(as_planar(a.pose_1), as_planar(a.pose_2))


@dataclass(frozen=True)
class TwoSecondFoldParams:
    grasp: GraspParams = GraspParams(close_wait_s=0.1)  # left grasp at p1, pushing along the line
    pinch_back_m: float = 0.026  # right pinch point: midpoint offset along its tool x ...
    pinch_side_m: float = 0.03  # ... and tool y (sign by the line direction)
    pinch_depth_m: float = 0.014  # ... and this far below the surface: a pinch from the top
    pinch_approach_m: float = 0.06
    pinch_roll_rad: float = 0.85  # right wrist roll about tool x after pinching
    carry_height_m: float = 0.25  # left arm passes this high above the midpoint (reference 0.10) ...
    carry_side_m: float = 0.18  # ... and this far beside it, away from the pinch (our capsule model is fatter; 0.12
    # met the pinching wrist laying p1 down: results/sim-2026-12-25-s22-2s-alone/probe_2s_grid.py)
    sequential_to_hang: bool = True  # reference: both arms in one synchronised move (collides in our model)
    regrasp_open_offset_m: float = 0.01  # release p1 at p2 + this along tool x, rolled by ...
    regrasp_open_roll_rad: float = 0.2
    regrasp_close_offset_m: float = 0.0  # ... then close this far along tool x, pitched by ... (reference 0.04: toward
    # the robot, where the left arm self-collides for p2 at x <= 0.24 m)
    regrasp_close_pitch_rad: float = 0.1
    regrasp_wait_s: float = 0.25
    hang_half_width_inset_m: float = 0.0  # hands hang at y = +-(d/2 - inset) (reference 0.035: 8-11 cm apart, where
    # our grippers collide)
    hang_low: tuple[float, float, float] = (0.456, 0.466, 0.10)  # (x left, x right, z) ...
    hang_high: tuple[float, float] = (0.40, 0.43)  # (x, z) of the hang
    shake_cycles: int = 10
    shake_dx_m: tuple[float, float] = (-0.02, -0.03)  # left, right shake offsets in x ...
    shake_dz_m: float = 0.03  # ... and z; roll 0.15, pitch 0.1, yaw 0.1 (reference)
    # (x, z) at fling speed; reference (0.31, 0.25), (0.51, 0.05): the hands 11 cm apart cannot reach x 0.49 at
    # z 0.07 with our IK (measured), so the sweep ends 4 cm nearer and 1 cm higher
    put_down: tuple[tuple[float, float], ...] = ((0.31, 0.25), (0.47, 0.06))
    retreat_up_m: float = 0.06
    settle_after_release_s: float = 0.5
    # the reference's RAPID zones (0: stop at every waypoint): the way to the hang z10 (one move only when not
    # sequential_to_hang), the put-down sweep z20. The lay of p1 on p2 (the reference's z20) is two moves here (over
    # the middle, then down), which stop between them; grasps and the retreat stay stops. The shake's reversals
    # (reference z1) stop: a 1 mm corner barely moves through them and its blended timing took 6.33 s against 6.13
    # (t-shirt seed 0, 2026-12-25); the put-down's sharp turn gains 0.02 s at z20
    hang_zone_m: float = 0.01
    shake_zone_m: float = 0.0
    put_down_zone_m: float = 0.02


def _inside_x(T: np.ndarray) -> np.ndarray:
    """``T`` with its x kept 1 cm inside the TCP workspace box's near face (``skills.fling.MIN_HAND_X_M``, the
    fling's stroke clamp). The lay-down and regrasp poses sit
    1-4 cm along tool x (toward the robot) from p2; with p2 near the body that left the box (t-shirt seed 0: x =
    0.1199 m, limit 0.12), which the motion layer rightly refuses."""
    T = T.copy()
    T[0, 3] = max(T[0, 3], MIN_HAND_X_M)
    return T


class TwoSecondFold(Skill):
    name = "two_second_fold"
    action_type = TwoSecondFoldAction
    params_type = TwoSecondFoldParams

    def plan(self, action: TwoSecondFoldAction, ctx: SkillContext, q_start=None) -> MotionPlan:
        p = self.params
        b = self.builder(action, ctx, q_start)
        require_in_workspace("p1", action.p1)
        require_in_workspace("p2", action.p2)
        line = action.p2.xy - action.p1.xy
        line_yaw = float(np.arctan2(line[1], line[0]))
        mid = 0.5 * (action.p1.xy + action.p2.xy)
        z_mid = 0.5 * (action.p1.z + action.p2.z)
        sgn = -1.0 if line[1] < 0 else 1.0  # which side of the line the pinch sits
        gl = grasp_waypoints(PlanarPose(action.p1.x, action.p1.y, line_yaw, action.p1.z), p.grasp)
        ryaw, _ = gripper_yaw(line_yaw)  # reference: the pinch frame is the line frame turned by pi
        pinch = tool(top_down(mid[0], mid[1], z_mid, ryaw), x=-p.pinch_back_m, y=-sgn * p.pinch_side_m,
                     z=p.pinch_depth_m)
        pinch[2, 3] = max(pinch[2, 3], WORKSPACE_M["z"][0] + 0.003)  # the mattress is soft; the workspace box is not
        b.plan.grasp_poses.update(left=[gl.push], right=[pinch])
        b.move("2s: approach", FULL_SPEED, free_space=True, left=gl.approach, right=tool(pinch, z=-p.pinch_approach_m))
        b.move("2s: grasp p1 + pinch middle", p.grasp.grasp_speed, left=[gl.tilt, gl.push], right=pinch)
        b.gripper("left", True, require_hold=True, label="p1")
        b.gripper("right", True, require_hold=True, label="pinch")
        b.wait(p.grasp.close_wait_s)
        rolled = tool(pinch, a=sgn * p.pinch_roll_rad)
        b.move("2s: roll pinch, lift p1", MOVE_CLOTHES_SPEED, left=gl.approach, right=rolled)
        lyaw = float(np.arctan2(gl.approach[1, 0], gl.approach[0, 0]))
        away = mid - pinch[:2, 3]  # pass beside the pinching gripper, not straight above it
        away = away / np.linalg.norm(away) if np.linalg.norm(away) > 1e-6 else np.array([0.0, 1.0])
        regrasp = top_down(action.p2.x, action.p2.y, action.p2.z, lyaw)
        b.move("2s: lift p1 high", MOVE_CLOTHES_SPEED, free_space=True,
               left=top_down(action.p1.x, action.p1.y, z_mid + p.carry_height_m, lyaw))

        def carry_over(side: float):
            o = mid + side * away
            over = top_down(o[0], o[1], z_mid + p.carry_height_m, lyaw)
            b.move("2s: over the middle", FULL_SPEED, free_space=True, left=over)
            b.move("2s: lay p1 on p2", MOVE_CLOTHES_SPEED, free_space=True,
                   left=_inside_x(tool(regrasp, x=p.regrasp_open_offset_m, a=p.regrasp_open_roll_rad)))
            return over

        # beside the middle away from the pinch; when that side lies out of reach (a line across the robot puts it
        # toward the body), nearer the middle, then on the pinch's side
        sides = (p.carry_side_m, 0.5 * p.carry_side_m, -p.carry_side_m)
        k, over, _ = b.first_that_plans([lambda side=side: carry_over(side) for side in sides], "2s carry side")
        b.plan.notes["carry_side_m"] = sides[k]
        b.gripper("left", False, label="lay p1")
        b.move("2s: regrasp both layers", FULL_SPEED, free_space=True,
               left=_inside_x(tool(regrasp, x=p.regrasp_close_offset_m, b=p.regrasp_close_pitch_rad)))
        b.gripper("left", True, require_hold=True, label="regrasp", all_layers=True)
        b.wait(p.regrasp_wait_s)
        d = float(np.linalg.norm(action.p1.xy - mid))
        yl, yr = d / 2 - p.hang_half_width_inset_m + 0.0, -(d / 2 - p.hang_half_width_inset_m)
        xl, xr, zl = p.hang_low
        xh, zh = p.hang_high
        if p.sequential_to_hang:  # one arm at a time: moving together, the left arm's wrist sweeps the right's
            b.move("2s: to hang (lift)", MOVE_CLOTHES_SPEED, free_space=True, left=over, right=tool(rolled, z=-0.05))
            b.move("2s: to hang (right)", MOVE_CLOTHES_SPEED, free_space=True,
                   right=top_down(xr, yr, zl, -np.pi / 2))
            b.move("2s: to hang (left)", MOVE_CLOTHES_SPEED, free_space=True,
                   left=top_down(xl, yl, zl, np.pi / 2 + 0.4))
        else:
            b.move("2s: to hang", MOVE_CLOTHES_SPEED, free_space=True, zone_m=p.hang_zone_m,
                   left=[over, top_down(xl, yl, zl, np.pi / 2 + 0.4)],
                   right=[tool(rolled, z=-0.05), top_down(xr, yr, zl, -np.pi / 2)])
        b.move("2s: hang", FULL_SPEED, free_space=True, left=hand_pose(xh, yl, zh, 0.0),
               right=hand_pose(xh, yr, zh, 0.0))
        b.check_hold("left", "right", label="hanging")
        base_l, base_r = hand_pose(xh, yl, zh, 0.0), hand_pose(xh, yr, zh, 0.0)
        shake_l = base_l @ transform(0, 0, 0, 0.15, 0.1, -0.1)
        shake_l[:3, 3] += (p.shake_dx_m[0], -0.01, p.shake_dz_m)
        shake_r = base_r @ transform(0, 0, 0, -0.15, -0.1, 0.1)
        shake_r[:3, 3] += (p.shake_dx_m[1], -0.01, p.shake_dz_m)
        wl, wr = [], []
        for _ in range(p.shake_cycles):
            wl += [shake_l, base_l]
            wr += [base_r, shake_r]
        b.move("2s: shake", FLING_SPEED, zone_m=p.shake_zone_m, left=wl, right=wr)
        (x1, z1), (x2, z2) = p.put_down
        b.move("2s: put down", FLING_SPEED, zone_m=p.put_down_zone_m,
               left=[hand_pose(x1, yl, z1, 0.0), hand_pose(x2, yl, z2, 0.0)],
               right=[hand_pose(x1, yr, z1, 0.0), hand_pose(x2, yr, z2, 0.0)])
        for arm in ("left", "right"):
            b.gripper(arm, False, label="release")
        b.wait(p.settle_after_release_s)
        b.move("2s: retreat", FULL_SPEED, free_space=True, left=hand_pose(x2, yl, z2 + p.retreat_up_m, 0.0),
               right=hand_pose(x2, yr, z2 + p.retreat_up_m, 0.0))
        return b.plan
