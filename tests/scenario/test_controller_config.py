"""A scenario file to a controller service over Zenoh (`nmpc/config`): options, vehicle,
obstacles and reference rows in one config change, within the contract's payload bound."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import zenoh
from scenario_files import write_toml

from contract import ConfigMessage, KeySpace, decode, encode, loopback
from contract.zenoh_session import open_session
from controller.config import NmpcConfig
from controller.service import NmpcService
from scenario import ScenarioError, load_scenario
from scenario.controller_changes import controller_changes
from sil.cli import main

KEYS = KeySpace(vehicle_id="sil")  # what `tractor-sil configure` addresses by default
SCENARIO = {
    "name": "two-poles",
    "path": {"points": [[0.0, 0.0], [20.0, 0.0], [30.0, 4.0]], "v_straight": 1.5},
    "vehicle": {"L_f": 0.9, "L_r": 1.4, "d1": 0.6, "d2": 1.5},
    "controller": {"solver": "baseline", "horizon": 12, "v_max": 1.8},
    "obstacles": [{"x": 8.0, "y": 0.5, "radius": 0.7}, {"x": 14.0, "y": -0.6, "radius": 0.5}],
}


@pytest.fixture
def controller(free_port: Callable[[], int]) -> Iterator[tuple[NmpcService, int]]:
    port = free_port()
    session = open_session(loopback(port))
    service = NmpcService(session, NmpcConfig(N=10, solver="baseline"), keys=KEYS)
    with service:
        yield service, port
    session.close()


def test_the_changes_carry_what_the_scenario_file_says(tmp_path: Path) -> None:
    scenario = load_scenario(write_toml(tmp_path, SCENARIO))
    changes = controller_changes(scenario)
    assert changes["vehicle"] == {"L_f": 0.9, "L_r": 1.4, "d1": 0.6, "d2": 1.5}
    assert [o["cx"] for o in changes["obstacles"]] == [8.0, 14.0]
    assert (changes["N"], changes["solver"], changes["v_max"]) == (12, "baseline", 1.8)
    assert np.array_equal(changes["reference"], scenario.reference(0.1).states())
    assert controller_changes(scenario, N=20)["N"] == 20  # the command line's override


def test_configure_sends_a_scenario_file_to_a_running_controller(
    tmp_path: Path, controller: tuple[NmpcService, int], capsys: pytest.CaptureFixture[str]
) -> None:
    service, port = controller
    source = write_toml(tmp_path, SCENARIO)
    assert main(["configure", "--scenario", str(source), "--connect", str(port)]) == 0
    assert "2 obstacle(s)" in capsys.readouterr().out
    expected = load_scenario(source)
    config = service.guidance.config
    assert config == expected.nmpc_config()  # obstacles, vehicle, horizon, solver, v_max
    assert np.array_equal(service.guidance.reference, expected.reference(0.1).states())


def test_a_bad_change_is_refused_and_changes_nothing(
    controller: tuple[NmpcService, int], free_port: Callable[[], int]
) -> None:
    service, port = controller
    client = open_session(loopback(free_port(), [port]))
    try:
        for obstacles, message in [
            ([{"cx": 1.0, "cy": 0.0, "a": 0.5}], "obstacles[0]"),
            ([{"cx": 1.0, "cy": 0.0, "a": -1.0, "b": 1.0}], "semi-axes must be > 0"),
            ([{"cx": 1.0, "cy": 0.0, "a": 1.0, "b": 1.0, "bodies": ["cab"]}], "bodies"),
            ("pole", "must be a list"),
            ([{"cx": 0.0, "cy": 0.0, "a": 1.0, "b": 1.0}] * 101, "at most 100"),
        ]:
            reply = _config(client, {"obstacles": obstacles})
            assert not reply.ok and message in reply.error, reply.error
        assert service.guidance.config.obstacles == ()
    finally:
        client.close()


def test_what_cannot_be_sent_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = {"points": [[0.0, 0.0], [20_000.0, 0.0]], "v_straight": 1.5}
    long_line = {**SCENARIO, "path": path, "obstacles": []}
    source = write_toml(tmp_path, long_line)
    with pytest.raises(ScenarioError, match=r"MB, over the contract's 1\.0 MB"):
        controller_changes(load_scenario(source))
    assert main(["configure", "--scenario", str(source), "--connect", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "tractor-sil controller --scenario FILE" in err
    with pytest.raises(ScenarioError, match="realistic sensors"):
        controller_changes(load_scenario("paper-field-realistic"))


def test_no_controller_answering_is_exit_1(
    tmp_path: Path, free_port: Callable[[], int], capsys: pytest.CaptureFixture[str]
) -> None:
    source = write_toml(tmp_path, SCENARIO)
    argv = ["configure", "--scenario", str(source), "--connect", str(free_port())]
    assert main([*argv, "--timeout", "1"]) == 1
    assert "no controller answered" in capsys.readouterr().err


def _config(client: zenoh.Session, changes: dict) -> ConfigMessage:
    payload = encode(ConfigMessage(changes=changes))
    for _ in range(50):
        replies = [r for r in client.get(KEYS.nmpc_config, payload=payload, timeout=10.0) if r.ok]
        if replies:
            return decode(bytes(replies[0].ok.payload.to_bytes()), ConfigMessage)
    raise AssertionError("no config reply")
