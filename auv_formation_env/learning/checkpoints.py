"""A training run's model files: saving a model with its normalisation statistics, finding the
newest checkpoint to resume from, and freezing all but the value function (value warm-up)."""

from __future__ import annotations

from pathlib import Path


def save_model(model, path: Path) -> None:
    model.save(str(path))
    normaliser = model.get_vec_normalize_env()
    if normaliser is not None:
        normaliser.save(str(path.with_suffix(".pkl")))


def newest_checkpoint(folder: Path) -> Path | None:
    found = sorted(folder.glob("step_*.zip"))
    return found[-1] if found else None


def freeze_policy(model, frozen: bool) -> None:
    """Freeze (or free) everything but the value function: no gradient, so Adam leaves it as
    is. The value function is its head and, unshared (``--no-share-extractor``), its own
    features extractor; a shared extractor is the policy's and freezes with it."""
    policy = model.policy
    own = () if policy.share_features_extractor else policy.vf_features_extractor.parameters()
    value = {id(p) for p in (*policy.mlp_extractor.value_net.parameters(),
                             *policy.value_net.parameters(), *own)}
    for parameter in policy.parameters():
        if id(parameter) not in value:
            parameter.requires_grad_(not frozen)


def run_provenance(script: Path, argv: list[str] | None) -> dict:
    """The command as run from the repository root, the git commit and the library versions."""
    import subprocess
    import sys

    import stable_baselines3
    import torch

    root = script.resolve().parents[1]
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, text=True,
                                capture_output=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=root, text=True, capture_output=True).stdout.strip()
        commit += " (with uncommitted changes)" if dirty else ""
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown (not a git checkout)"
    words = sys.argv[1:] if argv is None else list(argv)
    command = " ".join(["python", f"{script.parent.name}/{script.name}", *words])
    return {"command": command, "git_commit": commit,
            "python": sys.version.split()[0], "torch": torch.__version__,
            "stable_baselines3": stable_baselines3.__version__}
