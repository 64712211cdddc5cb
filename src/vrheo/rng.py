"""Counter-based random numbers for compiled kernels.

A random number is a pure function of ``(seed, stream, step, i, j)``: no hidden
state, so a run is bitwise reproducible whatever the thread count and a
checkpoint needs no generator state (HOOMD-blue's and Mirheo's approach).
The mixing function is the splitmix64 finaliser (Steele, Lea & Flood 2014),
applied twice.

Pair draws use ``(min(tag_i, tag_j), max(tag_i, tag_j))`` so that both members
of a pair see the same number, which makes ``f_ji = -f_ij`` exact.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_C1 = np.uint64(0xBF58476D1CE4E5B9)
_C2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S32 = np.uint64(32)
_S11 = np.uint64(11)
_LOW32 = np.uint64(0xFFFFFFFF)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53
_INV32 = 1.0 / 4294967296.0  # 2**-32
_SQRT3 = math.sqrt(3.0)
_TWO_PI = 2.0 * math.pi

# Stream identifiers: one per consumer of random numbers, so that they never
# share draws (HOOMD's RNGIdentifier).
STREAM_SDPD = 1
STREAM_VELOCITY_RESET = 2
STREAM_THERMOSTAT = 3
STREAM_INIT = 4

NOISE_GAUSSIAN = 0
NOISE_UNIFORM = 1


@njit(inline="always", cache=True)
def mix64(z):
    """Splitmix64 finaliser of a uint64 (bijective, full avalanche)."""
    z = (z ^ (z >> _S30)) * _C1
    z = (z ^ (z >> _S27)) * _C2
    return z ^ (z >> _S31)


@njit(cache=True)
def step_key(seed, stream, step):
    """Key shared by all draws of one (seed, stream, step); uint64."""
    k = mix64(np.uint64(seed) * _GOLDEN + np.uint64(stream))
    return mix64(k ^ mix64(np.uint64(step) + _GOLDEN))


@njit(inline="always", cache=True)
def hash_pair(key, i, j, sub):
    """uint64 hash of (key, min(i,j), max(i,j), sub): symmetric in i and j."""
    lo = i if i < j else j
    hi = j if i < j else i
    z = (np.uint64(lo) << _S32) | (np.uint64(hi) & _LOW32)
    z = mix64(z + np.uint64(sub) * _GOLDEN)
    return mix64(z ^ key)


@njit(inline="always", cache=True)
def hash_one(key, i, sub):
    """uint64 hash of (key, i, sub)."""
    z = mix64((np.uint64(i) << _S32) + np.uint64(sub) * _GOLDEN + np.uint64(1))
    return mix64(z ^ key)


@njit(inline="always", cache=True)
def gaussian_from_hash(z):
    """N(0,1) by Box-Muller from the two 32-bit halves of a uint64."""
    u1 = (np.float64(z >> _S32) + 0.5) * _INV32  # (0, 1)
    u2 = np.float64(z & _LOW32) * _INV32
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)


@njit(inline="always", cache=True)
def uniform_unit_variance_from_hash(z):
    """Uniform on [-sqrt3, sqrt3): zero mean, unit variance (Groot & Warren 1997)."""
    u = np.float64(z >> _S11) * _INV53
    return (2.0 * u - 1.0) * _SQRT3


@njit(inline="always", cache=True)
def noise_from_hash(z, kind):
    """Unit-variance noise of the requested kind (NOISE_GAUSSIAN / NOISE_UNIFORM)."""
    if kind == NOISE_UNIFORM:
        return uniform_unit_variance_from_hash(z)
    return gaussian_from_hash(z)


@njit(cache=True)
def pair_noise_array(seed, stream, step, i, j, sub, kind):
    """Vectorised pair noise for tests: arrays i, j of tags -> float64 array."""
    key = step_key(seed, stream, step)
    out = np.empty(i.shape[0])
    for k in range(i.shape[0]):
        out[k] = noise_from_hash(hash_pair(key, i[k], j[k], sub), kind)
    return out


@njit(cache=True)
def particle_gaussians(seed, stream, step, tag, dim):
    """(N, dim) standard normals keyed on (seed, stream, step, tag, component)."""
    key = step_key(seed, stream, step)
    n = tag.shape[0]
    out = np.empty((n, dim))
    for p in range(n):
        for k in range(dim):
            out[p, k] = gaussian_from_hash(hash_one(key, tag[p], k))
    return out
