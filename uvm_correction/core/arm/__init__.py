"""The arm (Fig. 3: IPK, inverse kinematics): its description, kinematics and dynamics.

The paper's closed form, arms from their URDF (serial chain, kinematic tree), the IK stage,
joint maps and the inverse dynamics on the moving base. Imports the blocks below it
(rotation, vehicle, program, correction).
"""
