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
the outer one ends), also when the body raises.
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
            gc.enable()
