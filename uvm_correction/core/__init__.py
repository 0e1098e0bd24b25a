"""ROS-free core, one subpackage per block of the paper's Fig. 3.

Lower blocks never import higher ones (``test/test_layout.py`` checks it)::

    rotation            frames, attitude angles, quaternions (the conventions, written once)
    vehicle             NS + H: the vehicle's motion, its navigation and gyros, the estimator
    program             FPS: the program path P(t)
    correction          CMT: eq. 2 and the weighted correction law
    arm                 IPK: the arm's kinematics, inverse kinematics, dynamics
    drives              CS + actuators: the control law, the motor, the simulated plant
    world               the physics world the vehicle and the arm move in
    runners             scenarios, the offline simulator, the envelope, metrics, the scene
"""
