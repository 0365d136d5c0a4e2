"""When a `tractor-sil run` of the path formulation is done: the controlled point has reached the
path end and the vehicle has stood there (closed-loop ends the same way, from the guidance's own
progress; the run's plant side has only the plant's state, so it follows the progress itself).

Progress is measured like the guidance does it: the point projected onto the path near its
previous progress, never more than it could have driven ahead, never backwards - so a point off
the path or lagging far behind cannot count as having arrived.
"""

from __future__ import annotations

import numpy as np

from controller.config import NmpcConfig
from controller.model import plant_to_controller
from controller.path_table import PathTable
from sil.closed_loop import STANDING_S, STANDING_V

END_M = 0.05  # m; progress this close to the path length is the end (closed-loop's test)
NEAR_M = 0.5  # m; and the point must stand this close to the path (the coverage radius)


class PathEnd:
    """Feed it every step; `done` turns True once the point has stood at the path end."""

    def __init__(self, config: NmpcConfig, reference_states: np.ndarray) -> None:
        self.config = config
        self.path = PathTable.from_states(reference_states, config.Ts)
        self.Ts = config.Ts
        self.progress: float | None = None
        self._last = np.zeros(2)
        self._standing_steps = 0

    def update(self, x_plant: np.ndarray, v_f: float) -> bool:
        """The plant state and the applied v_f of this step: True once done."""
        x_plant = np.asarray(x_plant, dtype=float)
        if x_plant.shape != (6,) or not np.all(np.isfinite(x_plant)) or not np.isfinite(v_f):
            self._standing_steps = 0  # a bad sample proves nothing; the run's own checks report
            return False
        # the point the controller steers: the trailer axle, or the front axle (tractor model)
        point = np.asarray(plant_to_controller(self.config.vehicle, self.config.model, x_plant))
        point = point[:2]
        distance = self._follow(point)
        arrived = self.progress is not None and self.progress >= self.path.length - END_M
        if arrived and distance <= NEAR_M and abs(v_f) <= STANDING_V:
            self._standing_steps += 1
        else:
            self._standing_steps = 0
        return self._standing_steps * self.Ts >= STANDING_S - 1e-9

    def _follow(self, point: np.ndarray) -> float:
        self.progress, distance = self.path.advance(point, self.progress, self._last)
        self._last = point
        return distance
