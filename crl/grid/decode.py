"""Decode a map drawn in a `grid { ... }` block into a `World`, and a world into facts.

Owns: the map alphabet (`meaning`: what each character means, the one table decoding,
redrawing and per-cell facts read), the padding rule, the `world_error`s a map can raise (each at the
file:line:col of the offending character), and the grid fact vocabulary.
Does not own: finding grid blocks in a file (the parser hands us their text and the span
of their first character) or the rules that give the facts a meaning (`dynamics.crl`).

Invariant: `facts(decode(text, origin))` depends only on the map text and the legend, and
every fact carries the span of the map character it comes from (ordinary cells share the
span of their row, so a 1000 x 1000 map needs a thousand spans, not a million).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable
from itertools import repeat

from crl import collector
from crl.errors import Span, WorldError
from crl.grid.world import _OPEN, _WALL, Cell, Walls, World, _positions

CHARACTERS = {"#": "wall", ".": "floor", "S": "start", "G": "goal"}
"""Characters with a fixed meaning besides the letters (keys a-z, doors A-Z) and the agent digits 1-9."""

RESERVED = "".join(CHARACTERS)

VOCABULARY = ("size", "cell", "wall", "floor", "start", "goal", "key", "door", "key_bit", "agent")
"""The predicates the decoder emits besides legend predicates, in the order it emits them
(`start` for a single-agent world, `agent(A, X, Y)` for each agent of a world with agents)."""

_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


def meaning(char: str, legend: dict[str, str]) -> tuple[str, object]:
    """What one map character means, as `(kind, value)`; the one table `decode`, `redraw` and
    `cell_facts` read. Kinds: "wall", "floor", "start", "goal" (value None), "key" and "door"
    (value: the key's letter), "agent" (its number), "legend" (its predicate), "none" (no meaning).

    >>> [meaning(c, {"~": "lava"}) for c in "#a B7~?"]
    [('wall', None), ('key', 'a'), ('none', None), ('door', 'b'), ('agent', 7), ('legend', 'lava'), ('none', None)]
    """
    if char in legend:
        return "legend", legend[char]
    if char in CHARACTERS:
        return CHARACTERS[char], None
    if len(char) == 1 and "1" <= char <= "9":
        return "agent", int(char)
    if len(char) == 1 and char.isascii() and char.isalpha():
        return ("key", char) if char.islower() else ("door", char.lower())
    return "none", None


def _facts_of(kind: str, value: object, cell: Cell) -> list[tuple[str, tuple]]:
    """The facts a cell of one meaning yields, besides `size` and `key_bit` (see `facts`)."""
    if kind == "wall":
        return [("wall", cell)]
    x, y = cell
    here = [("cell", cell)] if kind == "door" else [("cell", cell), ("floor", cell)]
    if kind in ("start", "goal"):
        here.append((kind, cell))
    elif kind in ("key", "door", "agent"):
        here.append((kind, (value, x, y)))
    elif kind == "legend":
        here.append((value, cell))
    return here


def decode(text: str, origin: Span, legend: dict[str, str] | None = None,
           starts: Iterable[tuple[int, Cell, Span | None]] = ()) -> World:
    """The world drawn by `text`, whose first character is at `origin` in its file.

    `starts` are agents' starts given beside the map, `(agent, cell, span)`, from facts
    `start_of(A, X, Y)`: for teams beyond the nine digits (docs/agents.md).

    Lines keep their leading characters and lose trailing whitespace; blank lines before
    the first and after the last map line are dropped; short rows are padded with walls.

    >>> from crl.errors import Source
    >>> w = decode("#####\\n#S.G#\\n####", Span(Source("w.crl", ""), 2, 1, 2, 2))
    >>> w.width, w.height, w.start, sorted(w.goals), (4, 2) in w.walls
    (5, 3, (1, 1), [(3, 1)], True)
    """
    legend = dict(legend or {})
    _check_legend(legend, origin)
    source = origin.source
    lines = [line.rstrip() for line in text.split("\n")]
    first = 0
    while first < len(lines) and not lines[first]:
        first += 1
    last = len(lines)
    while last > first and not lines[last - 1]:
        last -= 1
    if first == last:
        raise WorldError("the grid is empty", origin,
                         hint="draw the map between `grid {` and `}`, e.g. `#S.G#`")

    def line_col(i: int) -> tuple[int, int]:
        return (origin.line, origin.col) if i == 0 else (origin.line + i, 1)

    def cell_span(i: int, x: int) -> Span:
        line, col = line_col(i)
        return Span(source, line, col + x, line, col + x + 1)

    meaningful = re.compile("[^" + re.escape(RESERVED) + "A-Za-z1-9" + re.escape("".join(legend)) + "]")
    special = re.compile("[^#.]")
    rows = lines[first:last]
    width = max(len(row) for row in rows)
    height = len(rows)
    goals: list[Cell] = []
    keys: dict[Cell, str] = {}
    doors: dict[Cell, str] = {}
    cells_legend: dict[Cell, str] = {}
    spans: dict[Cell, Span] = {}
    row_spans: list[Span] = []
    start: Cell | None = None
    agents: dict[int, Cell] = {}
    with collector.paused():
        for y, row in enumerate(rows):
            i = first + y
            line, col = line_col(i)
            row_spans.append(Span(source, line, col, line, col + len(row)))
            if not row.strip("#."):  # walls and floor only, as most rows of a maze are: nothing to record
                continue
            if bad := meaningful.search(row):
                _raise_meaningless(bad.group(), cell_span(i, bad.start()))
            for found in special.finditer(row):
                c, x = found.group(), found.start()
                cell = (x, y)
                spans[cell] = cell_span(i, x)
                kind, value = meaning(c, legend)
                if kind == "legend":
                    cells_legend[cell] = value
                elif kind == "start":
                    if start is not None:
                        raise WorldError("the map has two starts `S`", spans[cell],
                                         hint="keep exactly one `S`; draw other cells as `.`",
                                         notes=(("the first start is here", spans[start]),))
                    start = cell
                elif kind == "goal":
                    goals.append(cell)
                elif kind == "agent":
                    if value in agents:
                        raise WorldError(f"the map has two starts of agent {c}", spans[cell],
                                         hint="each digit 1-9 marks one agent's start",
                                         notes=((f"agent {c} first starts here", spans[agents[value]]),))
                    agents[value] = cell
                elif kind == "key":
                    keys[cell] = value
                else:
                    doors[cell] = value
    drawing = tuple(row.ljust(width, "#") for row in rows)
    walls = Walls(drawing)
    for number, cell, span in starts:
        _add_start(agents, number, cell, span, walls, keys, doors, width, height, spans)
    if agents and start is not None:
        raise WorldError("the map has both a start `S` and agents", spans.get(start),
                         hint="draw one start `S` for a single agent, or digits 1-9 for several (docs/agents.md)")
    if agents:
        start = agents[min(agents)]
    if start is None:
        raise WorldError("the map has no start `S`", origin,
                         hint="put one `S` where the agent starts")
    return World(width=width, height=height, walls=walls, start=start,
                 goals=frozenset(goals), keys=keys, doors=doors, legend=cells_legend,
                 symbols=legend, spans=spans, rows=tuple(row_spans), drawing=drawing, agents=agents)


def _add_start(agents: dict[int, Cell], number: int, cell: Cell, span: Span | None, walls: Walls,
               keys: dict[Cell, str], doors: dict[Cell, str], width: int, height: int,
               spans: dict[Cell, Span]) -> None:
    """Agent `number` starts on `cell`, as a `start_of` fact says: a floor cell nobody else starts on."""
    x, y = cell
    if type(number) is not int or number < 1:
        raise WorldError(f"start_of names agent {number!r}: agents are numbered 1, 2, ...", span,
                         hint="write start_of(A, X, Y) with a whole number A >= 1")
    if number in agents:
        raise WorldError(f"agent {number} has two starts", span,
                         notes=((f"agent {number} also starts here", spans.get(agents[number])),),
                         hint="give each agent one start: a digit in the map or one start_of fact")
    if not (0 <= x < width and 0 <= y < height) or cell in walls or cell in doors or cell in keys:
        raise WorldError(f"agent {number} starts on ({x},{y}), which is not a free floor cell of the map", span,
                         hint="start agents on `.` or `G` cells")
    other = next((a for a, c in agents.items() if c == cell), None)
    if other is not None:
        raise WorldError(f"agents {other} and {number} both start on ({x},{y})", span,
                         hint="give each agent its own start cell")
    agents[number] = cell
    if span is not None:
        spans.setdefault(cell, span)


def _check_legend(legend: dict[str, str], origin: Span) -> None:
    for char, pred in legend.items():
        if len(char) != 1 or char.isspace():
            raise WorldError(f"legend entry {char!r} is not one visible character", origin,
                             hint='a legend maps one map character to a predicate: legend "~" lava.')
        if char in RESERVED or ("a" <= char.lower() <= "z"):
            raise WorldError(f"legend character {char!r} already means something in a map", origin,
                             hint="`#` `.` `S` `G` and the letters are taken; pick another character")
        if not _IDENTIFIER.match(pred):
            raise WorldError(f"legend predicate {pred!r} is not a predicate name", origin,
                             hint="use a name such as lava or one_way")
        if pred in VOCABULARY:
            raise WorldError(f"legend predicate {pred!r} is a predicate the grid already emits", origin,
                             hint=f"pick a name other than {', '.join(VOCABULARY)}")


def _raise_meaningless(char: str, span: Span) -> None:
    shown = repr(char)
    if char == " ":
        hint = "map lines are taken as written: remove the leading spaces or draw walls `#`"
    elif char == "\t":
        hint = "map lines are taken as written: remove the tab"
    else:
        escaped = char.replace("\\", "\\\\").replace('"', '\\"')
        hint = f'give it a meaning with a legend entry after the grid, e.g. `legend "{escaped}" pred.`'
    raise WorldError(f"character {shown} has no meaning in a map", span, hint=hint)


def facts(world: World, preds: Iterable[str] | None = None) -> list[tuple[str, tuple, Span | None]]:
    """The grid facts of `world` as `(predicate, args, span)`, grouped by predicate.

    `preds`, when given, keeps only those predicates (an evaluator may pass the
    predicates its program mentions: the dynamics need neither `wall`, `cell` nor `size`).

    >>> from crl.errors import Source
    >>> w = decode("Sa#A.G", Span(Source("w.crl", ""), 1, 1, 1, 2))
    >>> [(p, a) for p, a, _ in facts(w, ["key", "door", "key_bit", "goal"])]
    [('goal', (5, 0)), ('key', ('a', 1, 0)), ('door', ('a', 3, 0)), ('key_bit', ('a', 1))]
    """
    wanted = (set(VOCABULARY) | set(world.legend.values())) if preds is None else set(preds)
    out: list[tuple[str, tuple, Span | None]] = []
    rows = world.rows
    row_span = rows.__getitem__ if len(rows) == world.height else (lambda _y: None)
    spans = world.spans.get
    if "size" in wanted:
        out.append(("size", (world.width, world.height), rows[0] if rows else None))
    per_cell = [pred for pred in ("cell", "wall", "floor") if pred in wanted]
    if per_cell:
        out.extend(_cell_facts(world, per_cell, row_span))
    if "start" in wanted and not world.agents:
        out.append(("start", world.start, spans(world.start)))
    if "goal" in wanted:
        out.extend(("goal", g, spans(g)) for g in sorted(world.goals, key=_row_major))
    if "key" in wanted:
        out.extend(("key", (k, x, y), spans((x, y))) for (x, y), k in sorted(world.keys.items(), key=_item_order))
    if "door" in wanted:
        out.extend(("door", (k, x, y), spans((x, y))) for (x, y), k in sorted(world.doors.items(), key=_item_order))
    if "key_bit" in wanted:
        first: dict[str, Span | None] = {}
        for cell, letter in sorted([*world.keys.items(), *world.doors.items()], key=_item_order):
            first.setdefault(letter, spans(cell))
        out.extend(("key_bit", (k, b), first.get(k)) for k, b in world.key_bits().items())
    if "agent" in wanted:
        out.extend(("agent", (a, *cell), spans(cell)) for a, cell in sorted(world.agents.items()))
    legend_cells = sorted(world.legend.items(), key=_item_order)
    for pred in sorted(set(world.legend.values())):
        if pred in wanted:
            out.extend((pred, cell, spans(cell)) for cell, p in legend_cells if p == pred)
    return out


def _cell_facts(world: World, preds: list[str], row_span) -> list[tuple[str, tuple, Span | None]]:
    by_pred: dict[str, list] = {pred: [] for pred in preds}
    cell, wall, floor = by_pred.get("cell"), by_pred.get("wall"), by_pred.get("floor")
    door_xs: dict[int, set[int]] = {}
    for x, y in world.doors:
        door_xs.setdefault(y, set()).add(x)
    with collector.paused():
        for y, row in enumerate(world.drawing):
            span = row_span(y)
            if wall is not None:
                wall.extend([("wall", (x, y), span) for x, c in enumerate(row) if c == "#"])
            if cell is None and floor is None:
                continue
            xs = [x for x, c in enumerate(row) if c != "#"]
            if cell is not None:
                cell.extend([("cell", (x, y), span) for x in xs])
            if floor is not None:
                doors = door_xs.get(y, ())
                floor.extend([("floor", (x, y), span) for x in xs if x not in doors])
    return [fact for pred in preds for fact in by_pred[pred]]


def relations(world: World, preds: Iterable[str] | None = None) -> dict[str, list[tuple]]:
    """The grid facts of `world` as predicate -> rows, ready for `program.add_facts`.

    >>> from crl.errors import Source
    >>> relations(decode("S.G", Span(Source("w.crl", ""), 1, 1, 1, 2)), ["start", "goal"])
    {'start': [(0, 0)], 'goal': [(2, 0)]}
    """
    wanted = (set(VOCABULARY) | set(world.legend.values())) if preds is None else set(preds)
    out: dict[str, list[tuple]] = {}
    if "size" in wanted:
        out["size"] = [(world.width, world.height)]
    # The per-cell predicates, by far the most facts, as `facts` orders them but without a
    # (predicate, args, span) triple each: columns found at C speed, zipped with their row.
    per_cell = {pred: [] for pred in ("cell", "wall", "floor") if pred in wanted}
    cell, wall, floor = per_cell.get("cell"), per_cell.get("wall"), per_cell.get("floor")
    door_xs: dict[int, set[int]] = {}
    for x, y in world.doors:
        door_xs.setdefault(y, set()).add(x)
    columns = list(range(world.width))  # one int object per column, shared by the rows' facts
    with collector.paused():
        for y, row in enumerate(world.drawing if per_cell else ()):
            if wall is not None:
                wall.extend(zip(_positions(row, _WALL, columns), repeat(y)))
            if cell is None and floor is None:
                continue
            xs = _positions(row, _OPEN, columns)
            if cell is not None:
                xs = list(xs) if floor is not None else xs  # listed only when both read them
                cell.extend(zip(xs, repeat(y)))
            if floor is not None:
                doors = door_xs.get(y)
                floor.extend(zip(xs if doors is None else [x for x in xs if x not in doors], repeat(y)))
    out |= {pred: rows for pred, rows in per_cell.items() if rows}
    for pred, args, _span in facts(world, wanted - {"size", "cell", "wall", "floor"}):
        out.setdefault(pred, []).append(args)
    return out


def _row_major(cell: Cell) -> tuple[int, int]:
    return cell[1], cell[0]


def _item_order(item: tuple[Cell, str]) -> tuple[int, int]:
    return _row_major(item[0])


def redraw(world: World, cells: dict[Cell, str]) -> World:
    """`world` with some cells drawn anew (`{(x, y): char}`), in time proportional to the change.

    The characters mean what they mean in a map, with the world's legend; the errors are
    those `decode` raises for the same map. The width and the height stay.

    >>> from crl.errors import Source
    >>> w = redraw(decode("S.#G", Span(Source("w.crl", ""), 1, 1, 1, 2)), {(2, 0): "a"})
    >>> w.drawing, w.keys, (2, 0) in w.walls
    (('S.aG',), {(2, 0): 'a'}, False)
    """
    legend = dict(world.symbols)
    rows = {y: list(world.drawing[y]) for _, y in cells if 0 <= y < world.height}  # only the rows redrawn
    walls, goals = world.walls, set(world.goals)  # the walls are copied only when they change
    drawn = isinstance(walls, Walls)  # walls read from the drawing are read from the new one
    keys, doors, cells_legend, spans = dict(world.keys), dict(world.doors), dict(world.legend), dict(world.spans)
    start: Cell | None = world.start
    for (x, y), char in cells.items():
        if not (0 <= x < world.width and 0 <= y < world.height):
            raise WorldError(f"cell ({x},{y}) is outside the {world.width}x{world.height} map")
        kind, value = meaning(char, legend) if isinstance(char, str) and len(char) == 1 else ("none", None)
        if kind in ("none", "agent"):  # agents keep their starts: a redraw moves none of them
            raise WorldError(f"{char!r} is not a map character", hint="use # . S G, a key letter a-z, a door "
                             "letter A-Z, or a legend character")
        cell = (x, y)
        old = rows[y][x]
        if old == "S" and char != "S":
            start = None
        if not drawn and cell in walls:
            walls = walls if isinstance(walls, set) else set(walls)
            walls.discard(cell)
        goals.discard(cell), keys.pop(cell, None), doors.pop(cell, None)
        cells_legend.pop(cell, None), spans.pop(cell, None)
        rows[y][x] = char
        if kind == "wall":
            if not drawn:
                walls = walls if isinstance(walls, set) else set(walls)
                walls.add(cell)
            continue
        if kind == "floor":
            continue
        row = world.rows[y] if y < len(world.rows) else None
        if row is not None:
            spans[cell] = Span(row.source, row.line, row.col + x, row.line, row.col + x + 1)
        if kind == "legend":
            cells_legend[cell] = value
        elif kind == "start":
            if start is not None and start != cell:
                raise WorldError("the map has two starts `S`", spans.get(cell),
                                 hint="keep exactly one `S`: draw the old one as `.` in the same edit")
            start = cell
        elif kind == "goal":
            goals.add(cell)
        elif kind == "key":
            keys[cell] = value
        else:
            doors[cell] = value
    if start is None:
        raise WorldError("the map has no start `S`", hint="put one `S` where the agent starts")
    drawing = list(world.drawing)
    for y in {y for _, y in cells}:
        drawing[y] = "".join(rows[y])
    drawing = tuple(drawing)
    return dataclasses.replace(world, walls=Walls(drawing) if drawn else frozenset(walls), start=start,
                               goals=frozenset(goals), keys=keys, doors=doors, legend=cells_legend, spans=spans,
                               drawing=drawing, blocked=frozenset(), forbidden=frozenset())


def cell_facts(world: World, cells: Iterable[Cell], preds: Iterable[str]) -> set[tuple[str, tuple]]:
    """The grid facts about the given cells (all but `size` and `key_bit`), as `(predicate, args)`.

    >>> from crl.errors import Source
    >>> w = decode("Sa#A", Span(Source("w.crl", ""), 1, 1, 1, 2))
    >>> sorted(cell_facts(w, [(1, 0), (3, 0)], ["floor", "key", "door", "wall"]))
    [('door', ('a', 3, 0)), ('floor', (1, 0)), ('key', ('a', 1, 0))]
    """
    wanted = set(preds)
    legend = world.symbols
    out: set[tuple[str, tuple]] = set()
    for x, y in cells:
        kind, value = meaning(world.drawing[y][x], legend)
        out.update(f for f in _facts_of(kind, value, (x, y)) if f[0] in wanted)
    return out


def changed_facts(before: World, after: World, cells: Iterable[Cell], preds: Iterable[str]):
    """The grid facts of `preds` that redrawing `cells` adds and removes, as `(added, removed)`,
    each `{pred: [args, ...]}`: the cells' own facts, and `key_bit` when the letters changed.

    >>> from crl.errors import Source
    >>> w = decode("S.#G", Span(Source("w.crl", ""), 1, 1, 1, 2))
    >>> changed_facts(w, redraw(w, {(2, 0): "a"}), [(2, 0)], ["wall", "floor", "key", "key_bit"])
    ({'floor': [(2, 0)], 'key': [('a', 2, 0)], 'key_bit': [('a', 1)]}, {'wall': [(2, 0)]})
    """
    wanted = set(preds)
    old, new = cell_facts(before, cells, wanted), cell_facts(after, cells, wanted)
    if "key_bit" in wanted:
        old |= {("key_bit", row) for row in before.key_bits().items()}
        new |= {("key_bit", row) for row in after.key_bits().items()}
    added: dict[str, list] = {}
    removed: dict[str, list] = {}
    for pred, row in sorted(new - old):
        added.setdefault(pred, []).append(row)
    for pred, row in sorted(old - new):
        removed.setdefault(pred, []).append(row)
    return added, removed
