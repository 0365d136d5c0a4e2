"""Zenoh access control by role: what each component's credentials may publish or serve.

Every session of a run authenticates the links it ACCEPTS (transport/auth/usrpwd: it knows the
remote's user name there) and links it opened go to its own run's endpoints. So each session
gets, beside its credentials, ingress rules for the three user names: a remote authenticated as
`plant` may not put or delete any key another role owns, nor hold another role's liveliness
token, nor serve the controller's queryables; likewise for `controller` and `gateway`. With a
leaked password one can pose only as that role, never as another. Reading (subscribe, query,
liveliness queries) stays open to every authenticated role. Any other user of the dictionary
(e.g. an `observer`) is a reader: it may put no key of any role."""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any

from contract.keys import KeySpace

ROLES = ("plant", "controller", "gateway")


def role_keys(keys: KeySpace) -> dict[str, dict[str, list[str]]]:
    """Per role: the keys it publishes (`put`), its liveliness token, the queryables it serves."""
    return {
        "plant": {
            "put": [keys.plant_state, keys.plant_measurement],
            "token": [keys.alive("plant")],
            "serve": [],
        },
        "controller": {
            "put": [keys.nmpc_cmd, keys.nmpc_plan, keys.nmpc_estimate],
            "token": [keys.alive("controller")],
            "serve": [keys.nmpc_solve, keys.nmpc_config],
        },
        "gateway": {
            "put": [keys.ecu_status, keys.gateway_ack],
            "token": [keys.alive("gateway"), keys.alive("ecu")],
            "serve": [],
        },
    }


def role_access_control(keys: KeySpace, readers: Iterable[str] = ()) -> dict[str, Any]:
    """The `access_control` block: default allow (links this session opened carry no user
    name), and for each authenticated role a deny rule on everything the other roles own;
    `readers` (other user names of the dictionary) are denied everything every role owns."""
    owned = role_keys(keys)
    readers = sorted(set(readers) - set(ROLES))
    subjects = [{"id": role, "usernames": [role]} for role in ROLES]
    if readers:
        subjects.append({"id": "readers", "usernames": readers})
    rules, policies = [], []
    for role in (*ROLES, "readers") if readers else ROLES:
        others = [r for r in ROLES if r != role]
        denied = [
            _rule(f"{role}-not-put", ["put", "delete"], _union(owned, others, "put")),
            _rule(f"{role}-not-token", ["liveliness_token"], _union(owned, others, "token")),
        ]
        served = _union(owned, others, "serve")
        if served:
            denied.append(_rule(f"{role}-not-serve", ["declare_queryable", "reply"], served))
        rules.extend(denied)
        policies.append({"id": role, "rules": [r["id"] for r in denied], "subjects": [role]})
    return {
        "enabled": True,
        "default_permission": "allow",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def with_role_acl(config_json: str, keys: KeySpace, readers: Iterable[str] = ()) -> str:
    """The JSON config with the role rules of `keys` as its access control."""
    config = json.loads(config_json)
    config["access_control"] = role_access_control(keys, readers)
    return json.dumps(config)


def _rule(rule_id: str, messages: list[str], key_exprs: list[str]) -> dict[str, Any]:
    return {
        "id": rule_id,
        "permission": "deny",
        "flows": ["ingress"],
        "messages": messages,
        "key_exprs": key_exprs,
    }


def _union(owned: dict[str, dict[str, list[str]]], roles: list[str], kind: str) -> list[str]:
    return [key for role in roles for key in owned[role][kind]]
