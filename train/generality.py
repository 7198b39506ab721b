"""The generality checks of a learned policy against the analytical ones: scenario files for every
registered formation shape but line-abreast with 4 and 6 followers, and for teams of 10 and 16
followers on random graphs, written as TOML for ``auv-formation evaluate --scenarios``.

    python train/generality.py --out runs/generality
    auv-formation evaluate --scenarios runs/generality/*.toml --delays 0.5 \\
        --topologies ring star random --policies ppo-generalist predictor paper-consensus \\
        --seed-list 1000 ... 1019 --out runs/generality/eval
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from auv_formation_env.task.formation import SHAPES
from auv_formation_env.task.scenario import get_scenario, save_toml


def scenarios(base: str = "paper-homogeneous") -> dict[str, object]:
    """Name -> Scenario: ``shape-<shape>-<n>`` for each registered shape but line_abreast and n
    of 4 and 6 (K = n, so any graph fits), and ``team-<n>`` (line abreast) for n of 10 and 16."""
    out = {}
    for shape in SHAPES.names():
        if shape == "line_abreast":
            continue
        for n in (4, 6):
            name = f"shape-{shape.replace('_', '-')}-{n}"
            out[name] = dataclasses.replace(get_scenario(
                base, n_followers=n, neighbour_slots=n, formation={"shape": shape},
                topology={"kind": "ring"}), name=name)
    for n in (10, 16):
        name = f"team-{n}"
        out[name] = dataclasses.replace(get_scenario(
            base, n_followers=n, neighbour_slots=n, topology={"kind": "random"}), name=name)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--base", default="paper-homogeneous")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, scenario in scenarios(args.base).items():
        save_toml(scenario, args.out / f"{name}.toml")
        print(args.out / f"{name}.toml")


if __name__ == "__main__":
    main()
