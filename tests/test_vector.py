"""The compiled kernels' vector width (ridetherm._vector): chosen before numba loads, never
overriding numba's own settings, and without effect on the numbers."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import llvmlite.binding as ll
import pytest

PROBE = """
import json, os, sys
{pre}
import ridetherm
from ridetherm._vector import VECTOR_WIDTH
out = {{"width": VECTOR_WIDTH, "features": os.environ.get("NUMBA_CPU_FEATURES", "")}}
if {run}:
    import numpy as np
    from ridetherm.batch import simulate_summaries
    from ridetherm.presets import MASSES, paper_chain
    from ridetherm.scenario import build, paper_scenario
    from ridetherm.simulate import Case
    s = paper_scenario("ice")
    short = s.solver.model_copy(update={{"steps": 300}})
    case, solver = build(s.model_copy(update={{"solver": short}}))
    cases = [Case(paper_chain(MASSES["ice"], {{"x9": v}}), case.road, case.force)
             for v in np.linspace(3e3, 9e3, 70)]
    r = simulate_summaries(cases, solver)
    out["rms"] = r.rms.tolist()
    out["energy"] = r.energy.tolist()
print(json.dumps(out))
"""


def _probe(env: dict[str, str], pre: str = "", run: bool = False) -> dict:
    full = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_CPU", "RIDETHERM_"))}
    full.update(env)
    res = subprocess.run(
        [sys.executable, "-c", PROBE.format(pre=pre, run=run)],
        env=full, capture_output=True, text=True, check=True, timeout=600,
    )  # fmt: skip
    return json.loads(res.stdout.strip().splitlines()[-1])


AVX512 = ll.get_host_cpu_features().get("avx512f", False)


def test_256_keeps_llvm_default_and_numba_settings_are_respected():
    r = _probe({"RIDETHERM_VECTOR_WIDTH": "256"})
    assert r["features"] == "" and "RIDETHERM_VECTOR_WIDTH=256" in r["width"]
    r = _probe({"NUMBA_CPU_FEATURES": "+avx2"})
    assert r["features"] == "+avx2" and "numba's own" in r["width"]
    r = _probe({}, pre="import numba")
    assert r["features"] == "" and "numba was imported before ridetherm" in r["width"]
    r = _probe({"RIDETHERM_VECTOR_WIDTH": "wide"})
    assert r["features"] == "" and "'wide' is not one of auto, 256, 512" in r["width"]


@pytest.mark.skipif(not AVX512, reason="the host has no AVX-512")
def test_wide_vectors_do_not_change_a_single_bit():
    wide = _probe({"RIDETHERM_VECTOR_WIDTH": "512"}, run=True)
    assert wide["features"].endswith(",-prefer-256-bit") and wide["width"].startswith("512-bit")
    narrow = _probe({"RIDETHERM_VECTOR_WIDTH": "256"}, run=True)
    assert narrow["rms"] == wide["rms"] and narrow["energy"] == wide["energy"]
