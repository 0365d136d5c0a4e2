"""Records tests/realism/data/ekf_hostile.json.gz: ekf_replay.json.gz's 280 steps made more
hostile, with the estimates of the EKF + delay prediction found under SOURCE (a checkout).

    git archive c300b20 controller contract | tar -x -C /tmp/ekf-c300b20
    .venv/bin/python tests/realism/data/record_ekf_hostile.py /tmp/ekf-c300b20

c300b20: the implementation before the EKF was compiled to C (CasADi's virtual machine, one
Function per update row set, numpy covariance). Added to the recorded run: a 0.5 s blackout of
every sensor; 0.6 s without readings or commands (the prediction's segment spans six RK4
pieces); a hitch reading delivered one step late with its own time stamp (fused at the
estimate's time: no prediction); a NaN, an out-of-range, a future, an unknown-sensor and a
no-fix reading, a duplicate."""

from __future__ import annotations

import copy
import gzip
import json
import sys
from pathlib import Path

import numpy as np

DATA = Path(__file__).parent
BLACKOUT = range(60, 65)  # no readings
SILENT = range(150, 156)  # no readings, no command recorded
LATE_BETA = 200  # its beta reading arrives with step 201's readings


def hostile_steps() -> list[list]:
    """[readings, k, t, u or None (no command recorded)] per step."""
    steps = json.loads(gzip.decompress((DATA / "ekf_replay.json.gz").read_bytes()))["steps"]
    out = copy.deepcopy(steps)
    for k in BLACKOUT:
        out[k][0] = []
    for k in SILENT:
        out[k][0], out[k][3] = [], None
    late = [r for r in out[LATE_BETA][0] if r["sensor"] == "beta"]
    out[LATE_BETA][0] = [r for r in out[LATE_BETA][0] if r["sensor"] != "beta"]
    out[LATE_BETA + 1][0] = late + out[LATE_BETA + 1][0]
    t = out[220][2]
    out[220][0].append({"sensor": "gamma", "t": t, "values": {"gamma": None}, "std": {}})
    out[221][0][1]["values"]["gamma"] = 2.0  # out of range
    out[222][0].append({"sensor": "phi", "t": t + 0.7, "values": {"phi": 0.0}, "std": {}})
    out[223][0].append({"sensor": "heading", "t": t + 0.3, "values": {"heading": 0.1}})
    out[240][0].append(copy.deepcopy(out[240][0][1]))  # a duplicate
    fix = out[230][0][0]
    out[230][0][0] = {**fix, "quality": "none", "values": dict.fromkeys(fix["values"])}
    return out


def record(source: Path) -> dict:
    sys.path.insert(0, str(source))
    from contract.measurement import Reading
    from controller.delay import CommandHistory, Lags, Predictor, predict
    from controller.estimator import Ekf, EstimatorConfig
    from controller.model import VehicleParams

    assert Path(sys.modules["controller.estimator"].__file__).is_relative_to(source)
    delay = 0.1
    config = EstimatorConfig(
        gnss_body="front", gnss_lever_arm=1.5, lags=Lags(0.2, 0.2, 0.3), estimate_d2=True
    )
    vehicle = VehicleParams()
    history, predictor = CommandHistory(), Predictor(vehicle, config.lags)
    ekf = Ekf(config, vehicle, history, predictor)
    steps, estimates = hostile_steps(), []
    for k, (readings, _, t, u) in enumerate(steps):
        ekf.receive(tuple(Reading.from_payload(r, "reading") for r in readings), t)
        if ekf.x is None:
            estimates.append(None)
        else:
            predicted = predict(predictor, history, ekf.x, ekf.t, t + delay)
            P = np.asarray(ekf.P).tolist() if k % 10 == 0 else None
            estimates.append(
                {"t": ekf.t, "x": ekf.x.tolist(), "predicted": predicted.tolist(), "P": P}
            )
        if u is not None:
            history.record(t + delay, np.array(u))
    return {
        "command_delay_s": delay,
        "steps": steps,
        "estimates": estimates,
        "rejected": dict(ekf.rejected),
        "accepted": ekf.accepted,
    }


if __name__ == "__main__":
    recorded = record(Path(sys.argv[1]).resolve())
    (DATA / "ekf_hostile.json.gz").write_bytes(
        gzip.compress(json.dumps(recorded).encode(), mtime=0)
    )
    print(recorded["rejected"], recorded["accepted"])
