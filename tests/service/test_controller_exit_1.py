"""`tractor-sil controller` exits 1 when it fails for good, in the same process as its test.

No payload ends a worker (every handler error is caught and counted, test_service_hostile):
what ends the service is a solver that cannot be built (the fast solver compiles C with the
system compiler: a host without one) and a worker thread ending on a BaseException (a
pyo3 panic or SystemExit raised inside it). The first is a real host condition, reproduced
with a PATH without gcc; the second raises SystemExit inside the running worker thread of the
real service (CPython's asynchronous exception, what an interrupt does to a thread), so the
code path is the one a panic takes."""

from __future__ import annotations

import ctypes
import logging
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from contract import KeySpace, loopback
from contract.zenoh_session import open_session
from sil.cli import main

VEHICLE = "exit1-test"
KEYS = KeySpace(vehicle_id=VEHICLE)


def test_a_host_without_a_c_compiler_is_one_line_and_exit_1(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture, free_port
) -> None:
    bare = tmp_path / "bin"  # the shell is found, the compiler is not
    bare.mkdir()
    monkeypatch.setenv("PATH", str(bare))
    argv = ["controller", "--solver", "fast", "--horizon", "6", "--listen", str(free_port())]
    assert main(argv) == 1
    err = capsys.readouterr().err  # CasADi's own warnings may come first
    ours = [line for line in err.splitlines() if line.startswith("tractor-sil controller:")]
    assert len(ours) == 1 and "Traceback" not in err, err
    assert ours[0].startswith("tractor-sil controller: cannot build the NMPC: ")
    assert "Compilation failed" in ours[0]


def _raise_in(thread: threading.Thread, exc: type[BaseException]) -> None:
    done = ctypes.pythonapi.PyThreadState_SetAsyncExc(
        ctypes.c_ulong(thread.ident), ctypes.py_object(exc)
    )
    assert done == 1, "the worker thread was not found"


def _worker(name: str, deadline: float) -> threading.Thread:
    while time.monotonic() < deadline:
        for thread in threading.enumerate():
            if thread.name == name:
                return thread
        time.sleep(0.05)
    raise AssertionError(f"no {name} thread")


def _alive(client, expected: bool, deadline: float) -> None:
    while time.monotonic() < deadline:
        replies = client.liveliness().get(KEYS.alive("controller"), timeout=1.0)
        if any(r.ok for r in replies) == expected:
            return
        time.sleep(0.05)
    raise AssertionError(f"controller liveliness token present != {expected}")


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")
def test_a_worker_ending_on_a_base_exception_withdraws_the_token_and_exits_1(
    free_port: Callable[[], int],
    capsys: pytest.CaptureFixture,
    caplog: pytest.LogCaptureFixture,
) -> None:
    worker = "nmpc-state"  # the cyclic path (the query worker runs the same loop)
    port = free_port()
    client = open_session(loopback(free_port(), [port]))
    outcome: dict[str, object] = {}
    returned = threading.Event()

    def fail_a_worker() -> None:
        try:
            deadline = time.monotonic() + 60.0  # the service builds its solver first
            thread = _worker(worker, deadline)
            _alive(client, True, deadline)
            outcome["raised_at"] = time.monotonic()
            _raise_in(thread, SystemExit)
            _alive(client, False, time.monotonic() + 10.0)
            outcome["withdrawn"] = True
        except BaseException as exc:  # reported by the test, not lost in this thread
            outcome["error"] = exc
        finally:  # a service that does not notice would serve on: end it as an operator would
            if not returned.wait(timeout=10.0):
                signal.raise_signal(signal.SIGTERM)

    helper = threading.Thread(target=fail_a_worker, daemon=True)
    helper.start()
    argv = ["controller", "--solver", "baseline", "--horizon", "10", "--listen", str(port)]
    argv += ["--vehicle-id", VEHICLE]
    with caplog.at_level(logging.CRITICAL, logger="controller.service"):
        code = main(argv)
    returned.set()
    helper.join(timeout=15.0)
    client.close()
    assert "error" not in outcome, outcome.get("error")
    assert outcome.get("withdrawn") is True
    assert code == 1
    assert "tractor-sil controller: a worker ended; stopping" in capsys.readouterr().err
    assert any(worker in r.getMessage() and "ended" in r.getMessage() for r in caplog.records)
