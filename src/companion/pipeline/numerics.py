"""The floating-point code paths: pinned where that changes nothing on this project's
machine, so that x86-64 machines with different CPUs run more of the same kernels, and
reported, so that a result says which paths made it. That the pins select the kernels
this machine runs anyway was checked (a behaviour clone and a short PPO run are
bit-identical with and without them); that they make other CPUs agree was not (one kind
of CPU was available), and MKL is left unpinned (see :data:`PINS`).

PyTorch, Intel MKL (inside PyTorch) and OpenBLAS (inside NumPy) each pick their kernels
by the CPU they find at run time: AVX-512 kernels on a machine that has them, AVX2 on one
that does not. The kernels add in different orders, so PPO, which amplifies the last bit
of a rounding difference over thousands of updates, trains different experts on two such
machines from the same seed (measured on two of this project's machines, same code and
seed: the curved-track expert's value 0.225 on one, 0.154 on the other, which has no
AVX-512). :data:`PINS` asks PyTorch, oneDNN and OpenBLAS for their AVX2 paths; :func:`pin`
sets them in the environment of this process and of every process it starts, unless the
user set them already. The variables are read when each library loads, so ``make``
exports them too (a notebook imports NumPy before this package).
"""

from __future__ import annotations

import os
import platform

PINS = {"ATEN_CPU_CAPABILITY": "avx2",   # PyTorch's own kernels
        "ONEDNN_MAX_CPU_ISA": "AVX2",    # oneDNN, PyTorch's other CPU backend
        "OPENBLAS_CORETYPE": "Haswell"}  # NumPy's OpenBLAS: the AVX2 kernels
"""environment variable -> the AVX2 code path it selects. MKL is not pinned: on this
project's AMD machine any ``MKL_CBWR`` value, ``AUTO`` included, switches MKL into its
reproducibility mode and changes the trained policies (measured: the behaviour clones and
a short PPO run both came out different), so pinning it would re-draw every result the
references hold. A machine whose MKL picks other kernels (an Intel CPU with AVX-512) can
therefore still train other experts."""


def pin() -> None:
    """Set :data:`PINS` in ``os.environ`` where the user has not set them."""
    for key, value in PINS.items():
        os.environ.setdefault(key, value)


def cpu() -> dict[str, str]:
    """The CPU's vendor and the widest vector extension it offers (``avx512``, ``avx2``,
    ``avx`` or ``none``), read from ``/proc/cpuinfo`` (``unknown`` elsewhere). MKL, left
    unpinned (:data:`PINS`), picks its kernels by these, so they are part of the
    fingerprint: an Intel CPU with AVX-512 trains other experts than an AMD one with AVX2."""
    try:
        text = open("/proc/cpuinfo").read()
    except OSError:
        return {"cpu_vendor": "unknown", "cpu_isa": "unknown"}
    first = text.split("\n\n")[0]   # the first processor's entry
    fields = {k.strip(): v.strip() for k, v in (line.split(":", 1) for line in first.splitlines() if ":" in line)}
    flags, vendor = set(fields.get("flags", "").split()), fields.get("vendor_id", "unknown")
    isa = next((name for name, flag in (("avx512", "avx512f"), ("avx2", "avx2"), ("avx", "avx")) if flag in flags),
               "none")
    return {"cpu_vendor": vendor, "cpu_isa": isa}


def fingerprint() -> dict[str, str]:
    """The code paths this process actually uses: PyTorch's CPU capability, the MKL branch,
    OpenBLAS's core type, the CPU (:func:`cpu`) and the library versions. Two runs with
    equal fingerprints and equal code are expected to give bit-identical numbers."""
    import numpy as np
    import torch
    from threadpoolctl import threadpool_info

    blas = [i for i in threadpool_info() if i.get("internal_api") == "openblas"]
    return {"torch": torch.__version__, "torch_cpu": torch.backends.cpu.get_cpu_capability(),
            "mkl_cbwr": os.environ.get("MKL_CBWR", "unset"),
            "openblas": ",".join(sorted({str(i.get("architecture")) for i in blas})) or "none",
            "numpy": np.__version__, "machine": platform.machine(), **cpu()}
