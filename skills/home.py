"""Home (code facts 4.10): open the grippers, lift low TCPs clear of the cloth, joint move to the home state (both
arms together; when that path is refused, one arm after the other)."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from skills.base import RETRYABLE, Skill, SkillContext
from skills.errors import SkillFailure
from skills.types import FULL_SPEED, MotionPlan, Speed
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
    sidestep_m: tuple[float, ...] = (0.15, 0.10)  # last resort: one arm this far toward its own side first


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
        q0, n0 = b.q.copy(), len(b.plan.steps)
        try:
            if lift:
                b.move("home: lift clear", p.speed, **lift)
            b.joint("home", q_home, p.speed)
        except SkillFailure as f:  # a straight lift can fail beside the body: go home in joint space directly
            if f.reason not in RETRYABLE:
                raise
            del b.plan.steps[n0:]
            b.q = q0
            b.plan.notes["lift_failed"] = f.detail
            try:
                b.joint("home (joint space)", q_home, p.speed)
            except SkillFailure as g:  # both arms together pass too close (after a one-side fold): one at a time
                if g.reason not in RETRYABLE:
                    raise
                try:
                    self._one_arm_at_a_time(b, q0, q_home, n0, g)
                except SkillFailure as h:
                    if h.reason not in RETRYABLE:
                        raise
                    self._lift_high_first(b, q0, q_home, n0, g)
        return b.plan

    def _lift_high_first(self, b, q0: np.ndarray, q_home: np.ndarray, n0: int, first: SkillFailure) -> None:
        """The joint path from a crossed-over arm can swing its TCP down to the table (measured after a one-side
        fold: right TCP at z = 0.0349 < 0.035 m): lift both TCPs, or one, straight up to ``high_lift_m`` first."""
        tcp = b.tcp()
        for z in self.params.high_lift_m:
            for arms in (ARMS, ("right",), ("left",)):
                del b.plan.steps[n0:]
                b.q = q0.copy()
                try:
                    lift = {}
                    for arm in arms:
                        if tcp[arm][2, 3] < z:
                            T = tcp[arm].copy()
                            T[2, 3] = z
                            lift[arm] = T
                    if not lift:
                        continue
                    b.move(f"home: lift to {z:.2f} m", self.params.speed, **lift)
                    b.joint("home", q_home, self.params.speed)
                    b.plan.notes["lifted_first"] = (tuple(lift), z)
                    return
                except SkillFailure as f:
                    if f.reason not in RETRYABLE:
                        raise
        self._sidestep_first(b, q0, q_home, n0, first)

    def _sidestep_first(self, b, q0: np.ndarray, q_home: np.ndarray, n0: int, first: SkillFailure) -> None:
        """Arms crossed after a one-side fold (measured: left TCP at y = -0.12, right at +0.05): one arm first moves
        sideways toward its own side (``sidestep_m``), then home with both arms or one after the other."""
        tcp = b.tcp()
        for arm in ("right", "left"):
            for dy in self.params.sidestep_m:
                T = tcp[arm].copy()
                T[1, 3] += dy if arm == "left" else -dy
                for order in (ARMS, ("right", "left"), ("left", "right")):
                    del b.plan.steps[n0:]
                    b.q = q0.copy()
                    try:
                        b.move(f"home: {arm} arm sideways {dy:.2f} m", self.params.speed, **{arm: T})
                        q = b.q.copy()
                        if order is ARMS:
                            b.joint("home", q_home, self.params.speed)
                        else:
                            for a in order:
                                q[arm_slice(a)] = q_home[arm_slice(a)]
                                b.joint(f"home ({a} arm)", q.copy(), self.params.speed)
                        b.plan.notes["sidestep_first"] = (arm, dy, order)
                        return
                    except SkillFailure as f:
                        if f.reason not in RETRYABLE:
                            raise
        logging.getLogger(__name__).debug("home refused from q = %s: %s", np.round(q0, 4).tolist(), first)
        raise first

    def _one_arm_at_a_time(self, b, q0: np.ndarray, q_home: np.ndarray, n0: int, first: SkillFailure) -> None:
        for order in (("left", "right"), ("right", "left")):
            del b.plan.steps[n0:]
            b.q = q0.copy()
            try:
                q = q0.copy()
                for arm in order:
                    q[arm_slice(arm)] = q_home[arm_slice(arm)]
                    b.joint(f"home ({arm} arm)", q.copy(), self.params.speed)
                b.plan.notes["one_arm_at_a_time"] = order
                return
            except SkillFailure as f:
                if f.reason not in RETRYABLE:
                    raise
        raise first
