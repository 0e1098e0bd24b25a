"""The correction (Fig. 3: CMT): eq. 2, P* = R^T (P - Pc), and the law that weights it.

Imports :mod:`~uvm_correction.core.rotation` and :mod:`~uvm_correction.core.vehicle`.
"""
