# Integration example 2: a mavros stack (ArduSub) and ros2_control's JointTrajectoryController, with the
# 6-joint Bravo 7 class arm (config/arms/reach_bravo7.urdf) in pose mode, REP 103 / 105 frames: world
# `map` (ENU), body `base_link` (forward-left-up; mavros converts the autopilot's NED / FRD).
#
#   ros2 run uvm_correction fps --ros-args --params-file <this>
#   ros2 run uvm_correction cmt --ros-args --params-file <this> \
#       -r odom:=/mavros/local_position/odom -r gyro/imu:=/mavros/imu/data
#   ros2 run uvm_correction ipk --ros-args --params-file <this>
#
# mavros publishes both on sensor-data QoS (best effort), which cmt subscribes with. cmt takes the
# position from the odometry and the attitude, rates and specific force from the IMU
# (vehicle_input odometry_imu). Without a vehicle, `nav_gyro_sim` plays mavros (same remaps) and
# test/doubles/trajectory_controller.py the controller (test_integration.py).
# Units SI, angles in radians.

nav_gyro_sim:
  ros__parameters:
    world_frame: map
    body_frame: base_link
    body_axes: flu
    publish_odometry: true  # odom, remapped to /mavros/local_position/odom
    nav_rate: 30.0          # [Hz]
    gyro_rate: 100.0        # [Hz] gyro/imu, remapped to /mavros/imu/data
    truth_rate: 100.0       # [Hz]
    follow_program_start: true
    motion_lead: 2.0        # [s]

fps:
  ros__parameters:
    world_frame: map
    rate: 100.0             # [Hz]
    gx: "0.05*sin(7*y)"
    gz: "-0.5"
    y0: 1.1                 # [m]
    speed: 0.015            # [m/s]
    orientation_rpy: [0.0, 0.0, 1.5707963267948966]   # [rad] tool level, pointing forward
    ramp_time: 1.0          # [s]
    wait_for: [nav_gyro_sim, cmt, ipk]
    start_margin: 2.0       # [s]

cmt:
  ros__parameters:
    vehicle_input: odometry_imu
    world_frame: map
    body_frame: base_link
    target_mode: pose
    sensor_timeout: 0.5     # [s]
    max_extrapolation: 0.1  # [s]

ipk:
  ros__parameters:
    world_frame: map
    body_frame: base_link
    solver: numeric
    urdf: arms/reach_bravo7.urdf
    base_link: bravo_base_link
    tip_link: bravo_tool
    mount_position: [0.4, 0.0, -0.3]   # [m] in base_link: under the vehicle's front
    mount_rpy: [3.141592653589793, 0.0, 0.0]   # [rad] rolled by pi: hanging
    target_mode: pose
    velocity_limits: [2.0]  # [rad/s]
    outputs: [joint_trajectory]
    joint_trajectory_topic: joint_trajectory_controller/joint_trajectory
    trajectory_lead: 0.02   # [s] time_from_start of the one point
    command_lead: 0.027     # [s] target stamp to the joints moving, trajectory_lead included (measured)
