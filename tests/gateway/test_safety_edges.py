"""Edges of the gateway's and ECU's safety logic that a small bug would move: the 200 ms timeout
probed just inside and just outside, the GSC curvature away from γ = φ = ω1 = 0 (against the
front axle's path curvature computed from the model's geometry), shutdown frames, and the ECU's
armed/off/ramp rules."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from link_frames import CODEC, SESSION, commands_in, session_core

from controller.model import NX, VehicleParams, dynamics, front_axle
from gateway.curvature import Geometry, front_axle_curvature
from gateway.ecu_rules import EcuRules, EcuRulesConfig
from gateway.frames import ArticulatedCmd, GuidanceCommand, SpeedCommand

TS = 0.05


class Stream:
    def __init__(self, rules: EcuRules, t: float = 0.0) -> None:
        self.rules, self.t, self.counter = rules, t, 0

    def send(self, mode: str, u: tuple[float, float, float] = (0.0,) * 3, **kw: object) -> None:
        session = self.rules.session_token  # the ECU's token, as the gateway learns it
        frame = ArticulatedCmd(mode, *u, counter=self.counter % 16, session=session, **kw)  # type: ignore[arg-type]
        self.rules.on_frame(self.t, frame)
        self.counter += 1
        self.t += TS

    def engage(self, u: tuple[float, float, float] = (1.5, 0.1, -0.1)) -> None:
        for mode in ("off", "armed", "engaged"):
            self.send(mode, u if mode == "engaged" else (0.0, 0.0, 0.0))


# -- the ECU timeout, both sides of 200 ms ----------------------------------------------------------
@pytest.mark.parametrize(("gap", "state"), [(0.199, "engaged"), (0.2, "engaged"), (0.201, "fault")])
def test_timeout_is_200_ms_on_the_dot(gap: float, state: str) -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.engage()
    last = s.t - TS  # time of the last frame
    out = rules.update(last + gap)
    assert out.state == state
    if state == "fault":
        assert out.exit_code == "can_timeout" and (out.omega1, out.omega2) == (0.0, 0.0)


@pytest.mark.parametrize(("gap", "state"), [(0.199, "armed"), (0.201, "fault")])
def test_timeout_applies_while_armed_too(gap: float, state: str) -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.send("off")
    s.send("armed")
    assert rules.update(s.t - TS + gap).state == state


# -- ECU rules ------------------------------------------------------------------------------------
def test_engaged_to_armed_disengages_to_off_with_commanded_off_and_ramps() -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.engage((1.5, 0.1, -0.1))
    rules.update(s.t)
    s.send("armed", (1.5, 0.1, -0.1))
    out = rules.update(s.t)
    assert (out.state, out.exit_code) == ("off", "commanded_off")  # re-engage needs off first
    assert (out.omega1, out.omega2) == (0.0, 0.0)
    assert out.v_f == pytest.approx(1.5 - 5.0 * TS)  # ramped at 5 m/s², not cut


def test_off_with_a_stop_reason_while_armed_reports_the_timeout() -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.send("off")
    s.send("armed")
    s.send("off", stop_reason="command_timeout")
    assert (rules.state, rules.exit_code) == ("off", "remote_command_timeout")
    plain = EcuRules()
    p = Stream(plain)
    p.send("off")
    p.send("armed")
    p.send("off")  # reason none while armed: no exit code is invented
    assert (plain.state, plain.exit_code) == ("off", "none")


def test_reverse_speed_ramps_to_zero_at_the_deceleration_limit() -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.engage((-1.2, 0.0, 0.0))
    assert rules.update(s.t).v_f == -1.2
    s.send("off", stop_reason="command_timeout")
    t0 = s.t
    speeds = [rules.update(t0 + 0.1 * k).v_f for k in range(5)]
    # 0.05 s after the last update, then 0.1 s steps at 5 m/s²: -0.95, -0.45, 0, 0, 0
    assert speeds == pytest.approx([-0.95, -0.45, 0.0, 0.0, 0.0], abs=1e-9)
    assert all(v <= 0.0 for v in speeds)  # never overshoots into forward


def test_off_then_armed_needs_a_recent_off_frame() -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.send("off")
    s.t += 0.3  # the off frame is now older than the 200 ms timeout
    s.send("armed")
    assert (rules.state, rules.exit_code) == ("off", "sequence_error")
    fresh = EcuRules()
    f = Stream(fresh)
    f.send("off")
    f.t += 0.1
    f.send("armed")
    assert fresh.state == "armed"


# -- GSC curvature ----------------------------------------------------------------------------------
P = VehicleParams()
GEOMETRY = Geometry(L_f=P.L_f, L_r=P.L_r)


def _path_curvature(x: np.ndarray, u: np.ndarray) -> float:
    """Curvature of the front axle's path, (v × a)/|v|³, from the model's geometry and dynamics
    (the formula under test is derived differently: heading rate over speed)."""
    xs = ca.SX.sym("x", NX)
    f = dynamics(P)(xs, ca.DM(u))
    p = front_axle(P)(xs)
    v = ca.jtimes(p, xs, f)
    a = ca.jtimes(v, xs, f)
    vx, vy, ax, ay = (float(ca.Function("e", [xs], [e])(x)) for e in (v[0], v[1], a[0], a[1]))
    # Signed along the vehicle's heading, not its travel (ISO: the same steering, the same
    # curvature, forwards or reversing): flip when v_f < 0.
    return math.copysign(1.0, u[0]) * (vx * ay - vy * ax) / math.hypot(vx, vy) ** 3


@pytest.mark.parametrize(
    ("gamma", "phi", "u"),
    [
        (0.3, -0.2, (1.5, 0.1, -0.05)),
        (-0.4, 0.25, (0.8, -0.2, 0.15)),
        (0.5, 0.4, (-1.0, 0.12, 0.0)),  # reversing
        (0.0, 0.0, (1.9, 0.0, 0.0)),
    ],
)
def test_curvature_matches_the_front_axle_path(gamma: float, phi: float, u: tuple) -> None:
    x = np.array([3.0, -2.0, 0.7, gamma, 0.1, phi])
    kappa = front_axle_curvature(*u, gamma, phi, GEOMETRY)
    assert kappa == pytest.approx(_path_curvature(x, np.array(u)), rel=1e-9, abs=1e-12)


def test_curvature_is_undefined_below_the_minimum_speed() -> None:
    assert front_axle_curvature(0.049, 0.1, 0.1, 0.2, 0.1, GEOMETRY) is None
    assert front_axle_curvature(0.05, 0.0, 0.0, 0.0, 0.0, GEOMETRY) == 0.0


# -- gateway shutdown -------------------------------------------------------------------------------
def test_shutdown_sends_off_with_reason_none_and_zero_iso_commands() -> None:

    from contract import Command

    core = session_core()
    core.set_alive(0.0, True)
    engaged = core.on_command(0.0, Command(0, 0.0, (1.5, 0.1, -0.1)), lockstep=True)
    assert [f.mode for f in commands_in(engaged)] == ["off", "armed", "engaged"]
    shutdown = core.shutdown(0.15)
    frames = [CODEC.decode(m, SESSION) for m in shutdown.messages]
    cmds = commands_in(shutdown)
    assert len(cmds) == 1 and cmds[0].mode == "off" and cmds[0].stop_reason == "none"
    assert (cmds[0].v_f, cmds[0].omega1, cmds[0].omega2) == (0.0, 0.0, 0.0)
    gsc = [f for f in frames if isinstance(f, GuidanceCommand)]
    mssc = [f for f in frames if isinstance(f, SpeedCommand)]
    assert gsc and not gsc[0].intended_to_steer and mssc and mssc[0].speed == 0.0
    # After shutdown no command engages again.
    again = core.on_command(0.2, Command(1, 0.2, (1.0, 0.0, 0.0)), lockstep=True)
    assert all(f.mode != "engaged" for f in commands_in(again))


def test_a_clock_going_backwards_never_speeds_the_ramp_up() -> None:
    rules = EcuRules()
    s = Stream(rules)
    s.engage((1.5, 0.0, 0.0))
    rules.update(s.t)
    s.send("off", stop_reason="command_timeout")
    first = rules.update(s.t).v_f
    later = rules.update(s.t - 0.1).v_f  # an earlier time: no negative step, v_f held
    assert later == first < 1.5


def test_repeated_armed_frames_keep_armed_without_an_exit_code_or_a_new_dwell() -> None:
    rules = EcuRules(EcuRulesConfig(min_armed_s=0.1))
    s = Stream(rules)
    s.send("off")
    s.send("armed")  # armed from here on: the dwell starts now
    s.send("armed")
    assert (rules.state, rules.exit_code) == ("armed", "none")
    s.send("engaged", (1.0, 0.0, 0.0))  # 0.1 s after the first armed frame
    assert (rules.state, rules.exit_code) == ("engaged", "none")
