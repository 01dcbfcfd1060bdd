"""The step loop's garbage-collection settings: applied inside, restored after."""

import gc

from abm.engine.tuning import GC_GEN0_THRESHOLD, gc_tuned


def test_gc_tuned_sets_and_restores_the_thresholds_and_unfreezes():
    before = gc.get_threshold()
    frozen_before = gc.get_freeze_count()
    with gc_tuned():
        assert gc.get_threshold()[0] == GC_GEN0_THRESHOLD
        assert gc.get_threshold()[1:] == before[1:]
        assert gc.get_freeze_count() > frozen_before
    assert gc.get_threshold() == before
    assert gc.get_freeze_count() == frozen_before


def test_gc_tuned_still_collects_cycles_made_inside():
    class Node:
        pass

    with gc_tuned():
        before = gc.get_stats()[0]["collections"]
        for _ in range(GC_GEN0_THRESHOLD):  # two containers each: a collection runs by itself
            a, b = Node(), Node()
            a.other, b.other = b, a
        assert gc.get_stats()[0]["collections"] > before
