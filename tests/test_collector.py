"""The collector's pause (crl/collector.py): off inside, restored as found, also on error and when nested."""

from __future__ import annotations

import gc

import pytest

from crl import collector


def test_the_pause_restores_the_collector_as_it_found_it():
    assert gc.isenabled()
    with collector.paused():
        assert not gc.isenabled()
        with collector.paused():
            assert not gc.isenabled()
        assert not gc.isenabled()  # the inner pause does not switch it on under the outer one
    assert gc.isenabled()
    with pytest.raises(KeyError):
        with collector.paused():
            raise KeyError("x")
    assert gc.isenabled()
    gc.disable()
    try:
        with collector.paused():
            pass
        assert not gc.isenabled()  # off before, off after
    finally:
        gc.enable()


def test_the_library_never_freezes_and_an_opted_in_process_freezes_only_what_a_kept_pause_built(tmp_path):
    import crl
    from crl import api

    (tmp_path / "edge.tsv").write_text("1\t2\n2\t3\n", encoding="utf-8")
    (tmp_path / "p.crl").write_text("path(X, Y) :- edge(X, Y).\n", encoding="utf-8")
    gc.unfreeze()
    crl.evaluate(crl.load(tmp_path / "p.crl", facts=tmp_path))
    assert gc.get_freeze_count() == 0  # a long-lived process using the library keeps its collector whole
    api.short_lived()  # what the crl command does
    try:
        crl.evaluate(crl.load(tmp_path / "p.crl", facts=tmp_path))
        assert gc.get_freeze_count() == 0  # a small evaluation (one of many in a loop, say) freezes nothing
        with collector.paused(keep=True):
            built = [(i, -i) for i in range(1_200_000)]
        assert gc.get_freeze_count() >= len(built)  # more than a million new tuples: all frozen
        gc.unfreeze()
        collector.keep_built(at_least=0)
        with collector.paused():
            pass
        assert gc.get_freeze_count() == 0  # a pause whose output does not live on freezes nothing
        with pytest.raises(KeyError):
            with collector.paused(keep=True):
                raise KeyError("x")
        assert gc.get_freeze_count() == 0 and gc.isenabled()  # nor one that failed
        model = crl.evaluate(crl.load(tmp_path / "p.crl", facts=tmp_path))
        assert gc.get_freeze_count() > 0 and gc.isenabled()
        assert model.facts("path") == {(1, 2), (2, 3)}
    finally:
        collector.keep_built(False)
        gc.unfreeze()


def test_after_a_freeze_of_its_own_a_pause_does_not_count_the_frozen_objects(monkeypatch):
    # gc.get_freeze_count walks every frozen object (millions after loading facts); a pause after a
    # freeze of crl's own knows without asking that objects are frozen, and leaves them so.
    gc.unfreeze()
    collector.keep_built(at_least=0)
    try:
        with collector.paused(keep=True):
            built = [(i, -i) for i in range(1000)]
        frozen = gc.get_freeze_count()
        assert frozen >= len(built)
        with monkeypatch.context() as patch:
            patch.setattr(gc, "get_freeze_count", lambda: pytest.fail("counted the frozen objects"))
            with collector.paused():
                pass
        # Left frozen (an unfreeze would empty the count); objects frozen then and freed since, such as
        # the first pause's own context manager, leave the count, so it may have dropped a little.
        assert len(built) <= gc.get_freeze_count() <= frozen and gc.isenabled()
    finally:
        collector.keep_built(False)
        gc.unfreeze()
