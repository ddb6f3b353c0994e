"""SimCamera: the PhoXi-like overhead grey + depth view of the scene, drawn by world/render.py.

The cloth is drawn from its simulation mesh, the robot from its URDF collision primitives (spheres and cylinders
as capsules, boxes as boxes), the mattress as the analytic plane.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from world import render
from world.interfaces import Camera
from world.sim.scene import Scene
from world.types import PHOXI_T_WORLD_CAMERA, CameraIntrinsics, Observation, network_intrinsics

ROBOT_ALBEDO = 0.45


def _T(pos, orn) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.asarray(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
    T[:3, 3] = pos
    return T


class RobotGeometry:
    """The robot's collision primitives, read once; ``shapes()`` places them at the current joint state."""

    def __init__(self, scene: Scene):
        self.scene = scene
        cid, rob = scene.cid, scene.robot
        self.items = []  # (link, kind, dims, T_link_shape)
        for link in range(-1, p.getNumJoints(rob, physicsClientId=cid)):
            for s in p.getCollisionShapeData(rob, link, physicsClientId=cid):
                self.items.append((link, s[2], np.asarray(s[3], float), _T(s[5], s[6])))

    def _link_T(self, link: int) -> np.ndarray:
        cid, rob = self.scene.cid, self.scene.robot
        if link == -1:
            return _T(*p.getBasePositionAndOrientation(rob, physicsClientId=cid))
        ls = p.getLinkState(rob, link, computeForwardKinematics=1, physicsClientId=cid)
        return _T(ls[0], ls[1])  # collision frames are relative to the link's inertial frame

    def shapes(self) -> tuple[list, list]:
        capsules, boxes = [], []
        Ts = {}
        for link, kind, dims, T_ls in self.items:
            if link not in Ts:
                Ts[link] = self._link_T(link)
            T = Ts[link] @ T_ls
            if kind == p.GEOM_SPHERE:
                capsules.append(render.Capsule(T[:3, 3], T[:3, 3], float(dims[0]), ROBOT_ALBEDO))
            elif kind in (p.GEOM_CYLINDER, p.GEOM_CAPSULE):
                half = 0.5 * float(dims[0]) * T[:3, 2]
                capsules.append(render.Capsule(T[:3, 3] - half, T[:3, 3] + half, float(dims[1]), ROBOT_ALBEDO))
            elif kind == p.GEOM_BOX:
                boxes.append(render.Box(T, 0.5 * dims, ROBOT_ALBEDO))
        return capsules, boxes


def render_scene(scene: Scene, renderer: render.Renderer, robot: RobotGeometry | None):
    """A :class:`world.render.Frame` of the scene (cloth + robot primitives over the mattress plane)."""
    X = scene.positions()
    cloth = render.TriMesh(X, scene.model.triangles, scene.model.spec.albedo, render.ID_CLOTH)
    capsules, boxes = robot.shapes() if robot is not None else ([], [])
    return renderer.render([cloth], capsules, boxes)


class SimCamera(Camera):
    """Grey + depth at 256x192 with the network intrinsics and the reference PhoXi pose."""

    def __init__(self, scene: Scene, K: CameraIntrinsics | None = None, T_world_camera: np.ndarray | None = None,
                 with_robot: bool = True):
        self.scene = scene
        self.K = K or network_intrinsics()
        self.T_world_camera = PHOXI_T_WORLD_CAMERA.copy() if T_world_camera is None else T_world_camera
        self.with_robot = with_robot
        self.renderer = render.Renderer(self.K, self.T_world_camera)
        self._robot: RobotGeometry | None = None
        self._robot_body = None

    def connect(self) -> None:
        self.scene.connect()

    def robot_geometry(self) -> RobotGeometry:
        if self._robot is None or self._robot_body != (self.scene.cid, self.scene.robot):
            self._robot = RobotGeometry(self.scene)
            self._robot_body = (self.scene.cid, self.scene.robot)
        return self._robot

    def frame(self):
        """The full :class:`world.render.Frame` (grey, depth, object ids) of the scene now."""
        return render_scene(self.scene, self.renderer, self.robot_geometry() if self.with_robot else None)

    def capture(self) -> Observation:
        f = self.frame()
        return Observation(f.gray, f.depth_m, self.K, self.T_world_camera, self.scene.now())
