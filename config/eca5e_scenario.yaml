# A 5-joint arm of the ECA ARM 5E class (config/arms/eca_arm5e.urdf) on the paper's drifting vehicle.
# The paper's vehicle motion, actuators, CS and sensors (as config/paper_scenario.yaml); the arm and a
# path inside its reach are this file's. Units SI, angles in radians. Frames: see
# uvm_correction/core/rotation.py; the arm keys: uvm_correction/core/arm/description.py.

name: eca5e

simulation:
  duration: 10.0          # [s]
  control_period: 0.001   # [s] CS / plant period (1 kHz)
  torque_period: 0.01     # [s] joint torques (inverse dynamics) reported every 10 ms offline

trajectory:               # eq. (1), world frame
  gx: "0.2 + 0.05*sin(7*y)"   # [m]
  gz: "-0.25"
  y0: 0.9                 # [m]
  speed: 0.03             # [m/s]: 0.3 m of path in 10 s
  ramp_time: 1.0          # [s]

vehicle_motion:           # section 4: Pc(t) [m], alpha/beta/gamma(t) [rad]
  x: {terms: [{amplitude: 0.05, angular_frequency: 2.0}]}
  y: {terms: [{amplitude: -0.04, angular_frequency: 1.5}]}
  z: {terms: [{amplitude: 0.03, angular_frequency: 2.0}]}
  alpha: {terms: [{amplitude: 0.06, angular_frequency: 2.5}]}
  beta: {terms: [{amplitude: 0.04, angular_frequency: 2.0, phase: 1.5707963267948966}]}
  gamma: {terms: [{amplitude: 0.06, angular_frequency: 2.0, phase: 1.5707963267948966}]}

arm:
  urdf: arms/eca_arm5e.urdf
  base_link: eca_base
  tip_link: eca_tool
  joints: []              # every movable joint between base and tip: the dummy cable_twist ([0, 0]) is left out
  mount_position: [0.2, 0.45, -0.3]   # [m] base at the vehicle's front right, below the centre
  mount_rpy: [0.0, 0.0, 0.0]   # [rad] the arm stretches forward along body +Y at zero
  target_mode: position
  # The file's vendor-style velocity limits are 0 (unusable): this value is needed for the arm to load
  # at all, and it is above what following the paper's drift asks (offline_sim prints the rates asked).
  velocity_limits: [1.5]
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
