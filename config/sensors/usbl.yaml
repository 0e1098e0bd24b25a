# Sensor preset "usbl": acoustic positioning (the class of Sonardyne / Evologics USBL systems: a
# ship-side transceiver ranging to a transponder on the vehicle, at some tens of metres' slant
# range) with the DVL-aided INS preset's IMU on board. Datasheet-class figures: USBL accuracy is
# stated as a fraction of slant range (~0.1-0.2 %), update rates are limited by the acoustic travel
# time, and the fix is computed topside and sent down, so it is late.
# Keys and units: uvm_correction/core/vehicle/sensor_model.py (SensorParameters).

nav_rate: 4.0             # [Hz] acoustic fixes (1-5 Hz at short range, set by the travel time)
gyro_rate: 200.0          # [Hz] the on-board IMU, as dvl_ins
position_fix: usbl        # absolute fixes: large white noise, occasional outliers, no drift
position_noise: 0.05      # [m] ~0.1-0.2 % of 25-50 m slant range
position_drift_walk: 0.0  # [m/sqrt(s)] an acoustic fix does not drift
outlier_probability: 0.03 # [-] per fix: multipath / wrong replies
outlier_magnitude: 1.0    # [m] how far off an outlier is
attitude_noise: 0.0002    # [rad] as dvl_ins
rate_noise: 0.0005        # [rad/s] as dvl_ins
acceleration_noise: 0.02  # [m/s^2] as dvl_ins
gyro_bias: 0.00005        # [rad/s] as dvl_ins
gyro_bias_walk: 0.000001  # [rad/s/sqrt(s)]
accel_bias: 0.005         # [m/s^2]
accel_bias_walk: 0.0001   # [m/s^2/sqrt(s)]
latency: 0.01             # [s] the on-board IMU's delay
nav_latency: 0.3          # [s] the fix's: acoustic round trip at tens of metres plus topside
                          # processing and the link down the tether
latency_jitter: 0.005     # [s]
seed: 1
