# Sensor preset "dvl_ins": a DVL-aided inertial navigation system on a hovering work-class ROV
# (the class of the Nortek / Teledyne DVL-aided INS products: a tactical-grade MEMS or FOG IMU
# whose drift the DVL's bottom-track velocity bounds). Every figure is datasheet-class, the
# order of magnitude such products state, not one product's number.
# Keys and units: uvm_correction/core/vehicle/sensor_model.py (SensorParameters).

nav_rate: 10.0            # [Hz] the INS position output the integrator reads (DVL pings at 4-10 Hz)
gyro_rate: 200.0          # [Hz] IMU output (MEMS / FOG IMUs give 100-1000 Hz)
position_fix: dvl_ins     # smooth: small white noise plus a slow drift
position_noise: 0.002     # [m] short-term position noise at hover (mm-class relative accuracy)
position_drift_walk: 0.0001  # [m/sqrt(s)] hover drift: 0.3 mm in 10 s (drift spec ~0.1-0.2 % of
                          # distance travelled; a hovering vehicle travels centimetres)
attitude_noise: 0.0002    # [rad] ~0.01 deg roll / pitch / heading noise (FOG-class attitude output)
rate_noise: 0.0005        # [rad/s] per sample at 200 Hz: ~0.12 deg/sqrt(h) angle random walk
                          # (tactical MEMS gyro)
acceleration_noise: 0.02  # [m/s^2] per sample at 200 Hz: ~140 ug/sqrt(Hz) (tactical MEMS accelerometer)
gyro_bias: 0.00005        # [rad/s] turn-on bias std, ~10 deg/h
gyro_bias_walk: 0.000001  # [rad/s/sqrt(s)] bias instability class
accel_bias: 0.005         # [m/s^2] turn-on bias std, ~0.5 mg
accel_bias_walk: 0.0001   # [m/s^2/sqrt(s)]
latency: 0.05             # [s] both streams: the INS's filter and the serial / Ethernet link
latency_jitter: 0.002     # [s] std of each sample's delivery delay (in order per stream)
seed: 1
