"""FaultyBus per-frame loss streams: the same frames of each id are lost whatever the order in
which frames of different ids are sent (real time), unlike the one shared generator (lockstep)."""

from __future__ import annotations

import random
import uuid

import can
import pytest

from sil.faults.bus import FaultyBus

IDS = (0x0CFF101C, 0x0CAD131C, 0x0CF0E41C)


def _frames(order_seed: int) -> list[can.Message]:
    """40 frames of each id, numbered per id in byte 0, shuffled across ids (order kept per id)."""
    rng = random.Random(order_seed)
    pending = {i: 0 for i in IDS}
    out = []
    while any(n < 40 for n in pending.values()):
        i = rng.choice([i for i, n in pending.items() if n < 40])
        out.append(can.Message(arbitration_id=i, is_extended_id=True, data=bytes([pending[i]])))
        pending[i] += 1
    return out


def _lost(order_seed: int, *, per_frame: bool) -> tuple[set, set]:
    """((id, index) lost when sent, (id, index) lost when received) for one interleaving."""
    channel = f"streams-{uuid.uuid4().hex[:8]}"
    with (
        can.Bus(interface="virtual", channel=channel) as peer,
        can.Bus(interface="virtual", channel=channel) as inner,
    ):
        bus = FaultyBus(inner, drop_p=0.2, drop_rx_p=0.2, seed=7, per_frame=per_frame)
        frames = _frames(order_seed)
        for msg in frames:
            bus.send(msg)
        got = set()
        while (m := peer.recv(0.02)) is not None:
            got.add((m.arbitration_id, m.data[0]))
        for msg in frames:
            peer.send(msg)
        received = set()
        while (m := bus.recv(0.02)) is not None:  # a lost frame is skipped within one recv
            received.add((m.arbitration_id, m.data[0]))
        sent = {(m.arbitration_id, m.data[0]) for m in frames}
        assert bus.counts.dropped_tx == len(sent - got)
        assert bus.counts.dropped_rx == len(sent - received)
        bus.shutdown()
    return sent - got, sent - received


def test_per_frame_streams_lose_the_same_frames_in_any_interleaving() -> None:
    tx, rx = _lost(1, per_frame=True)
    assert 0 < len(tx) < 120 * 0.4 and 0 < len(rx) < 120 * 0.4  # ~20 % of 120 each way
    for order in (2, 3):
        assert _lost(order, per_frame=True) == (tx, rx)
    assert {i for i, _ in tx} == set(IDS)  # every id has its own losses


def test_one_shared_generator_loses_other_frames_when_the_interleaving_changes() -> None:
    """The lockstep default, and why real time needs the streams: same seed, other order."""
    assert _lost(1, per_frame=False) != _lost(2, per_frame=False)
    assert _lost(1, per_frame=False) == _lost(1, per_frame=False)  # seeded: same order, same


@pytest.mark.parametrize("per_frame", [True, False])
def test_no_loss_at_p_zero(per_frame: bool) -> None:
    channel = f"streams-{uuid.uuid4().hex[:8]}"
    with can.Bus(interface="virtual", channel=channel) as inner:
        bus = FaultyBus(inner, per_frame=per_frame)
        for msg in _frames(1):
            bus.send(msg)
        assert bus.counts.dropped_tx == 0 and bus.counts.sent == 120
        bus.shutdown()
