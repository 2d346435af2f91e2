"""The SSRF guard: webhooks go only to public http(s) addresses unless an admin allows more.

A webhook URL is a request our server makes on a user's behalf, so it must not reach the
server's own network: loopback, private (RFC 1918, unique-local IPv6), link-local,
carrier-grade NAT, multicast, reserved and unspecified addresses are refused, and so are
the cloud metadata endpoints (169.254.169.254, fd00:ec2::254). The name is checked
**after DNS resolution**, every address it resolves to must pass, and the delivery then
connects to the checked address itself (``pinned_url``), so a name that resolves to a
public address at check time and a private one at connect time (DNS rebinding) gets
nowhere. IPv4 addresses embedded in IPv6 ones (mapped, 6to4, NAT64) are judged as IPv4.

An admin allow-list of CIDRs and host names lets chosen internal receivers through (and
the tests' receiver on 127.0.0.1).
"""

from __future__ import annotations

import ipaddress
import socket
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from urllib.parse import urlsplit, urlunsplit

from .errors import UnsafeURLError

__all__ = ["ALLOWED_SCHEMES", "METADATA_ADDRESSES", "AllowList", "ResolvedURL", "Resolver",
           "address_problem", "check_url", "is_address", "pinned_url", "system_resolver"]

ALLOWED_SCHEMES = ("http", "https")
METADATA_ADDRESSES = frozenset({ipaddress.ip_address("169.254.169.254"),
                                ipaddress.ip_address("fd00:ec2::254")})
_NAT64 = ipaddress.ip_network("64:ff9b::/96")
_DEFAULT_PORTS = {"http": 80, "https": 443}

IPAddress = ipaddress.IPv4Address | ipaddress.IPv6Address
IPNetwork = ipaddress.IPv4Network | ipaddress.IPv6Network
Resolver = Callable[[str, int], list[str]]
"""``resolver(host, port) -> addresses``; raises OSError when the name does not resolve."""


def system_resolver(host: str, port: int) -> list[str]:
    """The addresses ``host`` resolves to (``socket.getaddrinfo``), in the system's order."""
    infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    return list(dict.fromkeys(str(info[4][0]).split("%", 1)[0] for info in infos))


def _embedded_ipv4(ip: IPAddress) -> IPAddress:
    if isinstance(ip, ipaddress.IPv6Address):
        if ip.ipv4_mapped is not None:
            return ip.ipv4_mapped
        if ip.sixtofour is not None:
            return ip.sixtofour
        if ip in _NAT64:
            return ipaddress.IPv4Address(int(ip) & 0xFFFFFFFF)
    return ip


def address_problem(address: str | IPAddress) -> str | None:
    """Why a webhook must not go to ``address`` ("loopback", ...), or None when it may."""
    ip = _embedded_ipv4(ipaddress.ip_address(address))
    checks = (("a cloud metadata address", ip in METADATA_ADDRESSES),
              ("unspecified", ip.is_unspecified), ("loopback", ip.is_loopback),
              ("link-local", ip.is_link_local), ("multicast", ip.is_multicast),
              ("reserved", ip.is_reserved), ("private", ip.is_private),
              ("not globally routable", not ip.is_global))
    return next((why for why, bad in checks if bad), None)


@dataclass(frozen=True)
class AllowList:
    """Addresses and host names an admin lets webhooks reach although they are not public.

    Attributes
    ----------
    networks : tuple of ip networks
        CIDRs (a single address is a /32 or /128).
    hosts : frozenset of str
        Host names (lower case), allowed whatever they resolve to.
    """

    networks: tuple[IPNetwork, ...] = ()
    hosts: frozenset[str] = field(default_factory=frozenset)

    @classmethod
    def parse(cls, entries: Iterable[str]) -> AllowList:
        """From strings such as ``"127.0.0.1"``, ``"10.20.0.0/16"``, ``"hooks.internal"``.

        Raises
        ------
        UnsafeURLError
            For an entry that is neither a CIDR nor a host name (e.g. a URL).
        """
        networks, hosts = [], set()
        for raw in entries:
            entry = raw.strip().lower()
            try:
                networks.append(ipaddress.ip_network(entry, strict=False))
                continue
            except ValueError:
                pass
            if not entry or any(c in entry for c in "/:@ ") or entry.startswith("."):
                raise UnsafeURLError(f"allow-list entry {raw!r} is neither a CIDR "
                                     "(10.0.0.0/8, ::1/128) nor a host name")
            hosts.add(entry.rstrip("."))
        return cls(tuple(networks), frozenset(hosts))

    def permits(self, host: str, address: str | IPAddress) -> bool:
        """Whether ``host`` (as named in the URL) at ``address`` is allowed by the admin."""
        if host.lower().rstrip(".") in self.hosts:
            return True
        ip = ipaddress.ip_address(address)
        candidates = {ip, _embedded_ipv4(ip)}
        return any(c.version == n.version and c in n for c in candidates for n in self.networks)


@dataclass(frozen=True)
class ResolvedURL:
    """A webhook URL that passed the guard.

    Attributes
    ----------
    url : str
        The URL as given.
    scheme, host : str
        Lower-case scheme and host (IPv6 without brackets).
    port : int
        Explicit or default port.
    addresses : tuple of str
        What ``host`` resolved to; every one passed.
    """

    url: str
    scheme: str
    host: str
    port: int
    addresses: tuple[str, ...]


def _split(url: str) -> tuple[str, str, int]:
    try:
        parts = urlsplit(url.strip())
        port = parts.port
    except ValueError as err:
        raise UnsafeURLError(f"webhook URL {url!r} is malformed: {err}") from None
    scheme = parts.scheme.lower()
    if scheme not in ALLOWED_SCHEMES:
        raise UnsafeURLError(f"webhook URL {url!r}: scheme {scheme or '(none)'!r} is refused; "
                             "use http:// or https://")
    if not parts.hostname:
        raise UnsafeURLError(f"webhook URL {url!r} has no host")
    if parts.username is not None or parts.password is not None:
        raise UnsafeURLError(f"webhook URL {url!r} carries credentials; remove them "
                             "(deliveries are authenticated by their signature)")
    return scheme, parts.hostname.rstrip("."), port or _DEFAULT_PORTS[scheme]


def is_address(host: str) -> bool:
    """Whether ``host`` is an IP address literal (IPv6 without brackets), not a name."""
    try:
        ipaddress.ip_address(host)
    except ValueError:
        return False
    return True


def check_url(url: str, allow: AllowList | None = None,
              resolver: Resolver | None = None) -> ResolvedURL:
    """Resolve ``url``'s host and refuse it unless every address is public or allow-listed.

    Parameters
    ----------
    url : str
        The subscription's URL.
    allow : AllowList, optional
        The admin's exceptions (default: none).
    resolver : Resolver, optional
        Name resolution (default :func:`system_resolver`; tests pass their own).

    Raises
    ------
    UnsafeURLError
        A scheme other than http/https, no host, credentials, or an address that is not
        public and not allowed; the message names the address and why.
    OSError
        The name does not resolve (a transient failure: retry later).
    """
    allow = allow or AllowList()
    scheme, host, port = _split(url)
    addresses = (host,) if is_address(host) else tuple((resolver or system_resolver)(host, port))
    if not addresses:
        raise OSError(f"{host} resolved to no address")
    for address in addresses:
        why = address_problem(address)
        if why and not allow.permits(host, address):
            what = host if host == address else f"{host} resolves to {address}, which"
            raise UnsafeURLError(f"webhook URL {url!r}: {what} is {why}; refused unless an "
                                 "admin allow-lists it")
    return ResolvedURL(url.strip(), scheme, host, port, addresses)


def pinned_url(target: ResolvedURL, address: str) -> str:
    """``target.url`` with its host replaced by the checked ``address`` (bracketed for IPv6)."""
    parts = urlsplit(target.url)
    host = f"[{address}]" if ":" in address else address
    return urlunsplit((target.scheme, f"{host}:{target.port}", parts.path or "/", parts.query, ""))
