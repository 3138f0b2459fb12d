"""The CPU that numba compiles for, for tests that pin results to the last bit.

Bit-for-bit results are reproducible on one CPU type, not across types: the same code and the same versions
of numpy and numba gave the paper's baseline 99.85444686307505 m^2 on the machine type of an earlier
session and 99.85514026133555 m^2 on an AMD EPYC (``znver5``, AVX-512), and numpy's own SIMD dispatch is not
the cause (``NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL"`` gives the same bits there). The folded net
amplifies a one-ulp difference to 1e-5..1e-3 in the metrics, as reordering the sums does
(tests/test_kernel_pins.py measures that floor). So a pinned value is checked exactly on the CPU type it was
made on, and within that round-off floor on another.
"""

from __future__ import annotations

import functools


@functools.cache
def host_cpu() -> str:
    """LLVM's name of this machine's CPU (``znver5``, ``skylake-avx512``, ...), as numba targets it."""
    import llvmlite.binding as llvm

    return llvm.get_host_cpu_name()
