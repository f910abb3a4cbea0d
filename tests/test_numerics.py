"""The pinned floating-point code paths: set (by companion.pipeline.session.start) before
NumPy and PyTorch load, a user's own setting wins, and the fingerprint reports the paths
the process really runs."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys

import pytest

from companion.pipeline import numerics, priority

KEYS = (*numerics.PINS, "MKL_CBWR")
PROBE = ("import json; from companion.pipeline import numerics, session; session.start(); import torch; "
         "print(json.dumps({'env': {k: __import__('os').environ.get(k) for k in (*numerics.PINS, 'MKL_CBWR')}, "
         "'fp': numerics.fingerprint()}))")


def _run(extra: dict[str, str]) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in KEYS} | extra
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_started_session_pins_every_path():
    d = _run({})
    assert d["env"] == {**numerics.PINS, "MKL_CBWR": None}
    assert d["fp"]["torch_cpu"] == "AVX2" and d["fp"]["mkl_cbwr"] == "unset"   # MKL is left alone
    assert d["fp"]["openblas"] == "Haswell"


def test_a_users_setting_wins_and_shows_in_the_fingerprint():
    d = _run({"MKL_CBWR": "COMPATIBLE", "ATEN_CPU_CAPABILITY": "default"})
    assert d["env"]["MKL_CBWR"] == "COMPATIBLE" and d["env"]["OPENBLAS_CORETYPE"] == "Haswell"
    assert d["fp"]["mkl_cbwr"] == "COMPATIBLE" and d["fp"]["torch_cpu"] == "DEFAULT"


def test_the_fingerprint_names_the_libraries():
    fp = numerics.fingerprint()
    assert {"torch", "torch_cpu", "mkl_cbwr", "openblas", "numpy", "machine"} <= set(fp)


# ---- the session's other setting: a niced kernel stays niced -----------------------------

AUTOGROUP = "/proc/self/autogroup"
NICE_PROBE = ("import os; from companion.pipeline import session; session.start(); "
              "print(os.nice(0), repr(open('/proc/self/autogroup').read()))")


def _own_group_nice() -> int | None:
    with open(AUTOGROUP) as f:
        return priority.autogroup_nice(f.read())


def _niced_import(new_session: bool) -> tuple[int, int | None]:
    out = subprocess.run([sys.executable, "-c", NICE_PROBE], capture_output=True, text=True,
                         check=True, start_new_session=new_session, preexec_fn=lambda: os.nice(5))
    niceness, text = out.stdout.strip().split(" ", 1)
    return int(niceness), priority.autogroup_nice(ast.literal_eval(text))


def test_the_autogroup_reader_knows_the_default_group():
    assert priority.autogroup_nice("/autogroup-42 nice 7\n") == 7
    assert priority.autogroup_nice("") is None


@pytest.mark.skipif(not os.path.exists(AUTOGROUP), reason="this kernel has no autogroups")
def test_a_niced_session_leader_nices_its_autogroup_and_leaves_a_shared_one_alone():
    niceness, group = _niced_import(new_session=True)      # as Jupyter starts a kernel
    assert niceness > 0 and group == niceness             # a new session has a group of its own
    ours = _own_group_nice()                               # None in the default group
    assert _niced_import(new_session=False)[1] == ours     # this session's group is untouched
    assert _own_group_nice() == ours
