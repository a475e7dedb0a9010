"""Uncertain input -> the set W of possible worlds, each an ordinary list of items.

Owns: reading the forms of uncertainty (`one_of { ... }` among facts, a legend character
`legend "?" one_of("#", ".")` whose every cell is one of several map characters, and
`legend "s" one_cell("S", ".")`: exactly one of its cells is the first character, e.g. an unknown
start among several cells, the others the second),
counting W, refusing past `MAX_WORLDS`, and naming each world by its choices.
Does not own: building a world's program (`crl.program.build` does, one world at a time) or
any reasoning across worlds (crl/planning/conformant.py, crl/api.py).

Invariant: world `i` is the mixed-radix number `i` over the choices in source order (`one_of`
blocks first, then the `?` cells row by row); its items are the program's items with each
`one_of` replaced by the facts of its chosen alternative and each uncertain cell drawn as its
chosen character, so a world is exactly a program without uncertainty.
"""

from __future__ import annotations

from dataclasses import replace

from crl.errors import CrlError, Frozen, WorldError, frozen
from crl.syntax import nodes as n

MAX_WORLDS = 8192
"""The most possible worlds crl reasons about: every world is evaluated (and proved) on its own."""


@frozen
class Choice(Frozen):
    """One uncertain input: its options (each a list of items to add, or a map character) and their names."""

    names: tuple[str, ...]
    span: object
    facts: tuple[tuple[n.Rule, ...], ...] = ()   # one_of: the facts of each alternative
    cell: tuple[int, int] | None = None          # an uncertain map cell (x, y)
    chars: tuple[str, ...] = ()                  # ... and the characters it may be
    drawn: tuple = ()                            # one_cell: per option, the ((x, y), char) of every cell

    def __init__(self, names: tuple[str, ...], span: object, facts: tuple[tuple[n.Rule, ...], ...] = (),
                 cell: tuple[int, int] | None = None, chars: tuple[str, ...] = (), drawn: tuple = ()):
        own = self.__dict__
        own["names"], own["span"], own["facts"], own["cell"], own["chars"], own["drawn"] = \
            names, span, facts, cell, chars, drawn

    @property
    def on_map(self) -> bool:
        return self.cell is not None or bool(self.drawn)


class Worlds:
    """The possible worlds of a program with uncertain input.

    >>> from crl.syntax.parse import parse_text
    >>> w = possible_worlds(list(parse_text("one_of { k(1); k(2) } one_of { d(a); d(b), e }").items))
    >>> len(w), w.choices(3)
    (4, ['k(2)', 'd(b), e'])
    """

    def __init__(self, items: list[n.Item], choices: list[Choice]):
        self.base = items
        self.options = choices
        self.first = None  # world 0's Program, set by `build`: every other world shares its rules
        self._facts0 = None

    def __len__(self) -> int:
        count = 1
        for choice in self.options:
            count *= len(choice.names)
        return count

    def picks(self, index: int) -> list[int]:
        """The option chosen by each uncertain input in world `index`."""
        out = []
        for choice in self.options:
            index, pick = divmod(index, len(choice.names))
            out.append(pick)
        return out

    def choices(self, index: int) -> list[str]:
        """World `index` named by its choices, one string per uncertain input."""
        return [choice.names[pick] for choice, pick in zip(self.options, self.picks(index))]

    def items(self, index: int) -> list[n.Item]:
        """The items of world `index`: a program without uncertainty."""
        picks = self.picks(index)
        cells = {c.cell: c.chars[p] for c, p in zip(self.options, picks) if c.cell is not None}
        for c, p in zip(self.options, picks):
            cells.update(c.drawn[p] if c.drawn else ())
        blocks = iter([c.facts[p] for c, p in zip(self.options, picks) if not c.on_map])
        out: list[n.Item] = []
        for item in self.base:
            if isinstance(item, n.OneOf):
                out.extend(next(blocks))
            elif isinstance(item, n.LegendChoice):
                continue
            elif isinstance(item, n.GridBlock) and cells:
                out.append(replace(item, text=_redraw(item.text, cells)))
            else:
                out.append(item)
        return out


    def facts(self, index: int) -> tuple[dict[str, set], object]:
        """The input facts of the uncertain predicates in world `index` (one_of facts, and the grid's
        facts when cells are uncertain), and the world's map (a `crl.grid.World`, or None)."""
        from crl.program.clauses import fold_fact
        from crl.program.program import _decode_grid, _dynamics_items, _mentioned, _starts

        items = self.items(index)
        preds = {fact.head.pred for c in self.options for alt in c.facts for fact in alt}
        out: dict[str, set] = {pred: set() for pred in preds}
        for item in items:
            if isinstance(item, n.Rule) and not item.body and item.head.pred in preds:
                out[item.head.pred].add(fold_fact(item))
        grids = [item for item in items if isinstance(item, n.GridBlock)]
        world = None
        if grids:
            legends = [item for item in items if isinstance(item, n.Legend)]
            world, rows = _decode_grid(grids[0], legends, _mentioned(_dynamics_items() + items), _starts(items))
            if any(c.on_map for c in self.options):
                for pred, found in rows.items():
                    out.setdefault(pred, set()).update(found)
        return out, world

    def named(self, index: int, make):
        """`make()`, with an error it raises saying which world it arose in (a choice may draw a
        second start, or a fact of the wrong arity)."""
        try:
            return make()
        except CrlError as exc:
            if len(self) == 1 or exc.message.startswith("in world "):
                raise
            names = ", ".join(self.choices(index)) or "no choice"
            raise type(exc)(f"in world {index + 1} ({names}): {exc.message}", exc.span, hint=exc.hint,
                            code=exc.code, notes=exc.notes) from None

    def program(self, index: int, base=None):
        """World `index` as a Program: `base` (world 0's program, or a program built from world 0's
        items plus more rules) with world `index`'s facts, sharing its rules, strata and compiled joins."""
        return self.named(index, lambda: self._program(index, base))

    def _redrawn(self, index: int):
        """World `index`'s grid facts as changes to world 0's, and its map, in time proportional to
        the uncertain cells (`crl.grid.redraw`); None when only a whole decode can tell (agents on
        the map, or a redraw that fails: the decode then raises the error with its span)."""
        from crl import grid

        first = self.first.world if self.first is not None else None
        if first is None or first.agents or not any(c.on_map for c in self.options):
            return None
        picks, picks0 = self.picks(index), self.picks(0)
        cells: dict = {}
        for c, p, p0 in zip(self.options, picks, picks0):
            if c.cell is not None and p != p0:
                cells[c.cell] = c.chars[p]
            elif c.drawn and p != p0:
                cells.update(c.drawn[p])
        try:
            world = grid.redraw(first, cells)
        except CrlError:
            return None
        arities = self.first.arities
        added, removed = grid.changed_facts(first, world, cells, {*arities, *first.symbols.values()})
        changes = {pred: (set(added.get(pred, ())), set(removed.get(pred, ()))) for pred in {*added, *removed}}
        if any(pred not in arities or any(len(row) != arities[pred][0] for row in rows[0])
               for pred, rows in changes.items()):
            return None  # a predicate only this world has
        return changes, world

    def _program(self, index: int, base=None):
        base = base if base is not None else self.first
        if index == 0:
            return base
        fast = self._redrawn(index)
        if fast is not None and all(c.on_map for c in self.options):
            out = base.with_facts(fast[0])
            return self._finish(out, index, base, fast[1])
        mine, world = self.facts(index)
        if self._facts0 is None:  # world 0's facts: every other world is told apart from them
            self._facts0 = self.facts(0)[0]
        theirs = self._facts0
        for pred in theirs:  # a grid predicate with no row in this world (no key drawn) is empty in it
            mine.setdefault(pred, set())
        for pred, rows in mine.items():
            arity = base.arities.get(pred, (None,))[0]
            if arity is None or any(len(row) != arity for row in rows):
                from crl.program.program import build

                return build(self.items(index), base.source)  # a predicate only this world has: build it whole
        out = base.with_facts({pred: (rows - theirs.get(pred, set()), theirs.get(pred, set()) - rows)
                               for pred, rows in mine.items()})
        return self._finish(out, index, base, world)

    def _finish(self, out, index: int, base, world):
        out.world = world if world is not None else base.world
        out.worlds = None
        if base.items is not None:  # what build prepended (the dynamics), this world's items, what base added
            added = len(self.first.items) - len(self.items(0))
            out.items = base.items[:added] + self.items(index) + base.items[len(self.first.items):]
        return out


def possible_worlds(items: list[n.Item]) -> Worlds | None:
    """The possible worlds of `items`, or None when nothing in them is uncertain.

    Refuses (`too_many_worlds`) a program with more than `MAX_WORLDS` worlds.
    """
    blocks = [item for item in items if isinstance(item, n.OneOf)]
    legends = [item for item in items if isinstance(item, n.LegendChoice)]
    if not blocks and not legends:
        return None
    choices = [Choice(tuple(", ".join(fact.text for fact in alt) for alt in block.alternatives), block.span,
                      facts=block.alternatives) for block in blocks]
    grids = [item for item in items if isinstance(item, n.GridBlock)]
    for entry in legends:
        if len(entry.char) != 1 or any(len(option) != 1 for option in entry.options):
            raise WorldError("an uncertain legend entry maps one character to one of several characters", entry.span,
                             hint='write e.g. legend "?" one_of("#", ".").')
        if entry.char in entry.options:
            raise WorldError(f"{entry.char!r} cannot be one of its own options", entry.span)
        if not grids:
            raise WorldError("a legend entry needs a grid block in the same program", entry.span)
        cells = _cells(grids[0].text, entry.char)
        if not cells:
            raise WorldError(f"the map has no {entry.char!r} cell", entry.span,
                             hint=f"draw {entry.char!r} where the map is uncertain, or drop the entry")
        if entry.one_cell:
            if len(entry.options) != 2:
                raise WorldError("a one_cell entry names two characters: the one cell's, and the others'", entry.span,
                                 hint='write e.g. legend "s" one_cell("S", ".") for a start in one of the s cells.')
            if len(cells) < 2:
                raise WorldError(f"one_cell needs at least two {entry.char!r} cells, the map has one", entry.span,
                                 hint=f"draw {entry.options[0]!r} there instead, or draw more {entry.char!r} cells")
            one, rest = entry.options
            choices.append(Choice(tuple(f"cell ({x}, {y}) is {one!r}" for x, y in cells), entry.span,
                                  drawn=tuple(tuple((c, one if c == pick else rest) for c in cells) for pick in cells)))
            continue
        for cell in cells:
            choices.append(Choice(tuple(f"cell ({cell[0]}, {cell[1]}) is {option!r}" for option in entry.options),
                                  entry.span, cell=cell, chars=entry.options))
    worlds = Worlds(items, choices)
    if len(worlds) > MAX_WORLDS:
        raise WorldError(f"the program has {len(worlds)} possible worlds; crl reasons about at most {MAX_WORLDS}",
                         choices[0].span, code="too_many_worlds",
                         hint="make fewer inputs uncertain, or give them fewer alternatives (docs/worlds.md)")
    return worlds


def _rows(text: str) -> tuple[list[str], int]:
    # The map's rows as crl.grid.decode reads them: the first row is the first non-blank line.
    lines = text.split("\n")
    first = 0
    while first < len(lines) and not lines[first].rstrip():
        first += 1
    return lines, first


def _cells(text: str, char: str) -> list[tuple[int, int]]:
    lines, first = _rows(text)
    return [(x, y - first) for y, line in enumerate(lines) if y >= first
            for x, c in enumerate(line) if c == char]


def _redraw(text: str, cells: dict[tuple[int, int], str]) -> str:
    lines, first = _rows(text)
    for (x, y), char in cells.items():
        row = lines[y + first]
        lines[y + first] = row[:x] + char + row[x + 1:]
    return "\n".join(lines)
