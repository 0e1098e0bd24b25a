# Integration example 1: a robot_localization-style stack and ros2_control's forward_position_controller,
# with the 4-joint Alpha 5 class arm (config/arms/reach_alpha5.urdf), in REP 103 / 105 frames:
# world `odom` (ENU, z up), body `base_link` (forward-left-up); the arm mounted in base_link.
#
#   ros2 run uvm_correction fps  --ros-args --params-file <this>
#   ros2 run uvm_correction cmt  --ros-args --params-file <this> -r odom:=odometry/filtered
#   ros2 run uvm_correction ipk  --ros-args --params-file <this>
#
# Your stack provides odometry/filtered (nav_msgs/Odometry, odom -> base_link, 30 Hz) and the
# controller (forward_position_controller/commands, joints alpha_axis_e .. alpha_axis_b) with
# joint_states. Without a vehicle, `nav_gyro_sim` plays robot_localization (odom at 30 Hz, truth
# for the report) and test/doubles/forward_controller.py the controller (test_integration.py):
#   ros2 run uvm_correction nav_gyro_sim --ros-args --params-file <this> -r odom:=odometry/filtered
# Units SI, angles in radians. Frame ids are given per node.

nav_gyro_sim:
  ros__parameters:
    world_frame: odom
    body_frame: base_link
    body_axes: flu          # REP 103 body axes for every body quantity
    publish_odometry: true  # odom (remapped to odometry/filtered) at nav_rate
    nav_rate: 30.0          # [Hz] robot_localization's default frequency
    gyro_rate: 100.0        # [Hz]
    truth_rate: 100.0       # [Hz] ground truth, recorded for the report
    follow_program_start: true
    motion_lead: 2.0        # [s] = fps start_margin

fps:
  ros__parameters:
    world_frame: odom
    rate: 100.0             # [Hz] program points
    gx: "0.02*sin(7*y)"
    gz: "-0.35"
    y0: 0.43                # [m]
    speed: 0.005            # [m/s]
    ramp_time: 1.0          # [s]
    wait_for: [nav_gyro_sim, cmt, ipk]   # the arm is the controller's: no arm_plant
    start_margin: 2.0       # [s]

cmt:
  ros__parameters:
    vehicle_input: odometry # position, attitude and twist from odom
    world_frame: odom       # odom's header.frame_id
    body_frame: base_link   # odom's child_frame_id; frame of cmt/target
    sensor_timeout: 0.5     # [s]
    max_extrapolation: 0.1  # [s]

ipk:
  ros__parameters:
    world_frame: odom
    body_frame: base_link
    solver: numeric
    urdf: arms/reach_alpha5.urdf
    base_link: alpha_base_link
    tip_link: alpha_tool
    joints: [axis_e, axis_d, axis_c, axis_b]   # the jaws (axis_a) have their own controller
    mount_position: [0.25, 0.0, -0.25]   # [m] in base_link: under the vehicle's front half
    mount_rpy: [0.0, 0.0, 3.141592653589793]   # [rad] the arm's x aft
    target_mode: position
    velocity_limits: [2.0]  # [rad/s] the URDF's 0.5 are below what the drift asks (docs/arms.md)
    outputs: [forward_command]
    forward_command_topic: forward_position_controller/commands
    joint_prefix: alpha_    # the controller's and joint_states' names: alpha_axis_e ...
    controller_joints: [axis_b, axis_c, axis_d, axis_e]   # the controller's `joints` order
    command_lead: 0.012      # [s] target stamp to the joints moving: 3 hops, the 100 Hz controller loop and its lag
