"""The garbage collector in a real-time loop (links.collector): a frozen start-up is never walked again."""

from __future__ import annotations

import gc

import pytest

from links.collector import CollectorPauses, freeze_after_warmup


@pytest.fixture
def unfrozen():
    """Each test starts with nothing frozen (the collector's state is the process's; left as the test leaves it:
    the plant servers other tests build freeze it anyway, and each unfreeze costs the next freeze a full walk)."""
    gc.unfreeze()


class _Node:
    """A tracked container object, in a reference cycle with itself (only the collector frees it)."""

    def __init__(self) -> None:
        self.me = self


def test_freezing_takes_what_is_alive_out_of_every_collection_and_still_frees_cycles_made_later(unfrozen) -> None:
    """After freeze_after_warmup an object alive before is in no generation (gc.get_objects), one made after is,
    and a cycle made after is still freed by a collection; the count returned is gc's own."""
    before = _Node()
    frozen = freeze_after_warmup()
    assert frozen == gc.get_freeze_count() > 0
    tracked = {id(thing) for thing in gc.get_objects()}
    after = _Node()
    assert id(before) not in tracked and id(after) in {id(thing) for thing in gc.get_objects()}
    cycle = _Node()
    handle = id(cycle)
    del cycle
    assert gc.collect() >= 1 and handle not in {id(thing) for thing in gc.get_objects()}


def test_pauses_are_noted_with_their_generation_and_only_while_installed(unfrozen) -> None:
    """A gc.collect(1) and a gc.collect(2) inside the block are noted as generations 1 and 2 with durations ≥ 0;
    one after it is not."""
    with CollectorPauses() as pauses:
        gc.collect(1)
        gc.collect(2)
    gc.collect(2)
    assert pauses.generation[-2:] == [1, 2] and len(pauses.generation) == len(pauses.started) == len(pauses.seconds)
    assert all(seconds >= 0.0 for seconds in pauses.seconds) and pauses.longest() == max(pauses.seconds)
    assert pauses.generation.count(2) == 1
