"""The PyBullet scene of one world: table, mattress, YuMi, one garment, two gripper bodies, and the world clock.

One physics client (DIRECT, never GUI) per Scene; every call passes ``physicsClientId`` so worlds can coexist.
Speed: the robot never collides with the cloth (its links are collision-filtered out; only anchors couple them),
so while the cloth rests and no gripper holds it the physics is not stepped at all -- the clock just advances
(``frozen``). Anything that grasps the cloth wakes it.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from world.garments import FlatPose, GarmentModel
from world.sim.cloth import Cloth, RestDetector
from world.sim.grasp import Gripper, hand_tension
from world.sim.params import SimParams
from world.types import ARMS, HOME_Q, JOINT_NAMES, MATTRESS_TOP_Z_M, TABLE_TOP_Z_M, TCP_FRAMES
from world.yumi import FINGER_JOINTS, URDF_PATH

MATTRESS_CENTER_XY_M = (0.45, 0.0)
MATTRESS_HALF_M = (0.40, 0.60, 0.03)  # half extents; top at MATTRESS_TOP_Z_M
TABLE_HALF_M = (0.9, 1.0, 0.03)
REST_CHECK_HZ = 60.0


class Scene:
    def __init__(self, model: GarmentModel, params: SimParams):
        self.model, self.params = model, params.validate()
        self.dt_s = params.physics_dt_s
        self.cid: int | None = None
        self.cloth: Cloth | None = None
        self.grippers: dict[str, Gripper] = {}
        self.steps = 0  # physics steps of robot time, including the frozen (skipped) ones
        self.sim_steps = 0  # steps actually simulated
        self.frozen = False
        self.rest = RestDetector(params)
        self._check_every = max(1, int(round(1.0 / (REST_CHECK_HZ * self.dt_s))))

    # -- lifecycle -------------------------------------------------------------------------------------------
    def connect(self) -> None:
        if self.cid is None:
            self.cid = p.connect(p.DIRECT)

    def disconnect(self) -> None:
        if self.cid is not None:
            p.disconnect(physicsClientId=self.cid)
            self.cid, self.cloth = None, None

    def build(self, pose: FlatPose = FlatPose()) -> None:
        """(Re)create everything from scratch with the garment flat at ``pose`` (bit-identical per pose).

        A fresh physics client every time: resetSimulation alone leaves self-collision state behind (measured:
        the same seed gave different piles after another reset with ``self_collision``)."""
        self.disconnect()
        self.connect()
        cid = self.cid
        p.resetSimulation(p.RESET_USE_DEFORMABLE_WORLD, physicsClientId=cid)
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        p.setTimeStep(self.dt_s, physicsClientId=cid)
        self._static_box(TABLE_HALF_M, (0.45, 0.0, TABLE_TOP_Z_M - TABLE_HALF_M[2]))
        self._static_box(MATTRESS_HALF_M, (*MATTRESS_CENTER_XY_M, MATTRESS_TOP_Z_M - MATTRESS_HALF_M[2]))
        self.robot = p.loadURDF(str(URDF_PATH), useFixedBase=True, physicsClientId=cid)
        n = p.getNumJoints(self.robot, physicsClientId=cid)
        info = [p.getJointInfo(self.robot, j, physicsClientId=cid) for j in range(n)]
        joint_idx = {i[1].decode(): i[0] for i in info}
        self.link_idx = {i[12].decode(): i[0] for i in info}
        for link in range(-1, n):  # the robot touches the cloth only through the grasp anchors
            p.setCollisionFilterGroupMask(self.robot, link, 0, 0, physicsClientId=cid)
        self.arm_joints = [joint_idx[nm] for nm in JOINT_NAMES]
        self.finger_joints = {a: [joint_idx[nm] for nm in FINGER_JOINTS[a]] for a in ARMS}
        self.tcp_link = {a: self.link_idx[TCP_FRAMES[a]] for a in ARMS}
        self.q = np.array(HOME_Q, dtype=float)
        self.set_q(self.q)
        self.set_fingers("left", 0.025)
        self.set_fingers("right", 0.025)
        self.cloth = Cloth(cid, self.model, self.params, pose)
        self.grippers = {a: Gripper(cid, *self.tcp_pose(a)) for a in ARMS}
        self.steps = self.sim_steps = 0
        self.frozen = False
        self._z_low = np.inf
        self.rest.reset()

    def _static_box(self, half, pos) -> int:
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=list(half), physicsClientId=self.cid)
        return p.createMultiBody(0, shape, -1, list(pos), physicsClientId=self.cid)

    # -- robot kinematics ------------------------------------------------------------------------------------
    def set_q(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        self.q = np.asarray(q, dtype=float).copy()
        qd = np.zeros(14) if qd is None else qd
        p.resetJointStatesMultiDof(self.robot, self.arm_joints, [[float(v)] for v in self.q],
                                   targetVelocities=[[float(v)] for v in qd], physicsClientId=self.cid)

    def set_fingers(self, arm: str, opening_m: float) -> None:
        for j in self.finger_joints[arm]:
            p.resetJointState(self.robot, j, opening_m, physicsClientId=self.cid)

    def tcp_pose(self, arm: str) -> tuple[np.ndarray, tuple]:
        ls = p.getLinkState(self.robot, self.tcp_link[arm], computeForwardKinematics=1, physicsClientId=self.cid)
        return np.array(ls[4]), tuple(ls[5])

    # -- clock and stepping ----------------------------------------------------------------------------------
    def now(self) -> float:
        return self.steps * self.dt_s

    @property
    def holding_any(self) -> bool:
        return any(g.holding for g in self.grippers.values())

    def positions(self) -> np.ndarray:
        return self.cloth.positions(self.sim_steps)

    def step(self, targets: dict[str, tuple[np.ndarray, tuple]] | None = None) -> None:
        """One physics step; ``targets`` moves gripper bodies first. Frozen cloth: only the clock advances."""
        if self.frozen and not self.holding_any:
            self.steps += 1
            if targets:
                for a, (pos, orn) in targets.items():
                    g = self.grippers[a]
                    g.pos, g.orn = np.asarray(pos, dtype=float), tuple(orn)
            return
        if self.frozen:
            self.unfreeze()
        if targets:
            for a, (pos, orn) in targets.items():
                self.grippers[a].move_to(pos, orn, self.dt_s)
        p.stepSimulation(physicsClientId=self.cid)
        self.steps += 1
        self.sim_steps += 1
        if self.sim_steps % self._check_every == 0:
            X = self.positions()
            self.cloth.check(X, self.steps)
            self._check_energy(X)
            if not self.holding_any:
                if self.rest.update(X, self.now()) and self.params.freeze_at_rest:
                    self.frozen = True
            else:
                self.rest.reset()

    def _check_energy(self, X: np.ndarray) -> None:
        """A free cloth must not climb: its centroid rising 5 cm above its lowest point since release means the
        solver is pumping energy in (self-collision in piles launches the cloth off the table)."""
        if self.holding_any:
            self._z_low = np.inf
            return
        z = float(X[:, 2].mean())
        self._z_low = min(getattr(self, "_z_low", np.inf), z)
        if z > self._z_low + 0.05:
            from world.errors import ClothUnstableError

            raise ClothUnstableError(f"free cloth gained height ({z - self._z_low:.2f} m): energy blow-up", self.steps)

    def unfreeze(self) -> None:
        self.frozen = False
        self.rest.reset()
        for g in self.grippers.values():  # the bodies were not moved while frozen: put them where they are now
            p.resetBasePositionAndOrientation(g.body, g.pos.tolist(), list(g.orn), physicsClientId=self.cid)
            p.resetBaseVelocity(g.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.cid)
        self.cloth.wake()

    def settle(self, timeout_s: float | None = None) -> bool:
        """Step (grippers still) until the cloth rests or ``timeout_s`` passes; True if it came to rest."""
        timeout_s = self.params.settle_timeout_s if timeout_s is None else timeout_s
        end = self.steps + int(round(timeout_s / self.dt_s))
        self.rest.reset()
        while self.steps < end:
            if self.frozen:
                return True
            self.step()
            if not self.params.freeze_at_rest and self.rest.count >= self.params.rest_checks:
                return True
        return self.frozen

    def drive_grippers(self, goals: dict[str, np.ndarray], duration_s: float, orn=(0.0, 0.0, 0.0, 1.0)) -> None:
        """Scripted moves (reset, tests, benchmarks): gripper bodies along smooth straight lines, arms untouched."""
        starts = {a: self.grippers[a].pos.copy() for a in goals}
        n = max(1, int(round(duration_s / self.dt_s)))
        for k in range(1, n + 1):
            s = k / n
            s = s * s * (3.0 - 2.0 * s)  # zero velocity at both ends
            self.step({a: (starts[a] + s * (np.asarray(g, float) - starts[a]), orn) for a, g in goals.items()})

    # -- grasping --------------------------------------------------------------------------------------------
    def close_gripper(self, arm: str, pose: tuple[np.ndarray, tuple] | None = None, all_layers: bool = False) -> int:
        """Anchor what lies between the fingertips at the TCP (or at ``pose``, for scripted gripper bodies): one layer,
        or with ``all_layers`` every layer of a flat folded stack (``SimParams.stack_grasp_height_m``), as fingers
        pushed under a folded edge take it; only a fold's or a move's grasp asks for that (a crumpled pile can lie
        flat within the stack height locally, and a fling by the layers of a crumple cannot spread it)."""
        g = self.grippers[arm]
        pos, orn = self.tcp_pose(arm) if pose is None else pose
        g.pos, g.orn = np.asarray(pos, dtype=float), tuple(orn)
        p.resetBasePositionAndOrientation(g.body, g.pos.tolist(), list(g.orn), physicsClientId=self.cid)
        n = g.close(self.cloth, self.positions(), self.params.grasp_radius_m, self.params.single_layer_factor,
                    self.params.stack_grasp_height_m if all_layers else 0.0)
        if n and self.frozen:
            self.unfreeze()
        self.set_fingers(arm, 0.002 if n else 0.0)
        return n

    def open_gripper(self, arm: str) -> None:
        self.grippers[arm].open()
        self.set_fingers(arm, 0.025)
        self.rest.reset()

    def tension(self) -> float:
        return hand_tension(self.positions(), self.cloth, self.grippers["left"], self.grippers["right"])
