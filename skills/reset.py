"""Reset (paper: "grasping it at a random position on its mask and dropping it from a fixed height"; code facts
4.9): one arm grasps near the mask centroid, lifts to a random release pose 0.40-0.45 m high, drops, and sweeps.

``use_world_reset=True`` lets a simulated world do the same with scripted physics (``World.reset_scene``), which
is faster and needs no reachable grasp; the robot version below is what runs on hardware.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skills.arms import arm_for_point, require_in_workspace
from skills.base import Skill, SkillContext
from skills.errors import SkillFailure
from skills.geometry import PlanarPose, as_planar, top_down, tool, transform
from skills.grasp import gripper_yaw
from skills.types import FULL_SPEED, MotionPlan, Reason, SkillResult


@dataclass(frozen=True)
class ResetAction:
    pick: PlanarPose | None = None  # None with use_world_reset; else e.g. the mask centroid + U[-30, 30) px
    seed: int = 0  # for the world reset

    @classmethod
    def from_generic(cls, a) -> "ResetAction":
        d = getattr(a, "details", None) or {}
        p = getattr(a, "pose_1", None)
        return cls(None if p is None else as_planar(p), int(d.get("seed", 0)))


@dataclass(frozen=True)
class ResetParams:
    use_world_reset: bool = False
    extra_depth_m: float = 0.005  # go this much deeper than the surface ...
    bunched_depth_m: tuple[tuple[float, float], ...] = ((0.075, 0.03), (0.065, 0.02), (0.055, 0.006))  # (z >, +d)
    approach_m: float = 0.04
    wait_before_close_s: float = 0.3
    wait_after_close_s: float = 0.4
    release_x_m: tuple[float, float] = (0.35, 0.45)
    release_y_m: tuple[float, float] = (-0.1, 0.1)
    release_z_m: tuple[float, float] = (0.40, 0.45)
    release_roll_rad: float = 0.5  # a = pi + U(-0.1, 0.1) + sgn * this
    release_noise_rad: tuple[float, float, float] = (0.1, 0.1, 0.2)  # a, b, c noise half-ranges
    sweep_roll_rad: float = 0.3
    sweep_z_m: float = 0.07
    sweep_dy_m: float = 0.1
    settle_s: float = 1.5
    centroid_offset_px: int = 9  # no pick given: mask centroid + U[-9, 9) network px (reference: 30 full-res px)


class Reset(Skill):
    name = "reset"
    action_type = ResetAction
    params_type = ResetParams

    def run(self, action: ResetAction, ctx: SkillContext) -> SkillResult:
        if self.params.use_world_reset:
            t0 = ctx.robot.now()
            if ctx.world is None:
                return SkillResult(self.name, False, Reason.HARDWARE, "use_world_reset needs ctx.world")
            try:
                ctx.world.reset_scene(action.seed)
            except NotImplementedError as e:
                return SkillResult(self.name, False, Reason.HARDWARE, str(e))
            res = SkillResult(self.name, True)
            res.phase_s["settle"] = ctx.robot.now() - t0
            return res
        return super().run(action, ctx)

    def plan(self, action: ResetAction, ctx: SkillContext, q_start=None) -> MotionPlan:
        p = self.params
        b = self.builder(action, ctx, q_start)
        pick = action.pick if action.pick is not None else self.pick_from_camera(ctx)
        require_in_workspace("pick", pick)
        depth = p.extra_depth_m + next((dz for z, dz in p.bunched_depth_m if pick.z > z), 0.0)
        arm = arm_for_point(pick)
        yaw, _ = gripper_yaw(pick.yaw)
        T = top_down(pick.x, pick.y, pick.z - depth, yaw)
        b.plan.grasp_poses[arm] = [T]
        b.move("reset: pick", FULL_SPEED, **{arm: [tool(T, z=-p.approach_m), T]})
        b.wait(p.wait_before_close_s)
        b.gripper(arm, True, require_hold=True, label="reset pick")
        b.wait(p.wait_after_close_s)
        rng = ctx.rng
        sgn = -1.0 if arm == "right" else 1.0
        na, nb, nc = p.release_noise_rad
        release = transform(rng.uniform(*p.release_x_m), rng.uniform(*p.release_y_m), rng.uniform(*p.release_z_m),
                            np.pi + rng.uniform(-na, na) + sgn * p.release_roll_rad, rng.uniform(-nb, nb),
                            sgn * np.pi + rng.uniform(-nc, nc))
        b.move("reset: lift", FULL_SPEED, free_space=True, **{arm: release})
        b.gripper(arm, False, label="drop")
        sweep = tool(release, a=sgn * p.sweep_roll_rad)
        sweep[2, 3] = p.sweep_z_m
        sweep2 = sweep.copy()
        sweep2[1, 3] += sgn * p.sweep_dy_m
        b.move("reset: sweep", FULL_SPEED, **{arm: [sweep, sweep2]})
        b.wait(p.settle_s, "cloth settles")
        b.plan.notes.update(arm=arm, release=release, pick=pick)
        return b.plan

    def pick_from_camera(self, ctx: SkillContext) -> PlanarPose:
        """The reference's pick: segment the camera image, mask centroid + a random pixel offset, random yaw."""
        from perception.segmentation import segment_observation
        from skills.pixels import pose_from_pixel

        camera = getattr(ctx.world, "camera", None) if ctx.world is not None else None
        if camera is None:
            raise SkillFailure(Reason.UNREACHABLE, "the robot reset needs a pick pose or a world with a camera")
        obs = camera.capture()
        seg = segment_observation(obs)
        if seg.empty:
            raise SkillFailure(Reason.GRASP_FAILED, "no garment in the camera image")
        n = self.params.centroid_offset_px
        for _ in range(50):
            u, v = (int(round(c)) + int(ctx.rng.integers(-n, n)) for c in seg.centroid)
            if 0 <= v < seg.mask.shape[0] and 0 <= u < seg.mask.shape[1] and seg.mask[v, u]:
                break
        return pose_from_pixel(u, v, None, obs, theta=float(ctx.rng.uniform(0, 2 * np.pi)))


RandomDrop = Reset  # the executive's registry name for the same primitive
