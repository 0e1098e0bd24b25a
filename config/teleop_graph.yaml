# The paper's graph with the pilot's target instead of the program (docs/teleop.md):
# `bash scripts/demo.sh --params-file config/teleop_graph.yaml`, or each node by
# `ros2 run uvm_correction <node> --ros-args --params-file <this>`. The vehicle drifts with the
# paper's motion from the moment the chain is ready (as for the program); teleoperation engages at
# the program's t = 0 at the first point the chain held the gripper on, and a pilot's twists on fps/twist
# (geometry_msgs/TwistStamped, frame id world, body or tool) move the gripper in the world.
# Units SI, angles in radians. Frame ids are given per node (not under /**), as in paper_graph.yaml.

nav_gyro_sim:
  ros__parameters:
    world_frame: world
    body_frame: body
    nav_rate: 50.0        # [Hz] navigation fixes (position of C)
    gyro_rate: 100.0      # [Hz] attitude and rates
    truth_rate: 100.0     # [Hz] ground truth for the plant
    position_noise: 0.0   # [m]
    attitude_noise: 0.0   # [rad]
    latency: 0.0          # [s]
    follow_program_start: true   # t = 0 is fps's program start (fps/program_start)
    motion_lead: 2.0      # [s] the vehicle rests until 2 s before t = 0 (= fps start_margin)

fps:
  ros__parameters:
    world_frame: world
    rate: 100.0           # [Hz] program points (each one is corrected, solved and tracked)
    gx: "0.3*sin(7*y) + 0.1"
    gz: "1.0"
    y0: 0.0               # [m]
    speed: 0.1            # [m/s]
    ramp_time: 1.0        # [s]
    wait_for: [nav_gyro_sim, cmt, ipk, arm_plant]   # start only when these report ready (status)
    start_margin: 2.0     # [s] from "all ready" to t = 0 (= nav_gyro_sim motion_lead)
    source: teleop        # P(t) from fps/twist from t = 0 on; `ros2 param set /fps source program` goes back
    body_frame: body      # frame id of body-frame twists (and of gyro/imu)
    tool_frame: tool      # frame id of tool-frame twists
    teleop_timeout: 0.1   # [s] no twist for this long: the target comes to rest and holds in the world
    max_linear_speed: 0.1           # [m/s]
    max_linear_acceleration: 0.2    # [m/s^2]
    max_angular_speed: 0.5          # [rad/s]
    max_angular_acceleration: 1.0   # [rad/s^2]
    workspace_center: [0.1, -0.2, 0.65]   # [m] body frame: the shoulder (mount_position + 0.05 m up)
    workspace_radius: 0.85                # [m] reach 1.0 m less 0.15 m: more than the drift's 115 mm

cmt:
  ros__parameters:
    world_frame: world
    body_frame: body
    # correction_enabled (default true) is left out on purpose: a node-specific value in a
    # params file outranks `-p correction_enabled:=false` on the command line.
    sensor_timeout: 0.5   # [s] the estimator predicts across a stalled process (0.3 s: ~5 mm) rather than
                          # stop the corrected stream (the arm would hold while the vehicle drifts 0.1 m/s)
    max_extrapolation: 0.1   # [s] bridges scheduling stalls on a loaded machine

ipk:
  ros__parameters:
    world_frame: world
    body_frame: body
    solver: closed_form
    mount_position: [0.1, -0.2, 0.6]   # [m] point O, body frame

arm_plant:
  ros__parameters:
    world_frame: world
    body_frame: body
    period: 0.001         # [s] CS and actuator period
    publish_rate: 100.0   # [Hz]
    command_timeout: 0.25 # [s] hold only after this long without a command
    command_wait: 0.2     # [s] a stalled plant process takes the queued commands before it steps on
                          # (below command_timeout: commands later than that are coasted past, then held)
    reference_window: 5   # [samples] reference estimator
    reference_degree: 3   # cubic fit: no lag in q*'' at 100 Hz commands (bench/gap_analysis.py)
    command_delay: 0.0    # [s] 0.02 makes the arm a function of the command stream only (replays reproduce
                          # runs) but, measured, more sensitive to scheduling stalls: README, node graph
    control_law: feedforward
    proportional_gain: 10.0   # [V/rad]
    voltage_limit: 48.0   # [V]
    mount_position: [0.1, -0.2, 0.6]   # [m]
    markers_rate: 10.0    # [Hz] viz/markers and viz/eps drawn by the plant (0 = off); bench/bench_viz.py --plant
    markers:              # the drawing, as the viz node's parameters of the same names
      trace_duration: 30.0    # [s] the effector's trace: a whole teleoperated run
      deviation_scale: 100.0  # [-] the deviation arrow is drawn 100 times its length (0.1 mm -> 1 cm)
      gx: "0.3*sin(7*y) + 0.1"   # the path, as fps's
      gz: "1.0"
      y0: 0.0
      path_length: 0.0     # [m] no program path drawn: the pilot sets the target

viz:
  ros__parameters:
    world_frame: world
    body_frame: body
    rate: 10.0            # [Hz] viz/markers (Foxglove, RViz); bench/bench_viz.py measures its cost
    trace_duration: 30.0  # [s] the effector's trace: a whole teleoperated run
    deviation_scale: 100.0   # [-] the deviation arrow is drawn 100 times its length (0.1 mm -> 1 cm)
    gx: "0.3*sin(7*y) + 0.1"   # the path, as fps's
    gz: "1.0"
    y0: 0.0
    path_length: 0.0      # [m] no program path drawn: the pilot sets the target
    mount_position: [0.1, -0.2, 0.6]   # [m] as arm_plant's
