# The paper's scenario on the MuJoCo world for the node graph (`bash scripts/demo.sh --params-file <this>`):
# config/paper_graph.yaml with arm_plant's arm in the physics engine (engine: mujoco), its vehicle body
# following nav_gyro_sim's truth (vehicle: prescribed) and the paper's W(s) drive (drive: paper). The same
# values as config/paper_engine_scenario.yaml (offline simulator). Units SI, angles in radians; docs/world.md.
# Frame ids are given per node (not under /**), so that a node never sees a key it does not have.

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
      trace_duration: 5.0     # [s] the effector's trace
      deviation_scale: 100.0  # [-] the deviation arrow is drawn 100 times its length (0.1 mm -> 1 cm)
      gx: "0.3*sin(7*y) + 0.1"   # the path, as fps's
      gz: "1.0"
      y0: 0.0
      path_length: 1.0     # [m] of y: the 10 s program at 0.1 m/s
    engine: mujoco        # the arm loaded from puma3.urdf by MuJoCo's parser, on a vehicle body, in water
    vehicle: prescribed   # the body follows truth/vehicle_pose and truth/imu (nav_gyro_sim's motion law)
    drive: paper          # the CS's voltage as the motor's torque N km/Ra u; armature N^2 J, damping N^2 km kw/Ra
    world:
      arm_buoyancy: 1.0   # neutrally buoyant links, as the paper says

viz:
  ros__parameters:
    world_frame: world
    body_frame: body
    rate: 10.0            # [Hz] viz/markers (Foxglove, RViz); bench/bench_viz.py measures its cost
    trace_duration: 5.0   # [s] the effector's trace
    deviation_scale: 100.0   # [-] the deviation arrow is drawn 100 times its length (0.1 mm -> 1 cm)
    gx: "0.3*sin(7*y) + 0.1"   # the path, as fps's
    gz: "1.0"
    y0: 0.0
    path_length: 1.0      # [m] of y: the 10 s program at 0.1 m/s
    mount_position: [0.1, -0.2, 0.6]   # [m] as arm_plant's
