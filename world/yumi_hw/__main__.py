"""``python -m world.yumi_hw {validate,check} --config FILE``

validate: load and validate the config and calibration; contacts nothing.
check:    the dry run. Connect with ``safety.dry_run`` forced on, print controller state, joints, grippers and one
          camera frame summary, then disconnect. Writes nothing to the controller and moves nothing.
Exit code 0 on success, 2 with one clear message (no traceback) on any error.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys

import numpy as np

from world.yumi_hw.calibration import load_calibration
from world.yumi_hw.config import load_config
from world.yumi_hw.errors import YumiHwError
from world.yumi_hw.joints import phys_to_abb_deg
from world.yumi_hw.world import make_yumi_world


def _validate(cfg) -> None:
    cal = load_calibration(cfg.resolve(cfg.camera.calibration))
    print(f"config ok: {cfg.source_path}")
    print(f"  controller {cfg.controller.rws_url}, tasks {cfg.controller.tasks.left}/{cfg.controller.tasks.right}, "
          f"EGM ports {cfg.egm.ports.left}/{cfg.egm.ports.right}")
    print(f"  speed_ratio {cfg.safety.speed_ratio}, dry_run {cfg.safety.dry_run}, "
          f"watchdog {cfg.egm.watchdog_timeout_s} s")
    print(f"  camera {cfg.camera.source}, calibration {cal.path} (camera at "
          f"{np.round(cal.T_world_camera[:3, 3], 3).tolist()} m)")


def _check(cfg) -> None:
    cfg = dataclasses.replace(cfg, safety=dataclasses.replace(cfg.safety, dry_run=True))
    world = make_yumi_world(config=cfg)
    with world:
        st = world.robot.status
        print(f"controller: state {st.ctrl_state}, mode {st.opmode}, RAPID {st.exec_state}, "
              f"speed {st.speed_ratio_percent:.0f} %")
        for name, t in st.tasks.items():
            print(f"  task {name}: active={t['active']} exec={t['excstate']} motion={t['motiontask']}")
        for e in st.errors:
            print(f"  event-log error: {e}")
        q = world.robot.joint_positions()
        for arm, sl in (("left", slice(0, 7)), ("right", slice(7, 14))):
            robax, ext = phys_to_abb_deg(q[sl])
            print(f"  {arm}: ABB axes 1-6 {np.round(robax, 2).tolist()} deg, axis 7 {ext[0]:.2f} deg; "
                  f"gripper {world.robot.controller.gripper_position_mm(arm):.1f} mm")
        print(f"  EGM listening on UDP {world.robot.egm_ports}")
        obs = world.camera.capture()
        valid = obs.depth_m[obs.depth_m > 0]
        print(f"camera: {obs.gray.shape[1]}x{obs.gray.shape[0]}, valid depth {valid.size / obs.depth_m.size:.0%}, "
              f"median {np.median(valid) if valid.size else 0:.3f} m")
    print("dry run ok: nothing was moved")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m world.yumi_hw", description=__doc__.split("\n\n")[0])
    ap.add_argument("command", choices=("validate", "check"))
    ap.add_argument("--config", required=True, help="hardware config YAML (see world/yumi_hw/yumi_example.yaml)")
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(message)s")
    try:
        cfg = load_config(args.config)
        _validate(cfg) if args.command == "validate" else _check(cfg)
    except YumiHwError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
