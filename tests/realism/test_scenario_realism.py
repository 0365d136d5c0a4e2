"""The scenario file is how a run is configured: the realistic built-ins are the issue-9 profile,
and the `[sensors]` / `[plant]` keys of any scenario file reach the realism runtime."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from controller.config import NmpcConfig
from scenario import Scenario, ScenarioError, load_scenario
from sil.realism import Realism, realism_for, realistic

NMPC = NmpcConfig(reference="time")


def _file(tmp_path: Path, plant: str, sensors: str) -> Path:
    """paper-field with these [plant] and [sensors] sections."""
    base = load_scenario("paper-field").resolved()
    base.pop("plant"), base.pop("sensors")
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(base) + f"\n[plant]\n{plant}\n[sensors]\n{sensors}\n")
    return path


def test_the_realistic_builtins_are_the_issue_profile_on_the_papers_route() -> None:
    ours = realism_for(load_scenario("paper-field-realistic"), NMPC)
    issue = realistic(NMPC)
    assert ours.sensors == issue.sensors and ours.actuators == issue.actuators
    assert ours.sensing == issue.sensing and ours.can_loss == issue.can_loss
    assert ours.fmu_params == pytest.approx(issue.fmu_params)
    no_hitch = realism_for(load_scenario("paper-field-realistic-no-hitch"), NMPC)
    assert no_hitch.sensors == issue.without_hitch_sensor().sensors
    paper = load_scenario("paper-field").reference(0.1)
    realistic_route = load_scenario("paper-field-realistic").reference(0.1)
    np.testing.assert_array_equal(realistic_route.xy, paper.xy)


def test_ideal_scenarios_add_nothing() -> None:
    assert realism_for(load_scenario("paper-field"), NMPC) == Realism()


def test_every_realism_key_reaches_the_runtime(tmp_path: Path) -> None:
    plant = "parameters = { tau_gamma = 0.1, tau_v = 0.5, d2 = 1.4 }\nlatency_s = 0.2"
    sensors = 'model = "realistic"\nnoise_pos_m = 0.03\nnoise_angle_deg = 0.4'
    scenario = Scenario.from_file(_file(tmp_path, plant, sensors))
    r = realism_for(scenario, NMPC)
    assert r.actuators.delay_steps == 2  # latency_s: the ECU applies commands 0.2 s late
    assert r.sensing is not None and r.sensing.command_delay_s == pytest.approx(0.2)
    lags = r.sensing.estimator.lags
    assert (lags.tau_gamma, lags.tau_phi, lags.tau_v) == (0.1, 0.0, 0.5)
    assert r.sensing.clock_delay_s == pytest.approx(0.7)
    assert r.fmu_params["d2"] == 1.4 and scenario.plant_params()["d2"] == 1.4
    assert r.sensors is not None and r.sensors.gnss is not None
    assert r.sensors.gnss.sigma_m == 0.03
    sigmas = {a.joint: a.sigma for a in r.sensors.angles}
    assert sigmas == pytest.approx({j: math.radians(0.4) for j in ("gamma", "phi", "beta")})
    # the ideal plant's shortcuts stay off: the sensors and the ECU model noise and latency
    assert scenario.latency_steps == 0 and scenario.noise_std == (0.0,) * 6


def test_hitch_keys(tmp_path: Path) -> None:
    base = 'model = "realistic"\nnoise_pos_m = 0.01\nnoise_angle_deg = 0.1\n'
    with_sigma = Scenario.from_file(_file(tmp_path, "", base + "hitch_noise_deg = 0.3"))
    angles = realism_for(with_sigma, NMPC).sensors.angles  # type: ignore[union-attr]
    assert {a.joint: a.sigma for a in angles}["beta"] == pytest.approx(math.radians(0.3))
    without = Scenario.from_file(_file(tmp_path, "", base + "hitch_sensor = false"))
    angles = realism_for(without, NMPC).sensors.angles  # type: ignore[union-attr]
    assert [a.joint for a in angles] == ["gamma", "phi"]


@pytest.mark.parametrize(
    "sensors",
    [
        'model = "realistic"',  # a real sensor has noise: the EKF needs its sigma
        'model = "realistic"\nnoise_pos_m = 0.01\nnoise_angle_deg = 0.0',
        'model = "lidar"\nnoise_pos_m = 0.01\nnoise_angle_deg = 0.1',
        'model = "realistic"\nnoise_pos_m = 0.01\nnoise_angle_deg = 0.1\nhitch_sensor = "no"',
        'model = "realistic"\nnoise_pos_m = 0.01\nnoise_angle_deg = 0.1\nhitch_noise_deg = 0',
    ],
)
def test_bad_realism_keys_are_refused(sensors: str, tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="sensors"):
        Scenario.from_file(_file(tmp_path, "", sensors))


def _with_controller(tmp_path: Path, scenario: str, controller: str) -> Path:
    """A built-in scenario with these `[controller]` keys."""
    base = load_scenario(scenario).resolved()
    base.pop("controller", None)
    path = tmp_path / "c.toml"
    path.write_text(tomli_w.dumps(base) + f"\n[controller]\n{controller}\n")
    return path


def test_the_robust_controller_runs_the_speed_feedforward_with_all_lags() -> None:
    """Time formulation: feedforward on and the speed lag modelled too; the path formulation (it
    has its own speed target) and feedforward off keep the steering lags only."""
    sensing = realistic().sensing  # the profile does not depend on the formulation
    assert sensing is not None and sensing.speed_feedforward and sensing.nmpc_lags == "auto"
    assert sensing == realistic(NMPC).sensing
    nmpc = sensing.nmpc_config(NMPC)
    assert nmpc.speed_feedforward and nmpc.lags == (0.2, 0.2, 0.3)
    path = NmpcConfig(reference="path")
    on_path = sensing.nmpc_config(path)
    assert not on_path.speed_feedforward and on_path.lags == (0.2, 0.2, 0.0)
    off = realistic(NMPC, speed_feedforward=False).sensing
    assert off is not None and off.nmpc_config(NMPC) == NMPC.updated(lags=(0.2, 0.2, 0.0))


def test_the_speed_feedforward_key(tmp_path: Path) -> None:
    realistic_off = Scenario.from_file(
        _with_controller(
            tmp_path, "paper-field-realistic", 'reference = "time"\nspeed_feedforward = false'
        )
    )
    sensing = realism_for(realistic_off, NMPC).sensing
    assert sensing is not None and not sensing.speed_feedforward
    assert not realistic_off.nmpc_config().speed_feedforward
    # unset: the robust controller's default (on); today's controller keeps the paper's cost
    builtin = load_scenario("paper-field-realistic")
    assert not builtin.nmpc_config().speed_feedforward
    assert (
        realism_for(builtin, builtin.nmpc_config())
        .nmpc_config(builtin.nmpc_config())
        .speed_feedforward
    )
    ideal_on = Scenario.from_file(
        _with_controller(tmp_path, "paper-field", 'reference = "time"\nspeed_feedforward = true')
    )
    assert ideal_on.nmpc_config().speed_feedforward and realism_for(ideal_on, NMPC) == Realism()
    for bad in ('reference = "path"\nspeed_feedforward = true', "speed_feedforward = 1"):
        with pytest.raises(ScenarioError, match="speed_feedforward"):
            Scenario.from_file(_with_controller(tmp_path, "paper-field", bad))


def test_the_side_slope_keys(tmp_path: Path) -> None:
    """`[plant] parameters` drift_x, drift_y slide the FMU; `[controller] estimate_drift` turns on
    the robust controller's drift states (realistic sensors only)."""
    base = load_scenario("paper-field-realistic").resolved()
    base["plant"]["parameters"]["drift_y"] = 0.03
    base["controller"]["estimate_drift"] = True
    path = tmp_path / "slope.toml"
    path.write_text(tomli_w.dumps(base))
    slope = Scenario.from_file(path)
    assert slope.plant_params()["drift_y"] == 0.03  # to the FMU with the other parameters
    sensing = realism_for(slope, NMPC).sensing
    assert sensing is not None and sensing.estimator.estimate_drift
    builtin = realism_for(load_scenario("paper-field-realistic"), NMPC).sensing
    assert builtin is not None and not builtin.estimator.estimate_drift  # off unless stated
    with pytest.raises(ScenarioError, match=r"estimate_drift needs sensors\.model"):
        Scenario.from_file(_with_controller(tmp_path, "paper-field", "estimate_drift = true"))


def test_the_controller_lags_key(tmp_path: Path) -> None:
    """`[controller] lags`: what the robust controller assumes (e.g. identified), apart from the
    plant's own lags in `[plant] parameters`."""
    base = load_scenario("paper-field-realistic").resolved()
    base["controller"]["lags"] = [0.25, 0.15, 0.3]
    path = tmp_path / "lags.toml"
    path.write_text(tomli_w.dumps(base))
    r = realism_for(Scenario.from_file(path), NMPC)
    assert r.sensing is not None
    lags = r.sensing.estimator.lags
    assert (lags.tau_gamma, lags.tau_phi, lags.tau_v) == (0.25, 0.15, 0.3)
    assert r.sensing.nmpc_config(NMPC).lags == (0.25, 0.15, 0.3)
    assert (r.fmu_params["tau_gamma"], r.fmu_params["tau_phi"]) == (0.2, 0.2)  # the plant's
    for bad in ("[0.2, 0.2]", "[0.2, -0.1, 0.3]", "[0.2, 0.2, 9.0]", '["0.2", 0.2, 0.3]'):
        base_bad = (
            tomli_w.dumps({k: v for k, v in base.items() if k != "controller"})
            + f'\n[controller]\nreference = "time"\nlags = {bad}\n'
        )
        path.write_text(base_bad)
        with pytest.raises(ScenarioError, match=r"controller\.lags"):
            Scenario.from_file(path)
    with pytest.raises(ScenarioError, match=r"controller\.lags needs sensors\.model"):
        Scenario.from_file(_with_controller(tmp_path, "paper-field", "lags = [0.2, 0.2, 0.3]"))
