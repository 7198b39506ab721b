"""Every shipped policy (each folder of ``shipped/`` with a model.zip, found, not listed) carries
a portable ``meta.json``: the command that made it, runnable from the repository root, the git
commit, training seeds, wall time, agent-steps and whether imitation is anywhere in its history;
nothing in it names a folder of the machine it was made on."""

import json
import re

import pytest

from auv_formation_env.app.policies import SHIPPED

REQUIRED = ("command", "git_commit", "training_seeds", "wall_time_s", "agent_steps",
            "imitation", "reward_version", "validation", "selection")
#: An absolute path of some machine: a leading slash followed by a path-like word, or a home.
ABSOLUTE = re.compile(r"(^|[\s='\"(])(/(tmp|work|root|home|Users|opt|var|usr|mnt)\b|~/|[A-Z]:\\)")


def _strings(value):
    if isinstance(value, str):
        yield value
    elif isinstance(value, dict):
        for k, v in value.items():
            yield str(k)
            yield from _strings(v)
    elif isinstance(value, list):
        for v in value:
            yield from _strings(v)


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_meta_json_is_complete_and_portable(name):
    meta = json.loads((SHIPPED[name].parent / "meta.json").read_text())
    missing = [k for k in REQUIRED if k not in meta]
    assert not missing, f"{name}: meta.json lacks {missing}"
    for text in _strings(meta):
        assert not ABSOLUTE.search(text), f"{name}: an absolute path in meta.json: {text!r}"
    command = meta["command"]
    commands = command if isinstance(command, list) else [command]
    assert all(c.split()[0] in ("python", "python3", "auv-formation") or " python " in f" {c} "
               for c in commands)
    assert isinstance(meta["imitation"], (bool, str, dict))


def test_ppo_scratch_has_no_imitation_in_its_history():
    if "ppo-scratch" not in SHIPPED:
        pytest.skip("ppo-scratch is not shipped in this checkout")
    meta = json.loads((SHIPPED["ppo-scratch"].parent / "meta.json").read_text())
    assert meta["imitation"] is False
    commands = meta["command"] if isinstance(meta["command"], list) else [meta["command"]]
    assert not any("--imitate" in c or "--init-from" in c for c in commands)
