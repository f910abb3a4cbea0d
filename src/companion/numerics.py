"""The floating-point code paths: pinned, so that x86-64 machines with different CPUs run
the same kernels, and reported, so that a result says which paths made it. That pinned
paths give bit-identical numbers across CPUs is what the libraries document (MKL's
conditional numerical reproducibility); it was checked here only on one kind of CPU,
where the pins select the kernels it runs anyway.

PyTorch, Intel MKL (inside PyTorch) and OpenBLAS (inside NumPy) each pick their kernels
by the CPU they find at run time: AVX-512 kernels on a machine that has them, AVX2 on one
that does not. The kernels add in different orders, so PPO, which amplifies the last bit
of a rounding difference over thousands of updates, trains different experts on two such
machines from the same seed (measured on two of this project's machines, same code and
seed: the curved-track expert's value 0.225 on one, 0.154 on the other, which has no
AVX-512). :data:`PINS` asks every library for
its AVX2 path; :func:`pin` sets them in the environment of this process and of every
process it starts, unless the user set them already. The variables are read when each
library loads, so ``make`` exports them too (a notebook imports NumPy before this package).
"""

from __future__ import annotations

import os
import platform

PINS = {"ATEN_CPU_CAPABILITY": "avx2",   # PyTorch's own kernels
        "MKL_CBWR": "AVX2",              # MKL's conditional numerical reproducibility branch
        "ONEDNN_MAX_CPU_ISA": "AVX2",    # oneDNN, PyTorch's other CPU backend
        "OPENBLAS_CORETYPE": "Haswell"}  # NumPy's OpenBLAS: the AVX2 kernels
"""environment variable -> the AVX2 code path it selects"""


def pin() -> None:
    """Set :data:`PINS` in ``os.environ`` where the user has not set them."""
    for key, value in PINS.items():
        os.environ.setdefault(key, value)


def fingerprint() -> dict[str, str]:
    """The code paths this process actually uses: PyTorch's CPU capability, the MKL branch,
    OpenBLAS's core type, the CPU and the library versions. Two runs with equal
    fingerprints and equal code are expected to give bit-identical numbers."""
    import numpy as np
    import torch
    from threadpoolctl import threadpool_info

    blas = [i for i in threadpool_info() if i.get("internal_api") == "openblas"]
    return {"torch": torch.__version__, "torch_cpu": torch.backends.cpu.get_cpu_capability(),
            "mkl_cbwr": os.environ.get("MKL_CBWR", "AUTO"),
            "openblas": ",".join(sorted({str(i.get("architecture")) for i in blas})) or "none",
            "numpy": np.__version__, "machine": platform.machine()}
