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
the outer one ends), also when the body raises. Nothing is exempt from collection: what the
outermost pause leaves behind is only moved into the oldest generation (`_promote`).
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def paused() -> Iterator[None]:
    """Run the body with the cyclic collector off, then restore it as it was.

    >>> import gc
    >>> with paused():
    ...     gc.isenabled()
    False
    >>> gc.isenabled()
    True
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            _promote()
            gc.enable()


def _promote() -> None:
    """Move every object the collector tracks into its oldest generation, without walking them.

    What the body built is still in the youngest generation, and the first collection after the
    pause would walk all of it (0.1-0.5 s after a plan's search, more than the search saves).
    `freeze` then `unfreeze` moves the lists of tracked objects as a whole; they stay collectable,
    by the next full collection. Left alone when someone else holds objects frozen (`gc.freeze`),
    which `unfreeze` would release.
    """
    if gc.get_freeze_count() == 0:
        gc.freeze()
        gc.unfreeze()
