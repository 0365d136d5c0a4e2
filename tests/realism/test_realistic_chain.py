"""paper-field-realistic through the whole chain: FMU + valves + sensors -> Zenoh plant/measurement
-> EKF + delay compensation + NMPC -> Zenoh -> gateway -> CAN with 1 % frame loss -> ECU."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sil.cli import main
from sil.runner import RunConfig, run_sil

SHORT_STEPS = 250  # the first row (21 s) and into the first turn


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("realistic") / "run"
    config = RunConfig(out=out, scenario="paper-field-realistic", steps=SHORT_STEPS, progress=False)
    return run_sil(config).metrics, out


def test_the_robust_controller_keeps_the_row_band_on_a_realistic_tractor(
    short_run: tuple[dict, Path],
) -> None:
    metrics, out = short_run
    assert metrics["exit"]["reason"] == "completed" and metrics["exit"]["ecu_state"] == "engaged"
    assert metrics["tracking"]["world"]["ey_straight_mid_max"] < 0.01
    run = json.loads((out / "run.json").read_text())["run"]
    assert run["reference_clock_delay_s"] == pytest.approx(0.4)
    assert run["reference_clock_start_s"] == pytest.approx(0.4)  # lockstep: moving from step 0
    assert run["realism"]["fmu_params"]["d2"] == pytest.approx(1.365)


def test_estimation_errors_and_rejections_are_in_metrics(short_run: tuple[dict, Path]) -> None:
    metrics = short_run[0]
    estimation = metrics["estimation"]
    # One estimate per answered measurement; nmpc/estimate is cyclic data (congestion control
    # DROP, like every cyclic key), so a loaded machine may drop a few: they are counted, not
    # hidden (samples), and the metrics stand on the rest.
    lost = metrics["link"]["commands_missing"] + metrics["link"]["deadline_misses"]
    assert estimation["samples"] >= 0.9 * (SHORT_STEPS - lost)
    assert set(estimation["rms"]) == {"x_t", "y_t", "theta_r", "gamma", "beta", "phi"}
    assert estimation["rms"]["y_t"] < 0.05 and estimation["max"]["beta"] < 0.02
    assert estimation["fused"] >= 4 * (SHORT_STEPS - lost - 5)  # GNSS, gamma, phi, hitch
    assert isinstance(estimation["rejected"], dict)
    # the servo lags, fitted to the measured gamma, phi responses (the FMU's are 0.2 s)
    for lag in ("tau_gamma", "tau_phi"):
        assert metrics["identification"][lag]["tau_s"] == pytest.approx(0.2, abs=0.02)


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--robust", "on"],  # needs a realistic scenario
        ["run", "--scenario", "paper-field-realistic", "--latency-steps", "1"],
        ["run", "--scenario", "paper-field-realistic", "--noise", "0.02", "0.005"],
    ],
)
def test_refused_combinations_exit_2_and_write_nothing(argv: list[str], tmp_path: Path) -> None:
    assert main([*argv, "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    assert not (tmp_path / "r").exists()


def test_the_plant_command_refuses_realistic_scenarios(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """It would not carry the sensors: refused, not run silently ideal."""
    argv = ["plant", "--scenario", "paper-field-realistic", "--out", str(tmp_path / "r")]
    assert main([*argv, "--no-progress"]) == 2
    assert "inline or processes layout" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_the_controller_command_refuses_robust_on_an_ideal_scenario(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["controller", "--scenario", "curved-track", "--robust", "on"]) == 2
    assert "--robust needs a realistic scenario" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.sweep
def test_the_sensed_controller_runs_as_a_child_process(tmp_path: Path) -> None:
    """processes layout: `tractor-sil controller --robust on` steers by plant/measurement."""
    config = RunConfig(
        out=tmp_path / "r",
        scenario="paper-field-realistic",
        layout="processes",
        steps=60,
        progress=False,
    )
    metrics = run_sil(config).metrics
    assert metrics["exit"]["reason"] == "completed" and metrics["exit"]["ecu_state"] == "engaged"
    assert metrics["estimation"]["samples"] >= 50  # the child's nmpc/estimate, one per step
    assert metrics["tracking"]["world"]["ey_straight_mid_max"] < 0.01


@pytest.mark.slow
@pytest.mark.sweep
@pytest.mark.parametrize("scenario", ["paper-field-realistic", "paper-field-realistic-no-hitch"])
def test_full_field_realistic_within_the_paper_bands(scenario: str, tmp_path: Path) -> None:
    """The whole field through the whole chain (60-80 s each, not in CI): the robust controller
    (EKF, delay compensation, all lags and the speed feedforward in the NMPC) keeps the paper's
    bands; measured 0.88 / 3.53 / 13.50 cm, without the hitch sensor 0.82 / 7.26 / 13.29 cm."""
    metrics = run_sil(RunConfig(out=tmp_path / "r", scenario=scenario, progress=False)).metrics
    world = metrics["tracking"]["world"]
    assert metrics["exit"]["reason"] == "completed"
    assert world["ey_straight_mid_max"] < 0.01
    assert world["ey_turn_max"] < 0.12
    assert world["ex_max_settled"] < 0.16
