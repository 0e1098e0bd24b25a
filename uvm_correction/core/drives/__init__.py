"""The drives (Fig. 3: CS, the control system, and the actuators): W(s), the control law, the plant.

Imports the blocks below it (rotation, vehicle, program, correction, arm).
"""
