# Camera calibration for world.yumi_hw: the camera optical frame (z forward, x right, y down) in the world frame
# (= YuMi base_link), and the full-frame pinhole intrinsics (no distortion). The network view (crop rows 0-655,
# cols 145-1019 of 1032x772, resized to 256x192) is derived from these.
#
# Values: the SpeedFolding reference's PhoXi calibration, data/calibrations/phoxi_to_world_bww.tf
# (from-frame phoxi, to-frame base_link) and phoxi_sensor.py's intrinsics (fx = fy = 1105 px at W = 1032,
# principal point at the image centre). Identical to world.types.PHOXI_T_WORLD_CAMERA / PHOXI_FULL.
# Your camera is mounted differently: calibrate it (hand-eye) and write your own file in this format.
T_world_camera:
  - [0.016783, -0.999855, -0.002891, 0.374278]
  - [-0.987661, -0.017028, 0.155680, -0.089685]
  - [-0.155706, 0.000243, -0.987803, 1.043344]
  - [0.0, 0.0, 0.0, 1.0]
intrinsics:
  fx: 1105.0
  fy: 1105.0
  cx: 516.0
  cy: 386.0
  width: 1032
  height: 772
