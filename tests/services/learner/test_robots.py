"""The seq of a robot's messages: above the last one, and at least the learner's clock in ms."""

from __future__ import annotations

from services.learner.robots import next_seq


def test_the_next_seq_rises_above_the_last_and_above_the_clock() -> None:
    now = 1_800_000_000.25  # s since the epoch
    assert next_seq(0, now) == 1_800_000_000_250  # the first message (or a record before seqs) takes the clock
    assert next_seq(1_800_000_000_250, now) == 1_800_000_000_251  # many within one millisecond still rise
    assert next_seq(7, now) > 7  # a restart that lost the last records still sends a higher seq
    assert next_seq(1_900_000_000_000, now) == 1_900_000_000_001  # a clock set back does not lower it
