"""A python-can bus from configuration, with receive filters for only the IDs the caller reads.

`virtual` (in-process, the default), `socketcan` on vcan0/can0, or anything python-can supports.
On socketcan the filters are set in the kernel (CAN_RAW_FILTER), so unrelated traffic never
reaches Python. The `virtual` bus gets no filters: python-can filters it in `recv`, where a
filtered-out frame ends a `recv(timeout=0)` early and strands the frames queued behind it; every
consumer here ignores frames that are not its own anyway. Cyclic sending is never delegated to the
bus (no kernel broadcast manager), so a dead sender means silence."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import can

EXTENDED_MASK = 0x1FFFFFFF
CAN_RTR_FLAG = 0x40000000  # linux/can.h
# Interfaces where python-can would filter in `recv` (see above): no filters given to them.
SOFTWARE_FILTERED = ("virtual", "tcphub")


@dataclass(frozen=True)
class BusConfig:
    interface: str = "virtual"
    channel: str = "tractor-sil"
    bitrate: int | None = None  # socketcan: set with `ip link`, not here
    options: dict[str, Any] = field(default_factory=dict)  # passed to can.Bus as keywords


def receive_filters(ids: Iterable[int]) -> list[can.typechecking.CanFilter]:
    """Exact-match filters on 29-bit IDs, data frames only: the RTR bit is in the mask (with 0 in
    the ID), so the kernel keeps remote frames with our IDs out too; error frames are not
    subscribed at all."""
    mask = EXTENDED_MASK | CAN_RTR_FLAG
    return [{"can_id": i, "can_mask": mask, "extended": True} for i in sorted(set(ids))]


def open_bus(config: BusConfig, receive_ids: Iterable[int]) -> can.BusABC:
    kwargs: dict[str, Any] = dict(config.options)
    if config.bitrate is not None:
        kwargs["bitrate"] = config.bitrate
    if config.interface == "virtual":
        kwargs.setdefault("receive_own_messages", False)
    if config.interface == "socketcan":
        kwargs.setdefault("ignore_rx_error_frames", True)  # python-can subscribes them by default
    try:
        return can.Bus(
            interface=config.interface,
            channel=config.channel,
            can_filters=None
            if config.interface in SOFTWARE_FILTERED
            else receive_filters(receive_ids),
            **kwargs,
        )
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise can.CanInitializationError(
            f"cannot open CAN bus {config.interface}:{config.channel}: {exc}"
        ) from exc
