"""The numerics identity: what decides the numbers (kernels, library versions), not raw
CPU flags; and "the same number" to nine digits, the rule that the reference check and
the draws chapter share."""

from __future__ import annotations

import math

import pytest

from companion.pipeline import numerics

AMD2 = {"torch": "2.13.0+cpu", "torch_cpu": "AVX2", "openblas": "Haswell", "mkl_cbwr": "unset",
        "numpy": "2.4.6", "machine": "x86_64", "cpu_vendor": "AuthenticAMD", "cpu_isa": "avx2"}


def test_an_amd_cpu_with_avx512_is_of_the_avx2_kind():
    amd512 = dict(AMD2, cpu_isa="avx512")
    assert numerics.identity(amd512) == numerics.identity(AMD2)
    assert numerics.kind(amd512) == numerics.kind(AMD2) == "AuthenticAMD-avx2"


def test_intel_kinds_follow_mkls_extension():
    intel512 = dict(AMD2, cpu_vendor="GenuineIntel", cpu_isa="avx512")
    intel2 = dict(intel512, cpu_isa="avx2")
    assert numerics.kind(intel512) == "GenuineIntel-avx512" and numerics.kind(intel2) == "GenuineIntel-avx2"
    assert numerics.identity(intel512) != numerics.identity(intel2)
    assert numerics.identity(intel512) != numerics.identity(dict(intel512, cpu_vendor="AuthenticAMD"))


def test_other_kernels_or_versions_are_another_identity():
    default = dict(AMD2, torch_cpu="DEFAULT")   # ATEN_CPU_CAPABILITY=default
    assert numerics.kind(default) == "AuthenticAMD-avx2-torch_default"
    assert numerics.identity(default) != numerics.identity(AMD2)
    assert numerics.kind(dict(AMD2, openblas="SkylakeX")) == "AuthenticAMD-avx2-blas_skylakex"
    newer = dict(AMD2, numpy="9.9")
    assert numerics.kind(newer) == numerics.kind(AMD2) and numerics.identity(newer) != numerics.identity(AMD2)


def test_this_process_has_an_identity_of_every_field():
    ident = numerics.identity()
    assert tuple(ident) == numerics.IDENTITY and all(isinstance(v, str) and v for v in ident.values())


@pytest.mark.parametrize("a, b, same", [
    (0.123456789, 0.123456789 * (1 + 1e-12), True),     # the last digits
    (0.123456789, 0.123456789 * (1 + 1e-7), False),     # the seventh digit
    (0.0, 1e-13, True), (0.0, 1e-9, False),
    (math.nan, math.nan, True), (math.nan, 0.0, False), (math.inf, math.inf, True), (math.inf, 1e308, False),
])
def test_same_number(a, b, same):
    assert numerics.same_number(a, b) is same


def test_disagreement_names_the_first_differing_entry():
    a = {"table2": {"mu_0": {"l_k": -2.0, "E": 0.5}}, "claims": [{"verdict": "holds", "estimate": 0.1}],
         "numerics": AMD2}
    b = {"table2": {"mu_0": {"l_k": -2.0 * (1 + 1e-13), "E": 0.5}}, "claims": [{"verdict": "holds", "estimate": 0.1}],
         "numerics": dict(AMD2, cpu_isa="avx512")}
    assert numerics.disagreement(a, b) is None
    b["claims"][0]["verdict"] = "refuted"
    assert numerics.disagreement(a, b) == "claims/0/verdict: 'holds' against 'refuted'"
    b["claims"][0]["verdict"] = "holds"
    b["table2"]["mu_0"]["l_k"] = -2.1
    assert numerics.disagreement(a, b) == "table2/mu_0/l_k: -2.0 against -2.1"
    b["table2"]["mu_0"]["l_k"] = -2.0
    b["numerics"] = dict(AMD2, torch_cpu="DEFAULT")
    assert numerics.disagreement(a, b).startswith("numerics: numerics AuthenticAMD-avx2 against")
    assert numerics.disagreement([1, 2], [1]) == ": 2 entries against 1"
    assert numerics.disagreement({"x": 1}, {"y": 1}) == "x: present in only one"
