"""scripts/narrow_simd.py: the environment it prints starts numpy, OpenCV and OpenBLAS, and holds them to AVX2 on
x86-64 (nothing above the baseline on aarch64), so `make test-narrow-simd` really runs the pins on a narrower CPU;
and the smallest sample recording regenerated with OpenCV's SIMD off altogether (`make test-narrow-simd` runs that
test too) still has the committed one's messages: its camera frames other bytes, their pixels within
compare.FRAME_TOLERANCE, as where OpenCV runs other kernels than x86-64's (aarch64: NEON)."""

from __future__ import annotations

import json
import os
import platform
import shlex
import subprocess
import sys
from pathlib import Path

from tests.test_recordings import ROOT, SMALLEST, assert_same_messages

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "narrow_simd.py"

PROBE = """
import json, cv2, numpy as np
from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
from threadpoolctl import threadpool_info
print(json.dumps({"numpy": [d for d in __cpu_dispatch__ if __cpu_features__.get(d)],
                  "opencv": cv2.getCPUFeaturesLine().split(),
                  "openblas": sorted({i.get("architecture") for i in threadpool_info()
                                      if i["internal_api"] == "openblas"})}))
"""


def probe(env: dict[str, str]) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE], env={**os.environ, **env}, capture_output=True, text=True,
                         check=True)
    assert "OPENCV: Trying to disable" not in out.stderr, out.stderr  # only names OpenCV knows, features it has
    return json.loads(out.stdout)


def test_the_narrowed_environment_takes_effect():
    lines = subprocess.run([sys.executable, str(SCRIPT)], capture_output=True, text=True, check=True).stdout.split()
    env = dict(line.split("=", 1) for line in lines)
    wide, narrow = probe({}), probe(env)
    disabled = env.get("NPY_DISABLE_CPU_FEATURES", "").split(",")
    assert set(narrow["numpy"]) == set(wide["numpy"]) - set(disabled)
    for name in env.get("OPENCV_CPU_DISABLE", "").split(","):
        if name:
            assert f"*{name}" in wide["opencv"] and f"*{name}?" in narrow["opencv"]
    if wide["numpy"] and "X86_V3" in wide["numpy"]:  # an x86-64 machine with AVX2: numpy and OpenBLAS stop there
        assert narrow["numpy"] == ["X86_V3"] and env["ATEN_CPU_CAPABILITY"] == "avx2"
        assert env["ONEDNN_MAX_CPU_ISA"] == env["MKL_ENABLE_INSTRUCTIONS"] == "AVX2"
        assert narrow["openblas"] == ["Haswell"]
        assert "*AVX2" in narrow["opencv"] and not [f for f in narrow["opencv"] if "AVX512" in f and "?" not in f]


# The manifest's command, run with OpenCV's plain C++ kernels: cv2.setUseOptimized(False) before workbench imports.
SIMD_OFF = """
import sys, cv2
cv2.setUseOptimized(False)
from workbench.cli import main
code = main(sys.argv[1:])
assert not cv2.useOptimized(), "something turned OpenCV's SIMD back on"
raise SystemExit(code)
"""


def test_regenerating_with_opencv_simd_off_gives_the_same_messages(tmp_path):
    argv = shlex.split(SMALLEST["command"].replace("--out recordings/", f"--out {tmp_path}/"))
    subprocess.run([sys.executable, "-c", SIMD_OFF, *argv[1:]], check=True, cwd=ROOT.parent)
    cmp = assert_same_messages(ROOT / SMALLEST["file"], tmp_path / SMALLEST["file"], frames_exact=False)
    frames = [d for t, d in cmp.topics.items() if "camera" in t and "camera_info" not in t]
    if platform.machine().lower() in ("x86_64", "amd64"):  # measured there: every frame other bytes, pixels moved
        assert frames and all(d.differing == d.messages and d.max_pixel_mean > 0 for d in frames)
