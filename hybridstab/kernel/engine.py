"""The numerical kernel: fixed-step RK4 with the hybrid automaton inline (paper §§II–IV).

Every function here is plain numba over arrays. All jitted pieces of the kernel live in this one
file on purpose: numba's cache checks only the source file of the function it caches, so helpers
kept in other modules could be edited without the cached kernel noticing. Everything uses
numba's ``error_model="numpy"`` (a division by zero gives inf/NaN, classified as diverged, instead
of raising inside a compiled loop), never ``fastmath`` (the NaN checks must stay). The plant is not
compiled in: it arrives as a first-class function value of type ``RHS_TYPE``, so one compiled
kernel serves every plant and its cache holds one entry.

The hybrid automaton
--------------------
Discrete modes: barrier patches ``0 .. K-1`` and the linear patch ``K``. With strictly
increasing levels l_0 < ... < l_{K-1} of the switching function h(x) = n . d(x), where
d(x) = x - target (angle coordinates wrapped into [-pi, pi) when ``wrap`` is set):

* patch i is active while l_{i-1} < h < l_{i+1} (l_{-1} = -inf, l_K = +inf), control
  ``controls[i]``; h > l_{i+1} moves to patch i+1, h < l_{i-1} to patch i-1 (§III);
* the linear patch is entered when r2 = |d(x)|^2 < enter_r2 and left when r2 > exit_r2
  (hysteresis, §IV: 0.002 / 0.005); there alpha = gains . f(x) with features f = d(x)
  (identity) or f_i = sin(x_i - target_i) on angle coordinates (sine: = -sin q at q = pi);
* a state in the overlap of two patches (at the start, or on leaving the linear patch) gets the
  patch chosen by ``rule``: 0 nearest (the patch whose own level l_i is nearest h; an exact tie,
  e.g. h = 0 midway between -l and +l, goes to the lower patch), 1 lower, 2 upper.

Without barriers (K = 0) and with a linear law, the linear law acts everywhere (enter_r2 = inf).
Without either, u = 0. Modes are updated from the state at the start of each step and the
control is held over the step. The control a mode gives is clipped into the actuator range
[u_min, u_max] (``saturated``; (-inf, inf) without a limit): in effect the linear law saturates,
since barrier controls outside the range are refused when the config is read.

Outcome codes (:class:`hybridstab.outcomes.Outcome`): 0 captured (in the linear patch with
r2 < capture_r2, or held in it for hold_steps steps when that rule is chosen), 1 bounded (horizon
reached), 2 escaped (|x - target|^2 > escape_r2 or a coordinate outside [lower, upper]), 3 diverged
(NaN/Inf).

The problem
-----------
Every kernel takes the problem as one :data:`KernelProblem` record (built by
``hybridstab.problem.Problem.kernel_args``) and reads its fields by name (``p.dt``,
``p.enter_r2``, ...); :data:`PROBLEM_FIELDS` defines them once, with their numba types. The
inlined helpers that run every step of a trajectory (``step_verdict`` and below) take the arrays
they read and ``num``, the record of the problem's numbers (:data:`KernelNumbers`,
``numbers_of(p)``), which they read by name (``num.dt``): numba counts the references to every
array of a tuple each time it passes the tuple into an inlined function, and passing the whole
problem down the automaton's nested helpers made the reference kernel ~20% slower per step; a
record of numbers costs nothing to pass.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import float64, int8, int32, int64, njit, types, uint8, void
from llvmlite import ir
from numba.core.extending import intrinsic
from numba.np.arrayobj import populate_array

from ..jit import lazy_njit
from .chunks import ChunkWorkers
from ..outcomes import Outcome
from ..plants.base import RHS_LANES_SIGNATURE, RHS_TYPE
# fdlibm's sin / cos kernel coefficients, for ``sincos_turn`` and ``sincos_angle`` (fixed numbers: that the cache does
# not watch the file they are written in does not matter)
from ..sincos_coefficients import C1, C2, C3, C4, C5, C6, S1, S2, S3, S4, S5, S6

# the outcome codes as plain integers, the constants the compiled kernel holds (fixed numbers: that
# the cache does not watch the file they are defined in does not matter)
CAPTURED = int(Outcome.CAPTURED)
BOUNDED = int(Outcome.BOUNDED)
ESCAPED = int(Outcome.ESCAPED)
DIVERGED = int(Outcome.DIVERGED)
#: the outcome a point keeps when a stop request ends its batch before its trajectory does
NOT_FINISHED = -1
#: a kernel looks at its stop flag every this many steps of a trajectory (``integrate``) or of a
#: chunk's lanes (``sweep_lanes``): a few milliseconds of work, a branch that costs nothing
STOP_POLL_MASK = 1023
RULE_NEAREST, RULE_LOWER, RULE_UPPER = 0, 1, 2
FEATURES_IDENTITY, FEATURES_SINE = 0, 1
TWO_PI = 2.0 * math.pi

_f1 = float64[::1]
_u1 = uint8[::1]

#: the problem as the kernels read it: (field, numba type), in ``KernelProblem``'s order
PROBLEM_FIELDS = (
    ("params", _f1),            # the plant's parameters
    ("target", _f1),            # the controller's target
    ("angle_mask", _u1),        # 1 on angle coordinates: wrapped in d(x) when ``wrap``, sine features
    ("wrap", int64),            # 1: angle coordinates of d(x) wrapped into [-pi, pi)
    ("normal", _f1),            # n of the switching function h = n . d(x)
    ("levels", _f1),            # l_0 < ... < l_{K-1}
    ("controls", _f1),          # the control of each barrier patch
    ("rule", int64),            # RULE_NEAREST / RULE_LOWER / RULE_UPPER
    ("gains", _f1),             # the linear law's gains
    ("feature_kind", int64),    # FEATURES_IDENTITY / FEATURES_SINE
    ("has_linear", int64),      # 1: there is a linear patch
    ("enter_r2", float64),      # the linear patch is entered when r2 < enter_r2 ...
    ("exit_r2", float64),       # ... and left when r2 > exit_r2
    ("dt", float64),            # the RK4 step
    ("n_steps", int64),         # the horizon, in steps
    ("capture_r2", float64),
    ("escape_r2", float64),
    ("lower", _f1),             # the box every coordinate must stay in
    ("upper", _f1),
    ("sigma", _f1),             # additive noise per coordinate
    ("has_noise", int64),       # 1: some sigma is not 0
    ("seed", int64),            # of every point's random stream
    ("hold_steps", int64),      # capture after this many steps in the linear patch (-1: by capture_r2)
    ("targets", float64[:, ::1]),  # the extra targets, shape (m, n)
    ("target_r2", _f1),         # each extra target's capture radius squared, shape (m,)
    ("u_min", float64),         # the actuator range every applied control is clipped into
    ("u_max", float64),         # (-inf, inf: no limit)
    ("regions", float64[:, :, ::1]),  # the region targets' boxes, shape (r, 3, n): centre, low, high
    ("region_hold", int64[::1]),      # the steps a trajectory must stay in each box, shape (r,)
)
#: the problem's arrays and numbers in one record, read by name inside the kernels
KernelProblem = namedtuple("KernelProblem", [name for name, _ in PROBLEM_FIELDS])
#: its numba type
PROBLEM_TYPE = types.NamedTuple([kind for _, kind in PROBLEM_FIELDS], KernelProblem)
_NUMBER_FIELDS = tuple((name, kind) for name, kind in PROBLEM_FIELDS if not isinstance(kind, types.Array))
#: the problem's numbers (the fields of KernelProblem that are not arrays), read by name: ``num.dt``
KernelNumbers = namedtuple("KernelNumbers", [name for name, _ in _NUMBER_FIELDS])
NUMBERS_TYPE = types.NamedTuple([kind for _, kind in _NUMBER_FIELDS], KernelNumbers)
_NUMBER_POSITIONS = tuple(KernelProblem._fields.index(name) for name in KernelNumbers._fields)


@intrinsic
def numbers_of(typingctx, p):
    """The KernelNumbers of the KernelProblem ``p`` (its number fields, copied by position)."""
    sig = NUMBERS_TYPE(p)

    def codegen(context, builder, signature, args):
        values = [builder.extract_value(args[0], i) for i in _NUMBER_POSITIONS]
        return context.make_tuple(builder, NUMBERS_TYPE, values)

    return sig, codegen


@intrinsic
def stop_requested(typingctx, flag):
    """``flag[0] != 0``, read from memory every time (an atomic load): another thread sets the
    flag while a kernel runs, and a plain load, which the compiler sees no write to inside the
    loop, would be hoisted out of it and read once."""
    sig = types.boolean(flag)

    def codegen(context, builder, signature, args):
        data = context.make_array(signature.args[0])(context, builder, args[0]).data
        value = builder.load_atomic(data, "monotonic", 1)
        return builder.icmp_unsigned("!=", value, value.type(0))

    return sig, codegen


@intrinsic
def uncounted_views(typingctx, arrays):
    """The tuple or named tuple ``arrays`` with each array in it as a view that numba does not
    reference-count (the same data, shape and strides, no meminfo), its other members as they are,
    so that passing the views to a function, or reading them from the record, costs no atomic
    increment and decrement of a count (on an array that several threads share, such as the
    problem's, those atomics contend for one cache line). The caller keeps the arrays themselves
    alive for as long as it uses the views (they are the caller's own arguments)."""
    if not (isinstance(arrays, types.BaseTuple) and any(isinstance(t, types.Array) for t in arrays.types)):
        return None
    sig = arrays(arrays)

    def codegen(context, builder, signature, args):
        members = []
        for i, kind in enumerate(signature.args[0].types):
            value = builder.extract_value(args[0], i)
            if isinstance(kind, types.Array):
                array = context.make_array(kind)(context, builder, value)
                view = context.make_array(kind)(context, builder)
                populate_array(view, data=array.data, shape=array.shape, strides=array.strides,
                               itemsize=array.itemsize, meminfo=None)
                value = view._getvalue()
            else:
                context.nrt.incref(builder, kind, value)
            members.append(value)
        return context.make_tuple(builder, signature.return_type, members)

    return sig, codegen


@njit(cache=True, error_model="numpy")
def splitmix64(state):
    """One step of SplitMix64 (Steele, Lea, Flood 2014): returns (next state, 64 random bits)."""
    state = state + np.uint64(0x9E3779B97F4A7C15)
    z = state
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return state, z ^ (z >> np.uint64(31))


@njit(cache=True, error_model="numpy")
def stream_seed(seed, index):
    """Initial RNG state of the stream of point ``index`` under ``seed``: a hash of both, so
    every initial condition has its own reproducible stream whatever the threads or tiles."""
    s, a = splitmix64(np.uint64(seed))
    s, b = splitmix64(a ^ np.uint64(index))
    return b


@intrinsic
def float_bits(typingctx, x):
    """The IEEE-754 binary64 encoding of x as a uint64 (a bitcast: no conversion, no branch)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.uint64(types.float64), codegen


@intrinsic
def bits_float(typingctx, bits):
    """The float64 whose IEEE-754 binary64 encoding is the uint64 ``bits`` (a bitcast)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.uint64), codegen


# fdlibm e_log.c: ln 2 in two parts (ln2_hi has 32 trailing zero bits, so k ln2_hi is exact) and
# the minimax coefficients of (log(1+f) - 2s + s f) / s with s = f / (2 + f), error < 2^-58.99
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10
_LG1, _LG2, _LG3 = 6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01
_LG4, _LG5, _LG6 = 2.222219843214978396e-01, 1.818357216161805012e-01, 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01
_U64_HI_SHIFT = np.uint64(32)
_U64_LOW_WORD = np.uint64(0xFFFFFFFF)
_U64_MANT_HI = np.uint64(0x000FFFFF)
_U64_SQRT_HALF_HI = np.uint64(0x3FE6A09E)          # high word of sqrt(2)/2
_U64_REBIAS = np.uint64(0x3FF00000 - 0x3FE6A09E)   # moves the exponent step from 1 to sqrt(2)
_U64_EXP_SHIFT = np.uint64(20)


@njit(cache=True, error_model="numpy", inline="always")
def log_branch_free(x):
    """Natural log of a positive normal float64 x (here a uniform u1 in [2^-53, 1]) without
    branches, so a loop over lanes vectorizes; fdlibm's e_log.c method (as FreeBSD / musl write
    it, branch-free), < 1 ulp.

    x = 2^k m with m in [sqrt(2)/2, sqrt(2)), k and m taken from the bits (adding
    0x3ff00000 - 0x3fe6a09e to the high word makes the exponent field step where the mantissa
    passes sqrt(2)); f = m - 1 (exact); s = f / (2 + f), so log(1 + f) = 2s + 2s^3/3 + ... =
    f - f^2/2 + s (f^2/2 + R(s^2)) with R the Lg1..Lg7 polynomial; log x = k ln2 + log(1 + f),
    ln 2 in two parts. Out of its domain (0, negative, subnormal, inf, NaN) the result is
    meaningless."""
    bits = float_bits(x)
    hi = (bits >> _U64_HI_SHIFT) + _U64_REBIAS
    k = np.float64(hi >> _U64_EXP_SHIFT) - 1023.0
    hi = (hi & _U64_MANT_HI) + _U64_SQRT_HALF_HI
    f = bits_float((hi << _U64_HI_SHIFT) | (bits & _U64_LOW_WORD)) - 1.0
    hfsq = 0.5 * f * f
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG2 + w * (_LG4 + w * _LG6))
    t2 = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7)))
    big_r = t2 + t1
    return s * (hfsq + big_r) + k * _LN2_LO - hfsq + f + k * _LN2_HI


_HALF_PI = 0.5 * math.pi


@njit(cache=True, error_model="numpy", inline="always")
def sincos_turn(u):
    """(sin 2 pi u, cos 2 pi u) for u in [0, 1) without branches (a loop over lanes vectorizes).

    2 pi u = k pi/2 + r with k = floor(4u + 1/2) and r = f pi/2, where f = 4u - k is exact (4u is
    exact, |f| <= 1/2) and |r| <= pi/4; sin r and cos r by fdlibm's __kernel_sin / __kernel_cos
    polynomials (the plants' ``sincos``'s), the quadrant k mod 4 applied by selects. The only
    roundings are r's product and the kernels', so the error is absolute, < 2e-16 of the exact
    sin / cos of 2 pi u (tests/test_noise.py), and the quadrant points are exact (sin 2 pi u = 0
    at u = 1/2, where libm's sin of the rounded 2 pi u gives 1.2e-16). The polynomial and quadrant
    lines repeat those of the plants' ``sincos`` on purpose: numba's cache watches only a
    function's own file, so a kernel helper shared from another module could change without the
    cached kernel noticing (the coefficients, fixed numbers, are imported)."""
    kf = math.floor(4.0 * u + 0.5)
    r = (4.0 * u - kf) * _HALF_PI
    z = r * r
    s = r + z * r * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))))
    q = np.int64(kf) & 3
    odd = (q & 1) == 1
    ss = c if odd else s
    cc = s if odd else c
    ss = -ss if (q & 2) != 0 else ss
    cc = -cc if ((q + 1) & 2) != 0 else cc
    return ss, cc


# pi/2 in three parts for the Cody-Waite reduction of ``sincos_angle`` (fdlibm's e_rem_pio2.c)
_PIO2_1, _PIO2_2, _PIO2_2T = 1.57079632673412561417e+00, 6.07710050630396597660e-11, 2.02226624879595063154e-21
_INV_PIO2 = 6.36619772367581382433e-01


@njit(cache=True, error_model="numpy", inline="always")
def sincos_angle(x):
    """(sin x, cos x) without branches (a loop over lanes vectorizes): bitwise the plants' ``sincos``
    (``hybridstab.plants.double_pendulum.sincos``, tests/test_lanes.py compares them), so the linear
    law's sine features are the same numbers wherever they are computed.

    x = k pi/2 + r with |r| <= pi/4 (three-part Cody-Waite reduction, exact products for
    |k| < 2^20, i.e. |x| < 1.6e6), fdlibm's kernel polynomials on r, the quadrant k mod 4 applied
    by selects; within 2 ulp of libm for |x| <= 1e5. The lines repeat the plants' ``sincos`` on
    purpose, as ``sincos_turn``'s do: numba's cache watches only a function's own file."""
    kf = math.floor(x * _INV_PIO2 + 0.5)
    r = ((x - kf * _PIO2_1) - kf * _PIO2_2) - kf * _PIO2_2T
    z = r * r
    s = r + z * r * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))))
    q = np.int64(kf) & 3
    odd = (q & 1) == 1
    ss = c if odd else s
    cc = s if odd else c
    ss = -ss if (q & 2) != 0 else ss
    cc = -cc if ((q + 1) & 2) != 0 else cc
    return ss, cc


_U64_UNIFORM_SHIFT = np.uint64(11)
_U64_ONE = np.uint64(1)
_TWO_M53 = 1.0 / 9007199254740992.0


@njit(cache=True, error_model="numpy", inline="always")
def standard_normal_pair(state):
    """Two independent N(0, 1) variates by Box-Muller; returns (state, z0, z1).

    Two SplitMix64 outputs a, b give the 53-bit uniforms u1 = (a >> 11 + 1) 2^-53 in (0, 1] and
    u2 = (b >> 11) 2^-53 in [0, 1); then z0 = rho cos(2 pi u2), z1 = rho sin(2 pi u2) with
    rho = sqrt(-2 log u1). log and sin / cos are the branch-free ``log_branch_free`` and
    ``sincos_turn``, so a loop drawing for many streams at once vectorizes (``add_noise_lanes``)."""
    state, a = splitmix64(state)
    state, b = splitmix64(state)
    u1 = ((a >> _U64_UNIFORM_SHIFT) + _U64_ONE) * _TWO_M53
    u2 = (b >> _U64_UNIFORM_SHIFT) * _TWO_M53
    rho = math.sqrt(-2.0 * log_branch_free(u1))
    sn, cs = sincos_turn(u2)
    return state, rho * cs, rho * sn


@njit(cache=True, error_model="numpy")
def normal_stream(seed, index, n_pairs):
    """The first 2 n_pairs normals of the stream of point ``index`` (as the kernel draws them)."""
    state = stream_seed(seed, index)
    out = np.empty(2 * n_pairs)
    for i in range(n_pairs):
        state, out[2 * i], out[2 * i + 1] = standard_normal_pair(state)
    return out


#: mixed into the seed of the parameter draws (``parameter_draws``), so a point's plant and its
#: noise come from different streams
PARAMETER_STREAM_KEY = 0x5EED0F9A7A3E7E25
DRAW_NORMAL, DRAW_UNIFORM = 0, 1


@njit(cache=True, error_model="numpy")
def parameter_draws(seed, first_index, nominal, columns, kinds, a, b, out):
    """out[i] = the plant's parameters of point ``first_index + i``: ``nominal`` with column
    ``columns[k]`` drawn for each k from that point's own stream (``stream_seed`` of the seed
    mixed with :data:`PARAMETER_STREAM_KEY`, a pure function of seed and index), in order:
    ``kinds[k]`` DRAW_NORMAL gives a[k] + b[k] z (z from ``standard_normal_pair``, its second
    normal unused), DRAW_UNIFORM a[k] + (b[k] - a[k]) u with u a 53-bit uniform in [0, 1)."""
    for i in range(out.shape[0]):
        state = stream_seed(seed ^ PARAMETER_STREAM_KEY, first_index + i)
        for j in range(nominal.shape[0]):
            out[i, j] = nominal[j]
        for k in range(columns.shape[0]):
            if kinds[k] == DRAW_NORMAL:
                state, z, _ = standard_normal_pair(state)
                out[i, columns[k]] = a[k] + b[k] * z
            else:
                state, bits = splitmix64(state)
                out[i, columns[k]] = a[k] + (b[k] - a[k]) * ((bits >> _U64_UNIFORM_SHIFT) * _TWO_M53)


@njit(cache=True, error_model="numpy", inline="always")
def wrap_angle(a):
    """a mapped into [-pi, pi)."""
    return a - TWO_PI * math.floor((a + math.pi) / TWO_PI)


@njit(cache=True, error_model="numpy", inline="always")
def deviation(x, target, angle_mask, num, out):
    """out = x - target, angle coordinates wrapped into [-pi, pi) when ``num.wrap``."""
    for j in range(x.shape[0]):
        d = x[j] - target[j]
        if num.wrap and angle_mask[j]:
            d = wrap_angle(d)
        out[j] = d


@njit(cache=True, error_model="numpy", inline="always")
def switching_coordinates(x, target, angle_mask, normal, num, d):
    """(h, r2) = (normal . d, |d|^2) with d = deviation(x) written into ``d``."""
    deviation(x, target, angle_mask, num, d)
    h = 0.0
    r2 = 0.0
    for j in range(x.shape[0]):
        h += normal[j] * d[j]
        r2 += d[j] * d[j]
    return h, r2


@njit(cache=True, error_model="numpy")
def switching_series(x, p, h, r2):
    """``h[k], r2[k]`` = :func:`switching_coordinates` of row k of ``x``: the switching value and
    squared distance to the target the automaton sees at each recorded state."""
    num = numbers_of(p)
    d = np.empty(x.shape[1])
    for k in range(x.shape[0]):
        h[k], r2[k] = switching_coordinates(x[k], p.target, p.angle_mask, p.normal, num, d)


@njit(cache=True, error_model="numpy", inline="always")
def select_patch(h, levels, rule):
    """Patch for a state with switching value h, among the (at most two) patches containing it.

    The strip j (number of levels below h) lies in patches j-1 and j; the ends in one only.
    """
    k = levels.shape[0]
    j = 0
    while j < k and levels[j] < h:
        j += 1
    if j == 0:
        return 0
    if j == k:
        return k - 1
    if rule == RULE_LOWER:
        return j - 1
    if rule == RULE_UPPER:
        return j
    if h - levels[j - 1] <= levels[j] - h:
        return j - 1
    return j


@njit(cache=True, error_model="numpy", inline="always")
def next_mode(mode, h, r2, levels, has_linear, enter_r2, exit_r2, rule):
    """The mode after the automaton sees (h, r2) in ``mode``; returns (mode, number of switches)."""
    k = levels.shape[0]
    if k == 0:
        return mode, 0
    if mode == k:
        if r2 > exit_r2:
            return select_patch(h, levels, rule), 1
        return mode, 0
    if has_linear and r2 < enter_r2:
        return k, 1
    # Patch i is left upward while h > l_{i+1}, downward while h < l_{i-1}. With the levels strictly
    # increasing, l_m < h iff m < below and l_m <= h iff m < at_or_below, so the upward walk ends at
    # max(mode, below - 1) and the downward walk at min(that, at_or_below): counted without branches.
    below = 0
    at_or_below = 0
    for i in range(k):
        below += levels[i] < h
        at_or_below += levels[i] <= h
    up = max(mode, below - 1)
    new = min(up, at_or_below)
    return new, (up - mode) + (up - new)


@njit(cache=True, error_model="numpy", inline="always")
def initial_mode(h, r2, levels, has_linear, enter_r2, rule):
    """Mode of an initial state: linear inside enter_r2 (or everywhere without barriers)."""
    k = levels.shape[0]
    if has_linear and (k == 0 or r2 < enter_r2):
        return k
    if k == 0:
        return -1
    return select_patch(h, levels, rule)


@njit(cache=True, error_model="numpy", inline="always")
def control_value(mode, x, d, target, angle_mask, gains, feature_kind, controls):
    """alpha in ``mode``: gains . features in the linear patch, the patch constant otherwise (sine
    features by ``sincos_angle``; ``linear_law_lanes`` computes the same for lanes)."""
    k = controls.shape[0]
    if mode < 0:
        return 0.0
    if mode < k:
        return controls[mode]
    a = 0.0
    for j in range(x.shape[0]):
        if feature_kind == FEATURES_SINE and angle_mask[j]:
            a += gains[j] * sincos_angle(x[j] - target[j])[0]
        else:
            a += gains[j] * d[j]
    return a


@njit(cache=True, error_model="numpy", inline="always")
def saturated(u, u_min, u_max):
    """u clipped into [u_min, u_max] (the actuator range). With the range (-inf, inf) every u,
    NaN included, is returned unchanged, so a survey without a limit keeps its bits."""
    if u > u_max:
        return u_max
    if u < u_min:
        return u_min
    return u


@njit(cache=True, error_model="numpy", inline="always")
def rk4_step(rhs, t, x, u, params, dt, k1, k2, k3, k4, tmp):
    """One classical RK4 step of x' = F(t, x, u), u held constant; x is updated in place."""
    n = x.shape[0]
    rhs(t, x, u, params, k1)
    for j in range(n):
        tmp[j] = x[j] + 0.5 * dt * k1[j]
    rhs(t + 0.5 * dt, tmp, u, params, k2)
    for j in range(n):
        tmp[j] = x[j] + 0.5 * dt * k2[j]
    rhs(t + 0.5 * dt, tmp, u, params, k3)
    for j in range(n):
        tmp[j] = x[j] + dt * k3[j]
    rhs(t + dt, tmp, u, params, k4)
    for j in range(n):
        x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@njit(cache=True, error_model="numpy", inline="always")
def classify_state(x, target, lower, upper, num):
    """DIVERGED if x is not finite, ESCAPED if outside [lower, upper] or num.escape_r2, else -1."""
    r2 = 0.0
    for j in range(x.shape[0]):
        if not math.isfinite(x[j]):
            return DIVERGED
        if x[j] < lower[j] or x[j] > upper[j]:
            return ESCAPED
        r2 += (x[j] - target[j]) ** 2
    if r2 > num.escape_r2:
        return ESCAPED
    return -1


@njit(cache=True, error_model="numpy", inline="always")
def automaton_decide(h, r2, step, mode, linear_since, levels, num):
    """The automaton at the start of step ``step`` for a state inside the bounds with switching
    coordinates (h, r2): updates the mode, applies the capture rule (``hold_steps < 0``: in the
    linear patch with r2 < capture_r2; else in it for hold_steps consecutive steps, the time to
    capture being the start of that stay; open loop, mode -1: r2 < capture_r2) and the horizon. Returns
    (verdict, mode, linear_since, switches added, time to capture); verdict -1 means "take the
    step", otherwise it is the outcome code and the trajectory ends."""
    mode, ns = next_mode(mode, h, r2, levels, num.has_linear, num.enter_r2, num.exit_r2, num.rule)
    if mode == levels.shape[0]:
        if linear_since < 0:
            linear_since = step
        if num.hold_steps < 0:
            if r2 < num.capture_r2:
                return CAPTURED, mode, linear_since, ns, step * num.dt
        elif step - linear_since >= num.hold_steps:
            return CAPTURED, mode, linear_since, ns, linear_since * num.dt
    else:
        linear_since = -1
        if mode < 0 and r2 < num.capture_r2:  # open loop: the classical basin of the target
            return CAPTURED, mode, linear_since, ns, step * num.dt
    if step >= num.n_steps:
        return BOUNDED, mode, linear_since, ns, np.nan
    return -1, mode, linear_since, ns, np.nan


@njit(cache=True, error_model="numpy", inline="always")
def automaton_step(x, d, step, mode, linear_since, target, angle_mask, normal, levels, controls, gains, lower,
                   upper, num):
    """The automaton at the start of step ``step``, state ``x`` (``d`` is scratch for x - target):
    classify the state, then ``automaton_decide``. Returns (verdict, mode, linear_since, switches
    added, time to capture, control to hold over the step, clipped into the actuator range)."""
    status = classify_state(x, target, lower, upper, num)
    if status >= 0:
        return status, mode, linear_since, 0, np.nan, 0.0
    h, r2 = switching_coordinates(x, target, angle_mask, normal, num, d)
    verdict, mode, linear_since, ns, tc = automaton_decide(h, r2, step, mode, linear_since, levels, num)
    if verdict >= 0:
        return verdict, mode, linear_since, ns, tc, 0.0
    u = control_value(mode, x, d, target, angle_mask, gains, num.feature_kind, controls)
    return -1, mode, linear_since, ns, tc, saturated(u, num.u_min, num.u_max)


@njit(cache=True, error_model="numpy", inline="always")
def extra_target_hit_lane(X, i, targets, target_r2, angle_mask, num):
    """k: the extra target capturing lane (column) i of X, row k - 1 of ``targets`` (shape (m, n)),
    or -1 for none. Among the targets within their own radius (|x - target_k|^2 < target_r2[k],
    angles wrapped when ``num.wrap``) the nearest one captures; the first of equals."""
    best = -1
    best_r2 = np.inf
    for k in range(targets.shape[0]):
        r2 = 0.0
        for j in range(X.shape[0]):
            dv = X[j, i] - targets[k, j]
            if num.wrap and angle_mask[j]:
                dv = wrap_angle(dv)
            r2 += dv * dv
        if r2 < target_r2[k] and r2 < best_r2:
            best, best_r2 = k + 1, r2
    return best


@njit(cache=True, error_model="numpy", inline="always")
def step_verdict(x, d, step, mode, linear_since, target, angle_mask, normal, levels, controls, gains, lower, upper,
                 targets, target_r2, num):
    """``automaton_step``, then the extra targets (``classify.targets``): a state inside the bounds
    that the automaton did not capture is captured by the nearest extra target among those within
    their own radius ``target_r2`` (``extra_target_hit_lane``; checked at the horizon too). Returns
    automaton_step's tuple and the index of the capturing target (0 the controller's, k >= 1 row
    k - 1 of ``p.targets``, -1 none)."""
    verdict, mode, linear_since, ns, tc, u0 = automaton_step(x, d, step, mode, linear_since, target, angle_mask,
                                                             normal, levels, controls, gains, lower, upper, num)
    which = 0 if verdict == CAPTURED else -1
    if targets.shape[0] > 0 and (verdict < 0 or verdict == BOUNDED):
        hit = extra_target_hit_lane(x.reshape((x.shape[0], 1)), 0, targets, target_r2, angle_mask, num)
        if hit > 0:
            return CAPTURED, mode, linear_since, ns, step * num.dt, 0.0, hit
    return verdict, mode, linear_since, ns, tc, u0, which


def renamed(function, name: str):
    """A copy of the Python function ``function`` (the same code) named ``name``: numba names a
    function's cache files after its qualified name, so a second jitted form of one function gets
    cache entries of its own."""
    copy = type(function)(function.__code__, function.__globals__, name, function.__defaults__, function.__closure__)
    copy.__qualname__ = name
    copy.__doc__ = function.__doc__
    return copy


#: ``step_verdict`` as a function of its own (with cache entries of its own), called, not inlined
#: into the caller's numba IR, by ``begin_point``, which runs once per point: numba's IR inlining
#: copies the callee's whole variable scope into every block it copies, so inlining step_verdict,
#: with the automaton inlined in it, into begin_point was most of a first run's compile of the lanes
#: sweep (docs/performance.md#cold-start)
step_verdict_call = njit(cache=True, error_model="numpy", no_cpython_wrapper=True)(
    renamed(step_verdict.py_func, "step_verdict_call"))


@njit(cache=True, error_model="numpy", inline="always")
def region_hit_lane(X, i, step, regions, region_hold, region_since, angle_mask):
    """The region target holding lane (column) i of X at step ``step``: (r, start of its stay) for
    the first box r of ``regions`` (shape (r, 3, n): rows centre, low, high) that the state has
    been inside for region_hold[r] steps, else (-1, -1). Coordinate j is inside when low <= v <=
    high with v = x_j - centre_j, wrapped into [-pi, pi) on angle coordinates (``angle_mask``).
    ``region_since[r]`` (the first step of the current stay in box r, -1 outside) is updated for
    every box."""
    best, best_since = -1, -1
    for r in range(regions.shape[0]):
        inside = True
        for j in range(X.shape[0]):
            v = X[j, i] - regions[r, 0, j]
            if angle_mask[j]:
                v = wrap_angle(v)
            if not (regions[r, 1, j] <= v <= regions[r, 2, j]):
                inside = False
        if not inside:
            region_since[r] = -1
            continue
        if region_since[r] < 0:
            region_since[r] = step
        if best < 0 and step - region_since[r] >= region_hold[r]:
            best, best_since = r, region_since[r]
    return best, best_since


@njit(cache=True, error_model="numpy", inline="always")
def noisy_pair(sigma, j):
    """Whether coordinate j or j + 1 (if there is one) has noise: the pair draws normals only then."""
    return sigma[j] != 0.0 or (j + 1 < sigma.shape[0] and sigma[j + 1] != 0.0)


@njit(cache=True, error_model="numpy")
def add_noise(x, sigma, sqdt, rng_state):
    """x_j += sigma_j sqrt(dt) N(0, 1) for every coordinate with noise (normals in pairs from
    ``rng_state``, one pair for coordinates (j, j + 1), j even, if either has sigma != 0); returns
    the advanced stream state."""
    n = x.shape[0]
    for j in range(0, n, 2):
        if not noisy_pair(sigma, j):
            continue
        rng_state, z0, z1 = standard_normal_pair(rng_state)
        x[j] += sigma[j] * sqdt * z0
        if j + 1 < n:
            x[j + 1] += sigma[j + 1] * sqdt * z1
    return rng_state


#: noise_lanes(X, sigma, sqdt, rng, active): the lanes kernel's noise pass, passed to ``sweep_lanes`` as a
#: first-class function value (``add_noise_lanes``, or ``no_noise_lanes`` for a problem without noise), so
#: that a survey without noise does not compile the noise pass
NOISE_LANES_SIGNATURE = void(float64[:, ::1], _f1, float64, types.uint64[::1], _u1)
NOISE_LANES_TYPE = types.FunctionType(NOISE_LANES_SIGNATURE)


@lazy_njit(NOISE_LANES_SIGNATURE, error_model="numpy")
def add_noise_lanes(X, sigma, sqdt, rng, active):
    """``add_noise`` on every lane (column) i of X with active[i] != 0, from stream state rng[i]:
    bitwise what add_noise gives lane by lane. Every lane draws and only the active ones keep the
    draw (selects, not branches), so the loops over lanes vectorize. Coordinates go in pairs
    (j, j + 1), z0 to j and z1 to j + 1; a lone last coordinate takes z0 and drops z1."""
    n, L = X.shape
    for j in range(0, n, 2):
        if not noisy_pair(sigma, j):
            continue
        a = sigma[j] * sqdt
        xa = X[j]
        if j + 1 < n:
            b = sigma[j + 1] * sqdt
            # row j | 1 (= j + 1, j even): LLVM sees it is >= 0, so no negative-index wrap-around
            # select is left on it; with X[j + 1] that select hid from LLVM that its overlap
            # check of the row with itself is void, the check always failed and the scalar loop ran
            xb = X[j | 1]
            for i in range(L):
                state, z0, z1 = standard_normal_pair(rng[i])
                on = active[i] != 0
                rng[i] = state if on else rng[i]
                xa[i] = xa[i] + a * z0 if on else xa[i]
                xb[i] = xb[i] + b * z1 if on else xb[i]
        else:
            for i in range(L):
                state, z0, _ = standard_normal_pair(rng[i])
                on = active[i] != 0
                rng[i] = state if on else rng[i]
                xa[i] = xa[i] + a * z0 if on else xa[i]


@lazy_njit(NOISE_LANES_SIGNATURE, error_model="numpy")
def no_noise_lanes(X, sigma, sqdt, rng, active):
    """The noise pass of a problem without noise (every sigma 0): leaves the lanes as they are."""


@njit(cache=True, error_model="numpy")
def integrate(rhs, x, p, params, rng_state, rec_x, rec_mode, rec_u, stop):
    """Integrate one trajectory of problem ``p`` from x (updated in place to the final state), the
    plant's parameters ``params`` (``p.params``, or the point's own draw: ``sweep``).

    ``stop`` (one byte) is looked at every :data:`STOP_POLL_MASK` + 1 steps: when it is set the
    trajectory ends at once with outcome :data:`NOT_FINISHED` (the caller discards it).

    Noise (``p.has_noise``): after each RK4 step, x_j += sigma_j sqrt(dt) N(0, 1) (Euler-Maruyama
    for additive noise), the normals drawn from the trajectory's own stream ``rng_state``.
    Capture: with ``p.hold_steps < 0``, in the linear patch with r2 < capture_r2; with
    ``p.hold_steps >= 0``, in the linear patch for hold_steps consecutive steps (the rule that
    makes sense under noise), the time to capture being the start of that final stay.

    Extra targets (rows of ``p.targets``): see ``step_verdict``. Region targets (``p.regions``):
    a state inside the bounds that no point target captured is captured by the first region
    target that has held it for its hold time (``region_hit_lane``; checked at the horizon too),
    its time to capture the start of that stay and its index ``p.targets.shape[0] + 1 + r``. (The
    check stands after ``step_verdict``, behind a test of the number of boxes, rather than in an
    inlined helper taking the region arrays: passing them every step slows every trajectory.)

    Returns (outcome, time to capture or NaN, final mode, number of switches, steps taken,
    capturing target: 0 the controller's, k >= 1 extra target k, -1 not captured). The
    final mode is the automaton's mode after it has seen the final state (so at the horizon it may
    differ from the mode held over the last step, and the switch count includes that update).
    When ``rec_x`` has n_steps + 1 rows, the state before each step is recorded in it, and the
    mode and control held over that step in ``rec_mode`` / ``rec_u`` (pass 0-row arrays otherwise).
    """
    n = x.shape[0]
    d = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    u = np.zeros(1)
    record = rec_x.shape[0] > 0
    num = numbers_of(p)
    h, r2 = switching_coordinates(x, p.target, p.angle_mask, p.normal, num, d)
    mode = initial_mode(h, r2, p.levels, p.has_linear, p.enter_r2, p.rule)
    switches = 0
    outcome = BOUNDED
    t_capture = np.nan
    step = 0
    linear_since = 0 if mode == p.levels.shape[0] else -1
    sqdt = math.sqrt(p.dt)
    which = -1
    n_region = p.regions.shape[0]
    region_since = np.full(n_region, -1, dtype=np.int64)
    while True:
        verdict, mode, linear_since, ns, tc, u0, which = step_verdict(
            x, d, step, mode, linear_since, p.target, p.angle_mask, p.normal, p.levels, p.controls, p.gains, p.lower,
            p.upper, p.targets, p.target_r2, num)
        if n_region > 0 and (verdict < 0 or verdict == BOUNDED):
            hit, start = region_hit_lane(x.reshape((n, 1)), 0, step, p.regions, p.region_hold, region_since,
                                         p.angle_mask)
            if hit >= 0:
                verdict, tc, which = CAPTURED, start * p.dt, p.targets.shape[0] + 1 + hit
        switches += ns
        if verdict >= 0:
            outcome = verdict
            t_capture = tc
            break
        u[0] = u0
        if (step & STOP_POLL_MASK) == STOP_POLL_MASK and stop_requested(stop):
            return NOT_FINISHED, np.nan, mode, switches, step, -1
        if record:
            for j in range(n):
                rec_x[step, j] = x[j]
            rec_mode[step] = mode
            rec_u[step] = u[0]
        rk4_step(rhs, step * p.dt, x, u, params, p.dt, k1, k2, k3, k4, tmp)
        if p.has_noise:
            rng_state = add_noise(x, p.sigma, sqdt, rng_state)
        step += 1
    if record:
        for j in range(n):
            rec_x[step, j] = x[j]
        rec_mode[step] = mode
        rec_u[step] = np.nan
    return outcome, t_capture, mode, switches, step, which


#: the types of the per-point outputs (the fields of ``hybridstab.points.POINT_FIELDS``, in order)
OUTPUTS_TYPE = types.Tuple((int8[::1], _f1, float64[:, ::1], int32[::1], int32[::1], int64[::1], int8[::1]))

SWEEP_CHUNK_SIGNATURE = void(RHS_TYPE, float64[:, ::1], PROBLEM_TYPE, float64[:, ::1], int64, int64, int64, _u1,
                             *OUTPUTS_TYPE.types)


@lazy_njit(SWEEP_CHUNK_SIGNATURE, nogil=True, error_model="numpy")
def sweep_chunk(rhs, x0, p, point_params, first_index, n_chunks, c, stop, outcome, t_capture, final_state, final_mode,
                switches, steps, target_index):
    """Integrate the rows c, c + n_chunks, ... of ``x0`` (shape (N, n)), chunk ``c`` of
    ``n_chunks`` (a ``c`` outside [0, n_chunks) does nothing), and write their per-point results,
    releasing the GIL: ``sweep`` runs every chunk in parallel from threads of its own.

    Row i is grid point ``first_index + i``: with noise it draws from the stream of that index.
    Its plant has the parameters ``point_params[i]`` (the point's draw of ``uncertain:``,
    shape (N, P)), or ``p.params`` for every row when ``point_params`` has no rows.
    When another thread sets ``stop[0]``, the trajectories end within a poll and the points not
    finished get outcome :data:`NOT_FINISHED` (or keep what the caller put there).

    ``p`` is the problem (a ``KernelProblem``).

    Outputs (length N, written in place): ``outcome`` int8 code, ``t_capture`` (NaN unless
    captured), ``final_state`` (N, n), ``final_mode``, ``switches`` (mode changes), ``steps``
    (RK4 steps taken), ``target_index`` (the capturing target, -1 none). Each point is independent
    of the others, so results do not depend on the chunks or the number of threads.
    """
    n_points, n = x0.shape
    n_chunks = max(1, n_chunks)
    if not 0 <= c < n_chunks:
        return
    p = uncounted_views(p)                # the problem's arrays, shared by every thread, uncounted
    no_rec_x = np.empty((0, n))
    no_rec_i = np.empty(0, dtype=np.int32)
    no_rec_u = np.empty(0)
    for i in range(c, n_points, n_chunks):
        if stop_requested(stop):
            continue
        x = x0[i].copy()
        params = p.params if point_params.shape[0] == 0 else point_params[i]
        o, tc, m, s, k, w = integrate(rhs, x, p, params, stream_seed(p.seed, first_index + i), no_rec_x, no_rec_i,
                                      no_rec_u, stop)
        if o == NOT_FINISHED:
            continue
        outcome[i] = o
        t_capture[i] = tc
        for j in range(n):
            final_state[i, j] = x[j]
        final_mode[i] = m
        switches[i] = s
        steps[i] = k
        target_index[i] = w


#: ``sweep(rhs, x0, p, point_params, first_index, n_chunks, stop, *outputs)``: every chunk of
#: ``sweep_chunk``, shared among numba's thread count of the calling thread (Python threads, not a
#: ``prange`` of ``parallel=True``, whose passes and lowering were a third of the reference kernel's
#: first compile, docs/performance.md#cold-start)
sweep = ChunkWorkers(sweep_chunk, at=6)


TRAJECTORY_SIGNATURE = void(
    RHS_TYPE, _f1, PROBLEM_TYPE, int64,
    float64[:, ::1], int32[::1], _f1, int64[::1], _f1,
)


@lazy_njit(TRAJECTORY_SIGNATURE, error_model="numpy")
def trajectory(rhs, x0, p, index, rec_x, rec_mode, rec_u, info_i, info_f):
    """One recorded trajectory from ``x0``: states (n_steps + 1, n), modes and controls per step.

    With noise it draws from the stream of grid point ``index`` (as ``sweep`` would).

    ``info_i`` receives (outcome, final mode, switches, steps taken, capturing target), ``info_f``
    (time to capture).
    Rows after the last step taken are left untouched.
    """
    x = x0.copy()
    o, tc, m, s, k, w = integrate(rhs, x, p, p.params, stream_seed(p.seed, index), rec_x, rec_mode, rec_u,
                                  np.zeros(1, dtype=np.uint8))
    info_i[0] = o
    info_i[1] = m
    info_i[2] = s
    info_i[3] = k
    info_i[4] = w
    info_f[0] = tc


# ------------------------------------------------------------------------- lanes of trajectories
#
# The same automaton and the same RK4, integrating L trajectories in lockstep: every step, one
# vectorized pass classifies all lanes and computes their switching coordinates
# (``observe_lanes``), a second one decides the automaton's common case, a lane staying in its
# barrier patch (``decide_lanes``), a third a lane staying in the linear patch
# (``decide_linear_lanes``), the rest of the mode logic runs per lane (``automaton_decide``, shared
# with ``integrate``), the linear law's control is computed for all lanes in the linear patch at once
# (``linear_law_lanes``), noise is drawn for all lanes at once (``add_noise_lanes``), and the
# RK4 stages run over all lanes at once through the plant's ``rhs_lanes``
# (signature RHS_LANES_SIGNATURE), whose loop over lanes the compiler vectorizes when the plant's
# arithmetic is branch-free (the double pendulum's sin/cos is written for that). When a lane's
# trajectory ends, the lane is refilled with the next trajectory of its chunk, so lanes stay busy
# however different the trajectories' lengths (on the paper surveys, lanes that wait for the
# longest trajectory of a fixed block would be ~45% idle). Every rhs_lanes computes exactly what the
# plant's rhs computes, so the results are bitwise those of ``sweep``, whatever the lanes, chunks
# or threads.

#: lanes per chunk: the lane loops pay a fixed cost per pass (LLVM's run-time overlap checks of the
#: ~10 arrays they touch), so wider is faster while the chunk's lanes are busy; measured on the
#: benchmark workload 72 ns/step at 64 lanes, 64 at 128, 63 at 256, but 256 made the hybrid 61 x 61
#: survey 12% slower (a chunk's last, long trajectories pay for every idle lane)
LANES = 128


@njit(cache=True, error_model="numpy", inline="always")
def observe_lanes(X, p, H, R2, raw, status):
    """``classify_state`` and ``switching_coordinates`` of every lane (column) of X at once, in
    the same arithmetic, written branch-free over lanes so the loops vectorize: status[i] is
    DIVERGED / ESCAPED / -1 exactly as classify_state (the first offending coordinate decides),
    (H[i], R2[i]) the switching coordinates (meaningful where status[i] == -1); ``raw`` is scratch
    for classify_state's unwrapped |x - target|^2."""
    n, L = X.shape
    for i in range(L):
        raw[i] = 0.0
        H[i] = 0.0
        R2[i] = 0.0
        status[i] = -1
    for j in range(n):
        tj = p.target[j]
        nj = p.normal[j]
        wj = p.wrap and p.angle_mask[j] != 0
        lo = p.lower[j]
        up = p.upper[j]
        for i in range(L):
            xv = X[j, i]
            st = status[i]
            st = DIVERGED if st < 0 and not math.isfinite(xv) else st
            st = ESCAPED if st < 0 and (xv < lo or xv > up) else st
            status[i] = st
            dv = xv - tj
            raw[i] += dv ** 2
            dv = wrap_angle(dv) if wj else dv
            H[i] += nj * dv
            R2[i] += dv * dv
    for i in range(L):
        status[i] = ESCAPED if status[i] < 0 and raw[i] > p.escape_r2 else status[i]


@njit(cache=True, error_model="numpy", inline="always")
def patch_bounds(mode, levels):
    """(l_{mode-1}, l_{mode+1}) for a barrier patch ``mode`` (-inf below the first patch, +inf
    above the last), (-inf, +inf) for any other mode: ``next_mode`` keeps a state in barrier
    patch i exactly while l_{i-1} <= h <= l_{i+1} (and it does not enter the linear patch)."""
    k = levels.shape[0]
    lo = -np.inf
    hi = np.inf
    if 0 <= mode < k:
        if mode > 0:
            lo = levels[mode - 1]
        if mode < k - 1:
            hi = levels[mode + 1]
    return lo, hi


@njit(cache=True, error_model="numpy", inline="always")
def decide_lanes(H, R2, status, active, step, mode, since, sw, U, lo, hi, p, may_decide, done):
    """The automaton's common step for every lane at once, branch-free so the loop vectorizes.

    Every active lane takes its step (``step[i] += 1``). A lane is *decided* here (``done[i] =
    1``) when its step is certain to be ``automaton_decide``'s plain case: its state is inside
    the bounds (status -1), it is in a barrier patch (mode < K) and does not enter the linear
    patch (not (p.has_linear and r2 < p.enter_r2)), or runs open loop (mode -1, K = 0) away from the
    target (r2 >= capture_r2), the horizon is not reached (step < n_steps), and ``may_decide``
    (no extra or region targets to look at). automaton_decide then sets linear_since = -1 and keeps the
    mode, and so its control, while lo[i] <= h <= hi[i] (``patch_bounds`` of the lane's mode,
    which the caller keeps up to date): nothing else to write. The rare decided lane whose h left
    its patch's bounds is walked to its new patch by ``next_mode`` itself (switches counted,
    control ``p.controls[new]``, bounds renewed). Every other active lane (an exit, the linear
    patch, a capture, the horizon, extra targets) is left with done[i] = 0 to the per-lane code
    (a lane staying in the linear patch is decided next, by ``decide_linear_lanes``); an idle lane
    gets done[i] = 1. Returns how many lanes it left with done[i] = 0."""
    L = H.shape[0]
    k = p.levels.shape[0]
    moved = 0
    left = 0
    for i in range(L):
        on = active[i] != 0
        st = step[i] + active[i]
        step[i] = st
        md = mode[i]
        r2 = R2[i]
        plain = (status[i] < 0) & (st < p.n_steps) & (md < k) & may_decide
        plain = plain & (not (p.has_linear & (r2 < p.enter_r2))) & (not ((md < 0) & (r2 < p.capture_r2)))
        decided = plain & on
        stays = (H[i] >= lo[i]) & (H[i] <= hi[i])
        since[i] = -1 if decided else since[i]
        done[i] = (1 if stays else 2) if decided else (0 if on else 1)
        moved += decided & (not stays)
        left += on & (not decided)
    if moved > 0:
        move_lanes(H, R2, mode, sw, U, lo, hi, p, done)
    return left


@njit(cache=True, error_model="numpy", no_cpython_wrapper=True)
def move_lanes(H, R2, mode, sw, U, lo, hi, p, done):
    """``decide_lanes``'s rare case, out of line so its loop stays small: the lanes with done[i]
    == 2 walk to their new barrier patch by ``next_mode`` (switches counted, control
    ``p.controls[new]``, patch bounds renewed) and are done."""
    for i in range(H.shape[0]):
        if done[i] == 2:
            new, ns = next_mode(mode[i], H[i], R2[i], p.levels, p.has_linear, p.enter_r2, p.exit_r2, p.rule)
            mode[i] = new
            sw[i] += ns
            U[i] = p.controls[new]
            lo[i], hi[i] = patch_bounds(new, p.levels)
            done[i] = 1


#: ``done`` of a lane whose step continues in the linear patch: its control is the linear law,
#: computed for all such lanes at once after the per-lane code (``linear_law_lanes``)
LINEAR_LAW = 3


@njit(cache=True, error_model="numpy", inline="always")
def decide_linear_lanes(R2, status, step, mode, since, p, may_decide, done):
    """``decide_lanes`` for the lanes in the linear patch, branch-free so the loop vectorizes; returns
    how many it decided.

    A lane left undecided (done[i] == 0) is decided here (done[i] = LINEAR_LAW) when its step is
    certain to be ``automaton_decide``'s plain case in the linear patch: its state is inside the
    bounds (status -1), its mode is the linear patch (mode K), it does not leave it (with barriers,
    r2 > exit_r2 leaves), it is not captured (``hold_steps < 0``: r2 < capture_r2; else in the
    patch for hold_steps steps since ``since``, the start of the stay, which is set if it was not),
    the horizon is not reached and ``may_decide`` (no extra targets to look at). The mode and the
    switch count stay; the control is the linear law (``linear_law_lanes``)."""
    k = p.levels.shape[0]
    decided = 0
    for i in range(R2.shape[0]):
        st = step[i]
        r2 = R2[i]
        sn = since[i] if since[i] >= 0 else st
        held = (done[i] == 0) & (status[i] < 0) & (mode[i] == k) & (st < p.n_steps) & may_decide
        held = held & ((k == 0) | (not (r2 > p.exit_r2)))
        captured = (r2 < p.capture_r2) if p.hold_steps < 0 else (st - sn >= p.hold_steps)
        held = held & (not captured)
        since[i] = sn if held else since[i]
        done[i] = LINEAR_LAW if held else done[i]
        decided += held
    return decided


@njit(cache=True, error_model="numpy")
def linear_law_lanes(X, p, law, U, done):
    """U[i] = the linear law's control of lane (column) i of X for every lane with done[i] ==
    LINEAR_LAW, bitwise ``control_value``'s in the linear patch clipped by ``saturated``: the
    gains . features summed in the same order (``law`` is scratch), sine features by
    ``sincos_angle``, branch-free so the loops over lanes vectorize; the other lanes keep U[i]."""
    n, L = X.shape
    for i in range(L):
        law[i] = 0.0
    sine = p.feature_kind == FEATURES_SINE
    for j in range(n):
        g = p.gains[j]
        tj = p.target[j]
        xj = X[j]
        if sine and p.angle_mask[j] != 0:
            for i in range(L):
                law[i] += g * sincos_angle(xj[i] - tj)[0]
        elif p.wrap and p.angle_mask[j] != 0:
            for i in range(L):
                law[i] += g * wrap_angle(xj[i] - tj)
        else:
            for i in range(L):
                law[i] += g * (xj[i] - tj)
    for i in range(L):
        U[i] = saturated(law[i], p.u_min, p.u_max) if done[i] == LINEAR_LAW else U[i]


@njit(cache=True, error_model="numpy", no_cpython_wrapper=True)
def rk4_lanes(rhs_lanes, step, X, U, params, dt, K1, K2, K3, K4, T, tt, active):
    """One RK4 step of every lane of X (shape (n, L)) with the controls U held, lane i at time
    step[i] * dt (``tt`` is scratch for the stage times); lanes with active == 0 keep their state."""
    n, L = X.shape
    h2 = 0.5 * dt
    for i in range(L):
        tt[i] = step[i] * dt
    rhs_lanes(tt, X, U, params, K1)
    for i in range(L):
        tt[i] = step[i] * dt + h2
    for j in range(n):
        for i in range(L):
            T[j, i] = X[j, i] + h2 * K1[j, i]
    rhs_lanes(tt, T, U, params, K2)
    for j in range(n):
        for i in range(L):
            T[j, i] = X[j, i] + h2 * K2[j, i]
    rhs_lanes(tt, T, U, params, K3)
    for i in range(L):
        tt[i] = step[i] * dt + dt
    for j in range(n):
        for i in range(L):
            T[j, i] = X[j, i] + dt * K3[j, i]
    rhs_lanes(tt, T, U, params, K4)
    for j in range(n):
        for i in range(L):
            new = X[j, i] + dt / 6.0 * (K1[j, i] + 2.0 * K2[j, i] + 2.0 * K3[j, i] + K4[j, i])
            X[j, i] = new if active[i] != 0 else X[j, i]


#: ``begin_point(x0, point, x, d, p, region_since)``: (verdict, mode, linear_since, switches, time to
#: capture, control, capturing target)
BEGIN_POINT_SIGNATURE = types.Tuple((int64, int64, int64, int64, float64, float64, int64))(
    float64[:, ::1], int64, _f1, _f1, PROBLEM_TYPE, int64[::1])
#: ``begin_point`` as ``refill_lanes`` takes it: a first-class function value, called through its
#: address, so that its code (with ``step_verdict``'s) is not linked into refill_lanes's and
#: optimized there a second time (docs/performance.md#cold-start)
BEGIN_POINT_TYPE = types.FunctionType(BEGIN_POINT_SIGNATURE)


@lazy_njit(BEGIN_POINT_SIGNATURE, error_model="numpy", no_cpython_wrapper=True)
def begin_point(x0, point, x, d, p, region_since):
    """Start point ``point`` as ``integrate`` does: x = x0[point], its initial mode, then the
    automaton and the region targets at step 0 (``region_since``, the lane's stays in the region
    targets, starts at -1). Returns ``step_verdict``'s (verdict, mode, linear_since, switches, time
    to capture, control, capturing target). Kept out of line: it runs once per point, and out of
    the lanes kernel's hot loop."""
    for j in range(x.shape[0]):
        x[j] = x0[point, j]
    region_since[:] = -1
    num = numbers_of(p)
    h, r2 = switching_coordinates(x, p.target, p.angle_mask, p.normal, num, d)
    mode = initial_mode(h, r2, p.levels, p.has_linear, p.enter_r2, p.rule)
    since = 0 if mode == p.levels.shape[0] else -1
    verdict, mode, since, ns, tc, u0, which = step_verdict_call(
        x, d, 0, mode, since, p.target, p.angle_mask, p.normal, p.levels, p.controls, p.gains, p.lower, p.upper,
        p.targets, p.target_r2, num)
    if p.regions.shape[0] > 0 and (verdict < 0 or verdict == BOUNDED):
        hit, start = region_hit_lane(x.reshape((x.shape[0], 1)), 0, 0, p.regions, p.region_hold, region_since,
                                     p.angle_mask)
        if hit >= 0:
            return CAPTURED, mode, since, ns, start * p.dt, 0.0, p.targets.shape[0] + 1 + hit
    return verdict, mode, since, ns, tc, u0, which


#: the lane state of a chunk of the lanes sweep: (X, x, d, U, active, point, step, mode, since, sw,
#: rng, the patch bounds lo, hi of ``decide_lanes``, and each lane's stays in the region targets,
#: rs (lanes, r))
LANE_STATE_TYPE = types.Tuple((float64[:, ::1], _f1, _f1, _f1, _u1, int64[::1], int64[::1], int64[::1], int64[::1],
                               int64[::1], types.uint64[::1], _f1, _f1, int64[:, ::1]))
#: what a step of the lanes sweep observed of every lane: (H, R2, status, done) of ``observe_lanes``
#: and ``decide_lanes``
LANE_VIEW_TYPE = types.Tuple((_f1, _f1, int64[::1], _u1))

REFILL_LANES_SIGNATURE = types.UniTuple(int64, 2)(BEGIN_POINT_TYPE, float64[:, ::1], int64, int64, int64,
                                                  LANE_STATE_TYPE, PROBLEM_TYPE, int64, OUTPUTS_TYPE)
#: ``refill_lanes`` as the lanes sweep's chunk takes it: a first-class function value, called through
#: its address, so that the chunk compiles without it (docs/performance.md#cold-start)
REFILL_LANES_TYPE = types.FunctionType(REFILL_LANES_SIGNATURE)


@lazy_njit(REFILL_LANES_SIGNATURE, error_model="numpy", no_cpython_wrapper=True)
def refill_lanes(begin, x0, queue, stride, idle, lanes, p, first_index, outputs):
    """Fill every idle lane with the next points ``queue, queue + stride, ...`` of x0 (a point
    that ends before its first step is written out at once and the next one taken). Returns the
    new (queue, number of idle lanes). Out of line, so the hot loop of ``sweep_lanes`` stays
    small: written inline it slowed every step by ~20% even when it never ran. ``begin`` is
    ``begin_point`` (``BEGIN_POINT_TYPE``), ``lanes`` the chunk's lane state (``LANE_STATE_TYPE``),
    ``p`` the problem, ``outputs`` the per-point outputs."""
    (X, x, d, U, active, point, step, mode, since, sw, rng, lo, hi, rs) = lanes
    outcome, t_capture, final_state, final_mode, switches, steps, target_index = outputs
    n_points, n = x0.shape
    for i in range(active.shape[0]):
        while active[i] == 0 and queue < n_points:
            pt = queue
            queue += stride
            verdict, md, sn, ns, tc, u0, which = begin(x0, pt, x, d, p, rs[i])
            for j in range(n):
                X[j, i] = x[j]
            if verdict >= 0:                  # ends before its first step
                outcome[pt] = verdict
                t_capture[pt] = tc
                for j in range(n):
                    final_state[pt, j] = x[j]
                final_mode[pt] = md
                switches[pt] = ns
                steps[pt] = 0
                target_index[pt] = which
                continue
            point[i] = pt
            step[i] = 0
            mode[i] = md
            lo[i], hi[i] = patch_bounds(md, p.levels)
            since[i] = sn
            sw[i] = ns
            rng[i] = stream_seed(p.seed, first_index + pt)
            U[i] = u0
            active[i] = 1
            idle -= 1
    return queue, idle

SETTLE_LANES_SIGNATURE = types.UniTuple(int64, 2)(LANE_STATE_TYPE, LANE_VIEW_TYPE, PROBLEM_TYPE, OUTPUTS_TYPE)
#: ``settle_lanes`` as the lanes sweep's chunk takes it: a first-class function value, so that the
#: chunk compiles without it (docs/performance.md#cold-start)
SETTLE_LANES_TYPE = types.FunctionType(SETTLE_LANES_SIGNATURE)


@lazy_njit(SETTLE_LANES_SIGNATURE, error_model="numpy", no_cpython_wrapper=True)
def settle_lanes(lanes, view, p, outputs):
    """The per-lane code of a step of the lanes sweep, for every active lane that neither
    ``decide_lanes`` nor ``decide_linear_lanes`` decided (done[i] == 0): a state outside the
    bounds ends with its status; otherwise ``automaton_decide`` on the lane's (H[i], R2[i]), then
    the extra targets (``extra_target_hit_lane``) and the region targets (``region_hit_lane``), as
    ``step_verdict`` and ``begin_point`` do. A lane whose trajectory goes on gets its new mode,
    patch bounds, stay and switches, and the patch's control (in the linear patch done[i] =
    LINEAR_LAW instead: ``linear_law_lanes`` computes its control with the other lanes'); a lane
    whose trajectory ends writes its point's outputs and becomes idle. ``lanes`` is the chunk's lane
    state (``LANE_STATE_TYPE``), ``view`` the step's (H, R2, status, done) (``LANE_VIEW_TYPE``).
    Returns (lanes given the linear law, trajectories ended). Out of line: it runs on few steps."""
    X, x, d, U, active, point, step, mode, since, sw, rng, LO, HI, RS = lanes
    H, R2, status, done = view
    outcome, t_capture, final_state, final_mode, switches, steps, target_index = outputs
    num = numbers_of(p)
    n = X.shape[0]
    k = p.levels.shape[0]
    n_extra = p.targets.shape[0]
    n_region = p.regions.shape[0]
    laws = 0
    ended = 0
    for i in range(X.shape[1]):
        if done[i] != 0:
            continue
        md, sn = mode[i], since[i]
        which = -1
        if status[i] >= 0:
            verdict, ns, tc = status[i], 0, np.nan
        else:
            verdict, md, sn, ns, tc = automaton_decide(H[i], R2[i], step[i], md, sn, p.levels, num)
            which = 0 if verdict == CAPTURED else -1
            if n_extra > 0 and (verdict < 0 or verdict == BOUNDED):
                hit = extra_target_hit_lane(X, i, p.targets, p.target_r2, p.angle_mask, num)
                if hit > 0:
                    verdict, tc, which = CAPTURED, step[i] * p.dt, hit
            if n_region > 0 and (verdict < 0 or verdict == BOUNDED):
                hit, start = region_hit_lane(X, i, step[i], p.regions, p.region_hold, RS[i], p.angle_mask)
                if hit >= 0:
                    verdict, tc, which = CAPTURED, start * p.dt, n_extra + 1 + hit
        if verdict < 0:
            mode[i] = md
            LO[i], HI[i] = patch_bounds(md, p.levels)
            since[i] = sn
            sw[i] += ns
            if md == k:                   # the linear law, with the other lanes' below
                done[i] = LINEAR_LAW
                laws += 1
            else:
                U[i] = saturated(control_value(md, x, d, p.target, p.angle_mask, p.gains,
                                               p.feature_kind, p.controls), p.u_min, p.u_max)
            continue
        pt = point[i]
        outcome[pt] = verdict
        t_capture[pt] = tc
        for j in range(n):
            final_state[pt, j] = X[j, i]
        final_mode[pt] = md
        switches[pt] = sw[i] + ns
        steps[pt] = step[i]
        target_index[pt] = which
        active[i] = 0
        ended += 1
    return laws, ended


RHS_LANES_TYPE = types.FunctionType(RHS_LANES_SIGNATURE)

#: the scratch arrays of one thread's chunks of the lanes sweep (``lanes_workspace``): X, K1..K4, T
#: (n, lanes); tt, U, H, R2, RAW, LAW; status; LO, HI; done, active; point, step, mode, since, sw;
#: rng; x, d (n); RS (lanes, r)
LANE_SCRATCH_TYPE = types.Tuple((*(float64[:, ::1],) * 6, *(_f1,) * 6, int64[::1], _f1, _f1, _u1, _u1,
                                 *(int64[::1],) * 5, types.uint64[::1], _f1, _f1, int64[:, ::1]))


def lanes_workspace(rhs_lanes, noise_lanes, x0, p, first_index, lanes, n_chunks) -> tuple:
    """The scratch arrays ``sweep_lanes_chunk`` takes (``LANE_SCRATCH_TYPE``) for the arguments
    of a ``sweep_lanes`` call: allocated here, in Python, once per thread (a ``ChunkWorkers``
    workspace); every chunk sets up the ones it reads before it reads them. ``p`` must be the
    problem record (``KernelProblem``), as the chunk's signature says (a TypeError otherwise)."""
    if not isinstance(p, KernelProblem):
        raise TypeError(f"sweep_lanes takes the problem as a KernelProblem record, got {type(p).__name__}")
    n, n_region = x0.shape[1], p.regions.shape[0]
    floats = tuple(np.empty((n, lanes)) for _ in range(6)) + tuple(np.empty(lanes) for _ in range(6))
    return (*floats, np.empty(lanes, dtype=np.int64), np.empty(lanes), np.empty(lanes),
            np.empty(lanes, dtype=np.uint8), np.empty(lanes, dtype=np.uint8),
            *(np.empty(lanes, dtype=np.int64) for _ in range(5)), np.empty(lanes, dtype=np.uint64),
            np.empty(n), np.empty(n), np.empty((lanes, n_region), dtype=np.int64))


SWEEP_LANES_CHUNK_SIGNATURE = void(REFILL_LANES_TYPE, SETTLE_LANES_TYPE, BEGIN_POINT_TYPE, RHS_LANES_TYPE,
                                   NOISE_LANES_TYPE,
                                   float64[:, ::1], PROBLEM_TYPE, int64, int64, int64, int64, LANE_SCRATCH_TYPE, _u1,
                                   *OUTPUTS_TYPE.types)


@lazy_njit(SWEEP_LANES_CHUNK_SIGNATURE, nogil=True, error_model="numpy")
def sweep_lanes_chunk(refill, settle, begin, rhs_lanes, noise_lanes, x0, p, first_index, lanes, n_chunks, c,
                      scratch, stop, outcome, t_capture, final_state, final_mode, switches, steps, target_index):
    """``sweep``'s contract (same problem, outputs and ``stop`` flag, plus ``lanes``, ``n_chunks``
    and ``c``) for chunk ``c`` of the points dealt into ``n_chunks`` interleaved chunks (chunk c:
    points c, c + n_chunks, ..., a sample of the whole grid, so chunks of one survey take similar
    times), run through ``lanes`` lanes, a lane refilled with the chunk's next point when its
    trajectory ends. It writes only its chunk's points and releases the GIL, so the chunks of one
    survey run in parallel from threads of their own (``sweep_lanes``); a ``c`` outside
    [0, n_chunks) does nothing (n_chunks is cut to the number of points).
    A point entering a lane gets exactly ``integrate``'s start: its initial mode, then the
    automaton at step 0 (``automaton_step`` on its state). Each point draws noise from its own
    stream, as in sweep, so the results do not depend on the chunks, the lanes or the threads.
    ``noise_lanes`` is the noise pass every step takes (``NOISE_LANES_TYPE``): ``add_noise_lanes``
    when the problem has noise, ``no_noise_lanes`` otherwise (``hybridstab.kernel.noise_lanes``).
    ``refill``, ``settle`` and ``begin`` are ``refill_lanes``, ``settle_lanes`` and the
    ``begin_point`` refill_lanes calls (first-class function values, ``REFILL_LANES_TYPE``,
    ``SETTLE_LANES_TYPE``, ``BEGIN_POINT_TYPE``, passed by ``sweep_lanes``), so the chunk compiles
    without them, and they without it, in another process on a first run
    (docs/performance.md#cold-start).
    ``scratch`` is the calling thread's arrays of ``lanes_workspace`` (``LANE_SCRATCH_TYPE``): the
    lanes' state and the steps' work, set up here, allocated in Python so that no numpy
    allocation is compiled into the chunk (docs/performance.md#cold-start).

    (The chunks run from Python threads (``sweep_lanes``, a ``ChunkWorkers``), not in a ``prange``
    of ``parallel=True``: numba's parfor passes and lowering of that loop are half of a first run's
    compile, docs/performance.md#cold-start. The chunk's arrays are uncounted views, since counting
    their references at every out-of-line call each step costs ~10% of the survey's CPU.)"""
    n_points, n = x0.shape
    n_extra = p.targets.shape[0]
    n_region = p.regions.shape[0]
    sqdt = math.sqrt(p.dt)
    n_chunks = max(1, min(n_chunks, n_points))
    if n_points == 0:
        return
    if 0 <= c < n_chunks:
        # the problem with its arrays uncounted: the loop reads them and passes ``p`` to out-of-line
        # functions every step, and a counted reference to an array all the chunks share is an
        # atomic on one cache line for every thread
        p = uncounted_views(p)
        params, sigma = p.params, p.sigma
        # the scratch arrays are this thread's (``lanes_workspace``), alive for the whole call; as
        # views numba does not count references to, the calls to out-of-line functions every step
        # (rk4_lanes and the plant's rhs_lanes inside it, the noise pass, linear_law_lanes,
        # settle_lanes) cost no atomic per array (counted, the survey takes ~10% more CPU)
        (X, K1, K2, K3, K4, T, tt, U, H, R2, RAW, LAW, status, LO, HI, done, active, point, step, mode, since, sw, rng,
         x, d, RS) = uncounted_views(scratch)
        for i in range(lanes):                    # every lane idle, with the state refill_lanes expects
            U[i] = 0.0
            LO[i] = -np.inf
            HI[i] = np.inf
            active[i] = 0
            point[i] = 0
            step[i] = 0
            mode[i] = 0
            since[i] = -1
            sw[i] = 0
            rng[i] = 0
            for r in range(n_region):
                RS[i, r] = -1
        queue = np.int64(c)
        for i in range(lanes):                    # idle lanes hold a finite copy of the first point
            for j in range(n):
                X[j, i] = x0[c, j]
        state = (X, x, d, U, active, point, step, mode, since, sw, rng, LO, HI, RS)
        outputs = uncounted_views((outcome, t_capture, final_state, final_mode, switches, steps, target_index))
        idle = lanes
        polls = 0
        while True:
            polls += 1
            if (polls & STOP_POLL_MASK) == 0 and stop_requested(stop):
                break                             # points in the lanes and the queue stay unfinished
            if idle > 0 and queue < n_points:
                queue, idle = refill(begin, x0, queue, n_chunks, idle, state, p, first_index, outputs)
            if idle == lanes:
                break
            rk4_lanes(rhs_lanes, step, X, U, params, p.dt, K1, K2, K3, K4, T, tt, active)
            noise_lanes(X, sigma, sqdt, rng, active)
            observe_lanes(X, p, H, R2, RAW, status)
            left = decide_lanes(H, R2, status, active, step, mode, since, sw, U, LO, HI, p, n_extra + n_region == 0,
                                done)
            n_law = decide_linear_lanes(R2, status, step, mode, since, p, n_extra + n_region == 0, done) if left else 0
            if left > n_law:                      # none on most steps of a fixed-step survey
                laws, ended = settle(state, (H, R2, status, done), p, outputs)
                n_law += laws
                idle += ended
            if n_law > 0:
                linear_law_lanes(X, p, LAW, U, done)


#: ``sweep_lanes(rhs_lanes, noise_lanes, x0, p, first_index, lanes, n_chunks, stop, *outputs)``: every
#: chunk of ``sweep_lanes_chunk`` (with ``refill_lanes``, ``settle_lanes`` and ``begin_point``),
#: shared among numba's thread count of the calling thread, each thread with its own scratch. On a
#: first run a helper process compiles settle_lanes and begin_point while this one compiles the
#: chunk, then refill_lanes (the two sides take about as long)
sweep_lanes = ChunkWorkers(sweep_lanes_chunk, at=7, functions=(refill_lanes, settle_lanes, begin_point),
                           workspace=lanes_workspace, kept=(refill_lanes,))


# ------------------------------------------------------------------------ observed trajectories
#
# ``integrate_observed`` is ``integrate`` (the same automaton, RK4 and noise, so its states are
# bitwise those of ``integrate`` step for step) that also watches where the trajectory settles and
# writes its orbit summary (the contract is in ``hybridstab/orbits.py``): a fixed point, a periodic
# orbit with its period, or the statistics of the set it moves on. Each trajectory is summarized
# on its own, so the summaries do not depend on threads, tiles or which points are computed.

#: the observation settings as the observing kernel reads them: (field, numba type), in
#: ``ObserveSpec``'s order
OBSERVE_FIELDS = (
    ("transient_steps", int64),   # no detection and no statistics before this step
    ("section_steps", int64),     # 0: autonomous; m > 0: a stroboscopic section every m steps (t = k m dt)
    ("tolerance", float64),       # max-norm distance of a return, a section match or a fixed point
    ("repeats", int64),           # consecutive confirmations needed (>= 1)
    ("max_period", int64),        # section: the largest period p looked for; else: steps before a new reference
    ("probe_steps", int64),       # autonomous: a fixed point compares the state with the one probe_steps earlier
    ("early_stop", int64),        # 1: a trajectory ends once its fixed point or periodic orbit is established
)
#: the observation settings in one record, read by name inside the observing kernel
ObserveSpec = namedtuple("ObserveSpec", [name for name, _ in OBSERVE_FIELDS])
#: its numba type
OBSERVE_TYPE = types.NamedTuple([kind for _, kind in OBSERVE_FIELDS], ObserveSpec)

ORBIT_NONE, ORBIT_FIXED_POINT, ORBIT_PERIODIC, ORBIT_SET = -1, 0, 1, 2
#: a return to the reference point counts only after the trajectory went this many tolerances away
RETURN_DEPARTURE = 10.0
#: the points of a periodic orbit of the section must lie this many tolerances apart: a slow spiral
#: into a period-1 point comes back within the tolerance p sections later, with its p points close
SECTION_POINTS_APART = 30.0
#: return intervals agree when they spread by at most this fraction of their mean (or 2 dt)
PERIOD_RELATIVE_AGREEMENT = 1e-3

# rows of a statistics accumulator (``accumulate``), shape (7, n): the first sample (the shift of
# the sums, so the variance does not cancel), the sums of x - shift and its square (coordinates
# that are not angles), of sin x and cos x (angle coordinates), and the box of the samples
_ACC_SHIFT, _ACC_SUM, _ACC_SQUARES, _ACC_SIN, _ACC_COS, _ACC_LOW, _ACC_HIGH = range(7)
_ACC_ROWS = 7


@njit(cache=True, error_model="numpy", inline="always")
def max_distance(a, b, angle_mask):
    """max_j |a_j - b_j|, the difference of angle coordinates wrapped into [-pi, pi)."""
    dmax = 0.0
    for j in range(a.shape[0]):
        dv = a[j] - b[j]
        if angle_mask[j]:
            dv = wrap_angle(dv)
        dmax = max(dmax, abs(dv))
    return dmax


@njit(cache=True, error_model="numpy", inline="always")
def squared_distance(a, b, angle_mask):
    """sum_j (a_j - b_j)^2, the difference of angle coordinates wrapped into [-pi, pi)."""
    r2 = 0.0
    for j in range(a.shape[0]):
        dv = a[j] - b[j]
        if angle_mask[j]:
            dv = wrap_angle(dv)
        r2 += dv * dv
    return r2


@njit(cache=True, error_model="numpy", inline="always")
def accumulate(acc, count, x, angle_mask):
    """Add the sample x to the statistics ``acc`` of ``count`` samples; returns count + 1.
    Angle coordinates enter as sin / cos and, wrapped into [-pi, pi), the box."""
    for j in range(x.shape[0]):
        if angle_mask[j]:
            v = wrap_angle(x[j])
            acc[_ACC_SIN, j] += math.sin(x[j])
            acc[_ACC_COS, j] += math.cos(x[j])
        else:
            v = x[j]
            if count == 0:
                acc[_ACC_SHIFT, j] = v
            dv = v - acc[_ACC_SHIFT, j]
            acc[_ACC_SUM, j] += dv
            acc[_ACC_SQUARES, j] += dv * dv
        if count == 0:
            acc[_ACC_LOW, j] = v
            acc[_ACC_HIGH, j] = v
        else:
            acc[_ACC_LOW, j] = min(acc[_ACC_LOW, j], v)
            acc[_ACC_HIGH, j] = max(acc[_ACC_HIGH, j], v)
    return count + 1


@njit(cache=True, error_model="numpy", inline="always")
def statistics(acc, count, angle_mask, point, spread, lower, upper):
    """Mean, standard deviation and box of the ``count`` (>= 1) samples of ``acc``: circular
    mean atan2(mean sin, mean cos) in [-pi, pi) and circular standard deviation sqrt(-2 ln R)
    (R the mean resultant length) on angle coordinates."""
    for j in range(point.shape[0]):
        if angle_mask[j]:
            s = acc[_ACC_SIN, j] / count
            c = acc[_ACC_COS, j] / count
            point[j] = wrap_angle(math.atan2(s, c))
            resultant = min(1.0, math.sqrt(s * s + c * c))
            spread[j] = math.sqrt(max(0.0, -2.0 * math.log(resultant)))
        else:
            mean = acc[_ACC_SUM, j] / count
            point[j] = acc[_ACC_SHIFT, j] + mean
            spread[j] = math.sqrt(max(0.0, acc[_ACC_SQUARES, j] / count - mean * mean))
        lower[j] = acc[_ACC_LOW, j]
        upper[j] = acc[_ACC_HIGH, j]


@njit(cache=True, error_model="numpy")
def section_matches(x, ring, n_sections, matches, angle_mask, o):
    """The section point x against the ``n_sections`` earlier ones (the last ring.shape[0] of them
    in ``ring``, point k in row k mod max_period): matches[p] counts the consecutive section points
    within ``o.tolerance`` of the one p sections earlier (reset to 0 by a miss). Pushes x into the
    ring; returns the smallest period p with matches[p] >= o.repeats whose other points are
    distinct: x is farther than SECTION_POINTS_APART tolerances from each of the points 1 .. p - 1
    sections earlier (0 when there is none). Without that, a slow spiral into a period-1 point of
    rotation angle about 2 pi / p matches p sections back before it matches the last one."""
    size = ring.shape[0]
    known = min(size, n_sections)
    for p in range(1, known + 1):
        if max_distance(x, ring[(n_sections - p) % size], angle_mask) < o.tolerance:
            matches[p] += 1
        else:
            matches[p] = 0
    found = 0
    for p in range(1, known + 1):
        if matches[p] >= o.repeats:
            distinct = True
            for q in range(1, p):
                if max_distance(x, ring[(n_sections - q) % size], angle_mask) <= SECTION_POINTS_APART * o.tolerance:
                    distinct = False
                    break
            if distinct:
                found = p
                break
    ring[n_sections % size, :] = x
    return found


@njit(cache=True, error_model="numpy")
def section_orbit(ring, n_sections, period, angle_mask, acc, point, spread, lower, upper):
    """Summary of a period-``period`` orbit of the section (its last ``period`` points in
    ``ring``): the lexicographically smallest of the points, angle coordinates wrapped into
    [-pi, pi), as ``point``; their standard deviation and box (``acc`` is scratch)."""
    size, n = ring.shape
    count = 0
    best = (n_sections - 1) % size
    for i in range(period):
        row = (n_sections - 1 - i) % size
        count = accumulate(acc, count, ring[row], angle_mask)
        if lexicographically_less(ring[row], ring[best], angle_mask):
            best = row
    statistics(acc, count, angle_mask, point, spread, lower, upper)
    for j in range(n):
        point[j] = wrap_angle(ring[best, j]) if angle_mask[j] else ring[best, j]


@njit(cache=True, error_model="numpy", inline="always")
def lexicographically_less(a, b, angle_mask):
    """Whether a < b in lexicographic order, angle coordinates wrapped into [-pi, pi) first."""
    for j in range(a.shape[0]):
        av = wrap_angle(a[j]) if angle_mask[j] else a[j]
        bv = wrap_angle(b[j]) if angle_mask[j] else b[j]
        if av != bv:
            return av < bv
    return False


#: Newton iterations that refine the closest approach on the Hermite cubic (from a secant start
#: the error squares each time: a few reach the rounding of the time)
CLOSEST_APPROACH_ITERATIONS = 4


@njit(cache=True, error_model="numpy", inline="always")
def hermite_terms(e, delta, slope_a, slope_b, s):
    """The cubic Hermite interpolant of one coordinate over a step, relative to the reference, and
    its first two derivatives in s (per step, s in [0, 1]): P(0) = e, P(1) = e + delta, P'(0) =
    slope_a, P'(1) = slope_b (the slopes are dt times the state's derivative)."""
    s2 = s * s
    s3 = s2 * s
    value = e + delta * (3.0 * s2 - 2.0 * s3) + slope_a * (s - 2.0 * s2 + s3) + slope_b * (s3 - s2)
    first = delta * (6.0 * s - 6.0 * s2) + slope_a * (1.0 - 4.0 * s + 3.0 * s2) + slope_b * (3.0 * s2 - 2.0 * s)
    second = delta * (6.0 - 12.0 * s) + slope_a * (6.0 * s - 4.0) + slope_b * (6.0 * s - 2.0)
    return value, first, second


@njit(cache=True, error_model="numpy", inline="always")
def hermite_offsets(xa, xb, ref, j, angle_mask):
    """For coordinate j of a step from xa to xb: (xa - ref, xb - xa), angle differences wrapped."""
    e = xa[j] - ref[j]
    delta = xb[j] - xa[j]
    if angle_mask[j]:
        e = wrap_angle(e)
        delta = wrap_angle(delta)
    return e, delta


@njit(cache=True, error_model="numpy", inline="always")
def distance_slope(xa, fa, xb, fb, dt, ref, angle_mask, s):
    """g(s) = P(s) . P'(s) (half the derivative of the squared distance from ``ref`` of the Hermite
    cubic P through the states xa, xb with derivatives fa, fb over a step dt) and g'(s)."""
    g = 0.0
    dg = 0.0
    for j in range(xa.shape[0]):
        e, delta = hermite_offsets(xa, xb, ref, j, angle_mask)
        value, first, second = hermite_terms(e, delta, dt * fa[j], dt * fb[j], s)
        g += value * first
        dg += first * first + value * second
    return g, dg


@njit(cache=True, error_model="numpy", inline="always")
def closest_approach(xa, fa, xb, fb, dt, ref, angle_mask):
    """The closest approach to ``ref`` over the step from xa (derivative fa) to xb (derivative fb),
    on the cubic Hermite interpolant P of the step (its error is O(dt^4), RK4's own order): the
    zero of g(s) = P(s) . P'(s) in [0, 1] by Newton's method from the secant of g's end values,
    each iterate kept in [0, 1] (a fixed CLOSEST_APPROACH_ITERATIONS steps: deterministic).
    Returns (s, the max-norm distance of P(s) from ``ref``, the speed |P'(s)| / dt)."""
    g0, _ = distance_slope(xa, fa, xb, fb, dt, ref, angle_mask, 0.0)
    g1, _ = distance_slope(xa, fa, xb, fb, dt, ref, angle_mask, 1.0)
    s = 0.5
    if g0 < 0.0 < g1:
        s = g0 / (g0 - g1)
    for _ in range(CLOSEST_APPROACH_ITERATIONS):
        g, dg = distance_slope(xa, fa, xb, fb, dt, ref, angle_mask, s)
        if dg > 0.0:
            s = min(1.0, max(0.0, s - g / dg))
    dmax = 0.0
    speed2 = 0.0
    for j in range(xa.shape[0]):
        e, delta = hermite_offsets(xa, xb, ref, j, angle_mask)
        value, first, _ = hermite_terms(e, delta, dt * fa[j], dt * fb[j], s)
        if angle_mask[j]:
            value = wrap_angle(value)
        dmax = max(dmax, abs(value))
        speed2 += first * first
    return s, dmax, math.sqrt(speed2) / dt


@njit(cache=True, error_model="numpy", inline="always")
def distance_rate(x, f, ref, angle_mask):
    """(x - ref) . f, angle differences wrapped: the sign of the rate at which the distance from
    ``ref`` changes at x moving with velocity f."""
    rate = 0.0
    for j in range(x.shape[0]):
        e = x[j] - ref[j]
        if angle_mask[j]:
            e = wrap_angle(e)
        rate += e * f[j]
    return rate


@njit(cache=True, error_model="numpy", inline="always")
def return_approach(rhs, t, older, f_older, old, f_old, x, f_x, u, params, dt, ref, angle_mask):
    """The closest approach to ``ref`` near the sample ``old``, a local minimum of the sampled
    distance between ``older`` and ``x`` (the states one step before and after, at time t):
    ``closest_approach`` over the step before ``old`` when the distance grows at ``old``, else over
    the step after, whose end derivative F(t, x, u) (on the control held over that step) is
    computed into ``f_x``. ``f_older`` and ``f_old`` are F at the step's start (RK4's first
    stage). Returns (the offset from ``old`` in steps, in [-1, 1], the distance, the speed)."""
    if distance_rate(old, f_old, ref, angle_mask) >= 0.0:
        s, dist, speed = closest_approach(older, f_older, old, f_old, dt, ref, angle_mask)
        return s - 1.0, dist, speed
    rhs(t, x, u, params, f_x)
    s, dist, speed = closest_approach(old, f_old, x, f_x, dt, ref, angle_mask)
    return s, dist, speed


@njit(cache=True, error_model="numpy", inline="always")
def euclidean_norm(v):
    """sqrt(sum_j v_j^2)."""
    total = 0.0
    for j in range(v.shape[0]):
        total += v[j] * v[j]
    return math.sqrt(total)


@njit(cache=True, error_model="numpy", inline="always")
def spiralling_in(speeds, count):
    """Whether the speeds at the last three returns (a ring, speed k in row k mod 3, ``count`` of
    them so far; the reference point's speed is the first) shrink geometrically to zero, as a
    spiral's into a stable focus does, rather than to a limit, as a stable cycle's do.

    Near a stable focus the flow is linear, F(x) = J (x - x*), so the orbit and its speed at a
    point scale together with its distance from the focus; returns to one reference point come
    at one phase of the rotation, each a turn later, a factor rho = exp(-decay rate x period)
    closer to the focus: the speeds are v_k = v_0 rho^k, whose limit is 0. A trajectory
    approaching a stable limit cycle deviates from it by c mu^k (mu its Floquet multiplier), so
    its return speeds are v_k = v_c + c' mu^k, whose limit is the cycle's speed v_c > 0. Aitken's
    extrapolation of three terms, v_inf = v_2 - d_2 q / (1 - q) (d_k = v_(k-1) - v_k, q = d_2 /
    d_1), is exact for both; the speeds spiral in when they decrease with 0 < q < 1 and v_inf lies
    below v_2 / 2, nearer the focus's limit than the cycle's. Speeds that do not decrease
    geometrically (a cycle settled to rounding, approached from inside, or jittering) are no
    spiral. Fewer than three returns: False."""
    if count < 3:
        return False
    v0 = speeds[(count - 3) % 3]
    v1 = speeds[(count - 2) % 3]
    v2 = speeds[(count - 1) % 3]
    d1 = v0 - v1
    d2 = v1 - v2
    if not (d1 > 0.0 and d2 > 0.0 and d2 < d1):
        return False
    q = d2 / d1
    return v2 - d2 * q / (1.0 - q) < 0.5 * v2


@njit(cache=True, error_model="numpy", inline="always")
def agreed_period(intervals, count, dt):
    """The mean of the last intervals.shape[0] return intervals (a ring, interval k in row k mod
    size, ``count`` of them so far) when there are that many and they agree (their range is at most
    PERIOD_RELATIVE_AGREEMENT of the mean, or 2 dt); NaN otherwise."""
    size = intervals.shape[0]
    if count < size:
        return np.nan
    lo = np.inf
    hi = -np.inf
    total = 0.0
    for i in range(size):
        lo = min(lo, intervals[i])
        hi = max(hi, intervals[i])
        total += intervals[i]
    mean = total / size
    if hi - lo <= max(PERIOD_RELATIVE_AGREEMENT * mean, 2.0 * dt):
        return mean
    return np.nan


@njit(cache=True, error_model="numpy", inline="always")
def fixed_point_summary(x, angle_mask, point, spread, lower, upper):
    """The summary of a fixed point at x: the point (angle coordinates wrapped into [-pi, pi)),
    spread 0, the box [point, point]."""
    for j in range(x.shape[0]):
        v = wrap_angle(x[j]) if angle_mask[j] else x[j]
        point[j] = v
        spread[j] = 0.0
        lower[j] = v
        upper[j] = v


@njit(cache=True, error_model="numpy", inline="always")
def no_summary(point, spread, lower, upper):
    """NaN summary arrays (kind -1)."""
    for j in range(point.shape[0]):
        point[j] = np.nan
        spread[j] = np.nan
        lower[j] = np.nan
        upper[j] = np.nan


@njit(cache=True, error_model="numpy", inline="always")
def observe_section(x, step, ring, matches, n_sections, drift, last_drift, window, n_window, angle_mask, o):
    """Observation at step ``step`` with a stroboscopic section every o.section_steps steps: the
    drift (the largest distance of the states since the last section point from it) grows, and at
    a section step the point is matched against the earlier ones (``section_matches``), enters
    the window's statistics, and the drift of the interval it closes becomes ``last_drift``.
    Returns (n_sections, established section period or 0 (at a section step; -1 otherwise),
    drift, last_drift, n_window)."""
    if n_sections > 0:
        drift = max(drift, max_distance(x, ring[(n_sections - 1) % ring.shape[0]], angle_mask))
    if step % o.section_steps != 0:
        return n_sections, -1, drift, last_drift, n_window
    period = section_matches(x, ring, n_sections, matches, angle_mask, o)
    n_window = accumulate(window, n_window, x, angle_mask)
    return n_sections + 1, period, 0.0, drift, n_window


@njit(cache=True, error_model="numpy", inline="always")
def probe_fixed_point(x, previous, step, probe, has_probe, still, angle_mask, o):
    """The fixed-point probe of an autonomous observation: every o.probe_steps steps from
    o.transient_steps, the state is compared with the probe state (the one probe_steps earlier)
    and becomes the new probe state; ``still`` counts the consecutive probes that moved less than
    o.tolerance and whose last step (from ``previous``, the state one step before), taken
    probe_steps times, moved less than o.tolerance too: a periodic orbit whose period divides
    the probe interval returns to the probe state, but it does not stand still. Returns
    (has_probe, still)."""
    if (step - o.transient_steps) % o.probe_steps != 0:
        return has_probe, still
    if has_probe:
        moved = max_distance(x, probe, angle_mask)
        speed = max_distance(x, previous, angle_mask) * o.probe_steps
        still = still + 1 if moved < o.tolerance and speed < o.tolerance else 0
    for j in range(x.shape[0]):
        probe[j] = x[j]
    return True, still


#: ``integrate_observed(rhs, x, p, o, rng_state, stop, point, spread, lower, upper)`` and a map's
#: ``iterate_observed``: (outcome, time to capture, final mode, switches, steps, capturing target,
#: orbit kind, orbit period)
OBSERVE_POINT_SIGNATURE = types.Tuple((int64, float64, int64, int64, int64, int64, int64, float64))(
    RHS_TYPE, _f1, PROBLEM_TYPE, OBSERVE_TYPE, types.uint64, _u1, _f1, _f1, _f1, _f1)
#: how the observing sweep's chunk takes ``integrate_observed`` or ``iterate_observed``: a
#: first-class function value, so the chunk compiles without it (and it without the chunk, in a
#: helper process on a first run: docs/performance.md#cold-start)
OBSERVE_POINT_TYPE = types.FunctionType(OBSERVE_POINT_SIGNATURE)


@lazy_njit(OBSERVE_POINT_SIGNATURE, error_model="numpy", no_cpython_wrapper=True)
def integrate_observed(rhs, x, p, o, rng_state, stop, point, spread, lower, upper):
    """``integrate`` (no recording) from x, observing the trajectory by the settings ``o`` (an
    ``ObserveSpec``) and writing its orbit summary (``hybridstab/orbits.py``) into ``point``,
    ``spread``, ``lower`` and ``upper`` (length n each). The automaton, RK4 steps and noise are
    ``integrate``'s own helpers, so the states are bitwise those of ``integrate`` step for step.

    From step o.transient_steps on, every state inside the bounds (the one at the horizon too)
    is observed (distances wrap angle coordinates, see ``max_distance``):

    * with a section (o.section_steps = m > 0), at every step that is a multiple of m the state
      is a section point, matched against the last o.max_period ones (``section_matches``): a
      periodic orbit of period p m dt is established when the smallest p with o.repeats
      consecutive matches exists; with p = 1 and a state that stayed within o.tolerance of the
      section point over the whole interval before it, a fixed point;
    * without one, a fixed point is established when o.repeats consecutive probes (one every
      o.probe_steps steps) moved less than o.tolerance (``probe_fixed_point``), and a periodic
      orbit by returns to a reference point: the first observed state, renewed when no return
      came within o.max_period steps. A return is a local minimum of the sampled squared
      distance to the reference, after the trajectory went farther than RETURN_DEPARTURE
      tolerances away, whose closest approach on the cubic Hermite interpolant of the states
      and their derivatives (RK4's first stages; ``return_approach``, O(dt^4) like RK4 itself;
      a sample itself can be dt times the speed away) lies within o.tolerance of the reference.
      When the last o.repeats return intervals agree (``agreed_period``; the first runs from
      the reference) and the speeds at the last returns (the reference's first) do not shrink
      geometrically to zero as a spiral's into a focus (``spiralling_in``), their mean is the
      period, and the samples of the last interval between two returns give the orbit's mean,
      spread and box.

    The window statistics (every observed state, or every section point with a section) give the
    summary of kind 2. Detection runs at every observation; with o.early_stop = 1 the trajectory
    ends (outcome BOUNDED) at the first observation where a fixed point or periodic orbit is
    established, with 0 it runs to the horizon and the summary is what is established there
    (fixed point before periodic orbit), else kind 2 from the window, else kind -1 (fewer than 2
    samples). A trajectory captured, escaped or diverged has kind -1 and NaN summaries.

    Returns ``integrate``'s (outcome, time to capture, final mode, switches, steps taken,
    capturing target) and (orbit kind, orbit period). A stop request (``stop``) ends the
    trajectory with outcome NOT_FINISHED and an unwritten summary.
    """
    n = x.shape[0]
    d = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    u = np.zeros(1)
    num = numbers_of(p)
    mask = p.angle_mask
    tol = o.tolerance
    # autonomous: the derivatives at the state two steps back and at the current state
    f_older = np.zeros(n)
    f_x = np.empty(n)
    # autonomous: the speeds at the last three returns (the reference's first)
    speeds = np.empty(3)
    n_speeds = 0
    sectioned = o.section_steps > 0
    # the window: every observed state, or every section point
    window = np.zeros((_ACC_ROWS, n))
    n_window = 0
    # a section: its last max_period points, their match counters, the drift between section points
    ring = np.empty((o.max_period if sectioned else 0, n))
    matches = np.zeros(o.max_period + 1 if sectioned else 0, dtype=np.int64)
    n_sections = 0
    section_period = 0
    drift = 0.0
    last_drift = 0.0
    # autonomous: the fixed-point probe
    probe = np.empty(n)
    has_probe = False
    still = 0
    # autonomous: returns to the reference point, their intervals, the samples since the last return
    ref = np.empty(n)
    observing = False
    far = False
    n_since_ref = 0
    before = 0.0
    at = 0.0
    older = np.empty(n)
    old = np.empty(n)
    last_return_time = 0.0
    last_return_step = 0
    intervals = np.empty(o.repeats)
    n_intervals = 0
    current = np.zeros((_ACC_ROWS, n))
    n_current = 0
    last_period = np.zeros((_ACC_ROWS, n))
    n_last_period = 0
    return_period = np.nan
    fixed = False
    periodic = False

    h, r2 = switching_coordinates(x, p.target, p.angle_mask, p.normal, num, d)
    mode = initial_mode(h, r2, p.levels, p.has_linear, p.enter_r2, p.rule)
    switches = 0
    outcome = BOUNDED
    t_capture = np.nan
    step = 0
    linear_since = 0 if mode == p.levels.shape[0] else -1
    sqdt = math.sqrt(p.dt)
    which = -1
    n_region = p.regions.shape[0]
    region_since = np.full(n_region, -1, dtype=np.int64)
    while True:
        verdict, mode, linear_since, ns, tc, u0, which = step_verdict(
            x, d, step, mode, linear_since, p.target, p.angle_mask, p.normal, p.levels, p.controls, p.gains, p.lower,
            p.upper, p.targets, p.target_r2, num)
        if n_region > 0 and (verdict < 0 or verdict == BOUNDED):
            hit, start = region_hit_lane(x.reshape((n, 1)), 0, step, p.regions, p.region_hold, region_since,
                                         p.angle_mask)
            if hit >= 0:
                verdict, tc, which = CAPTURED, start * p.dt, p.targets.shape[0] + 1 + hit
        switches += ns
        if verdict >= 0 and verdict != BOUNDED:
            outcome = verdict
            t_capture = tc
            break
        if step >= o.transient_steps and sectioned:
            n_sections, period, drift, last_drift, n_window = observe_section(
                x, step, ring, matches, n_sections, drift, last_drift, window, n_window, mask, o)
            if period >= 0:
                section_period = period
            periodic = section_period > 0
            fixed = section_period == 1 and max(last_drift, drift) < tol
        elif step >= o.transient_steps:
            n_window = accumulate(window, n_window, x, mask)
            has_probe, still = probe_fixed_point(x, old, step, probe, has_probe, still, mask, o)
            fixed = still >= o.repeats
            if not observing or step - last_return_step > o.max_period:
                # a new reference point: the returns so far are forgotten
                for j in range(n):
                    ref[j] = x[j]
                observing = True
                far = False
                at = 0.0
                n_since_ref = 1
                last_return_time = step * p.dt
                last_return_step = step
                n_intervals = 0
                n_current = 0
                current[:, :] = 0.0
                return_period = np.nan
                rhs(step * p.dt, x, u, p.params, f_x)
                speeds[0] = euclidean_norm(f_x)
                n_speeds = 1
            else:
                dist2 = squared_distance(x, ref, mask)
                dist_max = max_distance(x, ref, mask)
                if far and n_since_ref >= 2 and before >= at < dist2:
                    offset, nearest, speed = return_approach(rhs, step * p.dt, older, f_older, old, k1, x, f_x, u,
                                                             p.params, p.dt, ref, mask)
                else:
                    offset = 0.0
                    nearest = np.inf
                    speed = 0.0
                if nearest < tol:
                    t_return = (step - 1 + offset) * p.dt
                    intervals[n_intervals % o.repeats] = t_return - last_return_time
                    n_intervals += 1
                    speeds[n_speeds % 3] = speed
                    n_speeds += 1
                    return_period = agreed_period(intervals, n_intervals, p.dt)
                    if spiralling_in(speeds, n_speeds):
                        return_period = np.nan
                    last_return_time = t_return
                    last_return_step = step - 1
                    far = False
                    last_period[:, :] = current
                    n_last_period = n_current
                    current[:, :] = 0.0
                    n_current = 0
                if dist_max > RETURN_DEPARTURE * tol:
                    far = True
                before, at = at, dist2
                n_since_ref += 1
                n_current = accumulate(current, n_current, x, mask)
            for j in range(n):
                older[j] = old[j]
                old[j] = x[j]
                f_older[j] = k1[j]
            periodic = not math.isnan(return_period)
        if verdict == BOUNDED or (o.early_stop != 0 and (fixed or periodic)):
            outcome = BOUNDED
            break
        u[0] = u0
        if (step & STOP_POLL_MASK) == STOP_POLL_MASK and stop_requested(stop):
            return NOT_FINISHED, np.nan, mode, switches, step, -1, ORBIT_NONE, np.nan
        rk4_step(rhs, step * p.dt, x, u, p.params, p.dt, k1, k2, k3, k4, tmp)
        if p.has_noise:
            rng_state = add_noise(x, p.sigma, sqdt, rng_state)
        step += 1

    kind = ORBIT_NONE
    orbit_period = np.nan
    if outcome != BOUNDED:
        no_summary(point, spread, lower, upper)
    elif fixed:
        kind = ORBIT_FIXED_POINT
        fixed_point_summary(x, mask, point, spread, lower, upper)
    elif periodic and sectioned:
        kind = ORBIT_PERIODIC
        orbit_period = section_period * o.section_steps * p.dt
        section_orbit(ring, n_sections, section_period, mask, np.zeros((_ACC_ROWS, n)), point, spread, lower, upper)
    elif periodic:
        kind = ORBIT_PERIODIC
        orbit_period = return_period
        statistics(last_period, n_last_period, mask, point, spread, lower, upper)
    elif n_window >= 2:
        kind = ORBIT_SET
        statistics(window, n_window, mask, point, spread, lower, upper)
    else:
        no_summary(point, spread, lower, upper)
    return outcome, t_capture, mode, switches, step, which, kind, orbit_period


#: the types of the orbit summary outputs (the fields of ``hybridstab.orbits.OrbitSummary``, in order)
ORBIT_OUTPUTS_TYPE = types.Tuple((int8[::1], _f1, float64[:, ::1], float64[:, ::1], float64[:, ::1],
                                  float64[:, ::1]))

SWEEP_OBSERVED_CHUNK_SIGNATURE = void(OBSERVE_POINT_TYPE, RHS_TYPE, float64[:, ::1], PROBLEM_TYPE, OBSERVE_TYPE,
                                      int64, int64, int64, _u1, *OUTPUTS_TYPE.types, *ORBIT_OUTPUTS_TYPE.types)


@lazy_njit(SWEEP_OBSERVED_CHUNK_SIGNATURE, nogil=True, error_model="numpy")
def sweep_observed_chunk(observe_point, rhs, x0, p, o, first_index, n_chunks, c, stop, outcome, t_capture,
                         final_state, final_mode, switches, steps, target_index, orbit_kind, orbit_period,
                         orbit_point, orbit_spread, orbit_lower, orbit_upper):
    """``sweep`` (same problem, ``first_index``, ``stop`` and per-point outputs) through
    ``observe_point`` (``integrate_observed`` for a flow, ``iterate_observed`` for a map, a
    first-class function value, ``OBSERVE_POINT_TYPE``) with the observation settings ``o`` (an
    ``ObserveSpec``), writing each point's orbit summary too: ``orbit_kind`` (int8),
    ``orbit_period`` (N), ``orbit_point``, ``orbit_spread``, ``orbit_lower``, ``orbit_upper`` (N, n).

    It runs chunk ``c`` of ``n_chunks`` interleaved chunks (points c, c + n_chunks, ...; a ``c``
    outside [0, n_chunks) does nothing) and releases the GIL, so the chunks run in parallel from
    threads of their own (``sweep_observed``, ``sweep_map_observed``: ``ChunkWorkers``, not a
    ``prange`` of ``parallel=True``, whose passes and lowering were most of the first compile of
    an attractor survey, docs/performance.md#cold-start). A point not finished (a stop request)
    keeps what the caller put in every output. Each point is independent of the others, so the
    results do not depend on the chunks or the threads."""
    n_points, n = x0.shape
    n_chunks = max(1, n_chunks)
    if not 0 <= c < n_chunks:
        return
    p = uncounted_views(p)                # the problem's arrays, shared by every thread, uncounted
    point = np.empty(n)
    spread = np.empty(n)
    lower = np.empty(n)
    upper = np.empty(n)
    for i in range(c, n_points, n_chunks):
        if stop_requested(stop):
            continue
        x = x0[i].copy()
        oc, tc, m, s, k, w, kind, period = observe_point(rhs, x, p, o, stream_seed(p.seed, first_index + i), stop,
                                                         point, spread, lower, upper)
        if oc == NOT_FINISHED:
            continue
        outcome[i] = oc
        t_capture[i] = tc
        final_mode[i] = m
        switches[i] = s
        steps[i] = k
        target_index[i] = w
        orbit_kind[i] = kind
        orbit_period[i] = period
        for j in range(n):
            final_state[i, j] = x[j]
            orbit_point[i, j] = point[j]
            orbit_spread[i, j] = spread[j]
            orbit_lower[i, j] = lower[j]
            orbit_upper[i, j] = upper[j]


#: ``sweep_observed(rhs, x0, p, o, first_index, n_chunks, stop, *outputs, *orbit_outputs)``: every chunk
#: of ``sweep_observed_chunk`` through ``integrate_observed``, shared among numba's thread count of
#: the calling thread (no compile helper: integrate_observed is nearly all of the compile, so a
#: helper would only add its start)
sweep_observed = ChunkWorkers(sweep_observed_chunk, at=6, functions=(integrate_observed,), helped=False)


# ---------------------------------------------------------------------------------- iterated maps
#
# A map (``Plant.discrete``) has a right-hand side of the plants' signature that writes the next
# state f(x, u) instead of a derivative. Its kernels are ``integrate``, ``sweep``, ``trajectory``,
# ``integrate_observed`` and ``sweep_observed`` with one iteration (``map_step``: x becomes the
# generated f(x) exactly, no RK4 and no x + (f(x) - x) rounding) in place of the RK4 step; step k
# is time k dt (dt = 1 for a map), and the automaton, the extra targets, the noise and the
# outcome codes are the flows' own helpers. They are functions of their own, so the flows' kernels
# carry no branch on the plant's kind. The observation is the section's (``observe_section``) with
# a section point at every iteration (``o.section_steps`` = 1): a period-p orbit of the map is a
# period-p orbit of that section, and a fixed point is f(x) = x to the tolerance.


@njit(cache=True, error_model="numpy", inline="always")
def map_step(rhs, t, x, u, params, image):
    """One iteration x <- f(t, x, u) of a map whose ``rhs`` writes f into its last argument
    (``image`` is scratch): x becomes exactly the computed f(x)."""
    rhs(t, x, u, params, image)
    for j in range(x.shape[0]):
        x[j] = image[j]


@njit(cache=True, error_model="numpy")
def iterate(rhs, x, p, rng_state, rec_x, rec_mode, rec_u, stop):
    """``integrate`` for a map: the same automaton, targets, noise (x_j += sigma_j sqrt(dt) N(0, 1)
    after each iteration), stop flag, recording and returns, with ``map_step`` as the step."""
    n = x.shape[0]
    d = np.empty(n)
    image = np.empty(n)
    u = np.zeros(1)
    record = rec_x.shape[0] > 0
    num = numbers_of(p)
    h, r2 = switching_coordinates(x, p.target, p.angle_mask, p.normal, num, d)
    mode = initial_mode(h, r2, p.levels, p.has_linear, p.enter_r2, p.rule)
    switches = 0
    outcome = BOUNDED
    t_capture = np.nan
    step = 0
    linear_since = 0 if mode == p.levels.shape[0] else -1
    sqdt = math.sqrt(p.dt)
    which = -1
    while True:
        verdict, mode, linear_since, ns, tc, u0, which = step_verdict(
            x, d, step, mode, linear_since, p.target, p.angle_mask, p.normal, p.levels, p.controls, p.gains, p.lower,
            p.upper, p.targets, p.target_r2, num)
        switches += ns
        if verdict >= 0:
            outcome = verdict
            t_capture = tc
            break
        u[0] = u0
        if (step & STOP_POLL_MASK) == STOP_POLL_MASK and stop_requested(stop):
            return NOT_FINISHED, np.nan, mode, switches, step, -1
        if record:
            for j in range(n):
                rec_x[step, j] = x[j]
            rec_mode[step] = mode
            rec_u[step] = u[0]
        map_step(rhs, step * p.dt, x, u, p.params, image)
        if p.has_noise:
            rng_state = add_noise(x, p.sigma, sqdt, rng_state)
        step += 1
    if record:
        for j in range(n):
            rec_x[step, j] = x[j]
        rec_mode[step] = mode
        rec_u[step] = np.nan
    return outcome, t_capture, mode, switches, step, which


#: ``SWEEP_CHUNK_SIGNATURE`` without the per-point parameters (a map's survey draws none)
SWEEP_MAP_CHUNK_SIGNATURE = void(RHS_TYPE, float64[:, ::1], PROBLEM_TYPE, int64, int64, int64, _u1,
                                 *OUTPUTS_TYPE.types)


@lazy_njit(SWEEP_MAP_CHUNK_SIGNATURE, nogil=True, error_model="numpy")
def sweep_map_chunk(rhs, x0, p, first_index, n_chunks, c, stop, outcome, t_capture, final_state, final_mode, switches,
                    steps, target_index):
    """``sweep_chunk`` for a map (the same arguments but the per-point parameters, and the same
    outputs; ``steps`` counts iterations), each row of ``x0`` iterated by ``iterate``."""
    n_points, n = x0.shape
    n_chunks = max(1, n_chunks)
    if not 0 <= c < n_chunks:
        return
    p = uncounted_views(p)                # the problem's arrays, shared by every thread, uncounted
    no_rec_x = np.empty((0, n))
    no_rec_i = np.empty(0, dtype=np.int32)
    no_rec_u = np.empty(0)
    for i in range(c, n_points, n_chunks):
        if stop_requested(stop):
            continue
        x = x0[i].copy()
        o, tc, m, s, k, w = iterate(rhs, x, p, stream_seed(p.seed, first_index + i), no_rec_x, no_rec_i, no_rec_u,
                                    stop)
        if o == NOT_FINISHED:
            continue
        outcome[i] = o
        t_capture[i] = tc
        for j in range(n):
            final_state[i, j] = x[j]
        final_mode[i] = m
        switches[i] = s
        steps[i] = k
        target_index[i] = w


#: ``sweep_map(rhs, x0, p, first_index, n_chunks, stop, *outputs)``: every chunk of ``sweep_map_chunk``,
#: shared among numba's thread count of the calling thread
sweep_map = ChunkWorkers(sweep_map_chunk, at=5)


@lazy_njit(TRAJECTORY_SIGNATURE, error_model="numpy")
def map_trajectory(rhs, x0, p, index, rec_x, rec_mode, rec_u, info_i, info_f):
    """``trajectory`` for a map: one recorded orbit from ``x0`` (the state before each iteration),
    through ``iterate``."""
    x = x0.copy()
    o, tc, m, s, k, w = iterate(rhs, x, p, stream_seed(p.seed, index), rec_x, rec_mode, rec_u,
                                np.zeros(1, dtype=np.uint8))
    info_i[0] = o
    info_i[1] = m
    info_i[2] = s
    info_i[3] = k
    info_i[4] = w
    info_f[0] = tc


@lazy_njit(OBSERVE_POINT_SIGNATURE, error_model="numpy", no_cpython_wrapper=True)
def iterate_observed(rhs, x, p, o, rng_state, stop, point, spread, lower, upper):
    """``integrate_observed`` for a map (the same arguments and returns), its states bitwise those
    of ``iterate``. Every state from step o.transient_steps on is a section point
    (``observe_section``; o.section_steps must be 1): a periodic orbit of period p iterations
    when the smallest p with o.repeats consecutive returns within o.tolerance to the state p
    iterations earlier exists (its points more than SECTION_POINTS_APART tolerances apart; the
    canonical point the lexicographically smallest of its p points); with p = 1, a fixed point:
    |f(x) - x| < o.tolerance o.repeats times in a row. Otherwise, at the horizon, a set (the
    statistics of the observed states), and early stop as in ``integrate_observed``."""
    n = x.shape[0]
    d = np.empty(n)
    image = np.empty(n)
    u = np.zeros(1)
    num = numbers_of(p)
    mask = p.angle_mask
    window = np.zeros((_ACC_ROWS, n))
    n_window = 0
    ring = np.empty((o.max_period, n))
    matches = np.zeros(o.max_period + 1, dtype=np.int64)
    n_sections = 0
    section_period = 0
    drift = 0.0
    last_drift = 0.0
    fixed = False
    periodic = False

    h, r2 = switching_coordinates(x, p.target, p.angle_mask, p.normal, num, d)
    mode = initial_mode(h, r2, p.levels, p.has_linear, p.enter_r2, p.rule)
    switches = 0
    outcome = BOUNDED
    t_capture = np.nan
    step = 0
    linear_since = 0 if mode == p.levels.shape[0] else -1
    sqdt = math.sqrt(p.dt)
    which = -1
    while True:
        verdict, mode, linear_since, ns, tc, u0, which = step_verdict(
            x, d, step, mode, linear_since, p.target, p.angle_mask, p.normal, p.levels, p.controls, p.gains, p.lower,
            p.upper, p.targets, p.target_r2, num)
        switches += ns
        if verdict >= 0 and verdict != BOUNDED:
            outcome = verdict
            t_capture = tc
            break
        if step >= o.transient_steps:
            n_sections, period, drift, last_drift, n_window = observe_section(
                x, step, ring, matches, n_sections, drift, last_drift, window, n_window, mask, o)
            if period >= 0:
                section_period = period
            periodic = section_period > 0
            fixed = section_period == 1 and max(last_drift, drift) < o.tolerance
        if verdict == BOUNDED or (o.early_stop != 0 and (fixed or periodic)):
            outcome = BOUNDED
            break
        u[0] = u0
        if (step & STOP_POLL_MASK) == STOP_POLL_MASK and stop_requested(stop):
            return NOT_FINISHED, np.nan, mode, switches, step, -1, ORBIT_NONE, np.nan
        map_step(rhs, step * p.dt, x, u, p.params, image)
        if p.has_noise:
            rng_state = add_noise(x, p.sigma, sqdt, rng_state)
        step += 1

    kind = ORBIT_NONE
    orbit_period = np.nan
    if outcome != BOUNDED:
        no_summary(point, spread, lower, upper)
    elif fixed:
        kind = ORBIT_FIXED_POINT
        fixed_point_summary(x, mask, point, spread, lower, upper)
    elif periodic:
        kind = ORBIT_PERIODIC
        orbit_period = section_period * o.section_steps * p.dt
        section_orbit(ring, n_sections, section_period, mask, np.zeros((_ACC_ROWS, n)), point, spread, lower, upper)
    elif n_window >= 2:
        kind = ORBIT_SET
        statistics(window, n_window, mask, point, spread, lower, upper)
    else:
        no_summary(point, spread, lower, upper)
    return outcome, t_capture, mode, switches, step, which, kind, orbit_period


#: ``sweep_observed`` for a map (the same arguments and outputs): every chunk of
#: ``sweep_observed_chunk`` through ``iterate_observed``
sweep_map_observed = ChunkWorkers(sweep_observed_chunk, at=6, functions=(iterate_observed,), helped=False)
