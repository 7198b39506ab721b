"""Kernels read their offsets from the reference's layouts, and a layout changed in another file
never leaves a stale kernel in numba's on-disk cache (kernels/layouts.py)."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("numba")

KERNEL = '''
from numba import njit
from auv_formation_env.kernels.layouts import digest, guard
from constants import VALUE

@njit(cache=True)
def read():
    return VALUE
{guard}
print(read())
'''
GUARD = '''
guard(digest(VALUE), read)
'''


def run(folder: Path) -> str:
    out = subprocess.run([sys.executable, "kernel.py"], cwd=folder, capture_output=True,
                         text=True, check=True, env={"NUMBA_CACHE_DIR": str(folder / "cache"),
                                                     "PATH": "/usr/bin:/bin"})
    return out.stdout.strip()


@pytest.mark.parametrize("guarded", [False, True])
def test_a_layout_changed_elsewhere_recompiles_the_kernel(tmp_path, guarded):
    (tmp_path / "kernel.py").write_text(textwrap.dedent(KERNEL.format(
        guard=GUARD if guarded else "")))
    (tmp_path / "constants.py").write_text("VALUE = 1\n")
    assert run(tmp_path) == "1"
    (tmp_path / "constants.py").write_text("VALUE = 2\n")
    # Without the guard numba's cache (keyed on kernel.py alone) serves the old constant.
    assert run(tmp_path) == ("2" if guarded else "1")


def test_the_kernels_caches_are_stamped_with_todays_layouts():
    from auv_formation_env.kernels import (
        assembly,
        metrics,
        observation_build,
        point,
        torpedo_derivative,
        torpedo_step,
    )
    from auv_formation_env.kernels.layouts import stamp_path

    for module, kernel in ((assembly, assembly.advance), (metrics, metrics.outcome),
                           (observation_build, observation_build.build), (point, point.step),
                           (torpedo_derivative, torpedo_derivative.derivative),
                           (torpedo_step, torpedo_step.step)):
        assert stamp_path(kernel).read_text().strip() == str(module.LAYOUT_DIGEST)


def test_importing_a_kernel_module_compiles_nothing(tmp_path):
    """The guard reads and writes a stamp file; it never compiles (an import stays cheap)."""
    code = ("import auv_formation_env.kernels.torpedo_step, auv_formation_env.kernels.point, "
            "auv_formation_env.kernels.metrics")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300,
                   env={"NUMBA_CACHE_DIR": str(tmp_path), "PATH": "/usr/bin:/bin"})
    assert not list(tmp_path.rglob("*.nbc"))
    assert len(list(tmp_path.rglob("*.layout-digest"))) == 4  # torpedo_step imports its derivative


def test_the_observation_kernel_offsets_are_the_layouts():
    from auv_formation_env.kernels import observation_build as k
    from auv_formation_env.task.observation import ObservationLayout

    layout = ObservationLayout(3)
    own, slot = layout.own, layout.slot
    assert (k.OWN_SIZE, k.SLOT_SIZE) == (layout.own_size, layout.slot_size)
    assert k.S_REF_VELOCITY == slot["reference_velocity_at_send"].start
    assert k.O_REF_ACCELERATION == own["reference_acceleration"].start
