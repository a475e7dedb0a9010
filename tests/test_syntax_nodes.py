"""The syntax nodes behave as the frozen dataclasses they were, without compiling code at import.

crl/errors.py writes the methods `@dataclass(frozen=True)` would compile (six a class, ~25 ms
of every run's start on Python 3.11 for the sixteen nodes) once, in `Frozen`; the nodes, `Source`,
`Span` and the program's records (clauses, strata) are made with it. Each class is compared here with a reference
`dataclasses.make_dataclass(..., frozen=True)` of the same fields: equality, hash, repr, signature,
docstring, match arguments, `replace`, copying and the refusal to assign or delete a field.
"""

from __future__ import annotations

import copy
import dataclasses
import importlib
import inspect
import itertools
import pickle
import sys

import pytest

from crl import api, errors
from crl.errors import Source, Span
from crl.program import clauses, program, strata, worlds
from crl.syntax import nodes as n

CLASSES = [value for module in (n, errors, clauses, strata, program, worlds, api) for value in vars(module).values()
           if isinstance(value, type) and dataclasses.is_dataclass(value) and value.__module__ == module.__name__]
CLASSES.append(importlib.import_module("crl.planning.plan").Step)  # a plan's steps: thousands of them
SPAN = Span(Source("t.crl", "p."), 1, 1, 1, 3)


def reference(cls: type) -> type:
    specs = [(f.name, f.type, dataclasses.field(default=f.default, compare=f.compare, repr=f.repr))
             if f.default is not dataclasses.MISSING else (f.name, f.type, dataclasses.field(compare=f.compare))
             for f in dataclasses.fields(cls)]
    return dataclasses.make_dataclass(cls.__name__, specs, frozen=True, eq=cls.__eq__ is not object.__eq__)


def samples(cls: type) -> list[tuple]:
    """Argument tuples for `cls`: two values for each field, so that some instances are equal and some not."""
    choices = [(None, SPAN) if f.name in ("span", "origin") else ("a", (1, n.Var("X"))) for f in dataclasses.fields(cls)]
    return list(itertools.product(*choices))


def test_every_node_class_is_checked():
    assert {c.__name__ for c in CLASSES} >= {"Var", "Const", "Binary", "Atom", "Rule", "GridBlock", "Module",
                                             "Source", "Span", "Clause", "ProgramWarning", "Layer", "Edge", "Strata",
                                             "Written", "Choice", "Answers", "Proved", "WorldsProved", "Step"}


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_a_node_class_behaves_as_its_frozen_dataclass(cls):
    ref = reference(cls)
    assert str(inspect.signature(cls)) == str(inspect.signature(ref))
    assert cls.__match_args__ == ref.__match_args__
    if "__doc__" not in vars(cls) or not cls.__doc__ or cls.__doc__.startswith(cls.__name__ + "("):
        assert cls.__doc__ == ref.__doc__
    nodes = [(cls(*args), ref(*args)) for args in samples(cls)]
    for (a, ra), (b, rb) in itertools.product(nodes, repeat=2):
        assert (a == b) == (ra == rb) and (a != b) == (ra != rb)
    for node, ref_node in nodes:
        assert hash(node) == (object.__hash__(node) if cls.__eq__ is object.__eq__ else hash(ref_node))
        if "__repr__" not in vars(cls):  # (a Source shows its name only)
            assert repr(node) == repr(ref_node)
        assert node.__eq__(object()) is NotImplemented and ref_node.__eq__(object()) is NotImplemented
        for name in [f.name for f in dataclasses.fields(cls)] + ["other"]:
            for change in (lambda obj: setattr(obj, name, 1), lambda obj: delattr(obj, name)):
                with pytest.raises(dataclasses.FrozenInstanceError) as mine:
                    change(node)
                with pytest.raises(dataclasses.FrozenInstanceError) as theirs:
                    change(ref_node)
                assert str(mine.value) == str(theirs.value)
        first = dataclasses.fields(cls)[0].name
        changed = dataclasses.replace(node, **{first: "b"})
        assert getattr(changed, first) == "b" and changed != node
        for clone in (copy.copy, copy.deepcopy):  # (a copied Source is not equal to its original: sources are equal
            assert (clone(node) == node) == (clone(ref_node) == ref_node)  # only to themselves)
        assert repr(pickle.loads(pickle.dumps(node))) == repr(node)
        assert dataclasses.astuple(node) == dataclasses.astuple(ref_node)


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_a_node_class_s_methods_are_written_not_compiled_at_import(cls):
    assert cls.__init__.__code__.co_filename == sys.modules[cls.__module__].__file__
    for method in ("__eq__", "__hash__", "__repr__", "__setattr__"):
        method = getattr(cls, method)
        assert cls is Source or method.__code__.co_filename == errors.__file__, method


def test_a_world_behaves_as_its_frozen_dataclass():
    from crl.grid.world import Walls, World

    fields = [(f.name, f.type, f) for f in dataclasses.fields(World)]
    ref = dataclasses.make_dataclass("World", fields, frozen=True, eq=False)
    made = World(3, 1, frozenset(), (0, 0), frozenset({(2, 0)}))
    theirs = ref(3, 1, frozenset(), (0, 0), frozenset({(2, 0)}), drawing=("S.G",))
    assert repr(made) == repr(theirs) and made.drawing == ("S.G",)
    assert made == made and made != World(3, 1, frozenset(), (0, 0), frozenset({(2, 0)}))
    assert hash(made) == object.__hash__(made)
    assert made.keys is not World(1, 1, frozenset(), (0, 0), frozenset()).keys  # a dict of its own, as default_factory
    with pytest.raises(dataclasses.FrozenInstanceError):
        made.width = 4
    walls = Walls(("#S.", "##G"))
    moved = dataclasses.replace(made, walls=walls, drawing=walls.drawing, width=3, height=2)
    assert moved.walls == {(0, 0), (0, 1), (1, 1)} and moved.drawing == ("#S.", "##G") and moved.start == (0, 0)
