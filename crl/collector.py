"""The pause of Python's cyclic garbage collector that bulk work runs under.

Owns: `paused()`, the one place crl switches the collector off and back on. Used by the layers
that build tuples by the million: the grid decoder (crl/grid) and evaluation and its
maintenance (crl/engine). It imports nothing from crl and sits at the bottom beside errors;
tests/test_architecture.py lets those two layers import it.

Why: every container allocated counts toward a collection, and full collections walk the
whole growing heap again and again (measured at 35-40% of the time on large fixpoints, and
more than building a million grid facts costs). What is built under the pause (tuples of
ints, strings and other tuples, dicts and lists of them) forms no reference cycle, so
reference counting frees everything there is to free.

Invariant: the collector is left as it was found (a pause inside a pause keeps it off until
the outer one ends), also when the body raises. What the outermost pause leaves behind is
moved into the oldest generation (`_promote`), where it stays collectable.

Keeping what was built out of the collector's sight (`paused(keep=True)`, for the steps whose
output lives on: the facts read from files, the evaluated model) is opt-in, per process
(`keep_built`): the `crl` command opts in, the library never does. When opted in, a pause that
leaves at least a million new objects for the collector to track (`at_least`) ends with
`gc.freeze()`, which moves every object the collector tracks into its permanent
generation, so that no later collection walks the millions of tuples again (5 million input
facts: 0.6 s for the first collection after loading). Reference counting still frees frozen
objects, so nothing acyclic leaks; but a cycle among objects alive at the freeze is never
collected once it is garbage, which a short-lived command can afford and a long-lived process
using the library (a server, a notebook) should not be made to. The threshold keeps a command
that evaluates small programs in a loop (a learner, a planner over many worlds) from freezing
after each, so that what such a command leaks is at most its cyclic garbage at a few freezes.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


_keeping: int | None = None  # freeze after a kept pause leaving this many new tracked objects; None: never
_froze = False  # whether a pause here froze objects: then `_promote` has nothing to do, and need not count them


def keep_built(on: bool = True, at_least: int = 1_000_000) -> None:
    """Opt this process in (or out again): pauses with `keep=True` that leave `at_least` new
    objects for the collector end by freezing what exists (`gc.freeze()`), so later collections
    skip it. For a process that ends soon after its bulk work, as the `crl` command does; see
    the module docstring for what a long-lived one risks.

    >>> import gc
    >>> keep_built(at_least=0)
    >>> with paused(keep=True):
    ...     built = [(i, i) for i in range(3)]
    >>> gc.get_freeze_count() > 0
    True
    >>> keep_built(False); gc.unfreeze()
    """
    global _keeping, _froze
    _keeping, _froze = (at_least if on else None), False


@contextmanager
def paused(keep: bool = False) -> Iterator[None]:
    """Run the body with the cyclic collector off, then restore it as it was; with `keep`, in a
    process that opted in (`keep_built`), freeze what exists when the body built enough and ended
    without error.

    >>> import gc
    >>> with paused():
    ...     gc.isenabled()
    False
    >>> gc.isenabled()
    True
    """
    global _froze
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
        if keep and _keeping is not None and gc.get_count()[0] >= _keeping:
            gc.freeze()  # the young generation's count: tracked objects made since the last collection
            _froze = True
    finally:
        if enabled:
            _promote()
            gc.enable()


def _promote() -> None:
    """Move every object the collector tracks into its oldest generation, without walking them.

    What the body built is still in the youngest generation, and the first collection after the
    pause would walk all of it (0.1-0.5 s after a plan's search, more than the search saves).
    `freeze` then `unfreeze` moves the lists of tracked objects as a whole; they stay collectable,
    by the next full collection. Left alone when objects are held frozen (`gc.freeze`, by a pause
    here or by someone else), which `unfreeze` would release. `gc.get_freeze_count` walks every
    frozen object to count them (5 million input facts: 0.26 s at each pause), so after a freeze of
    our own it is not asked again.
    """
    if not _froze and gc.get_freeze_count() == 0:
        gc.freeze()
        gc.unfreeze()
