"""The ABB YuMi (IRB 14000) description: a generated URDF and its self-collision pairs.

Frames: ``base_link`` (body, = world), joints ``yumi_joint_{1,2,7,3,4,5,6}_{l,r}`` (see ``world.types.JOINT_NAMES``),
fingers ``gripper_{l,r}_joint`` / ``gripper_{l,r}_joint_m`` (independent prismatic, 0..0.025 m each; drive both),
fixed frames ``left_tool0``/``right_tool0`` (ABB flange = gripper base) and ``left_tcp``/``right_tcp`` (0.1325 m along
tool0 z). ``collisions.json`` lists the non-adjacent link pairs to check (PlaCo reads it next to the URDF).
Regenerate with ``python -m world.yumi.generate``.
"""

from __future__ import annotations

import json
from pathlib import Path

URDF_PATH = Path(__file__).resolve().parent / "yumi.urdf"
COLLISIONS_PATH = Path(__file__).resolve().parent / "collisions.json"
FINGER_JOINTS = {"left": ("gripper_l_joint", "gripper_l_joint_m"), "right": ("gripper_r_joint", "gripper_r_joint_m")}


def collision_pairs() -> list[tuple[str, str]]:
    """The link-name pairs of ``collisions.json`` (e.g. for PyBullet ``setCollisionFilterPair``)."""
    return [tuple(p) for p in json.loads(COLLISIONS_PATH.read_text())]
