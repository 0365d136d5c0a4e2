"""The message contract shared by every component: Zenoh keys, payload types, encode/decode.

Dependency-light on purpose (stdlib only) so that third-party tools can vendor or reimplement it.
"""

from contract.codec import VERSION, decode, encode, encoding
from contract.errors import ContractError
from contract.keys import KeySpace
from contract.measurement import Measurement, Reading, StateEstimate
from contract.messages import (
    COMMAND_MODES,
    ECU_STATES,
    INPUT_NAMES,
    STATE_NAMES,
    Command,
    ConfigMessage,
    EcuStatus,
    GatewayAck,
    Plan,
    PlantState,
    SolveReply,
    SolveRequest,
)
from contract.zenoh_config import ZenohEndpoints, loopback

__all__ = [
    "COMMAND_MODES",
    "ECU_STATES",
    "INPUT_NAMES",
    "STATE_NAMES",
    "VERSION",
    "Command",
    "ConfigMessage",
    "ContractError",
    "EcuStatus",
    "GatewayAck",
    "KeySpace",
    "Measurement",
    "Plan",
    "PlantState",
    "Reading",
    "SolveReply",
    "SolveRequest",
    "StateEstimate",
    "ZenohEndpoints",
    "decode",
    "encode",
    "encoding",
    "loopback",
]
