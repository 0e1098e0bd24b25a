# A 6-joint arm of the Reach Bravo 7 class (config/arms/reach_bravo7.urdf), hanging under the vehicle, full pose.
# The paper's vehicle motion, actuators, CS and sensors (as config/paper_scenario.yaml); the arm and a
# path inside its reach are this file's. Units SI, angles in radians. Frames: see
# uvm_correction/core/rotation.py; the arm keys: uvm_correction/core/arm/description.py.

name: bravo7

simulation:
  duration: 10.0          # [s]
  control_period: 0.001   # [s] CS / plant period (1 kHz)
  torque_period: 0.01     # [s] joint torques (inverse dynamics) reported every 10 ms offline

trajectory:               # eq. (1), world frame
  gx: "0.05*sin(7*y)"     # [m]
  gz: "-0.5"              # [m] 0.2 m below the arm's base, 0.7 to 0.85 m ahead of it
  y0: 1.1                 # [m]
  speed: 0.015            # [m/s]: 0.15 m of path in 10 s
  ramp_time: 1.0          # [s]
  orientation_rpy: [0.0, 0.0, 1.5707963267948966]   # [rad] tool (jaw axis, x) level, pointing forward (body +Y)

vehicle_motion:           # section 4: Pc(t) [m], alpha/beta/gamma(t) [rad]
  x: {terms: [{amplitude: 0.05, angular_frequency: 2.0}]}
  y: {terms: [{amplitude: -0.04, angular_frequency: 1.5}]}
  z: {terms: [{amplitude: 0.03, angular_frequency: 2.0}]}
  alpha: {terms: [{amplitude: 0.06, angular_frequency: 2.5}]}
  beta: {terms: [{amplitude: 0.04, angular_frequency: 2.0, phase: 1.5707963267948966}]}
  gamma: {terms: [{amplitude: 0.06, angular_frequency: 2.0, phase: 1.5707963267948966}]}

arm:
  urdf: arms/reach_bravo7.urdf
  base_link: bravo_base_link
  tip_link: bravo_tool
  joints: []              # the six axes g..b; the jaws (bravo_axis_a and its mimic) are held fixed
  mount_position: [0.0, 0.4, -0.3]   # [m] under the vehicle's front
  mount_rpy: [3.141592653589793, 0.0, 1.5707963267948966]   # [rad] rolled by pi: hanging, the arm's x forward
  target_mode: pose       # the tool's orientation is held fixed in the world too
  # The URDF's 0.5 rad/s are below what the paper's drift asks of the wrist in pose mode
  # (offline_sim prints the rates asked); overridden here to test the mechanics.
  velocity_limits: [2.0]
  acceleration_limits: [20.0]

actuator:
  voltage_limit: 48.0     # [V] motor supply

control:
  law: feedforward        # feedforward (the project's CS) or proportional (baseline)
  proportional_gain: 10.0 # [V/rad] baseline: critically damped loop

measurement:              # the navigation system and gyros (uvm_correction/core/vehicle/sensor_model.py)
  preset: paper           # config/sensors/paper.yaml: 50 Hz fixes, 100 Hz IMU, no noise, no delay;
                          # the keys below override the preset's values
  estimator: true         # the correction reads the vehicle-state estimator (core/vehicle/estimator.py) fed by
                          # the sensor model; false: the motion sampled `latency` late at every tick,
                          # plus white noise (position_noise per axis, attitude_noise per angle)
  position_noise: 0.0     # [m] standard deviation per axis (paper: accurate to 0.01 m)
  attitude_noise: 0.0     # [rad] standard deviation per angle (estimator: per body axis)
  latency: 0.0            # [s] age of the measurements used by the correction
  seed: 1
