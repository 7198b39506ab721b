"""Optional parts say how to install what they miss, right for a checkout and for a wheel, and
``bench --peers`` finds MPE2's simple_spread in mpe2 1.1 (``_v3``) and 1.2 (``_v4``)."""

import sys
import types

import pytest

from auv_formation_env import extras
from auv_formation_env.app.benchmarks import peers


def test_the_install_hint_matches_the_install(monkeypatch):
    assert extras.is_checkout()  # the suite runs from the source tree
    root = extras.Path(extras.__file__).resolve().parents[1]
    assert extras.install_command("train") == f"pip install -e '{root}[train]'"
    monkeypatch.setattr(extras, "is_checkout", lambda: False)  # as from a wheel
    assert extras.missing_extra("auv_formation_env.torchrl", "torchrl") == (
        "auv_formation_env.torchrl needs the 'torchrl' extra: "
        "pip install 'auv-formation-env[torchrl]'")


def test_a_ppo_policy_without_sb3_names_the_train_extra(monkeypatch, tmp_path):
    from auv_formation_env.app.policies import resolve_policy
    from auv_formation_env.validation import InputError

    (tmp_path / "model.zip").write_bytes(b"")
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    monkeypatch.setattr(extras, "is_checkout", lambda: False)
    with pytest.raises(InputError, match=r"^policy: PPO models need stable-baselines3; .*"
                                         r"pip install 'auv-formation-env\[train\]'$"):
        resolve_policy(f"ppo:{tmp_path}", 4, 2.0)


@pytest.mark.parametrize("versions", [(3,), (4,), (3, 4)])
def test_bench_peers_finds_simple_spread_of_either_mpe2(monkeypatch, versions):
    package = types.ModuleType("mpe2")
    monkeypatch.setitem(sys.modules, "mpe2", package)
    for v in (3, 4):
        monkeypatch.delitem(sys.modules, f"mpe2.simple_spread_v{v}", raising=False)
    for v in versions:
        module = types.ModuleType(f"mpe2.simple_spread_v{v}")
        monkeypatch.setitem(sys.modules, module.__name__, module)
    assert peers.simple_spread().__name__ == f"mpe2.simple_spread_v{max(versions)}"


def test_bench_peers_without_mpe2_says_so(monkeypatch):
    monkeypatch.setitem(sys.modules, "mpe2", None)
    assert peers.simple_spread() is None
