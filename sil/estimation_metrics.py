"""How well the sensed controller knew the truth: `estimation.{rms,max}.<state>` for metrics.json.

The controller publishes, per step, the state it handed the NMPC (`nmpc/estimate`, for the time
the command takes effect); the plant logs the truth every step. The error is taken at the same
instant (yaw differences wrapped), beside the counts of readings fused and rejected by reason."""

from __future__ import annotations

import logging
import math
import threading

import numpy as np
import zenoh

from contract import ContractError, KeySpace, StateEstimate, decode
from controller.model import STATE_NAMES

log = logging.getLogger("tractor_sil.estimation")


class EstimateLog:
    """Keeps every StateEstimate the controller publishes, by seq."""

    def __init__(self, session: zenoh.Session, keys: KeySpace) -> None:
        self.estimates: dict[int, StateEstimate] = {}
        self.undecodable = 0
        self._lock = threading.Lock()
        self._sub = session.declare_subscriber(keys.nmpc_estimate, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            estimate = decode(sample.payload.to_bytes(), StateEstimate)
        except ContractError as exc:
            self.undecodable += 1
            log.error("ignored a malformed state estimate: %s", exc)
            return
        with self._lock:
            self.estimates[estimate.seq] = estimate

    def close(self) -> None:
        self._sub.undeclare()

    def snapshot(self) -> list[StateEstimate]:
        with self._lock:
            return [self.estimates[k] for k in sorted(self.estimates)]


def estimation_metrics(estimates: list[StateEstimate], truth: np.ndarray, Ts: float) -> dict:
    """truth: (K, 6) true states at t = k·Ts. Estimates for instants outside the log are skipped."""
    rows = []
    for e in estimates:
        k = round(e.t_state / Ts)
        if 0 <= k < len(truth):
            rows.append(np.asarray(e.x) - truth[k])
    last = estimates[-1] if estimates else None
    out: dict = {
        "samples": len(rows),
        "fused": int(last.accepted) if last else 0,
        "rejected": dict(last.rejected) if last else {},
    }
    if not rows:
        out["rms"] = dict.fromkeys(STATE_NAMES)
        out["max"] = dict.fromkeys(STATE_NAMES)
        return out
    err = np.array(rows)
    err[:, 2] = (err[:, 2] + math.pi) % (2 * math.pi) - math.pi
    out["rms"] = {n: float(np.sqrt(np.mean(err[:, i] ** 2))) for i, n in enumerate(STATE_NAMES)}
    out["max"] = {n: float(np.max(np.abs(err[:, i]))) for i, n in enumerate(STATE_NAMES)}
    return out
