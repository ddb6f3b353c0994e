"""Batched numpy forward kinematics of the two YuMi arms, read from the URDF.

PlaCo answers one configuration at a time (~3 us per frame after a 2 us update); checks and the TOPP-RA TCP-speed
constraint need hundreds of configurations at once, so this module evaluates the same URDF chain vectorised over a
batch of joint vectors. ``tests/test_motion_kinematics.py`` holds it equal to PlaCo.

Shapes: ``q`` (N, 14) in ``world.types.JOINT_NAMES`` order; transforms (N, 4, 4) in the world (= base_link) frame.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from world.types import JOINT_NAMES, TCP_FRAMES


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:  # (3, 3), URDF convention Rz(y) Ry(p) Rx(r)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _origin(el) -> np.ndarray:  # (4, 4) from an <origin> element (or None)
    T = np.eye(4)
    if el is not None:
        T[:3, 3] = [float(v) for v in el.get("xyz", "0 0 0").split()]
        T[:3, :3] = rpy_matrix(*[float(v) for v in el.get("rpy", "0 0 0").split()])
    return T


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    kind: str  # revolute | prismatic | fixed
    parent: str
    child: str
    T_parent_joint: np.ndarray  # (4, 4)
    axis: np.ndarray  # (3,)
    lower: float = 0.0
    upper: float = 0.0
    velocity: float = 0.0


@dataclass(frozen=True)
class UrdfLink:
    name: str
    collisions: tuple  # of (kind, T_link_geom (4, 4), params dict)


def parse_urdf(path: str | Path) -> tuple[dict[str, UrdfJoint], dict[str, UrdfLink]]:
    """Joints keyed by child link, and links with their collision primitives."""
    root = ET.parse(str(path)).getroot()
    joints: dict[str, UrdfJoint] = {}
    for j in root.iter("joint"):
        axis = j.find("axis")
        a = np.array([float(v) for v in (axis.get("xyz") if axis is not None else "1 0 0").split()])
        child = j.find("child").get("link")
        lim = j.find("limit")
        lv = [float(lim.get(k, 0.0)) for k in ("lower", "upper", "velocity")] if lim is not None else [0.0] * 3
        joints[child] = UrdfJoint(j.get("name"), j.get("type"), j.find("parent").get("link"), child,
                                  _origin(j.find("origin")), a, *lv)
    links: dict[str, UrdfLink] = {}
    for link in root.iter("link"):
        cols = []
        for c in link.findall("collision"):
            g = list(c.find("geometry"))[0]
            cols.append((g.tag, _origin(c.find("origin")), {k: v for k, v in g.attrib.items()}))
        links[link.get("name")] = UrdfLink(link.get("name"), tuple(cols))
    return joints, links


class BatchFK:
    """Vectorised FK of any URDF link/frame reachable from ``base_link`` through the arm joints.

    Joints not in ``JOINT_NAMES`` (the fingers) take fixed values from ``fixed_joint_values`` (default 0).
    """

    def __init__(self, urdf: str | Path, fixed_joint_values: dict[str, float] | None = None):
        self.joints, self.links = parse_urdf(urdf)
        self.fixed_values = dict(fixed_joint_values or {})
        self._chains: dict[str, list] = {}
        self._plans: dict[tuple, tuple] = {}

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(14, 2) position limits (rad) and (14,) velocity limits (rad/s) in JOINT_NAMES order."""
        by_name = {j.name: j for j in self.joints.values()}
        missing = [n for n in JOINT_NAMES if n not in by_name]
        if missing:
            raise KeyError(f"URDF lacks joints {missing}")
        js = [by_name[n] for n in JOINT_NAMES]
        return np.array([[j.lower, j.upper] for j in js]), np.array([j.velocity for j in js])

    def chain(self, frame: str) -> list:
        """[(T_parent_joint, kind, axis, q index or None, fixed value)] from base_link to ``frame``."""
        if frame not in self._chains:
            steps, link = [], frame
            while link in self.joints:
                j = self.joints[link]
                idx = JOINT_NAMES.index(j.name) if j.name in JOINT_NAMES else None
                if j.kind == "revolute" and (idx is None or not np.allclose(j.axis, [0, 0, 1])):
                    raise ValueError(f"{j.name}: BatchFK supports arm joints about +z only")
                steps.append((j.T_parent_joint, j.kind, j.axis, idx, self.fixed_values.get(j.name, 0.0)))
                link = j.parent
            if link != "base_link":
                raise KeyError(f"frame {frame!r} is not below base_link; known: {sorted(self.joints)}")
            self._chains[frame] = steps[::-1]
        return self._chains[frame]

    def _plan(self, names: tuple[str, ...]) -> tuple[list, list[int]]:
        """Unique chain steps for ``names`` in evaluation order: (parent slot, T_origin, kind, axis, q index, value)
        and the slot of every name (-1 = base_link itself)."""
        if names not in self._plans:
            slots: dict[tuple, int] = {}
            steps, out = [], []
            for name in names:
                key, parent = (), -1
                for step in self.chain(name):
                    key = key + (id(step[0]),)
                    if key not in slots:
                        slots[key] = len(steps)
                        steps.append((parent, *step))
                    parent = slots[key]
                out.append(parent)
            self._plans[names] = (steps, out)
        return self._plans[names]

    def frames(self, q: np.ndarray, names: list[str] | tuple[str, ...]) -> dict[str, np.ndarray]:
        """World poses (N, 4, 4) of several frames; shared chain prefixes are computed once."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        n = len(q)
        steps, out_slots = self._plan(tuple(names))
        eye = np.broadcast_to(np.eye(4), (n, 4, 4))
        cq, sq = np.cos(q), np.sin(q)
        done: list[np.ndarray] = []
        for parent, M, kind, axis, idx, val in steps:
            P = eye if parent < 0 else done[parent]
            T = (P.reshape(-1, 4) @ M).reshape(n, 4, 4)  # one BLAS call for the fixed origin
            if kind == "revolute":  # T @ Rz(q): only columns 0 and 1 change
                c, s = cq[:, idx, None], sq[:, idx, None]
                c0, c1 = T[:, :, 0].copy(), T[:, :, 1].copy()
                T[:, :, 0] = c * c0 + s * c1
                T[:, :, 1] = c * c1 - s * c0
            elif kind == "prismatic":
                T[:, :, 3] += T[:, :, :3] @ (axis * val)
            done.append(T)
        return {name: (eye.copy() if k < 0 else done[k]) for name, k in zip(names, out_slots)}

    def tcp(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """{"left": (N, 4, 4), "right": (N, 4, 4)} world poses of left_tcp / right_tcp."""
        f = self.frames(q, tuple(TCP_FRAMES.values()))
        return {arm: f[name] for arm, name in TCP_FRAMES.items()}


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """Angle (rad) of R_a^T R_b for stacks (..., 3, 3)."""
    tr = np.einsum("...ij,...ij->...", R_a, R_b)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))
