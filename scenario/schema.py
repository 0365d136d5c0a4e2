"""The scenario file's schema (pydantic v2): unknown keys refused, numbers finite, paths kept as
written (resolved against the file's folder by `scenario.scenario`)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, Strict, StrictBool, StrictInt, model_validator

Num = Annotated[float, Strict()]  # an int or a float, never a string or a bool
Point = tuple[Num, Num]
Lag = Annotated[float, Strict(), Field(ge=0.0, le=5.0)]  # a servo lag in s (NmpcConfig's range)


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class FieldSection(Section):
    boundary: str | None = None  # GeoJSON Polygon/MultiPolygon or KML file
    polygon: list[Point] | None = None  # or the outline inline
    holes: list[list[Point]] = []  # inline inner boundaries (with `polygon`)
    crs: Literal["wgs84", "local"] | None = None  # default: wgs84 for files, local inline
    origin_lonlat: Point | None = None  # wgs84: origin of the local frame (default: centroid)
    headland_width: Num = Field(0.0, ge=0.0)

    @model_validator(mode="after")
    def _one_outline(self) -> FieldSection:
        if (self.boundary is None) == (self.polygon is None):
            raise ValueError("give exactly one of field.boundary (a file) or field.polygon")
        if self.holes and self.polygon is None:
            raise ValueError("field.holes go with field.polygon (a boundary file has its own)")
        return self


class PathSection(Section):
    file: str | None = None  # imported path: GeoJSON LineString or CSV x,y[,v]
    points: list[tuple[Num, ...]] | None = None  # or inline [x, y] / [x, y, v] (local)
    crs: Literal["wgs84", "local"] | None = None  # of the imported path
    working_width: Num | None = Field(None, gt=0.0)
    row_angle_deg: Num | Literal["auto"] = "auto"
    turn: Literal["auto", "semicircle", "bulb", "skip"] = "auto"
    turn_radius: Num | None = Field(None, gt=0.0)
    v_straight: Num = Field(1.92, gt=0.0)
    v_turn: Num = Field(1.3, gt=0.0)


class StartSection(Section):
    offset_m: Num = 0.0  # lateral offset of the controlled axle, left of the path > 0
    heading_deg: Num = Field(0.0, ge=-90.0, le=90.0)  # heading error at the start
    beta_deg: Num = Field(0.0, ge=-60.0, le=60.0)  # trailer hitch angle at the start


class EventSection(Section):
    at_s: Num = Field(ge=0.0)
    stop_for_s: Num = Field(gt=0.0)


class VehicleSection(Section):
    L_f: Num = Field(0.8, ge=0.0)
    L_r: Num = Field(1.3, gt=0.0)
    d1: Num = Field(0.5, ge=0.0)
    d2: Num = Field(1.3, gt=0.0)


VariableName = Annotated[str, Field(min_length=1, pattern=r"^\S(.*\S)?$")]


class PlantSection(Section):
    fmu: str | None = None  # default: the built FMU
    parameters: dict[str, Num] = {}  # plant-only values (explicit model mismatch)
    # the FMU's names for the project's (inputs, outputs, parameters): {gamma = "artic_angle"};
    # checked against the FMU's modelDescription.xml by the commands (sil.fmu_check)
    variables: dict[str, VariableName] = {}
    latency_s: Num = Field(0.0, ge=0.0, le=2.0)


class SensorsSection(Section):
    # ideal: the true state is published (plus the noise below, `run` only); realistic: RTK GNSS
    # and angle sensors with these sigmas, read by the EKF controller (sil.realism, issue 9)
    model: Literal["ideal", "realistic"] = "ideal"
    noise_pos_m: Num = Field(0.0, ge=0.0)
    noise_angle_deg: Num = Field(0.0, ge=0.0)
    hitch_sensor: StrictBool = True  # realistic: a hitch-angle (beta) sensor is fitted
    hitch_noise_deg: Num | None = Field(None, gt=0.0)  # realistic: default noise_angle_deg

    @model_validator(mode="after")
    def _realistic_needs_noise(self) -> SensorsSection:
        if self.model == "realistic" and (self.noise_pos_m <= 0 or self.noise_angle_deg <= 0):
            raise ValueError(
                "sensors.model = 'realistic' needs noise_pos_m > 0 and noise_angle_deg > 0 "
                "(the sensors' sigmas)"
            )
        return self


class ControllerSection(Section):
    model: Literal["trailer", "tractor"] = "trailer"
    solver: Literal["fast", "baseline"] = "fast"
    horizon: StrictInt = Field(60, ge=1, le=500)
    reference: Literal["time", "path"] = "path"  # paper-field states "time" (the paper's)
    v_max: Num = Field(2.0, gt=0.0)
    # time formulation: v_f against the reference's own front speed (NmpcConfig.speed_feedforward);
    # unset: on for the robust controller of a realistic scenario, off otherwise (the paper's)
    speed_feedforward: StrictBool | None = None
    # realistic sensors: the robust controller's EKF estimates a world-frame slide of the vehicle
    # (a side slope, e.g. [plant] parameters = { drift_y = 0.03 }) and tracks offset-free
    estimate_drift: StrictBool | None = None  # unset: off
    # realistic sensors: the servo lags the robust controller assumes [tau_gamma, tau_phi, tau_v]
    # in s (e.g. identified: metrics.json `identification`); unset: the plant's own lags
    lags: tuple[Lag, Lag, Lag] | None = None

    @model_validator(mode="after")
    def _feedforward_needs_time(self) -> ControllerSection:
        if self.speed_feedforward and self.reference == "path":
            raise ValueError(
                "speed_feedforward = true is for reference = 'time' (the path formulation has "
                "its own speed target)"
            )
        return self


class RunSection(Section):
    mode: Literal["lockstep", "realtime"] = "lockstep"
    layout: Literal["inline", "processes"] = "inline"
    steps: StrictInt | None = Field(None, ge=1)


class ObstacleSection(Section):
    x: Num
    y: Num
    radius: Num = Field(gt=0.0)


class ScenarioFile(Section):
    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    field: FieldSection | None = None
    path: PathSection
    start: StartSection = StartSection()
    events: list[EventSection] = []
    vehicle: VehicleSection = VehicleSection()
    plant: PlantSection = PlantSection()
    sensors: SensorsSection = SensorsSection()
    controller: ControllerSection = ControllerSection()
    run: RunSection = RunSection()
    obstacles: list[ObstacleSection] = []

    @model_validator(mode="after")
    def _field_or_path(self) -> ScenarioFile:
        imported = self.path.file is not None or self.path.points is not None
        if self.path.file is not None and self.path.points is not None:
            raise ValueError("give one of path.file or path.points")
        if imported == (self.field is not None):
            raise ValueError("give either [field] (rows are generated) or path.file / path.points")
        if self.field is not None and self.path.working_width is None:
            raise ValueError("path.working_width is required with [field]")
        if self.controller.lags is not None and self.sensors.model != "realistic":
            raise ValueError(
                "controller.lags needs sensors.model = 'realistic' (the robust controller's "
                "EKF, prediction and NMPC use them)"
            )
        if self.controller.estimate_drift and self.sensors.model != "realistic":
            raise ValueError(
                "controller.estimate_drift needs sensors.model = 'realistic' (the robust "
                "controller's EKF estimates the slide)"
            )
        for name in ("v_straight", "v_turn"):
            if getattr(self.path, name) > self.controller.v_max:
                raise ValueError(
                    f"path.{name} = {getattr(self.path, name)} m/s exceeds controller.v_max = "
                    f"{self.controller.v_max} m/s"
                )
        return self


def describe(error: Exception) -> str:
    """One line from a pydantic ValidationError: key path, value, what was expected."""
    from pydantic import ValidationError

    if not isinstance(error, ValidationError):
        return str(error)
    parts = []
    for e in error.errors(include_url=False):
        loc = ".".join(str(p) for p in e["loc"]) or "(top level)"
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            parts.append(f"{loc}: unknown key")
        elif e["type"] == "missing":
            parts.append(f"{loc}: required key missing")
        elif e["type"] == "value_error" and isinstance(e.get("input"), dict):
            parts.append(msg if not e["loc"] else f"{loc}: {msg}")  # a section's own check
        else:
            parts.append(f"{loc} = {e.get('input')!r}: {msg}")
    return "; ".join(parts)
