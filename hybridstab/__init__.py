"""hybridstab: basin-of-attraction surveys for hybrid stabilization of equilibria.

After J. Guckenheimer, "A Robust Hybrid Stabilization Strategy for Equilibria",
IEEE Trans. Automatic Control 40(2), 1995.
"""

__version__ = "0.2.0"
