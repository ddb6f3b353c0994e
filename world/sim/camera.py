"""SimCamera: the PhoXi-like overhead grey + depth view of the scene, drawn by world/render.py.

The cloth is drawn from its simulation mesh, the robot from its URDF collision primitives (spheres and cylinders
as capsules, boxes as boxes, read from the URDF), the mattress as the analytic plane.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pybullet as p

from world import render
from world.interfaces import Camera
from world.sim.scene import Scene
from world.types import PHOXI_T_WORLD_CAMERA, CameraIntrinsics, Observation, network_intrinsics
from world.yumi import URDF_PATH

ROBOT_ALBEDO = 0.45


def _T(pos, orn) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.asarray(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
    T[:3, 3] = pos
    return T


def _urdf_collisions(path) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """(link name, kind, dims, T_link_shape) of every URDF collision primitive (PyBullet turns cylinders into
    meshes, so the primitives are read from the URDF itself)."""
    out = []
    for link in ET.parse(path).getroot().iter("link"):
        for col in link.iter("collision"):
            org = col.find("origin")
            xyz = [float(v) for v in (org.get("xyz", "0 0 0") if org is not None else "0 0 0").split()]
            rpy = [float(v) for v in (org.get("rpy", "0 0 0") if org is not None else "0 0 0").split()]
            T = _T(xyz, p.getQuaternionFromEuler(rpy))
            g = col.find("geometry")[0]
            if g.tag == "sphere":
                dims = np.array([float(g.get("radius"))])
            elif g.tag == "cylinder" or g.tag == "capsule":
                dims = np.array([float(g.get("length")), float(g.get("radius"))])
            elif g.tag == "box":
                dims = np.array([float(v) for v in g.get("size").split()])
            else:
                continue
            out.append((link.get("name"), g.tag, dims, T))
    return out


class RobotGeometry:
    """The robot's collision primitives; ``shapes()`` places them at the current joint state."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.items = [(scene.link_idx.get(name, -1), kind, dims, T)
                      for name, kind, dims, T in _urdf_collisions(URDF_PATH)]

    def _link_T(self, link: int) -> np.ndarray:
        if link == -1:
            return np.eye(4)  # base_link: loaded at the world origin with a fixed base
        ls = p.getLinkState(self.scene.robot, link, computeForwardKinematics=1, physicsClientId=self.scene.cid)
        return _T(ls[4], ls[5])  # the URDF link frame

    def shapes(self) -> tuple[list, list]:
        capsules, boxes, Ts = [], [], {}
        for link, kind, dims, T_ls in self.items:
            if link not in Ts:
                Ts[link] = self._link_T(link)
            T = Ts[link] @ T_ls
            if kind == "sphere":
                capsules.append(render.Capsule(T[:3, 3], T[:3, 3], float(dims[0]), ROBOT_ALBEDO))
            elif kind in ("cylinder", "capsule"):
                half = 0.5 * float(dims[0]) * T[:3, 2]
                capsules.append(render.Capsule(T[:3, 3] - half, T[:3, 3] + half, float(dims[1]), ROBOT_ALBEDO))
            else:
                boxes.append(render.Box(T, 0.5 * dims, ROBOT_ALBEDO))
        return capsules, boxes


def render_scene(scene: Scene, renderer: render.Renderer, robot: RobotGeometry | None, extra_boxes=()):
    """A :class:`world.render.Frame` of the scene (cloth + robot primitives over the mattress plane)."""
    X = scene.positions()
    cloth = render.TriMesh(X, scene.model.triangles, scene.model.spec.albedo, render.ID_CLOTH)
    capsules, boxes = robot.shapes() if robot is not None else ([], [])
    return renderer.render([cloth], capsules, list(boxes) + list(extra_boxes))


def furniture_boxes() -> list:
    """The mattress and the table as boxes (for views where the infinite mattress plane looks wrong)."""
    from world.sim.scene import MATTRESS_CENTER_XY_M, MATTRESS_HALF_M, TABLE_HALF_M
    from world.types import MATTRESS_TOP_Z_M, TABLE_TOP_Z_M

    def box(center, half, albedo, tiles=4):  # tiled: huge screen triangles rasterise poorly
        out = []
        for i in range(tiles):
            for j in range(tiles):
                T = np.eye(4)
                T[:3, 3] = (center[0] + half[0] * ((2 * i + 1) / tiles - 1),
                            center[1] + half[1] * ((2 * j + 1) / tiles - 1), center[2])
                out.append(render.Box(T, np.array([half[0] / tiles, half[1] / tiles, half[2]]), albedo,
                                      render.ID_MATTRESS))
        return out

    # the drawn table is smaller than the physical one (which only catches a cloth that slides off the mattress),
    # so every corner stays in front of a side camera (the rasteriser drops triangles behind its near plane)
    return (box((*MATTRESS_CENTER_XY_M, MATTRESS_TOP_Z_M - MATTRESS_HALF_M[2]), MATTRESS_HALF_M, 0.10)
            + box((0.40, 0.0, TABLE_TOP_Z_M - TABLE_HALF_M[2]), (0.55, 0.75, TABLE_HALF_M[2]), 0.35))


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
