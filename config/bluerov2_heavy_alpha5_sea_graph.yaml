# A BlueROV2-Heavy-class vehicle, free in the sea, with the Alpha-5-class arm on its firmware servo at 100 Hz,
# for the node graph (`bash scripts/demo.sh --params-file <this>`): arm_plant runs the MuJoCo world (engine:
# mujoco, vehicle: free, drive: servo) at 3 m depth in a sea of Hs 0.2 m, Tp 5 s (JONSWAP) with a 0.1 m/s
# current, station keeping on, and publishes the vehicle's truth; nav_gyro_sim samples it (truth_source:
# topics) through its sensor model. The same arm, path and world as config/bluerov2_heavy_alpha5_sea_scenario.yaml
# (offline simulator); everything else as config/alpha5_graph.yaml. Units SI, radians; docs/world.md.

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
    truth_source: topics  # the plant's free vehicle (truth/vehicle_pose, truth/imu), not a motion law

fps:
  ros__parameters:
    world_frame: world
    rate: 100.0           # [Hz] program points (each one is corrected, solved and tracked)
    gx: "0.02*sin(7*y)"
    gz: "-0.35"
    y0: 0.43              # [m]
    speed: 0.005          # [m/s]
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
    loop_safe_rate_tracker: true   # the arm moves this light vehicle: the estimator's rate tracker kept within
                                   # 1/latency of the IMU (offline's rule; docs/world.md)

ipk:
  ros__parameters:
    world_frame: world
    body_frame: body
    solver: numeric
    urdf: arms/reach_alpha5.urdf   # relative: in the package's config/
    base_link: alpha_base_link
    tip_link: alpha_tool
    joints: [axis_e, axis_d, axis_c, axis_b]   # the jaws are held fixed
    mount_position: [0.0, 0.25, -0.25]   # [m] under the vehicle's front half
    mount_rpy: [0.0, 0.0, -1.5707963267948966]   # [rad] the arm's x aft: facing forward is axis_e = pi
    target_mode: position
    velocity_limits: [2.0]   # [rad/s] the URDF's 0.5 are below what the drift asks (docs/arms.md)

arm_plant:
  ros__parameters:
    world_frame: world
    body_frame: body
    period: 0.001         # [s] CS and actuator period
    publish_rate: 100.0   # [Hz]
    command_timeout: 0.25 # [s] hold only after this long without a command
    reference_window: 5   # [samples] reference estimator
    reference_degree: 2   # the servo is fed this fit at its ticks (at most 10 ms on): a cubic amplified the stream's
                          # noise into a 25 Hz shoulder-elbow ring (0.47-3.2 mm); quadratic 0.08 mm (docs/world.md)
    command_delay: 0.0    # [s] 0.02 makes the arm a function of the command stream only (replays reproduce
                          # runs) but, measured, more sensitive to scheduling stalls: README, node graph
    control_law: feedforward
    proportional_gain: 10.0   # [V/rad]
    voltage_limit: 48.0   # [V]
    urdf: arms/reach_alpha5.urdf   # relative: in the package's config/
    base_link: alpha_base_link
    tip_link: alpha_tool
    joints: [axis_e, axis_d, axis_c, axis_b]   # the jaws are held fixed
    mount_position: [0.0, 0.25, -0.25]   # [m] under the vehicle's front half
    mount_rpy: [0.0, 0.0, -1.5707963267948966]   # [rad] the arm's x aft: facing forward is axis_e = pi
    target_mode: position
    velocity_limits: [2.0]   # [rad/s] the URDF's 0.5 are below what the drift asks (docs/arms.md)
    initial_positions: [3.1270, 1.3045, -1.7674, -2.0379]   # [rad] the IK of the path's first point, vehicle at rest
    engine: mujoco        # the arm loaded from reach_alpha5.urdf by MuJoCo's parser, under the vehicle, in water
    vehicle: free         # Fossen's BlueROV2 Heavy (von Benzon et al. 2022), T200 thrusters, station keeping
    drive: servo          # the arm's firmware servo: limits from the URDF (speed: velocity_limits above)
    world:
      servo_rate: 100.0   # [Hz] Alpha-class serial link
      servo_bandwidth: 30.0   # [rad/s] the servo loop's triple pole (core/drives/servo.py)
      integrator: rk4
      arm_buoyancy: 1.0   # the links taken as neutrally buoyant (no published displaced volumes)
      sea:
        significant_height: 0.2   # [m]
        peak_period: 5.0          # [s]
        spectrum: jonswap
        seed: 1
        depth: 3.0                # [m] of C below the surface
        current: [0.1, 0.0, 0.0]  # [m/s] world frame
      station_keeping:
        enabled: true
        position_bandwidth: 1.0   # [rad/s] DVL-fed position hold
        attitude_bandwidth: 4.0   # [rad/s] IMU-fed attitude hold
    markers_rate: 10.0    # [Hz] viz/markers and viz/eps drawn by the plant (0 = off); bench/bench_viz.py --plant
    markers:              # the drawing, as the viz node's parameters of the same names
      trace_duration: 5.0     # [s] the effector's trace
      deviation_scale: 100.0  # [-] the deviation arrow is drawn 100 times its length (0.1 mm -> 1 cm)
      gx: "0.02*sin(7*y)"   # the path, as fps's
      gz: "-0.35"
      y0: 0.43
      path_length: 0.05     # [m] of y: the 10 s program at 0.005 m/s
