"""fdlibm's ``__kernel_sin`` / ``__kernel_cos`` polynomial coefficients (k_sin.c, k_cos.c).

On |r| <= pi/4: sin r = r + r^3 (S1 + z (S2 + ... + z S6)) and
cos r = 1 - z/2 + z^2 (C1 + z (C2 + ... + z C6)) with z = r^2, polynomial error <= 2^-58. Both
branch-free sin/cos of the package use them: the plants' ``sincos``
(:mod:`hybridstab.plants.double_pendulum`) and the kernel's ``sincos_turn``
(:mod:`hybridstab.kernel.engine`). A leaf module, so that neither side imports the other.

Numba's cache watches only the source file of the function it caches, not this one: a cached
kernel would not notice an edit here. These are fixed numbers that are never edited; a change
would need the kernel cache cleared (or the files that use them touched).
"""

S1, S2, S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
S4, S5, S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
C1, C2, C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
C4, C5, C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
