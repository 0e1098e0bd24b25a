# The paper's scenario (config/paper_scenario.yaml) on the MuJoCo world: prescribed vehicle (the paper's
# motion laws), the paper's W(s) drive as joint torque with its CS, perfect sensors. docs/world.md.
# Loaded by uvm_correction.core.runners.scenario (unknown keys are refused).

name: paper_engine

simulation:
  duration: 10.0          # [s] run length: the path's first 0.54 m of y (1 m along the curve)
  control_period: 0.001   # [s] CS / plant period (1 kHz)
  torque_period: 0.01     # [s] joint torques (inverse dynamics) reported every 10 ms offline

trajectory:               # eq. (1), world frame
  gx: "0.3*sin(7*y) + 0.1"
  gz: "1.0"
  y0: 0.0                 # [m]; start point (0.1, 0, 1)
  speed: 0.1              # [m/s] v(t) along the path after the ramp
  ramp_time: 1.0          # [s] C2 smooth start from rest (the arm starts still)

vehicle_motion:           # section 4: Pc(t) [m], alpha/beta/gamma(t) [rad]
  x: {terms: [{amplitude: 0.05, angular_frequency: 2.0}]}
  y: {terms: [{amplitude: -0.04, angular_frequency: 1.5}]}
  z: {terms: [{amplitude: 0.03, angular_frequency: 2.0}]}
  alpha: {terms: [{amplitude: 0.06, angular_frequency: 2.5}]}
  beta: {terms: [{amplitude: 0.04, angular_frequency: 2.0, phase: 1.5707963267948966}]}
  gamma: {terms: [{amplitude: 0.06, angular_frequency: 2.0, phase: 1.5707963267948966}]}

arm:
  urdf: puma3.urdf        # in config/
  mount_position: [0.1, -0.2, 0.6]   # [m] point O in the body frame (see README: workspace margin)
  acceleration_limits: [20.0, 20.0, 20.0]   # [rad/s^2] (URDF has none)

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

world:                    # docs/world.md; keys: uvm_correction/core/runners/world_scenario.py
  engine: mujoco
  vehicle: prescribed     # the vehicle body follows vehicle_motion above
  drive: paper            # the W(s) motor: torque N km/Ra u, armature N^2 J, damping N^2 km kw/Ra
  arm_buoyancy: 1.0       # neutrally buoyant links, as the paper says
  load_feedforward: drag  # the links' load from the package's model (rigid body + strip-theory drag) added to the CS
  cs_integral: true       # the CS with an integral, its three poles at the CS's 20 rad/s bandwidth
