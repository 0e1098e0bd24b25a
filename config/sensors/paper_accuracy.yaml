# Sensor preset "paper_accuracy": the paper's statement that the navigation system is "accurate to
# 0.01 m", read as a fix noise of 0.01 m per axis at a realistic 10 Hz, with the 1 mrad attitude
# noise of a MEMS AHRS, the dvl_ins preset's IMU and a 50 ms delay. Datasheet-class figures (the
# class of a MEMS-IMU INS with a coarse position aid), not one product's.
# Keys and units: uvm_correction/core/vehicle/sensor_model.py (SensorParameters).

nav_rate: 10.0            # [Hz]
gyro_rate: 200.0          # [Hz] as dvl_ins
position_fix: dvl_ins
position_noise: 0.01      # [m] the paper's "accurate to 0.01 m"
position_drift_walk: 0.0  # [m/sqrt(s)]
attitude_noise: 0.001     # [rad] ~0.06 deg: MEMS AHRS roll / pitch noise class
rate_noise: 0.0005        # [rad/s] as dvl_ins (tactical MEMS gyro)
acceleration_noise: 0.02  # [m/s^2] as dvl_ins (tactical MEMS accelerometer)
gyro_bias: 0.00005        # [rad/s]
gyro_bias_walk: 0.000001  # [rad/s/sqrt(s)]
accel_bias: 0.005         # [m/s^2]
accel_bias_walk: 0.0001   # [m/s^2/sqrt(s)]
latency: 0.05             # [s] both streams
latency_jitter: 0.0       # [s]
seed: 1
