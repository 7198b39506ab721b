"""First-call latency of the numba backend: the time from a fresh process's first environment
to the end of its first step, with an empty kernel cache (cold: numba compiles every kernel the
case uses and writes the on-disk cache) and again with that cache (warm: numba loads it).

Run: ``python -m auv_formation_env.app.benchmarks.first_call``. Each figure is one fresh process
(``NUMBA_CACHE_DIR`` pointing at a new temporary directory for the cold run, the same one for
the warm run); the import of the package is timed apart.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

_PROBE = """
import json, time
start = time.perf_counter()
import numpy as np
import auv_formation_env
from auv_formation_env.environment import AUVFormationEnv
from auv_formation_env.app.benchmarks.env import _scenario
imported = time.perf_counter()
env = AUVFormationEnv("paper-homogeneous", backend="numba", **_scenario({model!r}, 10))
env.reset(seed=0)
env.step({{a: np.zeros(3) for a in env.agents}})
done = time.perf_counter()
print(json.dumps({{"import_s": imported - start, "first_step_s": done - imported}}))
"""


def measure(model: str = "fossen6dof") -> dict:
    """Cold and warm first-call figures (s) for a ParallelEnv of ``model``, N = 10."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("cold", "warm"):
            run = subprocess.run([sys.executable, "-c", _PROBE.format(model=model)], env=env,
                                 capture_output=True, text=True, check=True)
            out[label] = json.loads(run.stdout.strip().splitlines()[-1])
    return out


def main() -> None:
    for model in ("fossen6dof", "kinematic"):
        figures = measure(model)
        for label, row in figures.items():
            print(f"{model:<11} {label}: import {row['import_s']:.2f} s, environment + reset + "
                  f"first step {row['first_step_s']:.2f} s")


if __name__ == "__main__":
    main()
