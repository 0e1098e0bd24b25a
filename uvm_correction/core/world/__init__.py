"""The physics world the vehicle and the arm move in (a physics engine behind the plant).

Imports the blocks below it (rotation, vehicle, program, correction, arm, drives); only
:mod:`~uvm_correction.core.runners` imports it.
"""
