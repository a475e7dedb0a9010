"""What `crl plan` spends after its search, phase by phase, in one process: CPU milliseconds, medians.

    nice python benchmarks/plan_phases.py WORLD.crl --repeat 9

The search runs once; then each phase runs `--repeat` times on its result and its median CPU
time is shown: the proof's extraction, reading the plan off it, the replay in the simulator, the
text `crl plan` prints, a fresh extraction with its JSON (substitutions rebuilt, if a checkout
defers them), and the JSON with the proof file's text. Phases timed in one process show changes
of a few milliseconds that a shared machine's load hides in whole processes; run it for two
checkouts (PYTHONPATH) to compare them.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import time

from crl import api, collector
from crl.engine import evaluate
from crl.grid import Simulator
from crl.proof import extract

plan_module = importlib.import_module("crl.planning.plan")  # `crl.planning.plan` is also the function


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("world")
    parser.add_argument("--repeat", type=int, default=9)
    args = parser.parse_args()
    program = api.load(args.world)
    with collector.paused():
        model = evaluate(program, goals=["plan_goal"], stop_when="plan_goal", model_type=plan_module.SearchModel)
        world = plan_module.with_rules(plan_module.world_of(program), model)
        goal = min(model.facts("plan_goal"))
        proof = extract(model, "plan_goal", goal)
        result = plan_module.read_plan(world, proof)
        result.replay = Simulator(world).replay(result.moves)
        phases = {
            "extract": lambda: extract(model, "plan_goal", goal),
            "read_plan": lambda: plan_module.read_plan(world, proof),
            "replay": lambda: Simulator(world).replay(result.moves),
            "text": lambda: api.plan_text(result),
            "extract+JSON": lambda: extract(model, "plan_goal", goal).to_json(),
            "JSON+file": lambda: api.proof_file_text(proof.to_json()),
        }
        print(f"{args.world}: {result.length} moves, {proof.steps} proof steps, "
              f"{len(result.replay.invalid)} invalid actions in the replay")
        for name, run in phases.items():
            times = []
            for _ in range(args.repeat):
                started = time.process_time()
                run()
                times.append(time.process_time() - started)
            print(f"{name:>12}: {statistics.median(times) * 1000:7.1f} ms")


if __name__ == "__main__":
    main()
