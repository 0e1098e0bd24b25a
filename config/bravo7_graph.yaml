# The 6-joint Bravo 7 class arm (config/arms/reach_bravo7.urdf) in pose mode for the node graph:
# `ros2 run uvm_correction <node> --ros-args --params-file <this>`. The same path, mount and limits as
# config/bravo7_scenario.yaml (offline simulator); everything else as config/paper_graph.yaml.
# Units SI, angles in radians. Frame ids are given per node (not under /**).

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
    gx: "0.05*sin(7*y)"
    gz: "-0.5"
    y0: 1.1               # [m]
    speed: 0.015          # [m/s]
    orientation_rpy: [0.0, 0.0, 1.5707963267948966]   # [rad] tool level, pointing forward (body +Y)
    ramp_time: 1.0        # [s]
    wait_for: [nav_gyro_sim, cmt, ipk, arm_plant]   # start only when these report ready (status)
    start_margin: 2.0     # [s] from "all ready" to t = 0 (= nav_gyro_sim motion_lead)

cmt:
  ros__parameters:
    world_frame: world
    body_frame: body
    # correction_enabled (default true) is left out on purpose: a node-specific value in a
    # params file outranks `-p correction_enabled:=false` on the command line.
    sensor_timeout: 0.5   # [s] the estimator predicts across a stalled process (0.3 s: ~5 mm) rather than
                          # stop the corrected stream (the arm would hold while the vehicle drifts 0.1 m/s)
    max_extrapolation: 0.1   # [s] bridges scheduling stalls on a loaded machine
    target_mode: pose     # cmt/target carries the tool orientation R^T R_target

ipk:
  ros__parameters:
    world_frame: world
    body_frame: body
    solver: numeric
    urdf: arms/reach_bravo7.urdf   # relative: in the package's config/
    base_link: bravo_base_link
    tip_link: bravo_tool
    mount_position: [0.0, 0.4, -0.3]   # [m] under the vehicle's front
    mount_rpy: [3.141592653589793, 0.0, 1.5707963267948966]   # [rad] rolled by pi: hanging
    target_mode: pose
    velocity_limits: [2.0]   # [rad/s] the URDF's 0.5 are below what the drift asks (docs/arms.md)

arm_plant:
  ros__parameters:
    world_frame: world
    body_frame: body
    period: 0.001         # [s] CS and actuator period
    publish_rate: 100.0   # [Hz]
    command_timeout: 0.25 # [s] hold only after this long without a command
    reference_window: 5   # [samples] reference estimator
    reference_degree: 3   # cubic fit: no lag in q*'' at 100 Hz commands (bench/gap_analysis.py)
    command_delay: 0.0    # [s] 0.02 makes the arm a function of the command stream only (replays reproduce
                          # runs) but, measured, more sensitive to scheduling stalls: README, node graph
    control_law: feedforward
    proportional_gain: 10.0   # [V/rad]
    voltage_limit: 48.0   # [V]
    urdf: arms/reach_bravo7.urdf   # relative: in the package's config/
    base_link: bravo_base_link
    tip_link: bravo_tool
    mount_position: [0.0, 0.4, -0.3]   # [m] under the vehicle's front
    mount_rpy: [3.141592653589793, 0.0, 1.5707963267948966]   # [rad] rolled by pi: hanging
    target_mode: pose
    velocity_limits: [2.0]   # [rad/s] the URDF's 0.5 are below what the drift asks (docs/arms.md)
    markers_rate: 10.0    # [Hz] viz/markers and viz/eps drawn by the plant (0 = off); bench/bench_viz.py --plant
    markers:              # the drawing, as the viz node's parameters of the same names
      trace_duration: 5.0     # [s] the effector's trace
      deviation_scale: 100.0  # [-] the deviation arrow is drawn 100 times its length (0.1 mm -> 1 cm)
      gx: "0.05*sin(7*y)"   # the path, as fps's
      gz: "-0.5"
      y0: 1.1
      path_length: 0.15     # [m] of y: the 10 s program at 0.015 m/s
