"""Parsing and checking the ``"HOST:PORT"`` channel string shared by hub and bus."""

from __future__ import annotations

import ipaddress
import socket

DEFAULT_HOST = "127.0.0.1"


def parse_channel(channel: object) -> tuple[str, int]:
    """Split ``"127.0.0.1:29536"`` (or a bare port) into host and port, or raise ValueError."""
    if isinstance(channel, int) and not isinstance(channel, bool):
        return DEFAULT_HOST, check_port(channel)
    if not isinstance(channel, str) or not channel.strip():
        raise ValueError(f"tcphub channel must be 'HOST:PORT', got {channel!r}")
    host, sep, port_text = channel.strip().rpartition(":")
    if not sep:
        host, port_text = DEFAULT_HOST, channel.strip()
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(
            f"tcphub channel {channel!r}: port {port_text!r} is not a number"
        ) from None
    return host.strip("[]") or DEFAULT_HOST, check_port(port)


def check_port(port: int) -> int:
    if not 0 < port < 65536:
        raise ValueError(f"tcphub port must be in 1..65535, got {port}")
    return port


def check_loopback(host: str, allow_remote: bool) -> None:
    """Refuse a non-loopback address unless the caller explicitly allows it (project rule)."""
    if allow_remote or is_loopback(host):
        return
    raise ValueError(
        f"tcphub address {host!r} is not loopback; pass allow_remote=True to use it deliberately"
    )


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def resolve_ipv4(host: str) -> str:
    """The IPv4 address to bind/connect (``localhost`` -> ``127.0.0.1``); IPv6 is not supported."""
    if host == "localhost":
        return socket.gethostbyname(host)
    try:
        address = ipaddress.ip_address(host)
    except ValueError:
        raise ValueError(f"tcphub host {host!r} is not an IP address or 'localhost'") from None
    if address.version != 4:
        raise ValueError(f"tcphub host {host!r}: only IPv4 is supported")
    return host
