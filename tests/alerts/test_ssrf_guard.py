"""The SSRF guard: schemes, addresses after resolution, the admin allow-list.

Host names resolve through a fake resolver (no DNS traffic); the system resolver sees only
``localhost`` (answered from /etc/hosts) and numeric forms of 127.0.0.1 (parsed, not looked up).
"""

from __future__ import annotations

import socket
from urllib.parse import urlsplit

import pytest

from vesselmotion.alerts import AllowList, UnsafeURLError, check_url
from vesselmotion.alerts.ssrf import address_problem, pinned_url, system_resolver

FAKE_DNS = {
    "hooks.example.com": ["93.184.216.34"],
    "internal.corp": ["10.1.2.3"],
    "metadata.google.internal": ["169.254.169.254"],
    "rebind.example": ["93.184.216.34", "127.0.0.1"],
    "v6.example": ["2606:4700::6810:84e5"],
    "mapped.example": ["::ffff:10.0.0.7"],
}


def fake_resolver(host: str, port: int) -> list[str]:
    if host not in FAKE_DNS:
        raise socket.gaierror(socket.EAI_NONAME, f"{host}: Name or service not known")
    return FAKE_DNS[host]


@pytest.mark.parametrize(("url", "why"), [
    ("http://127.0.0.1:8080/hook", "loopback"),
    ("http://127.8.9.10/", "loopback"),
    ("http://10.0.0.5/", "private"),
    ("http://172.16.3.4/", "private"),
    ("http://192.168.1.1/", "private"),
    ("http://169.254.169.254/latest/meta-data/", "a cloud metadata address"),
    ("http://169.254.1.1/", "link-local"),
    ("http://[fd00:ec2::254]/", "a cloud metadata address"),
    ("http://[::1]:9000/", "loopback"),
    ("http://[fe80::1]/", "link-local"),
    ("http://[fc00::5]/", "private"),
    ("http://[::ffff:127.0.0.1]/", "loopback"),
    ("http://[2002:7f00:1::]/", "loopback"),          # 6to4 wrapping 127.0.0.1
    ("http://[64:ff9b::a00:1]/", "private"),          # NAT64 wrapping 10.0.0.1
    ("http://0.0.0.0/", "unspecified"),
    ("http://224.0.0.251/", "multicast"),
    ("http://100.64.0.1/", "not globally routable"),  # carrier-grade NAT
    ("http://240.0.0.1/", "reserved"),
    ("http://localhost:8000/", "loopback"),
    ("http://2130706433/", "loopback"),               # 127.0.0.1 as one number
    ("http://127.1/", "loopback"),                    # inet_aton's short form
    ("http://0x7f.0.0.1/", "loopback"),
    ("http://internal.corp/hook", "private"),
    ("http://metadata.google.internal/computeMetadata/v1/", "a cloud metadata address"),
    ("http://rebind.example/", "loopback"),           # one bad address is enough
    ("http://mapped.example/", "private"),
])
def test_refused_addresses(url: str, why: str) -> None:
    with pytest.raises(UnsafeURLError, match=f"is {why}; refused unless an admin allow-lists it"):
        check_url(url, resolver=fake_resolver if urlsplit(url).hostname in FAKE_DNS else None)


@pytest.mark.parametrize("url", ["ftp://hooks.example.com/x", "file:///etc/passwd",
                                 "gopher://hooks.example.com/", "hooks.example.com/x",
                                 "javascript:alert(1)", "ws://hooks.example.com/"])
def test_only_http_and_https(url: str) -> None:
    with pytest.raises(UnsafeURLError, match="scheme .* is refused; use http:// or https://"):
        check_url(url, resolver=fake_resolver)


@pytest.mark.parametrize(("url", "message"), [
    ("http:///path", "has no host"),
    ("http://user:pw@hooks.example.com/", "carries credentials"),
    ("http://hooks.example.com:99999/", "malformed"),
])
def test_malformed_urls(url: str, message: str) -> None:
    with pytest.raises(UnsafeURLError, match=message):
        check_url(url, resolver=fake_resolver)


def test_public_addresses_pass() -> None:
    ok = check_url("https://hooks.example.com/vm?x=1", resolver=fake_resolver)
    assert (ok.scheme, ok.host, ok.port, ok.addresses) == ("https", "hooks.example.com", 443,
                                                           ("93.184.216.34",))
    v6 = check_url("http://v6.example:8080/", resolver=fake_resolver)
    assert v6.port == 8080 and v6.addresses == ("2606:4700::6810:84e5",)
    literal = check_url("HTTP://93.184.216.34/")  # a literal is not looked up
    assert literal.scheme == "http" and literal.addresses == ("93.184.216.34",)


def test_allow_list_by_cidr_and_by_host() -> None:
    allow = AllowList.parse(["127.0.0.0/8", "10.1.0.0/16", "::1", "Internal.Corp"])
    assert check_url("http://127.0.0.1:5000/", allow).addresses == ("127.0.0.1",)
    assert check_url("http://[::1]:5000/", allow).addresses == ("::1",)
    assert check_url("http://internal.corp/", allow, fake_resolver).host == "internal.corp"
    assert check_url("http://10.1.200.3/", allow).host == "10.1.200.3"
    assert check_url("http://[::ffff:127.0.0.1]/", allow).host == "::ffff:127.0.0.1"
    with pytest.raises(UnsafeURLError, match="10.2.0.1 is private"):
        check_url("http://10.2.0.1/", allow)
    with pytest.raises(UnsafeURLError, match="cloud metadata"):
        check_url("http://169.254.169.254/", allow)
    assert AllowList.parse([]) == AllowList()


@pytest.mark.parametrize("entry", ["http://10.0.0.1/", "", "a b", "user@host", ".corp"])
def test_bad_allow_list_entries(entry: str) -> None:
    with pytest.raises(UnsafeURLError, match="neither a CIDR"):
        AllowList.parse([entry])


def test_unresolvable_name_is_an_os_error() -> None:
    with pytest.raises(OSError, match="not known"):
        check_url("https://nowhere.invalid/", resolver=fake_resolver)


def test_system_resolver_reads_localhost() -> None:
    assert "127.0.0.1" in system_resolver("localhost", 80)


def test_address_problem_of_public_addresses() -> None:
    assert address_problem("93.184.216.34") is None
    assert address_problem("2606:4700::1") is None


def test_pinned_url() -> None:
    target = check_url("https://hooks.example.com/a/b?c=1#frag", resolver=fake_resolver)
    assert pinned_url(target, "93.184.216.34") == "https://93.184.216.34:443/a/b?c=1"
    v6 = check_url("http://v6.example/", resolver=fake_resolver)
    assert pinned_url(v6, v6.addresses[0]) == "http://[2606:4700::6810:84e5]:80/"
