"""FMU state get/set/serialise (FMI 2 CS + ME, FMI 3 CS): a rollback repeats the trajectory bit
for bit, a serialised state continues in a fresh instance, and corrupt bytes are refused with a
message while the instance keeps its state."""

from __future__ import annotations

import ctypes
import math
import struct
from collections.abc import Callable, Iterator

import pytest
from fmpy.fmi2 import FMU2Model
from raw_fmu import Fmi2, Fmi3

from sil.fmu_locator import fmu_path
from sil.fmu_plant import FmuError, FmuPlant

OUTPUTS = ("x_t", "y_t", "theta_r", "gamma", "beta", "phi", "x_f", "y_f")
HEADER = struct.Struct("=8sIIII")  # magic, version, byte-order mark, N_REALS, mode
MODE_STEP, MODE_EVENT = 4, 8  # fmu/src/instance.h
DT = 0.1


@pytest.fixture
def cs() -> Iterator[Fmi2]:
    fmu = Fmi2(fmu_path(2))
    fmu.init(tau_gamma=0.2)  # a lag state too, so that every state kind is rolled back
    yield fmu
    fmu.close()


def inputs(k: int) -> dict[str, float]:
    return {"v_f": 1.0 + 0.01 * k, "omega1": 0.2 * math.sin(0.3 * k), "omega2": -0.1}


def drive(fmu: Fmi2, t0: float, steps: int) -> list[list[float]]:
    """`steps` communication steps from t0 with inputs that depend on the step only."""
    out = []
    for k in range(steps):
        fmu.set(**inputs(k))
        fmu.fmu.doStep(t0 + k * DT, DT)
        out.append(fmu.get(*OUTPUTS))
    return out


def fnv1a(data: bytes) -> int:
    value = 14695981039346656037
    for byte in data:
        value = ((value ^ byte) * 1099511628211) % 2**64
    return value


def resealed(body: bytes) -> bytes:
    """Header + body with a valid hash: a well-formed snapshot with whatever values."""
    return body + struct.pack("=Q", fnv1a(body))


def test_rollback_repeats_the_trajectory_bit_for_bit(cs: Fmi2) -> None:
    drive(cs, 0.0, 20)
    state = cs.fmu.getFMUstate()
    first = drive(cs, 2.0, 30)
    cs.fmu.setFMUstate(state)
    assert drive(cs, 2.0, 30) == first  # time came back too: doStep at 2.0 is accepted
    cs.fmu.freeFMUstate(state)


def test_get_into_an_existing_state_overwrites_it(cs: Fmi2) -> None:
    state = cs.fmu.getFMUstate()
    drive(cs, 0.0, 10)
    after_ten = cs.get(*OUTPUTS)
    cs.fmu.fmi2GetFMUstate(cs.fmu.component, ctypes.byref(state))  # reuse, no new allocation
    drive(cs, 1.0, 5)
    cs.fmu.setFMUstate(state)
    assert cs.get(*OUTPUTS) == after_ten
    cs.fmu.freeFMUstate(state)
    assert state.value is None  # the FMU set the handle to NULL


def test_a_serialised_state_continues_in_a_fresh_instance(cs: Fmi2) -> None:
    drive(cs, 0.0, 15)
    state = cs.fmu.getFMUstate()
    data = cs.fmu.serializeFMUstate(state)
    expected = drive(cs, 1.5, 25)
    other = Fmi2(fmu_path(2))
    try:
        other.init()  # default parameters: the snapshot brings tau_gamma = 0.2 along
        restored = other.fmu.deSerializeFMUstate(data)
        other.fmu.setFMUstate(restored)
        assert other.get("tau_gamma") == [0.2]
        assert drive(other, 1.5, 25) == expected
        other.fmu.freeFMUstate(restored)
    finally:
        other.close()
    cs.fmu.freeFMUstate(state)


def test_the_serialised_form_is_the_documented_layout(cs: Fmi2) -> None:
    state = cs.fmu.getFMUstate()
    data = cs.fmu.serializeFMUstate(state)
    magic, version, mark, n_reals, mode = HEADER.unpack_from(data)
    assert (magic, version, mark, mode) == (b"TSILSNAP", 3, 0x01020304, MODE_STEP)
    assert n_reals == 1 + len(cs.vr)  # time and every variable of the FMI 2 model description
    assert len(data) == HEADER.size + 8 * (1 + n_reals) + 8
    assert struct.unpack_from("=Q", data, len(data) - 8)[0] == fnv1a(data[:-8])
    cs.fmu.freeFMUstate(state)


def test_fmi3_rollback_and_an_fmi2_snapshot_restored_in_fmi3() -> None:
    """Both front ends share the snapshot code: one model, one byte form."""
    fmi2 = Fmi2(fmu_path(2))
    fmi3 = Fmi3()
    try:
        fmi2.init()
        fmi3.fmu.enterInitializationMode()
        fmi3.fmu.exitInitializationMode()
        drive(fmi2, 0.0, 12)
        at_snapshot = fmi2.get(*OUTPUTS)
        snapshot = fmi2.fmu.getFMUstate()
        data = fmi2.fmu.serializeFMUstate(snapshot)
        fmi2.fmu.freeFMUstate(snapshot)
        expected = drive(fmi2, 1.2, 20)
        state = fmi3.fmu.deserializeFMUState(data)
        fmi3.fmu.setFMUState(state)
        vr = [fmi3.vr[n] for n in OUTPUTS]
        got = []
        for k in range(20):
            values = inputs(k)
            fmi3.fmu.setFloat64([fmi3.vr[n] for n in values], list(values.values()))
            fmi3.fmu.doStep(1.2 + k * DT, DT)
            got.append(fmi3.fmu.getFloat64(vr))
        assert got == expected
        fmi3.fmu.setFMUState(state)  # and a rollback in FMI 3
        assert fmi3.fmu.getFloat64(vr) == at_snapshot
        fmi3.fmu.freeFMUState(state)
    finally:
        fmi2.close()
        fmi3.close()


def test_model_exchange_rolls_back_the_continuous_states() -> None:
    me = Fmi2(fmu_path(2), FMU2Model)
    try:
        me.init(x_t0=2.0, theta_r0=0.3)
        me.fmu.enterContinuousTimeMode()
        me.set(v_f=1.0, omega2=0.1)
        states = (ctypes.c_double * 9)()
        me.fmu.fmi2GetContinuousStates(me.fmu.component, states, 9)
        before = list(states)
        state = me.fmu.getFMUstate()
        moved = (ctypes.c_double * 9)(*[0.1 * k for k in range(9)])
        me.fmu.fmi2SetContinuousStates(me.fmu.component, moved, 9)
        me.fmu.setTime(3.0)
        me.fmu.setFMUstate(state)
        me.fmu.fmi2GetContinuousStates(me.fmu.component, states, 9)
        assert list(states) == before and before[0] == 2.0
        assert me.get("x_t", "theta_r") == [2.0, 0.3]  # derived outputs follow the states
        me.fmu.freeFMUstate(state)
    finally:
        me.close()


# ------------------------------------------------------------------ bad bytes


def corruptions(data: bytes, vr: dict[str, int]) -> dict[str, tuple[bytes, str]]:
    """Named corruptions of a valid snapshot and the message fragment each must produce."""
    n_reals = HEADER.unpack_from(data)[3]
    body = data[:-8]
    time_at = HEADER.size  # then r[0..N_REALS), indexed by value reference

    def real_at(name: str) -> int:
        return time_at + 8 * (1 + vr[name])

    x_t_at, d2_at, h_max_at = real_at("x_t"), real_at("d2"), real_at("h_max")
    flipped = bytearray(data)
    flipped[x_t_at] ^= 0x01  # one bit of x_t, hash left as it was
    return {
        "empty": (b"", "wrong size"),
        "truncated": (data[:-1], "wrong size"),
        "too long": (data + b"\0", "wrong size"),
        "bad magic": (resealed(b"XXXXXXXX" + body[8:]), "bad magic"),
        "newer format": (
            resealed(body[:8] + struct.pack("=I", 4) + body[12:]),
            "format version",
        ),
        "byte order": (
            resealed(body[:12] + struct.pack("=I", 0x04030201) + body[16:]),
            "byte order",
        ),
        "other model": (
            resealed(body[:16] + struct.pack("=I", n_reals + 1) + body[20:]),
            "other variables",
        ),
        "no mode": (resealed(body[:20] + struct.pack("=I", 0) + body[24:]), "life-cycle mode"),
        "Model Exchange mode": (
            resealed(body[:20] + struct.pack("=I", MODE_EVENT) + body[24:]),
            "life-cycle mode",
        ),
        "bit flip": (bytes(flipped), "hash mismatch"),
        "NaN time": (
            resealed(body[:time_at] + struct.pack("=d", math.nan) + body[time_at + 8 :]),
            "time is not finite",
        ),
        "inf state": (
            resealed(body[:x_t_at] + struct.pack("=d", math.inf) + body[x_t_at + 8 :]),
            "x_t is not finite",
        ),
        "bad parameter": (
            resealed(body[:d2_at] + struct.pack("=d", -1.0) + body[d2_at + 8 :]),
            "d2 = -1 is outside its range [0.01, inf]",
        ),
        "parameter above its max": (
            resealed(body[:h_max_at] + struct.pack("=d", 100.0) + body[h_max_at + 8 :]),
            "h_max = 100 is outside its range [1e-06, 0.1]",
        ),
    }


def _raw_deserialize(fmu: Fmi2, data: bytes, handle: object) -> Callable[[], object]:
    """fmi2DeSerializeFMUstate of exactly these bytes into `handle` (fmpy pads nothing here)."""
    buffer = ctypes.create_string_buffer(data, size=max(1, len(data)))
    return lambda: fmu.fmu.fmi2DeSerializeFMUstate(
        fmu.fmu.component, buffer, len(data), ctypes.byref(handle)
    )


def test_corrupt_snapshots_are_refused_and_the_state_is_kept(cs: Fmi2) -> None:
    drive(cs, 0.0, 10)
    kept = cs.fmu.getFMUstate()
    data = cs.fmu.serializeFMUstate(kept)
    before = cs.get(*OUTPUTS)
    for name, (bad, fragment) in corruptions(data, cs.vr).items():
        handle = type(kept)(kept.value)  # a deserialise into an existing state must not touch it
        deserialize = _raw_deserialize(cs, bad, handle)
        cs.expect_error(deserialize, fragment)
        assert handle.value == kept.value, name
    cs.fmu.setFMUstate(kept)  # the kept state was not overwritten by any of them
    assert cs.get(*OUTPUTS) == before
    assert drive(cs, 1.0, 3)  # and the instance still steps
    cs.fmu.freeFMUstate(kept)


def test_null_arguments_are_errors(cs: Fmi2) -> None:
    c = cs.fmu.component
    cs.expect_error(lambda: cs.fmu.fmi2GetFMUstate(c, None), "null state pointer")
    cs.expect_error(lambda: cs.fmu.fmi2SetFMUstate(c, None), "null state")
    size = ctypes.c_size_t()
    cs.expect_error(
        lambda: cs.fmu.fmi2SerializedFMUstateSize(c, None, ctypes.byref(size)), "null argument"
    )
    state = cs.fmu.getFMUstate()
    buffer = ctypes.create_string_buffer(8)
    cs.expect_error(lambda: cs.fmu.fmi2SerializeFMUstate(c, state, buffer, 8), "buffer of 8 bytes")
    cs.fmu.freeFMUstate(state)
    cs.fmu.freeFMUstate(state)  # freeing a NULL handle is allowed


# ------------------------------------------------------------------ FmuPlant


def test_fmu_plant_save_and_restore_state_across_instances() -> None:
    with FmuPlant(params={"tau_phi": 0.3}) as plant, FmuPlant() as other:
        plant.set_inputs(1.2, 0.1, -0.2)
        for _ in range(20):
            plant.do_step(0.1)
        saved = plant.save_state()
        plant.do_step(0.5)
        expected = (plant.time, plant.state().tolist(), plant.outputs())
        other.restore_state(saved)  # parameters, inputs and time come along
        assert other.time == pytest.approx(2.0) and other.params == {}
        assert other.get(["tau_phi", "v_f", "omega2"]) == [0.3, 1.2, -0.2]
        other.do_step(0.5)
        assert (other.time, other.state().tolist(), other.outputs()) == expected
        plant.restore_state(saved)
        assert plant.time == pytest.approx(2.0) and plant.params == {"tau_phi": 0.3}


def test_fmu_plant_refuses_corrupt_state_and_keeps_its_own() -> None:
    with FmuPlant() as plant:
        plant.set_inputs(1.0, 0.0, 0.1)
        plant.do_step(1.0)
        saved = plant.save_state()
        before = (plant.time, plant.state().tolist())
        flipped = saved[:100] + bytes([saved[100] ^ 1]) + saved[101:]
        for bad, fragment in [(saved[:-3], "wrong size"), (flipped, "hash mismatch")]:
            with pytest.raises(FmuError, match=fragment):
                plant.restore_state(bad)
            assert (plant.time, plant.state().tolist()) == before
        plant.do_step(0.1)  # still usable
