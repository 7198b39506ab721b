"""The first run's notice: with an empty numba cache, the kernels of the models a run needs are
reported cold, and ``announce`` prints one line, once, on the numba backend only."""

from __future__ import annotations

import json
import os
import subprocess
import sys

PROBE = """
import io, json
from auv_formation_env.kernels.first_run import announce, cold_models
stream = io.StringIO()
first = announce("auv-formation simulate", ["kinematic", "fossen6dof"], "numba", stream)
again = announce("auv-formation simulate", ["fossen6dof"], "numba", stream)
numpy = announce("auv-formation simulate", ["kinematic"], "numpy", stream)
print(json.dumps({"cold": cold_models(["double_integrator", "kinematic", "fossen6dof"]),
                  "first": first, "again": again, "numpy": numpy,
                  "printed": stream.getvalue()}))
"""


def test_an_empty_cache_is_announced_once_on_the_numba_backend(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                         text=True, timeout=300, check=True)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["cold"] == ["point", "fossen6dof"]  # the point models share one set
    assert result["printed"].count("\n") == 1 and result["printed"].strip() == result["first"]
    assert "point-model and 6-DoF kernels" in result["first"]
    assert "first run only" in result["first"]
    assert result["again"] is None and result["numpy"] is None
    assert not (tmp_path / "cache").exists() or not any((tmp_path / "cache").rglob("*.nbc"))
