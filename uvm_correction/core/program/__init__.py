"""The program path (Fig. 3: FPS, the program trajectory former): P(t) in the world.

Path expressions and the trajectory along them. Imports only :mod:`uvm_correction.core.rotation`.
"""
