"""Home (code facts 4.10): open the grippers, lift low TCPs clear of the cloth, joint move to the home state (both
arms together; when that path is refused, one arm after the other, lifts and sidesteps first, and last a sampled
joint path around self-collisions)."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import partial

import numpy as np

from skills.base import Skill, SkillContext
from skills.errors import SkillFailure
from skills.types import FULL_SPEED, MotionPlan, Reason, Speed
from world.types import ARMS, HOME_Q, arm_slice


@dataclass(frozen=True)
class HomeAction:
    open_grippers: bool = True

    @classmethod
    def from_generic(cls, a) -> "HomeAction":
        return cls()


@dataclass(frozen=True)
class HomeParams:
    q_home: tuple[float, ...] = tuple(HOME_Q)  # reference home states (physical joint order)
    min_height_m: float = 0.15  # a TCP lower than this first rises to it (reference minimum_height)
    speed: Speed = FULL_SPEED
    already_home_rad: float = 1e-3  # nothing to do closer than this
    high_lift_m: tuple[float, ...] = (0.25, 0.20)  # late resort: lift the TCPs this high before the joint move
    sidestep_m: tuple[float, ...] = (0.15, 0.10)  # late resort: one arm this far toward its own side first
    plan_around: bool = True  # last resort: a joint path around self-collisions (RRT-Connect, skills.motion)


class Home(Skill):
    name = "home"
    action_type = HomeAction
    params_type = HomeParams

    def plan(self, action: HomeAction, ctx: SkillContext, q_start=None) -> MotionPlan:
        p = self.params
        b = self.builder(action, ctx, q_start)
        if action.open_grippers:
            for arm in ARMS:
                b.gripper(arm, False, label="home")
        q_home = np.asarray(p.q_home, dtype=float)
        if np.max(np.abs(b.q - q_home)) < p.already_home_rad:
            return b.plan
        lift = {}
        for arm, T in b.tcp().items():
            if T[2, 3] < p.min_height_m:
                T = T.copy()
                T[2, 3] = p.min_height_m
                lift[arm] = T
        p_ = self.params

        def lift_then_home():
            if lift:
                b.move("home: lift clear", p_.speed, **lift)
            b.joint("home", q_home, p_.speed)

        def joint_home():  # a straight lift can fail beside the body: go home in joint space directly
            b.joint("home (joint space)", q_home, p_.speed)

        q0 = b.q.copy()
        attempts = [lift_then_home, joint_home]
        # both arms together pass too close (after a one-side fold): one at a time
        attempts += [partial(self._one_arm_at_a_time, b, q0, q_home, order)
                     for order in (("left", "right"), ("right", "left"))]
        attempts += [partial(self._lift_high_first, b, q_home, z, arms)
                     for z in p_.high_lift_m for arms in (ARMS, ("right",), ("left",))]
        attempts += [partial(self._sidestep_first, b, q_home, arm, dy, order)
                     for arm in ("right", "left") for dy in p_.sidestep_m
                     for order in (ARMS, ("right", "left"), ("left", "right"))]
        if p_.plan_around:  # arms tangled so that no straight path leaves the pose: a sampled joint path
            attempts.append(lambda: b.joint_around("home (joint path around)", q_home, p_.speed))
        try:
            k, _, first = b.first_that_plans(attempts, "home path")
            if k:
                b.plan.notes["refused_first"] = str(first)[:200]
        except SkillFailure as f:
            logging.getLogger(__name__).debug("home refused from q = %s: %s", np.round(q0, 4).tolist(), f)
            raise
        return b.plan

    def _lift_high_first(self, b, q_home: np.ndarray, z: float, arms: tuple) -> None:
        """The joint path from a crossed-over arm can swing its TCP down to the table (measured after a one-side
        fold: right TCP at z = 0.0349 < 0.035 m): lift both TCPs, or one, straight up to ``z`` first."""
        tcp = b.tcp()
        lift = {}
        for arm in arms:
            if tcp[arm][2, 3] < z:
                T = tcp[arm].copy()
                T[2, 3] = z
                lift[arm] = T
        if not lift:
            raise SkillFailure(Reason.UNREACHABLE, f"home: nothing to lift to {z:.2f} m")
        b.move(f"home: lift to {z:.2f} m", self.params.speed, **lift)
        b.joint("home", q_home, self.params.speed)
        b.plan.notes["lifted_first"] = (tuple(lift), z)

    def _sidestep_first(self, b, q_home: np.ndarray, arm: str, dy: float, order: tuple) -> None:
        """Arms crossed after a one-side fold (measured: left TCP at y = -0.12, right at +0.05): one arm first moves
        sideways toward its own side (``dy``), then home with both arms or one after the other."""
        T = b.tcp()[arm].copy()
        T[1, 3] += dy if arm == "left" else -dy
        b.move(f"home: {arm} arm sideways {dy:.2f} m", self.params.speed, **{arm: T})
        q = b.q.copy()
        if order is ARMS:
            b.joint("home", q_home, self.params.speed)
        else:
            for a in order:
                q[arm_slice(a)] = q_home[arm_slice(a)]
                b.joint(f"home ({a} arm)", q.copy(), self.params.speed)
        b.plan.notes["sidestep_first"] = (arm, dy, order)

    def _one_arm_at_a_time(self, b, q0: np.ndarray, q_home: np.ndarray, order: tuple) -> None:
        q = q0.copy()
        for arm in order:
            q[arm_slice(arm)] = q_home[arm_slice(arm)]
            b.joint(f"home ({arm} arm)", q.copy(), self.params.speed)
        b.plan.notes["one_arm_at_a_time"] = order
