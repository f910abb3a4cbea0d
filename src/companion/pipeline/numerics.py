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

import math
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
    OpenBLAS's core type, the CPU (:func:`cpu`) and the library versions. What of it
    decides the numbers is :func:`identity`."""
    import numpy as np
    import torch
    from threadpoolctl import threadpool_info

    blas = [i for i in threadpool_info() if i.get("internal_api") == "openblas"]
    return {"torch": torch.__version__, "torch_cpu": torch.backends.cpu.get_cpu_capability(),
            "mkl_cbwr": os.environ.get("MKL_CBWR", "unset"),
            "openblas": ",".join(sorted({str(i.get("architecture")) for i in blas})) or "none",
            "numpy": np.__version__, "machine": platform.machine(), **cpu()}


def mkl_path(vendor: str, isa: str) -> str:
    """The vector extension MKL's kernels use on a CPU of ``vendor`` whose widest extension
    is ``isa``: MKL, left unpinned (:data:`PINS`), dispatches by the extension on Intel's
    CPUs (AVX-512 kernels on an AVX-512 Xeon) and takes its AVX2 path at most on other
    vendors' (measured: an AMD EPYC with AVX-512 trained the same experts, bit for bit, as
    an AMD EPYC without it)."""
    if vendor == "AuthenticAMD" and isa in ("avx512", "avx2"):
        return "avx2"
    return isa   # Intel's and any other vendor's: by the extension, to be safe


IDENTITY = ("torch", "torch_cpu", "openblas", "mkl", "mkl_cbwr", "numpy", "machine")
"""the fields of :func:`identity`: what changes the numbers a seeded run gives"""


def identity(fp: dict | None = None) -> dict[str, str]:
    """The numerics identity of a fingerprint (this process's by default): the fields that
    change results, :data:`IDENTITY`. PyTorch's CPU capability and OpenBLAS's core are the
    kernels those libraries run (pinned, so a CPU flag they do not use changes nothing);
    ``mkl`` is MKL's path (:func:`mkl_path`), which depends on the vendor; the library
    versions and the architecture complete it. Raw CPU flags are not part of it: two
    machines with equal identities run the same kernels and give the same draws, up to
    :data:`RTOL` (NumPy's own SIMD loops may still sum in another order)."""
    fp = fingerprint() if fp is None else fp
    out = {k: str(fp.get(k, "unknown")) for k in IDENTITY if k != "mkl"}
    out["mkl"] = mkl_path(str(fp.get("cpu_vendor", "unknown")), str(fp.get("cpu_isa", "unknown")))
    return {k: out[k] for k in IDENTITY}


def kind(fp: dict | None = None) -> str:
    """The name of a numerics identity, as results files carry it: ``<vendor>-<MKL's
    extension>`` (``AuthenticAMD-avx2``, ``GenuineIntel-avx512``), followed by the PyTorch
    capability or OpenBLAS core where either is not the one :data:`PINS` asks for (a user's
    own setting, e.g. ``ATEN_CPU_CAPABILITY=default``: ``...-torch_default``). Two
    fingerprints of one kind can still differ in library versions: :func:`identity` decides."""
    fp = fingerprint() if fp is None else fp
    ident = identity(fp)
    name = f"{fp.get('cpu_vendor', 'unknown')}-{ident['mkl']}"
    if ident["torch_cpu"].lower() not in (PINS["ATEN_CPU_CAPABILITY"], "unknown"):
        name += f"-torch_{ident['torch_cpu'].lower()}"
    if ident["openblas"] not in (PINS["OPENBLAS_CORETYPE"], "unknown", "none"):
        name += f"-blas_{ident['openblas'].lower()}"
    return name


RTOL = 1e-9
"""relative tolerance within which two numbers of one numerics identity are the same
number: nine significant digits, where the book prints at most four and its narrowest
interval is about a thousandth wide. Under one identity the seeded pipeline repeats
itself to the last bit or, where NumPy's own SIMD loops pick another width, to the last
one or two digits (measured: 29 of 208 headline numbers, AVX-512 against AVX2)."""
ATOL = 1e-12
"""absolute tolerance beside :data:`RTOL`, for numbers at or near zero"""


def same_number(a: float, b: float) -> bool:
    """Whether ``a`` and ``b`` are the same number by :data:`RTOL` and :data:`ATOL` (two
    NaNs are; a NaN and a number are not)."""
    if a is None or b is None:
        return a is b
    a, b = float(a), float(b)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= ATOL + RTOL * max(abs(a), abs(b))


def disagreement(a, b, path: str = "") -> str | None:
    """Where two results of one numerics identity differ, or None if they agree: nested
    dicts and lists compared item by item, numbers by :func:`same_number`, everything else
    exactly. A ``numerics`` entry is compared by its :func:`identity`. The answer names
    the first differing entry (``table2/mu_0/l_k: -2.1 against -2.0``)."""
    if isinstance(a, dict) and isinstance(b, dict):
        if path.rsplit("/", 1)[-1] == "numerics":
            return None if identity(a) == identity(b) else f"{path}: numerics {kind(a)} against {kind(b)}"
        for key in sorted(set(a) | set(b), key=str):
            if key not in a or key not in b:
                return f"{path}/{key}: present in only one" if path else f"{key}: present in only one"
            found = disagreement(a[key], b[key], f"{path}/{key}" if path else str(key))
            if found:
                return found
        return None
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return f"{path}: {len(a)} entries against {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            found = disagreement(x, y, f"{path}/{i}")
            if found:
                return found
        return None
    numeric = (int, float)
    if isinstance(a, numeric) and isinstance(b, numeric) and not isinstance(a, bool) and not isinstance(b, bool):
        return None if same_number(a, b) else f"{path}: {a!r} against {b!r}"
    return None if a == b else f"{path}: {a!r} against {b!r}"
