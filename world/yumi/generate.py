"""Write ``yumi.urdf`` and ``collisions.json`` for the ABB YuMi (IRB 14000) from the facts table.

Source of every number: ``shared/reference/yumi_kinematics.md`` (kinematic chain §3 with the 0.0405 m
joint_7->joint_3 correction, arm mounts §2, smart gripper §4, primitive collision geometry §6). No mesh is used:
links (fingers included) collide as capsules written as one cylinder plus two spheres (read the same way by PyBullet and by
pinocchio/hpp-fcl), the body as boxes. Masses/inertias are placeholders (the reference URDFs carry placeholders too).

Run ``python -m world.yumi.generate`` after changing a number here; the generated files are committed.
``python -m world.yumi.generate --check`` exits 1 if the committed files are stale.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from xml.sax.saxutils import quoteattr

HERE = Path(__file__).resolve().parent
PI = math.pi
HALF_PI = PI / 2

# Arm mounts (joint_1 origin in base_link), §2.
MOUNT = {
    "l": ((0.05355, 0.07250, 0.41492), (0.9781, -0.5716, 2.3180)),
    "r": ((0.05355, -0.07250, 0.41492), (-0.9795, -0.5682, -2.3155)),
}
# Arm chain, §3: (ABB axis, parent link no., child link no., xyz, rpy, lower, upper, velocity rad/s).
VEL_SLOW, VEL_FAST = math.radians(180.0), math.radians(400.0)
CHAIN = [
    (2, 1, 2, (0.03, 0.0, 0.10), (HALF_PI, 0.0, 0.0), -2.50455, 0.75922, VEL_SLOW),
    (7, 2, 3, (-0.03, 0.17283, 0.0), (-HALF_PI, 0.0, 0.0), -2.94088, 2.94088, VEL_SLOW),
    (3, 3, 4, (-0.0405, 0.0, 0.07873), (HALF_PI, -HALF_PI, 0.0), -2.15548, 1.39626, VEL_SLOW),
    (4, 4, 5, (0.0405, 0.16461, 0.0), (-HALF_PI, 0.0, 0.0), -5.06145, 5.06145, VEL_FAST),
    (5, 5, 6, (-0.027, 0.0, 0.10039), (HALF_PI, 0.0, 0.0), -1.53589, 2.40855, VEL_FAST),
    (6, 6, 7, (0.027, 0.029, 0.0), (-HALF_PI, 0.0, 0.0), -3.99680, 3.99680, VEL_FAST),
]
J1_LIMITS = (-2.94088, 2.94088, VEL_SLOW)
EFFORT_NM = 300.0  # placeholder, as in every public YuMi URDF
TOOL0_Z_M = 0.007  # flange: link_7 * Trans(0, 0, 0.007) * Rz(pi)
TCP_Z_M = 0.1325  # SpeedFolding TCP along tool0 z
FINGER_Z_M = 0.0837
FINGER_Y_M = 0.0065
FINGER_MAX_M = 0.025  # per finger
FINGER_VEL_MPS = 0.025  # SpeedFolding SGSettings max speed 25 mm/s
FINGER_EFFORT_N = 20.0  # default hold force

# §6 capsules in link frames: (p0, p1, radius); a None p1 means a sphere at p0.
CAPSULES = {
    "link_1": ((-0.012, 0.016, -0.038), (0.028, -0.037, 0.093), 0.061),
    "link_2": ((-0.001, -0.004, -0.030), (-0.030, 0.131, 0.000), 0.063),
    "link_3": ((-0.039, -0.033, 0.077), (-0.003, -0.005, 0.020), 0.055),
    "link_4": ((0.002, -0.003, -0.030), (0.039, 0.130, 0.005), 0.056),
    "link_5": ((-0.019, -0.051, 0.094), (0.003, 0.001, 0.011), 0.045),
    "link_6": ((0.016, -0.010, -0.016), None, 0.060),
    "gripper": ((0.000, 0.003, 0.059), (-0.002, 0.003, 0.023), 0.044),
}
LINK_7_DISC = (0.0315, -0.011, 0.0125)  # cylinder radius, z from, z to
FINGER_CAPSULE = ((0.000, 0.006, 0.000), (-0.007, 0.007, 0.044), 0.011)  # finger frame
# Body boxes in base_link (§6); the lower block (z < 0) is below the mounting plane and left out.
BODY_BOXES = [  # (x range, y range, z range)
    ((-0.358, 0.135), (-0.200, 0.200), (0.000, 0.050)),  # base incl. front feet (feet taper above z 0.05)
    ((-0.358, 0.064), (-0.200, 0.200), (0.050, 0.100)),
    ((-0.360, -0.123), (-0.116, 0.116), (0.100, 0.300)),  # torso
    ((-0.361, 0.088), (-0.130, 0.130), (0.300, 0.471)),  # shoulders / head
]
MASS_KG = {"link_1": 2.0, "link_2": 2.0, "link_3": 1.5, "link_4": 1.5, "link_5": 1.0, "link_6": 0.8,
           "link_7": 0.2, "gripper": 0.27, "finger": 0.01}
BODY_MASS_KG = 15.0
FRAME_MASS_KG = 1e-3  # frame-only links (tcp): PyBullet would give a link without <inertial> 1 kg


def _f(x) -> str:
    return " ".join(f"{v:.10g}" for v in x)


def _rpy_z_to(d) -> tuple[float, float, float]:
    """rpy (URDF Rz*Ry*Rx) of a rotation taking +z onto the unit vector d."""
    x, y, z = d
    pitch = math.atan2(math.hypot(x, y), z)
    yaw = math.atan2(y, x)
    # Rz(yaw) * Ry(pitch) takes z to (sin p cos y, sin p sin y, cos p) = d.
    return 0.0, pitch, yaw


def _capsule_xml(p0, p1, r) -> list[str]:
    out = [f'    <collision><origin xyz="{_f(p0)}"/><geometry><sphere radius="{r:g}"/></geometry></collision>']
    if p1 is None:
        return out
    d = [b - a for a, b in zip(p0, p1)]
    length = math.sqrt(sum(v * v for v in d))
    mid = [(a + b) / 2 for a, b in zip(p0, p1)]
    rpy = _rpy_z_to([v / length for v in d])
    out.append(f'    <collision><origin xyz="{_f(mid)}" rpy="{_f(rpy)}"/>'
               f'<geometry><cylinder radius="{r:g}" length="{length:.6g}"/></geometry></collision>')
    out.append(f'    <collision><origin xyz="{_f(p1)}"/><geometry><sphere radius="{r:g}"/></geometry></collision>')
    return out


def _inertial(mass: float, com=(0.0, 0.0, 0.0), radius: float = 0.05) -> str:
    i = max(0.4 * mass * radius * radius, 1e-9)  # solid sphere: a placeholder with the right order of magnitude
    return (f'    <inertial><origin xyz="{_f(com)}"/><mass value="{mass:g}"/>'
            f'<inertia ixx="{i:.4g}" ixy="0" ixz="0" iyy="{i:.4g}" iyz="0" izz="{i:.4g}"/></inertial>')


def _link(name: str, body: list[str]) -> str:
    return "\n".join([f"  <link name={quoteattr(name)}>", *body, "  </link>"])


def _joint(name, jtype, parent, child, xyz, rpy=(0, 0, 0), axis=None, limit=None) -> str:
    lines = [f'  <joint name="{name}" type="{jtype}">', f'    <parent link="{parent}"/>', f'    <child link="{child}"/>',
             f'    <origin xyz="{_f(xyz)}" rpy="{_f(rpy)}"/>']
    if axis is not None:
        lines.append(f'    <axis xyz="{_f(axis)}"/>')
    if limit is not None:
        lo, hi, effort, vel = limit
        lines.append(f'    <limit lower="{lo:.6g}" upper="{hi:.6g}" effort="{effort:g}" velocity="{vel:.8g}"/>')
        lines.append('    <dynamics damping="0.5"/>')
    lines.append("  </joint>")
    return "\n".join(lines)


def _capsule_com(key) -> tuple:
    p0, p1, _ = CAPSULES[key]
    return p0 if p1 is None else tuple((a + b) / 2 for a, b in zip(p0, p1))


def build_urdf() -> str:
    parts = ['<?xml version="1.0"?>',
             "<!-- GENERATED by world/yumi/generate.py from shared/reference/yumi_kinematics.md; do not edit. -->",
             '<robot name="yumi">']
    body = [_inertial(BODY_MASS_KG, (-0.2, 0.0, 0.2), 0.2)]
    for (x0, x1), (y0, y1), (z0, z1) in BODY_BOXES:
        c, s = ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2), (x1 - x0, y1 - y0, z1 - z0)
        body.append(f'    <collision><origin xyz="{_f(c)}"/><geometry><box size="{_f(s)}"/></geometry></collision>')
    parts.append(_link("base_link", body))
    for s in ("l", "r"):
        arm = "left" if s == "l" else "right"
        for n in range(1, 8):
            key = f"link_{n}"
            geo = []
            if key in CAPSULES:
                geo = _capsule_xml(*CAPSULES[key])
                inert = _inertial(MASS_KG[key], _capsule_com(key), CAPSULES[key][2])
            else:  # link_7: the flange disc
                r, z0, z1 = LINK_7_DISC
                geo = [f'    <collision><origin xyz="0 0 {(z0 + z1) / 2:.6g}"/>'
                       f'<geometry><cylinder radius="{r:g}" length="{z1 - z0:.6g}"/></geometry></collision>']
                inert = _inertial(MASS_KG[key], (0, 0, 0), r)
            parts.append(_link(f"yumi_link_{n}_{s}", [inert, *geo]))
        xyz, rpy = MOUNT[s]
        parts.append(_joint(f"yumi_joint_1_{s}", "revolute", "base_link", f"yumi_link_1_{s}", xyz, rpy, (0, 0, 1),
                            (J1_LIMITS[0], J1_LIMITS[1], EFFORT_NM, J1_LIMITS[2])))
        for axis_no, pa, ch, xyz, rpy, lo, hi, vel in CHAIN:
            parts.append(_joint(f"yumi_joint_{axis_no}_{s}", "revolute", f"yumi_link_{pa}_{s}", f"yumi_link_{ch}_{s}",
                                xyz, rpy, (0, 0, 1), (lo, hi, EFFORT_NM, vel)))
        # Smart gripper: tool0 (= gripper base) carries the gripper body; two independent prismatic fingers.
        tool0 = f"{arm}_tool0"
        parts.append(_link(tool0, [_inertial(MASS_KG["gripper"], _capsule_com("gripper"), 0.044),
                                   *_capsule_xml(*CAPSULES["gripper"])]))
        parts.append(_joint(f"{arm}_tool0_joint", "fixed", f"yumi_link_7_{s}", tool0, (0, 0, TOOL0_Z_M), (0, 0, PI)))
        centre = tuple((a + b) / 2 for a, b in zip(*FINGER_CAPSULE[:2]))
        for jname, fname, y, yaw in ((f"gripper_{s}_joint", f"gripper_{s}_finger_r", -FINGER_Y_M, 0.0),
                                     (f"gripper_{s}_joint_m", f"gripper_{s}_finger_l", FINGER_Y_M, PI)):
            parts.append(_link(fname, [_inertial(MASS_KG["finger"], centre, 0.02), *_capsule_xml(*FINGER_CAPSULE)]))
            parts.append(_joint(jname, "prismatic", tool0, fname, (0, y, FINGER_Z_M), (0, 0, yaw), (-1, 0, 0),
                                (0.0, FINGER_MAX_M, FINGER_EFFORT_N, FINGER_VEL_MPS)))
        tcp = f"{arm}_tcp"
        parts.append(_link(tcp, [_inertial(FRAME_MASS_KG, radius=0.01)]))
        parts.append(_joint(f"{arm}_tcp_joint", "fixed", tool0, tcp, (0, 0, TCP_Z_M)))
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def arm_links(s: str) -> list[str]:
    """Collision-carrying links of one arm, body outwards (fingers last)."""
    arm = "left" if s == "l" else "right"
    return [f"yumi_link_{n}_{s}" for n in range(1, 8)] + [f"{arm}_tool0", f"gripper_{s}_finger_r",
                                                          f"gripper_{s}_finger_l"]


def build_pairs() -> list[list[str]]:
    """Non-adjacent pairs: arm vs other arm, arm beyond the shoulder vs body, gripper vs own upper arm."""
    left, right = arm_links("l"), arm_links("r")
    # every link of one arm vs every link of the other, except the two shoulder links (both fixed to the body by
    # joint_1 only; their capsules overlap by 2 cm in every pose)
    pairs = [[a, b] for a in left for b in right if (a, b) != (left[0], right[0])]
    for links in (left, right):
        pairs += [["base_link", b] for b in links[2:]]  # link_3 onwards vs body (link_1/2 sit in the shoulder)
        grip = links[7:]  # tool0 + fingers vs own link_1..link_4 (wrist folded back onto the upper arm)
        pairs += [[a, g] for a in links[:4] for g in grip]
        pairs += [[links[1], links[5]], [links[0], links[5]]]  # link_6 (wrist ball) vs link_1, link_2
    return pairs


def write(out_dir: Path = HERE) -> tuple[Path, Path]:
    urdf, pairs = out_dir / "yumi.urdf", out_dir / "collisions.json"
    urdf.write_text(build_urdf())
    pairs.write_text(json.dumps(build_pairs(), indent=0) + "\n")
    return urdf, pairs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if the committed files differ from the generator")
    args = ap.parse_args(argv)
    if args.check:
        stale = [n for n, text in (("yumi.urdf", build_urdf()), ("collisions.json", json.dumps(build_pairs(), indent=0) + "\n"))
                 if not (HERE / n).exists() or (HERE / n).read_text() != text]
        if stale:
            print(f"stale: {', '.join(stale)}; run python -m world.yumi.generate", file=sys.stderr)
            return 1
        print("up to date")
        return 0
    for p in write():
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
