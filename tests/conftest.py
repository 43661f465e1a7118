"""Pins OpenBLAS's kernels for the whole test run, before numpy loads the library.

OpenBLAS picks its kernels from the CPU when it is loaded. On an AVX-512 Xeon it takes its
SkylakeX kernels; on an AVX-512 AMD EPYC (seen 2026-12-25) it takes its Haswell kernels, like a
CPU without AVX-512. The kernels round differently in the last place, and the plan's linear
algebra (modes, discretisation) carries that into every payload. The payload digests of
`tests/test_regression_digests.py` therefore depend on two things: numpy's SIMD loops (its
AVX512_SKX loops where the CPU has them) and OpenBLAS's kernels. On an AVX-512 CPU the run takes
SkylakeX kernels, the pair main's 'twin' digests were made with. Elsewhere OpenBLAS picks as it
always does (Haswell on the CPUs seen here, the 'twin_no_avx512' digests), or as the caller's
OPENBLAS_CORETYPE says. The machines of 2026-12-25 export OPENBLAS_CORETYPE=Haswell for every
process, so on an AVX-512 CPU the test run sets it over the caller's value. The variable is
inherited by every process a test starts.
"""

from __future__ import annotations

import os
import sys

# the instruction sets OpenBLAS's SkylakeX kernels use (OpenBLAS cpuid_x86.c checks AVX512BW too)
SKYLAKEX_FLAGS = {"avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl"}


def _cpu_flags() -> set[str]:
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


if "numpy" not in sys.modules and SKYLAKEX_FLAGS <= _cpu_flags():
    os.environ["OPENBLAS_CORETYPE"] = "SkylakeX"
