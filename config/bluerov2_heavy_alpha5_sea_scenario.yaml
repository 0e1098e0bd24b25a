# A BlueROV2-Heavy-class vehicle, free in the sea, with the Alpha-5-class arm (config/arms/reach_alpha5.urdf)
# driven by its firmware servo at 100 Hz: 3 m depth, Hs 0.2 m, Tp 5 s (JONSWAP), 0.1 m/s current, station
# keeping on. The vehicle_motion section is not used (the engine moves the vehicle). Units SI, radians.
# Frames: uvm_correction/core/rotation.py; the world: docs/world.md.

name: bluerov2_heavy_alpha5_sea

simulation:
  duration: 10.0          # [s]
  control_period: 0.001   # [s] CS / plant period (1 kHz)
  torque_period: 0.01     # [s] joint torques (inverse dynamics) reported every 10 ms offline

trajectory:               # eq. (1), world frame
  gx: "0.02*sin(7*y)"     # [m] a small wave across the path
  gz: "-0.35"             # [m] in front of and below the shoulder, where the one-sided shoulder and
                          # elbow reach with room for the vehicle's drift (about 8 cm at the tool)
  y0: 0.43                # [m] start 0.25 m from the shoulder
  speed: 0.005            # [m/s]: 5 cm of path in 10 s; the arm reaches about 0.37 m
  ramp_time: 1.0          # [s]

vehicle_motion:           # section 4: Pc(t) [m], alpha/beta/gamma(t) [rad]
  x: {terms: [{amplitude: 0.05, angular_frequency: 2.0}]}
  y: {terms: [{amplitude: -0.04, angular_frequency: 1.5}]}
  z: {terms: [{amplitude: 0.03, angular_frequency: 2.0}]}
  alpha: {terms: [{amplitude: 0.06, angular_frequency: 2.5}]}
  beta: {terms: [{amplitude: 0.04, angular_frequency: 2.0, phase: 1.5707963267948966}]}
  gamma: {terms: [{amplitude: 0.06, angular_frequency: 2.0, phase: 1.5707963267948966}]}

arm:
  urdf: arms/reach_alpha5.urdf
  base_link: alpha_base_link
  tip_link: alpha_tool
  joints: [axis_e, axis_d, axis_c, axis_b]   # the jaws (axis_a and its mimic finger) are held fixed
  mount_position: [0.0, 0.25, -0.25]   # [m] base under the vehicle's front half
  mount_rpy: [0.0, 0.0, -1.5707963267948966]   # [rad] z up, the arm's x aft (body -Y): facing forward
                          # is then axis_e = pi, the middle of its one-sided range [0.03, 6.0]
  target_mode: position
  # The URDF's 0.5 rad/s are below what following the paper's drift needs at the shoulder
  # (offline_sim prints the rates asked); overridden here to test the mechanics.
  velocity_limits: [2.0]
  acceleration_limits: [20.0]   # [rad/s^2] every joint (the URDF format has none)

actuator:
  voltage_limit: 48.0     # [V] motor supply

control:
  law: feedforward        # feedforward (the project's CS) or proportional (baseline)
  proportional_gain: 10.0 # [V/rad] baseline: critically damped loop

measurement:              # the navigation system and gyros (uvm_correction/core/vehicle/sensor_model.py)
  preset: paper           # config/sensors/paper.yaml: 50 Hz fixes, 100 Hz IMU, no noise, no delay;
                          # the keys below override the preset's values
  estimator: false        # false: the engine's pose at each tick, plus white noise (position_noise per axis,
                          # attitude_noise per angle); `offline_sim --sensors dvl_ins` runs the sensor model
                          # and the estimator on the engine's vehicle (core/runners/online_sensors.py)
  position_noise: 0.0     # [m] standard deviation per axis (paper: accurate to 0.01 m)
  attitude_noise: 0.0     # [rad] standard deviation per angle (estimator: per body axis)
  latency: 0.0            # [s] age of the measurements used by the correction
  seed: 1

world:                    # docs/world.md; keys: uvm_correction/core/runners/world_scenario.py
  engine: mujoco
  vehicle: free           # Fossen's model, thrusters, station keeping, in the sea below
  drive: servo            # the arm's firmware servo
  servo_rate: 100.0       # [Hz] Alpha-class serial link
  servo_bandwidth: 30.0   # [rad/s] (core/drives/servo.py DEFAULT_BANDWIDTH)
  integrator: rk4
  arm_buoyancy: 1.0       # the links taken as neutrally buoyant (no published displaced volumes)
  vehicle_model: {}       # BlueROV2 Heavy (von Benzon et al. 2022), T200 thrusters at 16 V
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
