"""How a protocol's layouts treat the expert and a blind policy, on the tuning seeds (choosing a design).

    python -m research.protocol2_design --protocol 2 --seeds 20 --out results/protocol2/design

Per task: the scripted expert on the first SEEDS tuning seeds, and the mean of the expert's
actions over 32 demonstration seeds (nominal, no noise) replayed open loop on the same tuning seeds
(the blind floor). Writes OUT.json and prints a line per task. For choosing a layout design only:
the reported floors use `mgu eval` on the evaluation seeds (results/protocol2.md).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

DEMOS = 32  # demonstration seeds per task averaged into the blind plan


def expert_episode(env, seed: int) -> tuple[bool, list[np.ndarray]]:
    """The expert on (env's task, seed): its success and its actions (fewer if it cannot plan)."""
    from kitchen_sim import constants as C
    from kitchen_sim.experts import ScriptedExpert
    from kitchen_sim.kinematics import UnreachableError

    env.reset(seed=seed)
    expert, actions, info = ScriptedExpert(env.task, env.physics, env.layout), [], {"is_success": False}
    try:
        for _ in range(C.EPISODE_STEPS):
            actions.append(expert.act())
            _, _, terminated, _, info = env.step(actions[-1])
            expert.observe()
            if terminated:
                break
    except UnreachableError:
        return False, actions
    return bool(info["is_success"]) and len(actions) == C.EPISODE_STEPS, actions


def replay(env, seed: int, plan: np.ndarray) -> bool:
    """`plan` (T, 5) replayed open loop on (env's task, seed): its success."""
    env.reset(seed=seed)
    info = {"is_success": False}
    for action in plan:
        _, _, terminated, _, info = env.step(action)
        if terminated:
            break
    return bool(info["is_success"])


def measure(task: str, protocol: int, seeds_per_task: int) -> dict:
    from kitchen_sim import seeds
    from kitchen_sim.env import KitchenEnv

    env = KitchenEnv(task, protocol=protocol)
    demos = [a for ok, a in (expert_episode(env, s) for s in seeds.DEMO.seeds(task, DEMOS)) if ok]
    plan = np.mean(demos, axis=0)
    tuning = seeds.TUNING.seeds(task, seeds_per_task)
    expert = sum(expert_episode(env, s)[0] for s in tuning)
    blind = sum(replay(env, s, plan) for s in tuning)
    env.close()
    return {"expert": expert, "blind": blind, "seeds": seeds_per_task, "demos_solved": len(demos), "demo_seeds": DEMOS}


def main(argv: list[str] | None = None) -> int:
    from benchmarks.cli.args import positive_int, protocol_arg
    from kitchen_sim import constants as C

    parser = argparse.ArgumentParser(prog="python -m research.protocol2_design", description=__doc__.split("\n")[0])
    parser.add_argument("--protocol", type=protocol_arg, default=2)
    parser.add_argument("--seeds", type=positive_int, default=20, help="tuning seeds per task (default 20)")
    parser.add_argument("--tasks", nargs="+", choices=C.TASK_NAMES, default=list(C.TASK_NAMES))
    parser.add_argument("--out", type=Path, required=True, help="prefix: writes OUT.json")
    args = parser.parse_args(argv)
    result = {"command": "python -m research.protocol2_design " + " ".join(sys.argv[1:] if argv is None else argv),
              "protocol": args.protocol, "tasks": {}}
    for task in args.tasks:
        result["tasks"][task] = measure(task, args.protocol, args.seeds)
        print(task, result["tasks"][task], flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
