# Sensor preset "paper": the perfect, prompt navigation of the paper's simulation (Filaretov &
# Konoplin 2015): exact fixes and IMU samples, no noise, no bias, no delay. Not a real device.
# Keys and units: uvm_correction/core/vehicle/sensor_model.py (SensorParameters). Read by
# load_sensor_preset and by a scenario's `measurement: {preset: paper}`.

nav_rate: 50.0            # [Hz] position fixes
gyro_rate: 100.0          # [Hz] IMU: orientation, body rates, specific force
position_fix: dvl_ins     # the kind only matters with drift or outliers, none here
position_noise: 0.0       # [m]
position_drift_walk: 0.0  # [m/sqrt(s)]
attitude_noise: 0.0       # [rad]
rate_noise: 0.0           # [rad/s]
acceleration_noise: 0.0   # [m/s^2]
gyro_bias: 0.0            # [rad/s]
gyro_bias_walk: 0.0       # [rad/s/sqrt(s)]
accel_bias: 0.0           # [m/s^2]
accel_bias_walk: 0.0      # [m/s^2/sqrt(s)]
latency: 0.0              # [s]
latency_jitter: 0.0       # [s]
seed: 1
