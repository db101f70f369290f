"""Print the environment that holds numpy, OpenBLAS, OpenCV and torch to a narrower SIMD level than this CPU's:
on x86-64 nothing above AVX2 (the AVX-512 paths off), on aarch64 nothing above the baseline (NEON).

    env $(python scripts/narrow_simd.py) python -m pytest ...

`make test-narrow-simd` runs the determinism and regression tests so, so that a pin which holds only on the CPU
kind it was made on fails on CI's machine too. Each variable lists only what this CPU has: numpy refuses to start
when asked to disable a feature it did not find. One `NAME=value` a line, values without spaces.
"""

from __future__ import annotations

import platform
import sys

import cv2
from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

X86 = platform.machine().lower() in ("x86_64", "amd64", "i686", "x86")
ARM = platform.machine().lower() in ("aarch64", "arm64")
# numpy's dispatch targets an AVX2 machine also has (numpy 2.4 names levels X86_V2/X86_V3; older ones AVX2, FMA3...).
X86_UP_TO_AVX2 = {"X86_V2", "X86_V3", "SSE3", "SSSE3", "SSE41", "POPCNT", "SSE42", "AVX", "F16C", "FMA3", "AVX2"}


def numpy_disabled() -> list[str]:
    found = [name for name in __cpu_dispatch__ if __cpu_features__.get(name)]
    return [n for n in found if n not in X86_UP_TO_AVX2] if X86 else found


def opencv_disabled() -> list[str]:
    """OpenCV's dispatched features this CPU has ('*NAME' in its features line, '*NAME?' where it lacks one) above
    the limit: after AVX2 on x86-64, all of them elsewhere."""
    line = cv2.getCPUFeaturesLine().split()
    names = [f.strip("*?") for f in line]
    dispatched = [f.strip("*") for f in line if f.startswith("*") and not f.endswith("?")]
    if X86:
        above = names[names.index("AVX2") + 1 :] if "AVX2" in names else []
        return [f for f in dispatched if f in above]
    return dispatched


def environment() -> dict[str, str]:
    has_avx2 = bool(__cpu_features__.get("AVX2"))
    env = {"NPY_DISABLE_CPU_FEATURES": ",".join(numpy_disabled()),
           "OPENCV_CPU_DISABLE": ",".join(opencv_disabled())}
    if X86 and has_avx2:
        env["OPENBLAS_CORETYPE"] = "Haswell"  # OpenBLAS's AVX2 kernels
        env["ATEN_CPU_CAPABILITY"] = "avx2"
        # torch's convolutions are oneDNN's and its matrix products MKL's: each dispatches on its own, not on ATen's.
        env["ONEDNN_MAX_CPU_ISA"] = "AVX2"
        env["MKL_ENABLE_INSTRUCTIONS"] = "AVX2"
    elif ARM:
        env["OPENBLAS_CORETYPE"] = "ARMV8"  # the generic NEON kernels
        env["ATEN_CPU_CAPABILITY"] = "default"
    else:
        env["ATEN_CPU_CAPABILITY"] = "default"
    return {k: v for k, v in env.items() if v}


def main() -> int:
    if not (X86 or ARM):
        print(f"narrow_simd: {platform.machine()} is neither x86-64 nor aarch64; nothing narrowed", file=sys.stderr)
    for name, value in environment().items():
        print(f"{name}={value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
