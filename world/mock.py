"""The mock backend: an instant robot, a rendered 2-D garment and a tiny, documented state model.

For fast tests of perception, skills and the executive end to end. It is a mock, never a stand-in for the simulation
in results. The model (docs/render_mock.md):

- The garment is a :mod:`world.garments` mesh placed by a :class:`~world.garments.FlatPose` and crumpled by one
  number, ``spread`` in (0, 1]: node xy = centre + spread * (flat - centre) + (1 - spread) * (a seeded smooth random
  shift), node z = mattress + (1 - spread) * (seeded random bumps). Flat at spread 1; coverage grows roughly as
  spread^2.
- A closing gripper holds the cloth when a node lies within ``grasp_radius_m`` (xy) of its TCP and the TCP is at most
  ``grasp_max_height_m`` above that node (or as ``grasp_script`` says). While held, the garment follows the grippers
  rigidly in the plane (one hold: translation; two holds: translation + yaw).
- When the last gripper opens, the hold is classified and ``spread`` moves towards 1: by ``fling_gain`` if both
  hands held and were lifted above ``lift_height_m``, ``place_gain`` for a one-hand lift, ``drag_gain`` if the hold
  stayed low. So a smoothing loop converges after a few flings.
- ``tension()`` while both hold = ``tension_stiffness_n_per_m`` * max(0, hand distance - the held nodes' flat
  distance), or ``tension_n`` when set.
- The robot integrates a trajectory instantly: its clock jumps by the duration; the TCPs come from ``fk(q)``
  (default: pinocchio on world/yumi/yumi.urdf; the skills' MotionBackend.fk has the same signature).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Callable

import numpy as np

from world.errors import InvalidParameterError, WorldError
from world.garments import FlatPose, GarmentModel, get_garment
from world.interfaces import Camera, GroundTruth, Robot, World
from world.render import Noise, Renderer, TriMesh
from world.types import ARMS, HOME_Q, JOINT_NAMES, MATTRESS_TOP_Z_M, TCP_FRAMES, ExecutionResult, JointTrajectory

Fk = Callable[[np.ndarray], dict[str, np.ndarray]]  # q (14,) -> arm -> (4, 4) T_world_tcp


@dataclass(frozen=True)
class MockParams:
    grasp_radius_m: float = 0.03  # a node this close (xy) to the closing TCP is grasped
    grasp_max_height_m: float = 0.04  # the TCP may be at most this far above that node
    lift_height_m: float = 0.15  # a hold is "lifted" once a holding TCP rose this far above the mattress
    fling_gain: float = 0.6  # share of the remaining crumple (1 - spread) a two-hand lifted release removes
    place_gain: float = 0.15  # ... a one-hand lift and release (pick-and-place)
    drag_gain: float = 0.25  # ... a hold that stayed low (drag)
    tension_stiffness_n_per_m: float = 300.0
    tension_n: float | None = None  # fixed tension while both hands hold (overrides the model)
    spread_range: tuple[float, float] = (0.45, 0.65)  # reset_scene draws the crumple from this range
    grasp_script: tuple[bool, ...] = ()  # forced outcomes of the first closes (then the model decides)
    gripper_time_s: float = 0.2  # robot time of one gripper close/open
    depth_noise_m: float = 0.0  # camera noise (world.render.Noise), off by default
    gray_noise: float = 0.0

    def validate(self) -> MockParams:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("tension_n", "grasp_script", "spread_range"):
                continue
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise InvalidParameterError(f"mock.{f.name}", v, "a finite number >= 0")
        lo, hi = self.spread_range
        if not 0.05 <= lo <= hi <= 1.0:
            raise InvalidParameterError("mock.spread_range", self.spread_range, "0.05 <= low <= high <= 1")
        return self


def urdf_fk() -> Fk:
    """TCP forward kinematics of world/yumi/yumi.urdf with pinocchio (imported lazily)."""
    import pinocchio as pin

    from world.yumi import URDF_PATH

    model = pin.buildModelFromUrdf(str(URDF_PATH))
    data = model.createData()
    idx = [model.idx_qs[model.getJointId(n)] for n in JOINT_NAMES]
    frames = {a: model.getFrameId(f) for a, f in TCP_FRAMES.items()}
    q_full = pin.neutral(model)

    def fk(q: np.ndarray) -> dict[str, np.ndarray]:
        q_full[idx] = q
        pin.framesForwardKinematics(model, data, q_full)
        return {a: data.oMf[f].homogeneous.copy() for a, f in frames.items()}

    return fk


def _bumps(rng: np.random.Generator, n: int, half_extent: np.ndarray, dim: int, width: float):
    """A smooth random field: n Gaussian bumps (sigma ~ width * garment size) over the garment's box;
    returns f(xy (N, 2)) -> (N, dim)."""
    centres = rng.uniform(-1, 1, (n, 2)) * half_extent
    widths = rng.uniform(1.0, 2.0, n) * width * half_extent.mean()
    amps = rng.normal(0, 1, (n, dim))
    return lambda xy: np.exp(-((xy[:, None] - centres) ** 2).sum(-1) / (2 * widths ** 2)) @ amps


class MockGarment:
    """The garment state: pose, spread, crumple shape and holds. All positions world frame, metres."""

    SHIFT_M, BUMP_M = 0.12, 0.05  # scale of the crumple's in-plane shift and height at spread 0

    def __init__(self, model: GarmentModel, params: MockParams):
        self.model, self.params = model, params
        self.half_extent = np.abs(model.vertices_xy).max(axis=0)
        self.lay_flat()

    def lay_flat(self, pose: FlatPose = FlatPose()) -> None:
        self.pose, self.spread = pose, 1.0
        self._shape(np.random.default_rng(0))
        self.holds: dict[str, dict] = {}  # arm -> {"node", "xy" (TCP xy last seen), "lifted"}
        self._episode: list[dict] = []  # every hold since the garment was last free
        self.events: list[tuple] = []

    def crumple(self, rng: np.random.Generator) -> None:
        lo, hi = self.params.spread_range
        self.pose = FlatPose(x_m=rng.uniform(0.38, 0.50), y_m=rng.uniform(-0.08, 0.12),
                             yaw_rad=rng.uniform(-np.pi, np.pi))
        self.spread = float(rng.uniform(lo, hi))
        self._shape(rng)
        self.holds, self._episode, self.events = {}, [], [("reset", self.spread)]

    def _shape(self, rng: np.random.Generator) -> None:
        xy = self.model.vertices_xy
        self._shift = _bumps(rng, 4, self.half_extent, 2, 0.3)(xy) * self.SHIFT_M / 2
        self._bump = np.abs(_bumps(rng, 10, self.half_extent, 1, 0.15)(xy)[:, 0]) * self.BUMP_M / 2

    def nodes(self) -> np.ndarray:  # (N, 3)
        s = self.spread
        local = self.model.vertices_xy * s + (1 - s) * self._shift
        x = self.pose.to_world(local, lift_m=0.002)
        x[:, 2] += (1 - s) * self._bump
        return x

    def grasp(self, arm: str, tcp: np.ndarray, forced: bool | None) -> bool:
        x = self.nodes()
        d = np.linalg.norm(x[:, :2] - tcp[:2], axis=1)
        i = int(d.argmin())
        ok = bool(d[i] <= self.params.grasp_radius_m and tcp[2] - x[i, 2] <= self.params.grasp_max_height_m) \
            if forced is None else bool(forced)
        if ok:
            self.holds[arm] = {"node": i, "xy": tcp[:2].copy(), "lifted": False}
            self._episode.append(self.holds[arm])
        self.events.append(("grasp", arm, ok))
        return ok

    def follow(self, tcp: dict[str, np.ndarray]) -> None:
        """Move the garment rigidly in the plane with the holding TCPs (at their new positions)."""
        arms = [a for a in ARMS if a in self.holds]
        if not arms:
            return
        old = np.array([self.holds[a]["xy"] for a in arms])
        new = np.array([tcp[a][:2] for a in arms])
        dyaw = 0.0
        if len(arms) == 2 and np.linalg.norm(old[1] - old[0]) > 1e-6 and np.linalg.norm(new[1] - new[0]) > 1e-6:
            (ox, oy), (nx, ny) = old[1] - old[0], new[1] - new[0]
            dyaw = np.arctan2(ny, nx) - np.arctan2(oy, ox)
        c, s = np.cos(dyaw), np.sin(dyaw)
        o_old, o_new = old.mean(0), new.mean(0)
        centre = np.array([self.pose.x_m, self.pose.y_m]) - o_old
        centre = o_new + np.array([c * centre[0] - s * centre[1], s * centre[0] + c * centre[1]])
        self.pose = replace(self.pose, x_m=float(centre[0]), y_m=float(centre[1]), yaw_rad=self.pose.yaw_rad + dyaw)
        for a in arms:
            self.holds[a]["xy"] = tcp[a][:2].copy()
            if tcp[a][2] > MATTRESS_TOP_Z_M + self.params.lift_height_m:
                self.holds[a]["lifted"] = True

    def release(self, arm: str) -> None:
        if self.holds.pop(arm, None) is None or self.holds:
            return
        # the last hand let go: the hold episode's effect on the crumple
        p, lifted = self.params, [h["lifted"] for h in self._episode]
        kind = "fling" if len(lifted) >= 2 and all(lifted) else "place" if any(lifted) else "drag"
        gain = {"fling": p.fling_gain, "place": p.place_gain, "drag": p.drag_gain}[kind]
        self.spread = float(1.0 - (1.0 - self.spread) * (1.0 - gain))
        self.events.append(("release", kind, self.spread))
        self._episode = []

    def tension(self, tcp: dict[str, np.ndarray]) -> float:
        if len(self.holds) < 2:
            return 0.0
        if self.params.tension_n is not None:
            return float(self.params.tension_n)
        v = self.model.vertices_xy
        rest = np.linalg.norm(v[self.holds["left"]["node"]] - v[self.holds["right"]["node"]])
        dist = np.linalg.norm(tcp["left"][:3] - tcp["right"][:3])
        return float(self.params.tension_stiffness_n_per_m * max(0.0, dist - rest))


class MockNotConnectedError(WorldError):
    def __init__(self, what: str):
        self.what = what
        super().__init__(f"mock {what} used before connect()")


class MockRobot(Robot):
    """Executes checked trajectories instantly in robot time; grippers act on a :class:`MockGarment`."""

    def __init__(self, garment: MockGarment, params: MockParams, fk: Fk | None = None,
                 home_q: np.ndarray | None = None):
        self.garment, self.params, self._fk = garment, params, fk
        self.home_q = np.array(HOME_Q if home_q is None else home_q, float)
        self._q, self._t, self._closed = self.home_q.copy(), 0.0, {a: False for a in ARMS}
        self._script = list(params.grasp_script)
        self._connected = False

    def connect(self) -> None:
        if self._fk is None:
            self._fk = urdf_fk()
        self._connected = True

    def disconnect(self) -> None:
        self._connected = False

    def _need(self) -> None:
        if not self._connected:
            raise MockNotConnectedError("robot")

    def tcp_positions(self, q: np.ndarray | None = None) -> dict[str, np.ndarray]:  # arm -> (3,) world
        T = self._fk(self._q if q is None else np.asarray(q, float))
        return {a: np.asarray(T[a])[:3, 3].copy() for a in ARMS}

    def home(self) -> None:
        """Teleport to the home state with both grippers open (reset_scene)."""
        self._q, self._closed = self.home_q.copy(), {a: False for a in ARMS}

    def joint_positions(self) -> np.ndarray:
        return self._q.copy()

    def execute(self, traj: JointTrajectory, *, stop_on_tension_n: float | None = None) -> ExecutionResult:
        self._need()
        if not traj.is_checked:
            return ExecutionResult(False, "refused", 0.0, self._q.copy(), {"why": "trajectory not limit-checked"})
        if len(traj.t_s) == 0:
            return ExecutionResult(False, "refused", 0.0, self._q.copy(), {"why": "empty trajectory"})
        start_err = float(np.abs(np.asarray(traj.q[0]) - self._q).max())
        if start_err > 1e-3:
            return ExecutionResult(False, "refused", 0.0, self._q.copy(),
                                   {"why": f"starts {start_err:.4g} rad from the joint state (tolerance 1e-3)"})
        q_end, dt, stopped = np.asarray(traj.q[-1], float), traj.duration_s, False
        if self.garment.holds and len(traj.t_s) > 1:  # sample the motion: lift detection, early stop on tension
            ts = np.unique(np.r_[traj.t_s[::5], np.linspace(0.0, dt, 101)])
            qs = np.stack([np.interp(ts, traj.t_s, traj.q[:, j]) for j in range(traj.q.shape[1])], axis=1)
            for tk, qk in zip(ts, qs):
                tcp = self.tcp_positions(qk)
                self.garment.follow(tcp)
                if stop_on_tension_n is not None and self.garment.tension(tcp) > stop_on_tension_n:
                    q_end, dt, stopped = qk, float(tk), True
                    break
        self._q = q_end.copy()
        self._t += dt
        return ExecutionResult(True, "", dt, self._q.copy(), {"stopped_on_tension": stopped})

    def set_gripper(self, arm: str, closed: bool, all_layers: bool = False) -> bool:
        self._need()
        if arm not in ARMS:
            raise InvalidParameterError("arm", arm, f"one of {ARMS}")
        self._t += self.params.gripper_time_s
        if closed and not self._closed[arm]:
            forced = self._script.pop(0) if self._script else None
            self.garment.grasp(arm, self.tcp_positions()[arm], forced)
        elif not closed:
            self.garment.release(arm)
        self._closed[arm] = bool(closed)
        return self.holding(arm)

    def holding(self, arm: str) -> bool:
        return arm in self.garment.holds

    def tension(self) -> float:
        return self.garment.tension(self.tcp_positions()) if len(self.garment.holds) == 2 else 0.0

    def now(self) -> float:
        return self._t

    def wait(self, duration_s: float) -> None:
        self._t += max(0.0, float(duration_s))


class MockCamera(Camera):
    """Renders the garment (no robot) with world.render; stamps frames with the robot's clock."""

    def __init__(self, garment: MockGarment, clock: Callable[[], float], params: MockParams):
        self.garment, self.clock, self.params = garment, clock, params
        self._renderer: Renderer | None = None
        self._frames = 0

    def connect(self) -> None:
        self._renderer = Renderer()

    def capture(self):
        if self._renderer is None:
            raise MockNotConnectedError("camera")
        p, self._frames = self.params, self._frames + 1
        noise = Noise(p.depth_noise_m, p.gray_noise, 0.0, self._frames) if (p.depth_noise_m or p.gray_noise) else None
        g = self.garment
        mesh = TriMesh(g.nodes(), g.model.triangles, g.model.spec.albedo)
        return self._renderer.render([mesh], noise=noise).to_observation(self.clock())


class MockGroundTruth(GroundTruth):
    def __init__(self, garment: MockGarment):
        self.garment = garment

    def node_positions(self) -> np.ndarray:
        return self.garment.nodes()

    def flat_node_positions(self) -> np.ndarray:
        return self.garment.model.flat_world(FlatPose(), lift_m=0.002)

    def keypoints(self) -> dict[str, np.ndarray]:
        x = self.garment.nodes()
        return {k: x[i].copy() for k, i in self.garment.model.keypoints.items()}

    def triangles(self) -> np.ndarray:
        return self.garment.model.triangles


class MockWorld(World):
    """Mock robot + camera + ground truth over one :class:`MockGarment`. ``connect()`` lays the garment flat."""

    def __init__(self, garment: str = "towel", seed: int = 0, fk: Fk | None = None,
                 params: MockParams = MockParams(), home_q: np.ndarray | None = None):
        self.params, self.seed = params.validate(), seed
        self.garment = MockGarment(get_garment(garment), self.params)
        self.robot = MockRobot(self.garment, self.params, fk, home_q)
        self.camera = MockCamera(self.garment, self.robot.now, self.params)
        self.ground_truth = MockGroundTruth(self.garment)

    def connect(self) -> None:
        self.robot.connect()
        self.camera.connect()
        self.garment.lay_flat()

    def close(self) -> None:
        self.robot.disconnect()

    def reset_scene(self, seed: int) -> None:
        """A new crumpled state, the same for the same seed; robot at home, grippers open."""
        self.seed = seed
        self.robot.home()
        self.garment.crumple(np.random.default_rng(seed))

    def __enter__(self) -> MockWorld:
        self.connect()
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def make_mock_world(garment: str = "towel", seed: int = 0, fk: Fk | None = None, home_q: np.ndarray | None = None,
                    **params) -> MockWorld:
    """A MockWorld (not connected). ``params`` are :class:`MockParams` fields; unknown keys name the valid ones.
    ``fk`` (q -> arm -> T_world_tcp) defaults to the URDF's; ``home_q`` (14,) to world.types.HOME_Q."""
    valid = {f.name for f in fields(MockParams)}
    for k, v in params.items():
        if k not in valid:
            raise InvalidParameterError(k, v, "valid mock keys: " + ", ".join(sorted(valid)))
    if "grasp_script" in params:
        params["grasp_script"] = tuple(bool(b) for b in params["grasp_script"])
    return MockWorld(garment, seed, fk, MockParams(**params), home_q)
