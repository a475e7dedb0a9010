"""Gridworlds: maps drawn in `grid { ... }` blocks, their facts, dynamics, simulator, pictures.

Owns: decoding a map into a `World` and plain `(predicate, args, span)` facts, the shipped
dynamics (`dynamics.crl`, ordinary crl rules), a simulator that knows nothing of rules,
and text and SVG pictures.
Does not own: parsing `.crl` files, clauses or evaluation; this package sits below
`crl.program` and imports nothing from crl but `crl.errors`.

Invariant: the dynamics and the simulator agree on every world (the tests check both
against an independent breadth-first search).
"""

from __future__ import annotations

from pathlib import Path

from crl.grid.decode import VOCABULARY, cell_facts, changed_facts, decode, facts, redraw, relations
from crl.grid.render import events, moves_of, render_svg, render_text
from crl.grid.simulator import REASONS, Replay, Simulator, State
from crl.grid.world import DIRECTIONS, MOVES, World

_DYNAMICS = Path(__file__).with_name("dynamics.crl")
"""The shipped dynamics, beside this module (a file, not read through importlib.resources, which
imports ~20 ms of modules that a run needs for nothing else)."""

DYNAMICS_PARTS = ("reach", "plan")
"""The parts of `dynamics.crl`: the monotone knowledge Gamma, and the search over states."""


def dynamics_path() -> str:
    """The file name of the shipped dynamics, for messages and proof sources."""
    return str(_DYNAMICS)


def dynamics_source(parts: tuple[str, ...] = DYNAMICS_PARTS) -> str:
    """The text of the shipped dynamics, or of some of its parts.

    Each part starts at a line `% Part NAME: ...`; text before the first part (the header
    comment) is always kept. Lines of parts left out become blank, so line numbers of the
    rules kept still match the file.

    >>> "goal_reached :-" in dynamics_source(("reach",)), "plan_goal" in dynamics_source(("reach",))
    (True, False)
    """
    unknown = set(parts) - set(DYNAMICS_PARTS)
    if unknown:
        raise ValueError(f"unknown dynamics part(s) {sorted(unknown)}: the parts are {DYNAMICS_PARTS}")
    text = _DYNAMICS.read_text(encoding="utf-8")
    out, keep = [], True
    for line in text.split("\n"):
        if line.startswith("% Part "):
            keep = line[len("% Part "):].split(":")[0].strip() in parts
        out.append(line if keep else "")
    return "\n".join(out)


__all__ = [
    "DIRECTIONS", "DYNAMICS_PARTS", "MOVES", "REASONS", "VOCABULARY", "Replay", "Simulator", "State", "World",
    "cell_facts", "changed_facts", "decode", "dynamics_path", "dynamics_source", "events", "facts", "moves_of", "redraw",
    "relations", "render_svg", "render_text",
]
