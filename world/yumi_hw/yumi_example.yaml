# world.yumi_hw example configuration (docs/real_robot.md). Copy it, edit the controller address, keep dry_run
# on for the first connection. Relative paths are resolved against this file's folder.
type: yumi

controller:
  rws_url: http://192.168.125.1        # the controller's WAN port address (RobotStudio: http://127.0.0.1)
  username: Default User
  password: robotics
  http_timeout_s: 2.0
  tasks: {left: T_ROB_L, right: T_ROB_R}
  mechunits: {left: ROB_L, right: ROB_R}
  egm_start_signal: EGM_START_JOINT    # StateMachine Add-In inputs; verify the names on your controller
  egm_stop_signal: EGM_STOP
  start_rapid: true
  stop_rapid_on_close: true

safety:
  speed_ratio: 0.1                     # required; 1.0 = as planned. Start at 0.1 with the e-stop in hand
  dry_run: true                        # connect and read state only; set false for the first careful run

egm:
  bind_host: 0.0.0.0                   # or this PC's address on the robot network
  ports: {left: 6511, right: 6512}     # must match the controller's UDP devices for ROB_L / ROB_R
  period_s: 0.004
  watchdog_timeout_s: 0.1
  start_timeout_s: 3.0
  max_feedback_lag_s: 0.2
  max_tracking_error_rad: 0.2
  settle_tolerance_rad: 0.0005        # below the Robot contract's 1e-3 rad start tolerance
  settle_timeout_s: 1.0
  send_speed_ref: true

grippers:
  hold_force_n: 20.0                   # reference SGSettings [25 mm/s, 20 N, 25 mm]
  max_speed_mm_s: 25.0
  physical_limit_mm: 25.0
  open_position_mm: 25.0
  held_min_position_mm: 0.5            # closed but fingers further apart than this = cloth held; tune on hardware
  settle_timeout_s: 3.0
  settle_s: 0.3
  poll_s: 0.05
  command_symbol: TRobSG/command_input
  target_symbol: TRobSG/target_position_input
  settings_symbol: TRobSG/settings
  run_signal: RUN_SG_ROUTINE
  position_signals: {left: hand_ActualPosition_L, right: hand_ActualPosition_R}
  position_mm_per_unit: 0.1
  initialize_on_connect: true

camera:
  source: recorded                     # recorded | phoxi
  calibration: phoxi_calibration.yaml  # the reference's PhoXi calibration; replace with yours
  recorded_dir: ../../../shared/reference/speedfolding_data/dataset
  loop: false
  phoxi:
    cti_path: ""                       # the GenTL producer from PhoXi Control
    serial: "1703005"
    texture_component: 0
    depth_component: 1
    depth_m_per_unit: 0.001
    fetch_timeout_s: 5.0
