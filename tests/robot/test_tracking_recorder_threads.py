"""TraceRecorder across threads: the link's thread appends while the store's flushes;
every sample is in exactly one flushed piece (nothing lost, nothing doubled)."""

from __future__ import annotations

import threading

import numpy as np

from robot.demos import seed001_demo
from robot.links.base import FeedbackBlock
from robot.tracking import Trace, TraceRecorder

LEG = seed001_demo(1).leg
PER_BLOCK = 5


def _block(k: int) -> FeedbackBlock:
    """Block ``k``: samples ``k * PER_BLOCK ...``, each sample's number in its time."""
    seq = np.arange(k * PER_BLOCK, (k + 1) * PER_BLOCK)
    t = seq * 0.01
    q = np.stack([0.5 + 1e-3 * np.sin(t), -0.8 + 1e-3 * np.cos(t), 0.0 * t], axis=1)
    return FeedbackBlock("running", 1, seq, t, t, q, 0 * q, 0 * q, q, 0 * q)


def _sample_numbers(pieces: list[Trace]) -> np.ndarray:
    return np.round(np.concatenate([p.t_s for p in pieces]) / 0.01).astype(int)


def test_a_writer_and_a_flusher_in_two_threads_lose_and_double_nothing():
    rec = TraceRecorder(LEG)
    n_blocks = 3000
    pieces: list[Trace] = []
    done = threading.Event()

    def writer():
        for k in range(n_blocks):
            rec(_block(k))
        done.set()

    def flusher():
        while not done.is_set():
            pieces.append(rec.flush())
        pieces.append(rec.flush())

    threads = [threading.Thread(target=writer), threading.Thread(target=flusher)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(60)
    got = _sample_numbers(pieces)
    assert sum(len(p) for p in pieces) == n_blocks * PER_BLOCK == len(rec)
    np.testing.assert_array_equal(got, np.arange(n_blocks * PER_BLOCK))  # in order, once each
    assert Trace.concat(pieces) == rec.trace()
    assert sum(1 for p in pieces if len(p)) > 1  # the flusher did interleave with the writer


def test_a_block_arriving_while_a_piece_is_built_goes_to_the_next_flush():
    """The interleaving that lost a block: the link appends between the flush's slice and
    its bookkeeping.  Forced here: building the piece lets a writer thread append."""
    rec = TraceRecorder(LEG)
    rec(_block(0))
    build = rec._trace

    def slow_build(blocks, t0):
        th = threading.Thread(target=rec, args=(_block(1),))
        th.start()
        th.join(0.3)  # appends at once when the flush does not hold the recorder
        return build(blocks, t0)

    rec._trace = slow_build
    first = rec.flush()
    rec._trace = build
    second = rec.flush()
    assert len(first) + len(second) == 2 * PER_BLOCK == len(rec)
    np.testing.assert_array_equal(_sample_numbers([first, second]), np.arange(2 * PER_BLOCK))
