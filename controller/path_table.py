"""The reference path as a function of arc length s, for the path-parametrised NMPC.

Built from the reference samples alone (x, y, yaw every Ts): s is the cumulative distance, the
planned speed at s is the sample spacing / Ts (so a time-indexed reference carries its speed
profile by position), curvature is dyaw/ds. Evaluated by linear interpolation in s; the OCP gets,
per horizon node, the path point, tangent, curvature and speed cap at a guessed progress s_bar
(a local linearisation, keeping the QP small).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

NR = 6  # per-node path parameters: x, y, yaw, curvature, s_bar, speed cap
PROGRESS_BACK = 0.5  # m; the measured progress may fall back this much (noise, settling)
PROGRESS_AHEAD = 0.1  # m; with PROGRESS_GAIN x the distance moved: how far progress may advance
PROGRESS_GAIN = 1.5  # projection speed / point speed, inside a curve (R / (R - offset))
BRAKE_DECEL = 0.3  # m/s^2; the speed cap brakes this gently ahead of a slower part and the end
SLOW_HOLD_M = 4.0  # m; the cap rises only this far past a slower part (the vehicle has left it)
MIN_STEP = 1e-9  # m; repeated samples (a stationary reference) add no length


@dataclass(frozen=True)
class PathTable:
    s: np.ndarray  # (K,) strictly increasing arc length, s[0] = 0
    xy: np.ndarray  # (K, 2)
    yaw: np.ndarray  # (K,) unwrapped
    kappa: np.ndarray  # (K,)
    speed: np.ndarray  # (K,) planned speed at s (m/s)
    cap: np.ndarray  # (K,) speed cap: planned speed, braking ahead of slower parts, 0 at the end

    @classmethod
    def from_states(cls, states: np.ndarray, Ts: float) -> PathTable:
        """From (K, >=3) reference rows [x, y, yaw, ...] sampled every Ts."""
        ref = np.asarray(states, dtype=float)
        steps = np.linalg.norm(np.diff(ref[:, :2], axis=0), axis=1)
        keep = np.concatenate([[True], steps > MIN_STEP])
        if keep.sum() < 2:
            raise ValueError("path reference: the reference has no length (all samples equal)")
        xy, yaw = ref[keep, :2], np.unwrap(ref[keep, 2])
        ds = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(ds)])
        # time per kept step: the samples dropped in between were a planned wait, not speed
        ticks = np.diff(np.flatnonzero(keep))
        speed = np.concatenate([ds / (ticks * Ts), [ds[-1] / (ticks[-1] * Ts)]])
        kappa = np.concatenate([np.diff(yaw) / ds, [0.0]])
        cap = np.minimum(_braking_cap(s, speed), _held_low(s, speed))
        return cls(s=s, xy=xy, yaw=yaw, kappa=kappa, speed=speed, cap=cap)

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def point(self, s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        return np.stack(
            [np.interp(s, self.s, self.xy[:, 0]), np.interp(s, self.s, self.xy[:, 1])], -1
        )

    def speed_cap(self, s: np.ndarray) -> np.ndarray:
        """The cap by position (m/s): never above the planned speed, 0 at the path end."""
        return np.interp(np.asarray(s, dtype=float), self.s, self.cap)

    def parameters(self, s_bar: np.ndarray) -> np.ndarray:
        """(len(s_bar), NR) rows [x, y, yaw, kappa, s_bar, cap] for the OCP's nodes."""
        s_bar = np.clip(np.asarray(s_bar, dtype=float), 0.0, self.length)
        xy = self.point(s_bar)
        # curvature of the segment s_bar lies on (piecewise constant, not smeared across joins)
        i = np.clip(np.searchsorted(self.s, s_bar, side="right") - 1, 0, len(self.s) - 1)
        yaw = self.yaw[i] + self.kappa[i] * (s_bar - self.s[i])
        return np.column_stack([xy, yaw, self.kappa[i], s_bar, self.speed_cap(s_bar)])

    def project(self, point: np.ndarray, s_lo: float, s_hi: float) -> tuple[float, float]:
        """Progress s in [s_lo, s_hi] of the path point nearest to `point`, and its distance."""
        lo = max(0, int(np.searchsorted(self.s, s_lo, side="right")) - 1)
        hi = min(len(self.s) - 1, int(np.searchsorted(self.s, s_hi, side="left")))
        if hi <= lo:
            hi = min(lo + 1, len(self.s) - 1)
            lo = hi - 1
        a, b = self.xy[lo:hi], self.xy[lo + 1 : hi + 1]
        d = b - a
        seg_len2 = np.maximum(np.sum(d * d, axis=1), MIN_STEP)
        t = np.clip(np.sum((point - a) * d, axis=1) / seg_len2, 0.0, 1.0)
        foot = a + t[:, None] * d
        dist = np.linalg.norm(point - foot, axis=1)
        j = int(np.argmin(dist))
        s = self.s[lo + j] + t[j] * (self.s[lo + j + 1] - self.s[lo + j])
        return float(np.clip(s, s_lo, s_hi)), float(dist[j])

    def advance(
        self, point: np.ndarray, progress: float | None, last_point: np.ndarray, entry: float = 0.0
    ) -> tuple[float, float]:
        """The next progress of a driven point and its distance from the path: projected near the
        previous progress, never ahead of what the point could have covered since `last_point`
        (a far point cannot skip), never backwards (no lap twice). First call (`progress` None):
        from `entry`."""
        if progress is None:
            lo = entry
            hi = min(self.length, lo + PROGRESS_AHEAD)
        else:
            moved = float(np.linalg.norm(point - last_point))
            lo = max(0.0, progress - PROGRESS_BACK)
            hi = min(self.length, progress + PROGRESS_GAIN * moved + PROGRESS_AHEAD)
        s, distance = self.project(point, lo, hi)
        return max(s, progress or 0.0), distance

    def first_entry(
        self, point: np.ndarray, heading: float, radius: float, max_heading: float
    ) -> float | None:
        """Smallest progress s whose path point lies within `radius` of `point` with the path's
        yaw within `max_heading` (rad) of `heading`, or None: where a vehicle standing on the
        path (a re-engagement mid-field) joins it."""
        a, d = self.xy[:-1], np.diff(self.xy, axis=0)
        seg_len2 = np.maximum(np.sum(d * d, axis=1), MIN_STEP)
        t = np.clip(np.sum((point - a) * d, axis=1) / seg_len2, 0.0, 1.0)
        dist = np.linalg.norm(point - (a + t[:, None] * d), axis=1)
        s = self.s[:-1] + t * np.diff(self.s)
        yaw = self.yaw[:-1] + t * np.diff(self.yaw)
        error = np.abs(np.remainder(heading - yaw + math.pi, 2 * math.pi) - math.pi)
        hits = (dist <= radius) & (error <= max_heading)
        if not hits.any():
            return None
        first = int(np.argmax(hits))  # the earliest stretch of hits, at its nearest point
        end = first + int(np.argmin(hits[first:])) if not hits[first:].all() else len(hits)
        return float(s[first + int(np.argmin(dist[first:end]))])

    def heading_error(self, s: float, heading: float) -> float:
        """Heading minus the path's yaw at s, wrapped to (-pi, pi]."""
        yaw = float(np.interp(s, self.s, self.yaw))
        return math.remainder(heading - yaw, 2 * math.pi)


def _braking_cap(s: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """min over s' >= s of sqrt(v(s')^2 + 2 a (s' - s)), with v = 0 at the end: one backward pass."""
    cap = speed.astype(float).copy()
    cap[-1] = 0.0
    for k in range(len(s) - 2, -1, -1):
        cap[k] = min(speed[k], math.sqrt(cap[k + 1] ** 2 + 2 * BRAKE_DECEL * (s[k + 1] - s[k])))
    return cap


def _held_low(s: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """min of the planned speed over [s - SLOW_HOLD_M, s]: no speeding up while the vehicle,
    running a little ahead of its progress, may still be in the slower part."""
    start = np.searchsorted(s, s - SLOW_HOLD_M, side="left")
    return np.array([speed[a : k + 1].min() for k, a in enumerate(start)])
