"""WGS84 lon/lat <-> a local metric frame (pyproj): a transverse Mercator centred on the field,
so x points east and y north in metres, with scale 1 at the origin (an ENU plane)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from scenario.errors import ScenarioError

if TYPE_CHECKING:
    from pyproj import CRS


@dataclass(frozen=True)
class LocalFrame:
    lon0: float
    lat0: float

    def __post_init__(self) -> None:
        if not (-180.0 <= self.lon0 <= 180.0 and -85.0 <= self.lat0 <= 85.0):
            raise ScenarioError(
                f"origin lon/lat ({self.lon0}, {self.lat0}) is not a WGS84 position "
                "(lon in [-180, 180], lat in [-85, 85]); is the file in local metres (crs = 'local')?"
            )

    def _crs(self) -> CRS:
        from pyproj import CRS  # imported here: only WGS84 fields need it, and it loads slowly

        return CRS.from_proj4(
            f"+proj=tmerc +lat_0={self.lat0!r} +lon_0={self.lon0!r} +k=1 +x_0=0 +y_0=0 "
            "+ellps=WGS84 +units=m +no_defs"
        )

    def to_local(self, lonlat: np.ndarray) -> np.ndarray:
        lonlat = np.asarray(lonlat, dtype=float)
        _check_lonlat(lonlat)
        from pyproj import Transformer

        t = Transformer.from_crs("EPSG:4326", self._crs(), always_xy=True)
        x, y = t.transform(lonlat[:, 0], lonlat[:, 1])
        return np.column_stack([x, y])

    def to_wgs84(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=float)
        from pyproj import Transformer

        t = Transformer.from_crs(self._crs(), "EPSG:4326", always_xy=True)
        lon, lat = t.transform(xy[:, 0], xy[:, 1])
        return np.column_stack([lon, lat])


def frame_for(lonlat: np.ndarray) -> LocalFrame:
    """A frame centred on the middle of the points' bounding box."""
    lonlat = np.asarray(lonlat, dtype=float)
    _check_lonlat(lonlat)
    lo, hi = lonlat.min(axis=0), lonlat.max(axis=0)
    return LocalFrame(float((lo[0] + hi[0]) / 2), float((lo[1] + hi[1]) / 2))


def _check_lonlat(lonlat: np.ndarray) -> None:
    bad = ~((np.abs(lonlat[:, 0]) <= 180.0) & (np.abs(lonlat[:, 1]) <= 85.0))
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ScenarioError(
            f"coordinate {i} ({lonlat[i, 0]}, {lonlat[i, 1]}) is not WGS84 lon/lat; "
            "set crs = 'local' for coordinates in metres"
        )
