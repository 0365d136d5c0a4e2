"""Named realism profiles: what a real tractor adds to the paper's ideal loop, on both sides.

Plant side: sensors (sil.sensors), valves and a command delay (sil.actuators), FMU lags and a
geometry that differs from the controller's, CAN frame loss. Controller side: the sensed guidance
(controller.sensed: EKF, delay compensation, lag-aware prediction). `paper-field` has none of it,
so the paper's numbers stay reproducible."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from controller.config import NmpcConfig
from controller.estimator import EstimatorConfig
from controller.extended_model import Lags
from controller.sensed import SensingConfig
from sil.actuators import ActuatorConfig
from sil.sensors import SensorsConfig
from sil.sensors.angle import AngleSensor
from sil.sensors.gnss import GnssSensor, Outage

if TYPE_CHECKING:
    from scenario import Scenario


@dataclass(frozen=True)
class Realism:
    sensors: SensorsConfig | None = None  # None: the controller gets the true state
    actuators: ActuatorConfig = field(default_factory=ActuatorConfig)
    fmu_params: dict[str, float] = field(default_factory=dict)  # lags, true geometry
    can_loss: float = 0.0  # probability that a CAN frame is lost (each direction)
    sensing: SensingConfig | None = None  # the robust controller; None: today's controller

    def __post_init__(self) -> None:
        p = self.can_loss
        if isinstance(p, bool) or not isinstance(p, int | float) or not 0 <= p < 0.5:
            raise ValueError(f"realism.can_loss must be in [0, 0.5), got {p!r}")
        if self.sensing is not None and self.sensors is None:
            raise ValueError("the sensed controller needs sensors on the plant")

    @property
    def clock_delay_s(self) -> float:
        """When the controller's reference clock starts (the metrics use the same clock)."""
        return self.sensing.clock_delay_s if self.sensing is not None else 0.0

    def nmpc_config(self, nmpc: NmpcConfig) -> NmpcConfig:
        """The NMPC the robust controller runs (its model through the servo lags, if so
        configured); today's controller keeps the paper's model."""
        return self.sensing.nmpc_config(nmpc) if self.sensing is not None else nmpc

    def without_hitch_sensor(self) -> Realism:
        """No beta sensor; then d2 is unobservable too (the tractor's motion does not depend on
        the trailer), so the estimator holds it at the controller's value."""
        assert self.sensors is not None
        angles = tuple(a for a in self.sensors.angles if a.joint != "beta")
        sensing = self.sensing
        if sensing is not None:
            sensing = replace(sensing, estimator=replace(sensing.estimator, estimate_d2=False))
        return replace(self, sensors=replace(self.sensors, angles=angles), sensing=sensing)

    def with_controller(self, robust: bool) -> Realism:
        """The same plant with today's controller (robust=False: it is handed the true state)."""
        if robust:
            return self
        return replace(self, sensing=None, sensors=None)


ISSUE_LAGS = Lags(tau_gamma=0.2, tau_phi=0.2, tau_v=0.3)
GNSS_LEVER_ARM_M = 1.5  # RTK antenna ahead of the joint, on the front body
VALVE_RATE_FRACTION = 0.8  # valves reach 80 % of the NMPC's omega bound
CAN_LOSS = 0.01


def realistic(
    nmpc: NmpcConfig | None = None,
    *,
    lags: Lags = ISSUE_LAGS,
    delay_steps: int = 1,
    gnss_sigma_m: float = 0.01,
    angle_sigma: float = math.radians(0.1),
    hitch_sigma: float | None = math.radians(0.2),
    d2_plant: float | None = None,
    speed_feedforward: bool = True,
    controller_lags: Lags | None = None,
) -> Realism:
    """The issue's profile by default: 100 ms latency in total (the ECU applies commands one
    100 ms cycle late), tau_gamma = tau_phi = 0.2 s, tau_v = 0.3 s, valves at 80 % of the NMPC's
    omega bound, RTK GNSS 1 cm at 1.5 m ahead of the joint on the front body, heading 0.1 deg,
    gamma/phi 0.1 deg, hitch 0.2 deg (None: no hitch sensor), 1 % CAN frame loss, plant d2 5 %
    longer than the controller's. The robust controller: EKF, delay compensation, and, in the
    time formulation, the speed feedforward with all three lags in the NMPC's model (without
    the feedforward, or in the path formulation: the steering lags only; SensingConfig).
    controller_lags: the lags the robust controller assumes (e.g. identified from a run's
    measured responses, sil.servo_identification); None: the plant's own `lags`."""
    nmpc = nmpc or NmpcConfig()
    angles = [AngleSensor("gamma", angle_sigma), AngleSensor("phi", angle_sigma)]
    if hitch_sigma is not None:
        angles.append(AngleSensor("beta", hitch_sigma))
    sensors = SensorsConfig(
        gnss=GnssSensor(
            body="front",
            lever_arm=GNSS_LEVER_ARM_M,
            sigma_m=gnss_sigma_m,
            heading_sigma=angle_sigma,
        ),
        angles=tuple(angles),
    )
    actuators = ActuatorConfig(
        rate_limit=VALVE_RATE_FRACTION * nmpc.omega_max, delay_steps=delay_steps
    )
    estimator = EstimatorConfig(
        gnss_body="front",
        gnss_lever_arm=GNSS_LEVER_ARM_M,
        lags=lags if controller_lags is None else controller_lags,
        estimate_d2=hitch_sigma is not None,  # observable from the hitch angle's response only
    )
    return Realism(
        sensors=sensors,
        actuators=actuators,
        fmu_params={
            "tau_gamma": lags.tau_gamma,
            "tau_phi": lags.tau_phi,
            "tau_v": lags.tau_v,
            "d2": nmpc.vehicle.d2 * 1.05 if d2_plant is None else d2_plant,
        },
        can_loss=CAN_LOSS,
        sensing=SensingConfig(
            estimator,
            command_delay_s=actuators.delay_steps * nmpc.Ts,
            clock_delay_s=actuators.delay_steps * nmpc.Ts + estimator.lags.tau_v,
            speed_feedforward=speed_feedforward,
        ),
    )


def realism_for(scenario: Scenario, nmpc: NmpcConfig) -> Realism:
    """A scenario's realism: none unless `[sensors] model = "realistic"`; then its sensor sigmas,
    `[plant] latency_s` (the ECU applies each command that late, rounded to Ts), the lags and
    d2 of `[plant] parameters` (the FMU's defaults where absent: no lag, the controller's d2;
    a side slope's drift_x, drift_y go to the FMU with the rest), and `[controller]
    speed_feedforward`, `estimate_drift` and `lags` for the robust controller."""
    if not scenario.realistic:
        return Realism()
    sensors, plant = scenario.spec.sensors, scenario.spec.plant
    params = scenario.plant_params()
    lags = Lags(**{k: params.get(k, 0.0) for k in ("tau_gamma", "tau_phi", "tau_v")})
    hitch = (
        sensors.hitch_noise_deg if sensors.hitch_noise_deg is not None else sensors.noise_angle_deg
    )
    profile = realistic(
        nmpc,
        lags=lags,
        delay_steps=round(plant.latency_s / nmpc.Ts),
        gnss_sigma_m=sensors.noise_pos_m,
        angle_sigma=math.radians(sensors.noise_angle_deg),
        hitch_sigma=math.radians(hitch) if sensors.hitch_sensor else None,
        d2_plant=params["d2"],
        speed_feedforward=_feedforward(scenario),
        controller_lags=None
        if scenario.spec.controller.lags is None
        else Lags(*scenario.spec.controller.lags),
    )
    if not scenario.spec.controller.estimate_drift:
        return profile
    assert profile.sensing is not None
    estimator = replace(profile.sensing.estimator, estimate_drift=True)
    return replace(profile, sensing=replace(profile.sensing, estimator=estimator))


def _feedforward(scenario: Scenario) -> bool:
    """`[controller] speed_feedforward`; unset: on for the robust controller."""
    stated = scenario.spec.controller.speed_feedforward
    return True if stated is None else stated


def with_side_slope(base: Realism, drift: tuple[float, float], estimate: bool = True) -> Realism:
    """The profile on a side slope: the whole vehicle slides at `drift` (world-frame m/s) while
    it moves; `estimate`: the robust controller estimates the slide and tracks offset-free."""
    params = {**base.fmu_params, "drift_x": float(drift[0]), "drift_y": float(drift[1])}
    sensing = base.sensing
    if sensing is not None:
        sensing = replace(sensing, estimator=replace(sensing.estimator, estimate_drift=estimate))
    return replace(base, fmu_params=params, sensing=sensing)


def gnss_degraded(
    base: Realism, float_s: tuple[float, float], dropout_s: tuple[float, float]
) -> Realism:
    """The profile with a GNSS float stretch (20 cm) and a dropout (start, end in seconds)."""
    assert base.sensors is not None and base.sensors.gnss is not None
    gnss = replace(
        base.sensors.gnss,
        floats=(Outage(*float_s, sigma_m=0.2),),
        dropouts=(Outage(*dropout_s),),
    )
    return replace(base, sensors=replace(base.sensors, gnss=gnss))
