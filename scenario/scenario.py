"""One `Scenario`, built once from a TOML file or a built-in name, used by every command.

Loading reads and validates the file, resolves its geometry (boundary file or inline polygon,
WGS84 projected to a local frame) and checks that the route or the imported path is drivable.
`to_toml()` writes the resolved scenario with every default and the geometry inline, so a run
folder's scenario.toml repeats the run without the files it came from.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from dataclasses import field as dataclass_field
from functools import cached_property
from pathlib import Path

import numpy as np
import tomli_w
from pydantic import ValidationError
from shapely.geometry import Polygon

from controller.config import NmpcConfig
from controller.model import VehicleParams
from controller.obstacles import Ellipse
from controller.reference import ReferencePath, sample_path
from scenario.boundary import field_polygon, read_rings
from scenario.coverage import Coverage, CoverageSpec, plan_coverage
from scenario.errors import ScenarioError
from scenario.imported import imported_reference, read_points
from scenario.projection import LocalFrame, frame_for
from scenario.schema import ScenarioFile, describe
from scenario.turns import min_turn_radius

BUILTIN_DIR = Path(__file__).resolve().parent / "builtin"
DEFAULT_TS = 0.1


def builtin_names() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in BUILTIN_DIR.glob("*.toml")))


def load_scenario(name_or_file: str | Path) -> Scenario:
    """A built-in name (see `builtin_names`) or a path to a .toml file."""
    text = str(name_or_file)
    if text in builtin_names():
        return Scenario.from_file(BUILTIN_DIR / f"{text}.toml")
    path = Path(text)
    if path.suffix.lower() != ".toml" and not path.exists():
        raise ScenarioError(
            f"unknown scenario {text!r}: neither a built-in ({', '.join(builtin_names())}) "
            "nor a .toml file"
        )
    return Scenario.from_file(path)


@dataclass(frozen=True)
class Scenario:
    spec: ScenarioFile  # resolved: geometry inline in local metres, file paths absolute
    source: Path | None = None
    field: Polygon | None = None
    coverage: Coverage | None = None
    _references: dict = dataclass_field(default_factory=dict, compare=False, repr=False)

    # -- building -------------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: Path) -> Scenario:
        if path.is_dir():
            raise ScenarioError(f"scenario file {path} is a folder, not a TOML file")
        if not path.is_file():
            raise ScenarioError(f"scenario file {path} not found")
        try:
            data = tomllib.loads(path.read_text())
        except (UnicodeDecodeError, OSError) as exc:
            raise ScenarioError(f"{path}: cannot be read ({exc})") from exc
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{path}: malformed TOML ({exc})") from exc
        return cls.from_dict(data, base=path.parent, source=path)

    @classmethod
    def from_dict(cls, data: dict, *, base: Path, source: Path | None = None) -> Scenario:
        where = source.name if source else "scenario"
        try:
            spec = ScenarioFile.model_validate(data)
        except ValidationError as exc:
            raise ScenarioError(f"{where}: {describe(exc)}") from exc
        spec = _resolve_files(spec, base)
        polygon = _field(spec) if spec.field is not None else None
        scenario = cls(spec, source, polygon)
        if polygon is not None:
            object.__setattr__(scenario, "coverage", plan_coverage(polygon, scenario.coverage_spec))
        _check_start_clear(spec, scenario.reference(DEFAULT_TS))  # checked now, not at step 0
        return scenario

    # -- what the consumers take ----------------------------------------------------------
    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def is_builtin(self) -> bool:
        return self.source is not None and self.source.parent == BUILTIN_DIR

    @property
    def label(self) -> str:
        """How the run and the config queryable name it: built-in name or file path."""
        if self.is_builtin:
            return self.name
        return str(self.source) if self.source is not None else self.name

    @property
    def vehicle(self) -> VehicleParams:
        v = self.spec.vehicle
        return VehicleParams(L_f=v.L_f, L_r=v.L_r, d1=v.d1, d2=v.d2)

    @cached_property
    def min_radius(self) -> float:
        defaults = NmpcConfig()
        return min_turn_radius(self.vehicle, defaults.gamma_max, defaults.phi_max)

    @property
    def coverage_spec(self) -> CoverageSpec:
        p, f = self.spec.path, self.spec.field
        assert p.working_width is not None and f is not None
        return CoverageSpec(
            working_width=p.working_width,
            row_angle_deg=None if p.row_angle_deg == "auto" else float(p.row_angle_deg),
            headland_width=f.headland_width,
            turn=p.turn,
            turn_radius=p.turn_radius,
            min_radius=self.min_radius,
            v_straight=p.v_straight,
            v_turn=p.v_turn,
        )

    def reference(self, Ts: float) -> ReferencePath:
        if Ts not in self._references:
            if self.coverage is not None:
                segments = list(self.coverage.segments)
                _check_duration(sum(s.length / s.speed for s in segments))
                self._references[Ts] = sample_path(segments, Ts)
            else:
                p = self.spec.path
                points = np.array(p.points, dtype=float)
                self._references[Ts] = imported_reference(
                    points, Ts, p.v_straight, self.spec.controller.v_max, self.min_radius
                )
        return self._references[Ts]

    def nmpc_config(self, **overrides: object) -> NmpcConfig:
        """The controller's options: the scenario's, then the command line's `overrides`."""
        c = self.spec.controller
        obstacles = tuple(Ellipse(o.x, o.y, o.radius, o.radius) for o in self.spec.obstacles)
        values = {
            "vehicle": self.vehicle,
            "model": c.model,
            "solver": c.solver,
            "N": c.horizon,
            "v_max": c.v_max,
            "reference": c.reference,
            "obstacles": obstacles,
        }
        if c.speed_feedforward is not None:  # unset: the robust controller decides (sil.realism)
            values["speed_feedforward"] = c.speed_feedforward
        values.update({k: v for k, v in overrides.items() if v is not None})
        return NmpcConfig().updated(**values)

    def plant_params(self) -> dict[str, float]:
        """FMU parameters: the vehicle's lengths, then the plant-only values (the mismatch)."""
        v = self.spec.vehicle
        return {"L_f": v.L_f, "L_r": v.L_r, "d1": v.d1, "d2": v.d2, **self.spec.plant.parameters}

    @property
    def plant_variables(self) -> dict[str, str]:
        """The plant FMU's names for the project's variables, where they differ."""
        return dict(self.spec.plant.variables)

    @property
    def fmu(self) -> Path | None:
        return Path(self.spec.plant.fmu) if self.spec.plant.fmu else None

    @property
    def start_offset(self) -> tuple[float, float, float]:
        """(lateral m, heading rad, beta rad) of the start pose relative to the path start."""
        s = self.spec.start
        return s.offset_m, math.radians(s.heading_deg), math.radians(s.beta_deg)

    @property
    def realistic(self) -> bool:
        """Sensors, latency and lags are modelled by the realism runtime (sil.realism)."""
        return self.spec.sensors.model == "realistic"

    @property
    def latency_steps(self) -> int:
        """The ideal plant's stale published state (realistic: 0, the ECU applies late)."""
        return 0 if self.realistic else round(self.spec.plant.latency_s / DEFAULT_TS)

    @property
    def noise_std(self) -> tuple[float, ...]:
        """The ideal plant's noise on the published state (realistic: 0, the sensors have it)."""
        if self.realistic:
            return (0.0,) * 6
        s = self.spec.sensors
        return (s.noise_pos_m,) * 2 + (math.radians(s.noise_angle_deg),) * 4

    # -- writing ----------------------------------------------------------------------------
    def resolved(self) -> dict:
        return self.spec.model_dump(mode="json", exclude_none=True)

    def to_toml(self) -> str:
        return tomli_w.dumps(self.resolved())

    def write(self, path: Path) -> Path:
        path.write_text(self.to_toml())
        return path


MAX_DURATION_S = 24 * 3600.0  # a reference longer than a day is a unit mistake, not a field


def _check_duration(seconds: float) -> None:
    if seconds > MAX_DURATION_S:
        raise ScenarioError(
            f"the path takes {seconds / 3600:.0f} h at its speeds (more than 24 h): check "
            "path.v_straight / v_turn and the field's units"
        )


def _check_start_clear(spec: ScenarioFile, reference: ReferencePath) -> None:
    """The controlled axle starts at the path start: inside a keep-out circle no solve is
    feasible (the controller would stop at once)."""
    x0, y0 = (float(v) for v in reference.xy[0])
    for i, o in enumerate(spec.obstacles):
        if math.hypot(x0 - o.x, y0 - o.y) <= o.radius:
            raise ScenarioError(
                f"obstacles.{i} (x = {o.x}, y = {o.y}, radius = {o.radius}) covers the path's "
                f"start ({x0:.2f}, {y0:.2f}): the vehicle would start inside it"
            )


# -- resolution ----------------------------------------------------------------------------------
def _resolve_files(spec: ScenarioFile, base: Path) -> ScenarioFile:
    """Geometry inline in local metres, the FMU path absolute: the file stands on its own."""
    updates: dict = {}
    if spec.field is not None and spec.field.boundary is not None:
        updates["field"] = _inline_field(spec, base)
    if spec.path.file is not None:
        updates["path"] = _inline_path(spec, base)
    elif spec.path.points is not None and spec.path.crs == "wgs84":
        updates["path"] = spec.path.model_copy(
            update={"points": _project_points(np.array(spec.path.points)), "crs": "local"}
        )
    if spec.field is not None and spec.field.boundary is None and spec.field.crs == "wgs84":
        f = spec.field
        rings = [np.array(f.polygon, dtype=float)] + [np.array(h, dtype=float) for h in f.holes]
        updates["field"] = _field_from_rings(f, rings, "wgs84", "field.polygon")
    if spec.plant.fmu is not None:
        fmu = (base / spec.plant.fmu).resolve()
        updates["plant"] = spec.plant.model_copy(update={"fmu": str(fmu)})
    spec = spec.model_copy(update=updates)
    if spec.field is not None and spec.field.crs is None:
        spec = spec.model_copy(update={"field": spec.field.model_copy(update={"crs": "local"})})
    return spec


def _inline_field(spec: ScenarioFile, base: Path):
    f = spec.field
    assert f is not None and f.boundary is not None
    rings, kind = read_rings(base / f.boundary)
    crs = "wgs84" if kind == "wgs84" else (f.crs or "wgs84")
    if kind == "wgs84" and f.crs == "local":
        raise ScenarioError("field.crs = 'local' but a KML boundary is always WGS84 lon/lat")
    return _field_from_rings(f, rings, crs, f"field.boundary ({f.boundary})")


def _field_from_rings(f, rings: list[np.ndarray], crs: str, where: str):
    origin = f.origin_lonlat
    if crs == "wgs84":
        frame = LocalFrame(*origin) if origin is not None else frame_for(rings[0])
        rings = [frame.to_local(r) for r in rings]
        origin = (frame.lon0, frame.lat0)
    field_polygon(rings, where)  # every geometry error names the file now
    to_list = [tuple(map(float, p)) for p in _open_ring(rings[0])]
    holes = [[tuple(map(float, p)) for p in _open_ring(r)] for r in rings[1:]]
    return f.model_copy(
        update={
            "boundary": None,
            "polygon": to_list,
            "holes": holes,
            "crs": "local",
            "origin_lonlat": origin,
        }
    )


def _open_ring(ring: np.ndarray) -> np.ndarray:
    ring = np.asarray(ring, dtype=float)
    return ring[:-1] if len(ring) > 1 and np.array_equal(ring[0], ring[-1]) else ring


def _inline_path(spec: ScenarioFile, base: Path):
    p = spec.path
    assert p.file is not None
    points, kind = read_points(base / p.file)
    crs = p.crs or ("wgs84" if kind == "geojson" else "local")
    if crs == "wgs84":
        points = _project_points(points)
    return p.model_copy(
        update={"file": None, "points": [tuple(map(float, r)) for r in points], "crs": "local"}
    )


def _project_points(points: np.ndarray) -> list[tuple[float, ...]]:
    frame = frame_for(points[:, :2])
    xy = frame.to_local(points[:, :2])
    return [tuple(map(float, r)) for r in np.column_stack([xy, points[:, 2:]])]


def _field(spec: ScenarioFile) -> Polygon:
    f = spec.field
    assert f is not None and f.polygon is not None
    rings = [np.array(f.polygon, dtype=float)] + [np.array(h, dtype=float) for h in f.holes]
    return field_polygon(rings, "field.polygon")
