"""Re-planning after small edits of a world, repairing only what the edit changes.

Owns: `Replanner`: plan once, keeping the search as a maintained model (crl/engine/maintain.py);
after an edit of some cells, turn the edit into the grid facts it adds and removes, update the
model, and read the new plan off it. It owns its `Lemmas` (the proof steps built so far,
crl/proof/extract.py), which it passes to every extraction, and its own copy of the edited
program; the `Maintained` search owns the program it keeps up to date, which is not touched here.

Why that is exact and cheap. The search is semi-naive evaluation of the dynamics stopped at
the first `plan_goal`; a state's rank in it is its breadth-first distance, and the maintained
model keeps every rank and every recorded derivation exactly as an evaluation of the edited
world from scratch would have them (up to the choice between derivations of equal rank). The
update does work only for the facts whose rank or derivation the edit changes: an edit far
from every shortest path to the goal costs a few probes, one that opens a shortcut re-ranks
the states the shortcut brings closer, at about twice the cost per state of a search from scratch. Lemmas (proof steps) are reused for every fact whose
derivation is unchanged. Reading the plan (extracting its proof, replaying it in the
simulator) costs its length, as it does from scratch.
"""

from __future__ import annotations

import copy
import dataclasses
import time

from crl.engine.maintain import Maintained
from crl.grid import Simulator, changed_facts, redraw
from crl.program import Program
from crl.proof import Lemmas, Proof
from crl.syntax import nodes as n

from crl.planning.plan import Plan, check_replay, plan_of_model, with_rules, world_of


class Replanner:
    """Plan a world, then re-plan it after edits, repairing only what the edits change.

    >>> import crl
    >>> r = Replanner(crl.parse("grid {\\n######\\n#S..G#\\n#....#\\n######\\n}\\n"))
    >>> r.plan.length, r.edit({(2, 1): "#"}).length, r.edit({(2, 1): "."}).length
    (3, 5, 3)
    """

    def __init__(self, program: Program):
        self.world = world_of(program)
        self._lemmas: Lemmas = {}
        self._proved: set = set()
        self._proved_for = None
        self.plan: Plan | None = None
        started = time.perf_counter()
        self._maintained = Maintained(program, goals=["plan_goal"], stop_when="plan_goal")
        self.search_seconds = time.perf_counter() - started  # the search alone, without reading the plan
        self.program = program
        self.plan = self._read(started)

    @property
    def repaired(self) -> int:
        """How many facts the last update settled or removed (its work, against `plan.states`)."""
        return self._maintained.work

    def edit(self, cells: dict[tuple[int, int], str]) -> Plan:
        """Change map characters (`{(x, y): "#"}`, `"."`, a key or door letter, ...) and re-plan."""
        started = time.perf_counter()
        world = redraw(self.world, cells)
        add, remove = changed_facts(self.world, world, cells, self.program.arities)
        t0 = time.perf_counter()
        self._maintained.update(add=add, remove=remove)
        self.search_seconds = time.perf_counter() - t0
        program = copy.copy(self._maintained.program)  # the same rules and facts, with the edited map
        program.world = world
        program.items = _redrawn(self.program.items, world)
        self.program, self.world = program, world
        self.plan = self._read(started)
        return self.plan

    def _read(self, started: float) -> Plan:
        model = self._maintained.model
        previous = self.plan
        if previous is not None and previous.solvable and self._still_proved(previous, model):
            # No fact of the previous proof changed rank, presence or derivation, and the goal
            # is the only one: the same proof, in the edited model, is the plan's proof again.
            # Only the replay (the simulator's witness that no action is invalid) is redone.
            world = with_rules(world_of(self.program), model)
            proof = Proof(model, previous.proof.nodes)
            plan = dataclasses.replace(previous, world=world, proof=proof, steps=list(previous.steps),
                                       replay=Simulator(world).replay(previous.moves), states=model.count("at"))
            check_replay(plan)
            plan.seconds = time.perf_counter() - started
            return plan
        # Lemmas of the previous world stay valid for every fact whose derivation is unchanged;
        # extraction checks that for each one it reuses.
        return plan_of_model(self.program, model, started, self._lemmas)

    def _still_proved(self, previous: Plan, model) -> bool:
        goal = previous.proof.goal
        touched = self._maintained.touched
        if model.count("plan_goal") != 1 or not model.contains(goal.pred, goal.args):
            return False
        if self._proved_for is not previous.proof:  # the facts of a proof, gathered once per proof
            self._proved = {(node.pred, node.args) for node in previous.proof.nodes}
            self._proved_for = previous.proof
        return self._proved.isdisjoint(touched)


def _redrawn(items, world):
    """The program's items with its grid block showing the edited map, so that it can be built again."""
    if items is None:
        return None
    text = "\n".join(world.drawing) + "\n"
    return [dataclasses.replace(item, text=text) if isinstance(item, n.GridBlock) else item for item in items]
