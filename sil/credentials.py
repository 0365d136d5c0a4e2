"""Per-run Zenoh credentials: only the run's own components can join its sessions.

`tractor-sil run` listens on loopback ports any local process can find (`ss -ltn`). Each run
therefore makes fresh random passwords for plant, controller and gateway, in a dictionary file
inside a private 0700 directory (the file 0600). Every session presents its own user/password
and checks every link it accepts against the dictionary: a stranger without the run's secret is
refused at the transport and can neither publish nor query nor see anything. Each session also
carries the role rules of contract.zenoh_acl: a component whose password leaked can still pose
only as itself (a leaked plant password cannot publish nmpc/cmd or hold alive/controller)."""

from __future__ import annotations

import os
import secrets
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from contract.errors import ContractError
from contract.keys import KeySpace
from contract.zenoh_acl import with_role_acl
from contract.zenoh_config import with_auth

COMPONENTS = ("plant", "controller", "gateway")


@dataclass(frozen=True)
class RunCredentials:
    directory: Path
    passwords: dict[str, str]
    keys: KeySpace = field(default_factory=KeySpace)  # the run's keys, for the role rules

    @property
    def dictionary(self) -> Path:
        return self.directory / "credentials.txt"

    @classmethod
    def create(cls, keys: KeySpace | None = None) -> RunCredentials:
        directory = Path(tempfile.mkdtemp(prefix="tractor-sil-run-"))  # mode 0700
        passwords = {name: secrets.token_urlsafe(24) for name in COMPONENTS}
        text = "".join(f"{name}:{secret}\n" for name, secret in passwords.items())
        fd = os.open(directory / "credentials.txt", os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as file:
            file.write(text)
        return cls(directory, passwords, keys or KeySpace())

    def secure(self, config_json: str, name: str) -> str:
        """The component's session config with its credentials, the run's dictionary and the
        role rules (what each authenticated remote may publish)."""
        config = with_auth(config_json, name, self.passwords[name], str(self.dictionary))
        return with_role_acl(config, self.keys)

    def remove(self) -> None:
        shutil.rmtree(self.directory, ignore_errors=True)


def password_from(dictionary: Path, user: str) -> str:
    """The password of `user` in a `user:password` dictionary file (Zenoh's format)."""
    try:
        lines = dictionary.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ContractError(f"cannot read the zenoh credentials file {dictionary}: {exc}") from exc
    for line in lines:
        name, sep, secret = line.partition(":")
        if sep and name == user and secret:
            return secret
    raise ContractError(f"user {user!r} has no password in {dictionary}")


def users_in(dictionary: Path) -> list[str]:
    """The user names of a `user:password` dictionary file (for the role rules' readers)."""
    try:
        lines = dictionary.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ContractError(f"cannot read the zenoh credentials file {dictionary}: {exc}") from exc
    return [name for name, sep, _ in (line.partition(":") for line in lines) if sep and name]
