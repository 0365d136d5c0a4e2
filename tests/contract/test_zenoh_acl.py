"""contract/zenoh_acl.py without a router: which keys each role's credentials may not touch
(the integration test, tests/sil/test_sil_roles.py, shows Zenoh enforcing them)."""

from __future__ import annotations

import json

from contract.keys import KeySpace
from contract.zenoh_acl import ROLES, role_access_control, role_keys, with_role_acl

KEYS = KeySpace(vehicle_id="acl")


def _denied(acl: dict, role: str) -> dict[str, list[str]]:
    """kind (put / token / serve) -> keys denied to `role`."""
    [policy] = [p for p in acl["policies"] if p["id"] == role]
    rules = {r["id"]: r for r in acl["rules"]}
    return {rid.rsplit("-", 1)[1]: rules[rid]["key_exprs"] for rid in policy["rules"]}


def test_each_role_is_denied_exactly_what_the_other_two_roles_own() -> None:
    owned = role_keys(KEYS)
    acl = role_access_control(KEYS)
    for role in ROLES:
        others = [r for r in ROLES if r != role]
        denied = _denied(acl, role)
        assert set(denied["put"]) == {k for r in others for k in owned[r]["put"]}, role
        assert set(denied["token"]) == {k for r in others for k in owned[r]["token"]}, role
        served = {k for r in others for k in owned[r]["serve"]}
        assert set(denied.get("serve", [])) == served, role
        assert not set(denied["put"]) & set(owned[role]["put"]), role
    assert "serve" not in _denied(acl, "controller")  # no other role serves queryables


def test_readers_are_the_other_dictionary_users_denied_what_every_role_owns() -> None:
    acl = role_access_control(KEYS, readers=["plant", "observer", "audit", "observer"])
    [readers] = [s for s in acl["subjects"] if s["id"] == "readers"]
    assert readers["usernames"] == ["audit", "observer"]  # a role's own name stays a role
    owned = role_keys(KEYS)
    assert set(_denied(acl, "readers")["put"]) == {k for r in ROLES for k in owned[r]["put"]}
    assert [s["id"] for s in role_access_control(KEYS)["subjects"]] == list(ROLES)


def test_the_rules_deny_ingress_only_and_the_json_config_carries_them() -> None:
    acl = role_access_control(KEYS)
    assert acl["enabled"] is True and acl["default_permission"] == "allow"
    assert {tuple(r["flows"]) for r in acl["rules"]} == {("ingress",)}
    assert {r["permission"] for r in acl["rules"]} == {"deny"}
    config = json.loads(with_role_acl(json.dumps({"mode": "peer"}), KEYS))
    assert config["mode"] == "peer" and config["access_control"] == acl
