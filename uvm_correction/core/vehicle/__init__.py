"""The vehicle and its navigation (Fig. 3: NS, the navigation system, and H, the gyros).

The vehicle's motion laws, the sensor model that samples them, stamp checks, frame
conventions, the pairing of pose and attitude streams and the vehicle-state estimator.
Imports only :mod:`uvm_correction.core.rotation`.
"""
