"""EKF state estimator on the paper's model and the tractor's sensor model.

State: the plant's six [x_t, y_t, theta_r, gamma, beta, phi], the servo-lag states
[gamma_cmd, phi_cmd, v_act] (controller.delay.Predictor; with no lags configured they just follow
the commands) and the model-error states [d2, w_x, w_y]: the trailer's hitch-to-axle length
(observable from the hitch angle's response in turns: a plant trailer longer than the
controller's shifts the trailer axle along the row) and a world-frame drift (a side slope; offset-
free tracking). Either is held at its nominal value (d2 = the controller's, no drift) when its
estimation is off. Readings (contract.measurement) are checked one by one before anything is fused:
non-finite, out of range, from the future, out of order or duplicated (per sensor), stale (older
than max_age_s), no fix, or an outlier by the innovation's Mahalanobis distance (chi-square gate).
Each rejection is counted and logged; a rejected reading changes nothing. Readings are fused in
time order after a `fusion_delay_s` hold, so sensors of different latencies need not arrive in
order; the estimate then stands at the newest fused reading's time stamp."""

from __future__ import annotations

import heapq
import itertools
import logging
import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from contract.measurement import Reading
from controller.buffered import Buffered
from controller.delay import CommandHistory, Predictor
from controller.ekf_library import FUSE_INPUTS, library
from controller.extended_model import D2, NXA, WX, WY, Lags, extended, parameters, pieces
from controller.kalman_update import ANGLE_STATES, GNSS_ROWS, READINGS, ROWS
from controller.model import ACTUATED_STATE_NAMES, NU, VehicleParams

log = logging.getLogger("tractor_sil.estimator")

BODIES = ("front", "rear")
REJECTIONS = (
    "non_finite",
    "out_of_range",
    "future",
    "out_of_order",
    "duplicate",
    "stale",
    "no_fix",
    "outlier",
    "unknown_sensor",
)
CHI2_999 = {1: 10.83, 2: 13.82, 3: 16.27}  # chi-square 99.9 % quantiles by dimension
POSITION_LIMIT = 1e5
ANGLE_LIMIT = math.pi / 2
HEADING_LIMIT = math.pi + 1e-9  # headings arrive wrapped
STATE_INDEX = {name: ACTUATED_STATE_NAMES.index(name) for name in ("gamma", "phi", "beta")}
assert all(ANGLE_STATES[name] == i for name, i in STATE_INDEX.items())
DIMENSION = {"gnss": GNSS_ROWS, **dict.fromkeys(ANGLE_STATES, 1)}  # rows of each reading
SLOT = {name: i for i, name in enumerate(READINGS)}  # a reading's entry in the update's mask
# its first row of z (kalman_update's layout: the fix's three, then one per angle in order)
ROW = {"gnss": 0, **{name: GNSS_ROWS + j for j, name in enumerate(ANGLE_STATES)}}
# fuse's w after [u, h, dt]: z, var and mask, in FUSE_INPUTS's layout; no reading there yet
_W = {name: start for name, start, _ in FUSE_INPUTS}
Z, VAR, MASK = _W["z"], _W["var"], _W["mask"]
EMPTY_READINGS = (0.0,) * ROWS + (1.0,) * ROWS + (0.0,) * len(READINGS)
assert Z == NU + 2 and VAR == Z + ROWS and MASK == VAR + ROWS == FUSE_INPUTS[-1][2] - len(READINGS)
MAX_STD = {"gnss": 100.0, "heading": 1.0, "gamma": 1.0, "phi": 1.0, "beta": 1.0}
GNSS_NAMES = frozenset(("x", "y", "heading"))
DEFAULT_ANGLE_STD = math.radians(0.1)  # an angle reading without its sigma


def _positive(owner: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise ValueError(f"{owner} must be a number > 0, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{owner} must be finite, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class EstimatorConfig:
    gnss_body: str = "front"  # the antenna's body and its lever arm from the joint (m)
    gnss_lever_arm: float = 1.5
    lags: Lags = field(default_factory=Lags)
    # process noise density per state (units/sqrt(s)): model error, slip, the trailer's geometry
    process_std: tuple[float, ...] = (0.02, 0.02, 0.005, 0.01, 0.02, 0.01, 0.01, 0.01, 0.05)
    initial_std: tuple[float, ...] = (0.05, 0.05, 0.02, 0.01, 0.1, 0.01, 0.01, 0.01, 0.05)
    gating: bool = True
    max_age_s: float = 0.5  # an older reading is stale
    fusion_delay_s: float = 0.0  # hold readings this long, then fuse them in time order
    position_timeout_s: float = 3.0  # without a valid position this long: controlled stop
    # model-error states: initial sigma and random-walk density; off = held at nominal
    estimate_d2: bool = True
    d2_std: float = 0.05  # m: a trailer 4 % off the controller's d2 at 1 sigma
    d2_process_std: float = 0.002  # m/sqrt(s)
    estimate_drift: bool = False
    drift_std: float = 0.05  # m/s
    drift_process_std: float = 0.005  # m/s/sqrt(s)

    def __post_init__(self) -> None:
        if self.gnss_body not in BODIES:
            raise ValueError(f"estimator.gnss_body must be one of {BODIES}, got {self.gnss_body!r}")
        if not isinstance(self.gnss_lever_arm, int | float) or abs(self.gnss_lever_arm) > 10:
            raise ValueError(
                f"estimator.gnss_lever_arm must be within ±10 m, got {self.gnss_lever_arm!r}"
            )
        if not isinstance(self.lags, Lags):
            raise ValueError("estimator.lags must be a Lags")
        for name in ("process_std", "initial_std"):
            values = getattr(self, name)
            if len(values) != len(ACTUATED_STATE_NAMES):
                raise ValueError(
                    f"estimator.{name} needs {len(ACTUATED_STATE_NAMES)} values "
                    f"{ACTUATED_STATE_NAMES}"
                )
            for v in values:
                _positive(f"estimator.{name}", v)
        for name in (
            "max_age_s",
            "position_timeout_s",
            "d2_std",
            "d2_process_std",
            "drift_std",
            "drift_process_std",
        ):
            _positive(f"estimator.{name}", getattr(self, name))
        for name in ("estimate_d2", "estimate_drift"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"estimator.{name} must be true or false")
        if (
            not isinstance(self.fusion_delay_s, int | float)
            or not 0 <= self.fusion_delay_s < self.max_age_s
        ):
            raise ValueError("estimator.fusion_delay_s must be in [0, max_age_s)")
        if not isinstance(self.gating, bool):
            raise ValueError("estimator.gating must be true or false")


class Ekf:
    def __init__(
        self,
        config: EstimatorConfig,
        vehicle: VehicleParams,
        history: CommandHistory,
        predictor: Predictor | None = None,
    ) -> None:
        self.config, self.vehicle, self.history = config, vehicle, history
        self.predictor = predictor or Predictor(vehicle, config.lags)
        initial, process = _model_error_stds(config)
        self._q = np.concatenate([config.process_std, process]) ** 2
        # the compiled prediction and update (controller.ekf_library), this configuration bound
        p = parameters(vehicle, self.predictor.lags, config.gnss_body, config.gnss_lever_arm)
        functions = library()
        self._piece = Buffered(functions.piece, fixed={4: self._q, 6: p})
        self._update = Buffered(functions.fuse, fixed={2: self._q, 3: p})
        self.x: np.ndarray | None = None  # None until initialised
        self.P = np.diag(np.concatenate([config.initial_std, initial]) ** 2)
        self.t = 0.0
        self.rejected: Counter[str] = Counter()
        self.accepted = 0
        self.last_position_t: float | None = None
        self._last_t: dict[str, float] = {}  # per sensor: newest time stamp seen
        self._pending: list[tuple[float, int, Reading]] = []
        self._order = itertools.count()

    # -- start ------------------------------------------------------------------------------
    def initialise(self, x0: np.ndarray, t: float, P0: np.ndarray | None = None) -> None:
        self.x, self.t = extended(np.asarray(x0, dtype=float), self.vehicle), float(t)
        if P0 is not None:
            P0 = np.array(P0, dtype=float)
            n = len(P0)  # the first n states' covariance; the model-error states keep theirs
            self.P[:n, :n] = P0
        self.last_position_t = float(t)

    def _initialise_from(self, r: Reading, angles: dict[str, float]) -> None:
        """From the first valid GNSS fix and the angle readings next to it (beta: 0 if unknown)."""
        c, p = self.config, self.vehicle
        gamma, phi, beta = (angles.get(k, 0.0) for k in ("gamma", "phi", "beta"))
        heading = r.values["heading"]
        theta_r = heading - gamma if c.gnss_body == "front" else heading
        e = lambda a: np.array([math.cos(a), math.sin(a)])  # noqa: E731
        arm = c.gnss_lever_arm * e(heading) * (1 if c.gnss_body == "front" else -1)
        joint = np.array([r.values["x"], r.values["y"]]) - arm
        trailer = joint - (p.d1 + p.L_r) * e(theta_r) - p.d2 * e(theta_r - beta)
        self.initialise(np.array([*trailer, theta_r, gamma, beta, phi]), r.t)
        log.info("estimator initialised at t=%.2f s from a %s GNSS fix", r.t, r.quality)

    # -- readings ---------------------------------------------------------------------------
    def receive(self, readings: tuple[Reading, ...], now: float) -> None:
        """Check each reading on arrival; fuse the held ones that are due, in time order (readings
        with the same time stamp in one update)."""
        valid = [r for r in readings if self._accepted(r, now)]
        due = now - self.config.fusion_delay_s + 1e-9
        if not self._pending and all(r.t <= due for r in valid):
            # nothing held and all due (always so without a fusion delay): the hold queue would
            # hand them back at once, in the same order (time, then arrival: a stable sort)
            batch = valid if _in_time_order(valid) else sorted(valid, key=_time_stamp)
        else:
            for r in valid:
                heapq.heappush(self._pending, (r.t, next(self._order), r))
            batch = []
            while self._pending and self._pending[0][0] <= due:
                batch.append(heapq.heappop(self._pending)[2])
        if self.x is None:
            self._try_initialise(batch)
        for group in _same_time(batch):
            self._fuse(group)

    def _accepted(self, r: Reading, now: float) -> bool:
        """r passes the checks (its time stamp is then its sensor's newest); else rejected."""
        reason = self._check(r, now)
        if reason is not None:
            self._reject(r, reason)
            return False
        self._last_t[r.sensor] = r.t
        return True

    def _check(self, r: Reading, now: float) -> str | None:
        sensor, values, std, t = r.sensor, r.values, r.std, r.t
        if sensor not in SLOT:
            return "unknown_sensor"
        if sensor == "gnss" and r.quality == "none":
            return "no_fix"
        finite = math.isfinite
        if not (all(map(finite, values.values())) and all(map(finite, std.values()))):
            return "non_finite"
        if not _in_range(sensor, values, std):
            return "out_of_range"
        if t > now + 1e-6:
            return "future"
        last = self._last_t.get(sensor)
        if last is not None and t == last:
            return "duplicate"
        if (last is not None and t < last) or (self.x is not None and t < self.t - 1e-9):
            return "out_of_order"
        if now - t > self.config.max_age_s + 1e-9:
            return "stale"
        return None

    def _reject(self, r: Reading, reason: str) -> None:
        self.rejected[reason] += 1
        level = logging.DEBUG if reason == "no_fix" else logging.WARNING
        log.log(level, "estimator rejected a %s reading (t=%.3f s): %s", r.sensor, r.t, reason)

    def _try_initialise(self, batch: list[Reading]) -> None:
        fixes = [r for r in batch if r.sensor == "gnss"]
        if not fixes:
            return
        angles = {r.sensor: r.values[r.sensor] for r in batch if r.sensor != "gnss"}
        self._initialise_from(fixes[0], angles)

    # -- EKF --------------------------------------------------------------------------------
    def predict_to(self, t: float) -> None:
        x, P, u, h, dt = self._last_piece(t)
        if h > 0:
            x, P = self._piece(x, P, u, h, dt)
        self.x, self.P = x, P
        self.t = max(self.t, t)

    def _last_piece(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
        """The prediction to t under the commands in force since the estimate's time stamp, but
        its last RK4 piece: (x, P, u, h, dt) for piece or fuse (dt: the process noise's time,
        the segment's duration at its last piece). h = 0 when t is the estimate's own time:
        then piece and fuse leave x and P as they are."""
        assert self.x is not None
        x, P = self.x, self.P
        segments = self.history.segments(self.t, t)
        for i, (duration, u) in enumerate(segments):
            steps = pieces(duration)
            for j, h in enumerate(steps):
                segment_end = j == len(steps) - 1
                dt = duration if segment_end else 0.0  # the process noise once per segment
                if segment_end and i == len(segments) - 1:
                    return x, P, u, h, dt
                x, P = self._piece(x, P, u, h, dt)
        return x, P, np.zeros(NU), 0.0, 0.0

    def _fuse(self, group: list[Reading]) -> None:
        """Predict to the readings' time, gate each one alone, update with the accepted ones at
        once; rejected readings leave everything as it was."""
        if self.x is None:
            return
        t = group[0].t
        x, P, u, h, dt = self._last_piece(t)
        w = [*u.tolist(), h, dt, *EMPTY_READINGS]  # fuse's w (ekf_library.FUSE_INPUTS)
        for r in group:
            _place(r, w)
        accepted = group
        x_in, P_in, w_in = self._update.inputs
        x_out, P_out, distance2 = self._update.outputs
        x_in[...], P_in[...] = x, P
        while True:
            w_in[...] = w
            self._update.evaluate()
            if not self.config.gating:
                break
            d = distance2.tolist()
            failed = [r for r in accepted if d[SLOT[r.sensor]] > CHI2_999[DIMENSION[r.sensor]]]
            if not failed:
                break
            for r in failed:
                self._reject(r, "outlier")
                w[MASK + SLOT[r.sensor]] = 0.0
            accepted = [r for r in accepted if r not in failed]
            if not accepted:
                return
        x_next, P_next = x_out.copy(), P_out.copy(order="K")
        nominal = self.vehicle.d2  # a trailer is not half or twice as long as on its drawing
        x_next[D2] = min(max(x_next[D2], 0.5 * nominal), 2.0 * nominal)
        self.x, self.P = x_next, P_next
        self.t = max(self.t, t)
        self.accepted += len(accepted)
        if w[MASK + SLOT["gnss"]]:
            self.last_position_t = t

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.maximum(np.diag(self.P), 0.0))


NOMINAL_STD = 1e-9  # a model-error state whose estimation is off: held at its nominal value


def _model_error_stds(c: EstimatorConfig) -> tuple[np.ndarray, np.ndarray]:
    """Initial sigma and random-walk density of [d2, w_x, w_y]."""
    d2 = (c.d2_std, c.d2_process_std) if c.estimate_d2 else (NOMINAL_STD, NOMINAL_STD)
    w = (c.drift_std, c.drift_process_std) if c.estimate_drift else (NOMINAL_STD, NOMINAL_STD)
    initial = np.array([d2[0], w[0], w[0]])
    process = np.array([d2[1], w[1], w[1]])
    assert len(initial) == NXA - D2 and WY == NXA - 1 and WX == D2 + 1
    return initial, process


def _in_range(sensor: str, values: Mapping[str, float], std: Mapping[str, float]) -> bool:
    if sensor == "gnss":
        if values.keys() != GNSS_NAMES:
            return False
        position, sigma = POSITION_LIMIT, MAX_STD["gnss"]
        return (
            abs(values["x"]) <= position
            and abs(values["y"]) <= position
            and abs(values["heading"]) <= HEADING_LIMIT
            and 0 < std.get("x", 0.01) <= sigma
            and 0 < std.get("y", 0.01) <= sigma
            and 0 < std.get("heading", 0.01) <= MAX_STD["heading"]
        )
    if len(values) != 1 or sensor not in values:
        return False
    return abs(values[sensor]) < ANGLE_LIMIT and 0 < std.get(sensor, 0.01) <= 1.0


def _place(r: Reading, w: list[float]) -> None:
    """r's values, variances and mask entry into fuse's w (ekf_library.FUSE_INPUTS)."""
    sensor, v, std = r.sensor, r.values, r.std
    row = ROW[sensor]
    if sensor == "gnss":
        w[Z + row : Z + row + GNSS_ROWS] = v["x"], v["y"], v["heading"]
        get = std.get
        w[VAR + row : VAR + row + GNSS_ROWS] = (
            max(get("x", 0.01), 1e-6) ** 2,
            max(get("y", 0.01), 1e-6) ** 2,
            max(get("heading", 0.01), 1e-6) ** 2,
        )
    else:
        w[Z + row] = v[sensor]
        w[VAR + row] = max(std.get(sensor, DEFAULT_ANGLE_STD), 1e-6) ** 2
    w[MASK + SLOT[sensor]] = 1.0


def _time_stamp(r: Reading) -> float:
    return r.t


def _in_time_order(readings: list[Reading]) -> bool:
    return all(a.t <= b.t for a, b in itertools.pairwise(readings))


def _same_time(batch: list[Reading]) -> list[list[Reading]]:
    """Time-ordered readings grouped by identical time stamps."""
    groups: list[list[Reading]] = []
    for r in batch:
        if groups and groups[-1][0].t == r.t:
            groups[-1].append(r)
        else:
            groups.append([r])
    return groups
