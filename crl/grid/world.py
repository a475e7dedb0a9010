"""The decoded gridworld: a plain, immutable description of a map.

Owns: `World`, the map as sets and dictionaries of cells, with the source span of every
special cell so that facts and errors can point back at the map text.
Does not own: reading map text (`decode`), turning a world into facts (`decode.facts`),
moving an agent (`simulator`), or anything about rules.

Invariant: coordinates are `(x, y)` with x the column from 0 at the left and y the row
from 0 at the top; every cell inside `width x height` that is not in `walls` is a cell an
agent may stand on unless a door or `blocked` says otherwise. `keys`, `doors` and `legend`
never name a wall, and `start` is never a wall, key or door.
"""

from __future__ import annotations

from dataclasses import field
from collections.abc import Iterable, Iterator, Mapping, Set
from itertools import compress, repeat

from crl.errors import Frozen, Span, frozen

Cell = tuple[int, int]

MOVES: dict[str, tuple[int, int]] = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}
"""The four moves and their (dx, dy); y grows downwards."""

DIRECTIONS: dict[tuple[int, int], str] = {delta: move for move, delta in MOVES.items()}
"""The move of each (dx, dy): `MOVES` read backwards."""

_WALL, _OPEN = "#".__eq__, "#".__ne__
# The same tests as byte tables (1 where the test passes), for rows of ASCII: translating a row's
# bytes reads a 300-column map row twice as fast as calling the test on each character.
_TABLES = {_WALL: bytes(c == ord("#") for c in range(256)), _OPEN: bytes(c != ord("#") for c in range(256))}


def _positions(row: str, test, columns: list[int] | None = None) -> Iterable[int]:
    """The columns of `row` whose character passes `test` (`_WALL` or `_OPEN`), found without a Python loop;
    taken from `columns` (a list of 0, 1, ... at least as long as the row) when given.

    >>> list(_positions("#S.#", _WALL)), list(_positions("#S.#", _OPEN)), list(_positions("#é#", _OPEN))
    ([0, 3], [1, 2], [1])
    """
    columns = range(len(row)) if columns is None or len(columns) < len(row) else columns
    if row.isascii():
        return compress(columns, row.encode("ascii").translate(_TABLES[test]))
    return compress(columns, map(test, row))


class Walls(Set):
    """The wall cells of a map, read from its drawing (the `#` characters): a set of cells built
    only if it is asked about a lot. A decoded world's walls are most of its cells, and a plan asks
    only about the few its replay steps onto; building them as tuples was a third of loading a maze.
    Asked about more often than a quarter of the map's cells (a search over states in Python),
    it builds them once as a frozenset, and answers from it.

    It is a read-only set like `frozenset`, and equal to the frozenset of the same cells, which it
    iterates as; operators with other sets give a frozenset.

    >>> walls = Walls(("#S.", "##G"))
    >>> (0, 1) in walls, (2, 1) in walls, len(walls), walls == {(0, 0), (0, 1), (1, 1)}
    (True, False, 3, True)
    >>> sorted(walls | {(2, 2)})
    [(0, 0), (0, 1), (1, 1), (2, 2)]
    """

    __slots__ = ("drawing", "_cells", "_unasked")

    def __init__(self, drawing: tuple[str, ...]):
        self.drawing = drawing
        self._cells: frozenset[Cell] | None = None
        self._unasked = sum(map(len, drawing)) // 4  # questions answered from the drawing before building

    @classmethod
    def _from_iterable(cls, cells) -> frozenset[Cell]:
        return frozenset(cells)

    def cells(self) -> frozenset[Cell]:
        """The walls as a frozenset, built on the first call."""
        if self._cells is None:
            built: list[Cell] = []
            columns = list(range(max(map(len, self.drawing), default=0)))
            for y, row in enumerate(self.drawing):
                built.extend(zip(_positions(row, _WALL, columns), repeat(y)))
            self._cells = frozenset(built)
        return self._cells

    def __contains__(self, cell) -> bool:
        if self._cells is None and self._unasked > 0 and type(cell) is tuple and len(cell) == 2 \
                and type(cell[0]) is int and type(cell[1]) is int:
            self._unasked -= 1
            x, y = cell
            return 0 <= y < len(self.drawing) and 0 <= x < len(self.drawing[y]) and self.drawing[y][x] == "#"
        return cell in self.cells()  # anything but a pair of ints is answered as the frozenset answers it

    # frozenset's named methods, answered by it
    def union(self, *others) -> frozenset[Cell]:
        return self.cells().union(*others)

    def intersection(self, *others) -> frozenset[Cell]:
        return self.cells().intersection(*others)

    def difference(self, *others) -> frozenset[Cell]:
        return self.cells().difference(*others)

    def symmetric_difference(self, other) -> frozenset[Cell]:
        return self.cells().symmetric_difference(other)

    def issubset(self, other) -> bool:
        return self.cells().issubset(other)

    def issuperset(self, other) -> bool:
        return self.cells().issuperset(other)

    def copy(self) -> frozenset[Cell]:
        return self.cells()

    def __iter__(self) -> Iterator[Cell]:
        return iter(self.cells())

    def __len__(self) -> int:
        return len(self._cells) if self._cells is not None else sum(row.count("#") for row in self.drawing)

    def __hash__(self) -> int:
        return hash(self.cells())  # as the equal frozenset's

    def __repr__(self) -> str:
        return f"Walls({len(self)} cells)"


@frozen  # a frozen dataclass, written once (crl/errors.py); equal only to itself
class World(Frozen):
    """A gridworld map.

    `keys` and `doors` map a cell to its lowercase letter (door `A` is opened by key `a`).
    `legend` maps a cell to the predicate its legend character yields; `symbols` is the
    legend as given, character -> predicate, kept so the map can be drawn again.
    `blocked` and `forbidden` are what a world's own rules add (`blocked(X, Y)` cells and
    `no_move(X, Y, Dir)` moves); the decoder leaves them empty and whoever evaluates the
    rules fills them in with `dataclasses.replace`.
    `walls` is a set of cells: a frozenset, or for a decoded map its `Walls`, read from `drawing`.
    `spans` holds the span of every start, goal, key, door and legend cell; `rows` holds
    the span of each map line, used for the facts of ordinary cells. `drawing` is the map
    as text, one string of `width` characters per row; it is drawn from the other fields
    when not given. `agents` maps each agent's number (a map digit `1`-`9`) to its start;
    a world with agents has no `S`, and `start` is then the lowest numbered agent's start.

    >>> w = World(3, 1, frozenset(), (0, 0), frozenset({(2, 0)}))
    >>> w.is_cell((1, 0)), w.is_cell((3, 0)), w.drawing
    (True, False, ('S.G',))
    """

    width: int
    height: int
    walls: frozenset[Cell] | Walls
    start: Cell
    goals: frozenset[Cell]
    keys: Mapping[Cell, str] = field(default_factory=dict)
    doors: Mapping[Cell, str] = field(default_factory=dict)
    legend: Mapping[Cell, str] = field(default_factory=dict)
    blocked: frozenset[Cell] = frozenset()
    forbidden: frozenset[tuple[int, int, str]] = frozenset()
    symbols: Mapping[str, str] = field(default_factory=dict)
    spans: Mapping[Cell, Span] = field(default_factory=dict)
    rows: tuple[Span, ...] = ()
    drawing: tuple[str, ...] = ()
    agents: Mapping[int, Cell] = field(default_factory=dict)

    def __init__(self, width: int, height: int, walls: frozenset[Cell] | Walls, start: Cell, goals: frozenset[Cell],
                 keys: Mapping[Cell, str] | None = None, doors: Mapping[Cell, str] | None = None,
                 legend: Mapping[Cell, str] | None = None, blocked: frozenset[Cell] = frozenset(),
                 forbidden: frozenset[tuple[int, int, str]] = frozenset(), symbols: Mapping[str, str] | None = None,
                 spans: Mapping[Cell, Span] | None = None, rows: tuple[Span, ...] = (), drawing: tuple[str, ...] = (),
                 agents: Mapping[int, Cell] | None = None):
        own = self.__dict__
        own["width"], own["height"], own["walls"], own["start"], own["goals"] = width, height, walls, start, goals
        own["keys"] = {} if keys is None else keys
        own["doors"] = {} if doors is None else doors
        own["legend"] = {} if legend is None else legend
        own["blocked"], own["forbidden"] = blocked, forbidden
        own["symbols"] = {} if symbols is None else symbols
        own["spans"] = {} if spans is None else spans
        own["rows"] = rows
        own["agents"] = {} if agents is None else agents
        own["drawing"] = drawing or self._draw()

    __eq__ = object.__eq__
    __hash__ = object.__hash__

    def _draw(self) -> tuple[str, ...]:
        glyph = {pred: char for char, pred in sorted(self.symbols.items(), reverse=True)}
        grid = [["." for _ in range(self.width)] for _ in range(self.height)]
        for x, y in self.walls:
            grid[y][x] = "#"
        for cell, pred in self.legend.items():
            grid[cell[1]][cell[0]] = glyph.get(pred, "?")
        for x, y in self.goals:
            grid[y][x] = "G"
        for (x, y), letter in self.keys.items():
            grid[y][x] = letter
        for (x, y), letter in self.doors.items():
            grid[y][x] = letter.upper()
        if not self.agents:
            grid[self.start[1]][self.start[0]] = "S"
        for number, (x, y) in self.agents.items():
            grid[y][x] = str(number) if number < 10 else "@"
        return tuple("".join(row) for row in grid)

    def is_cell(self, cell: Cell) -> bool:
        """Whether `cell` is inside the map and not a wall."""
        x, y = cell
        return 0 <= x < self.width and 0 <= y < self.height and cell not in self.walls

    def key_bits(self) -> dict[str, int]:
        """Each key/door letter's bit: 1 shifted by its index among the letters in order.

        >>> World(2, 1, frozenset(), (0, 0), frozenset(), doors={(1, 0): "b"}).key_bits()
        {'b': 1}
        """
        letters = sorted(set(self.keys.values()) | set(self.doors.values()))
        return {letter: 1 << i for i, letter in enumerate(letters)}

    def span_of(self, cell: Cell) -> Span | None:
        """The span of `cell` in the map text: exact for special cells, the row otherwise."""
        if cell in self.spans:
            return self.spans[cell]
        y = cell[1]
        return self.rows[y] if 0 <= y < len(self.rows) else None
