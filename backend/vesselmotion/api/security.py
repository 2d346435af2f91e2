"""Secrets of the access layer: password hashes, API keys, session tokens, CSRF tokens.

- Passwords: Argon2id (argon2-cffi's defaults: RFC 9106 low-memory profile, 64 MiB, t=3),
  the PHC string stored as is; a hash made with older parameters is re-hashed at log-in.
- API keys: ``vm_<prefix>_<secret>``; the prefix (12 hex digits) is public and finds the
  key, the secret carries 256 random bits. Only the SHA-256 of the whole key is stored: a
  slow KDF adds nothing against guessing 256 bits and would cost every request.
- Session tokens: 256 random bits in the cookie, their SHA-256 in ``user_sessions``.
- CSRF tokens: HMAC-SHA256(secret key, session token), so a cookie planted by another site
  cannot be paired with a header of the attacker's choice ("signed double submit").
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from dataclasses import dataclass
from functools import cache
from typing import Annotated

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError
from pydantic import AfterValidator, Field
from pydantic_core import PydanticCustomError

__all__ = ["MIN_PASSWORD_CHARS", "StrongPassword", "API_KEY_PREFIX", "WeakPasswordError", "hash_password",
           "verify_password", "needs_rehash", "check_password_strength", "NewApiKey",
           "new_api_key", "split_api_key", "sha256_hex", "new_session_token", "csrf_token",
           "same_secret", "dummy_password_hash"]

MIN_PASSWORD_CHARS = 12
MAX_PASSWORD_CHARS = 1024
API_KEY_PREFIX = "vm_"
_PREFIX_HEX = 12

_hasher = PasswordHasher()


class WeakPasswordError(ValueError):
    """A password that would be too easy to guess; the message says what to change."""


def check_password_strength(password: str) -> None:
    """Raise :class:`WeakPasswordError` unless ``password`` is acceptable.

    Length is what matters (NIST SP 800-63B): at least 12 characters, not one character
    repeated; no composition rules.
    """
    if len(password) < MIN_PASSWORD_CHARS:
        raise WeakPasswordError(f"the password has {len(password)} characters; use at least "
                                f"{MIN_PASSWORD_CHARS} (a few unrelated words will do)")
    if len(password) > MAX_PASSWORD_CHARS:
        raise WeakPasswordError(f"the password has {len(password)} characters; use at most "
                                f"{MAX_PASSWORD_CHARS}")
    if len(set(password)) < 4:
        raise WeakPasswordError("the password repeats too few distinct characters; "
                                "use at least 4 different ones")


def _strong(password: str) -> str:
    try:
        check_password_strength(password)
    except WeakPasswordError as err:
        raise PydanticCustomError("weak_password", str(err)) from None
    return password


#: A request field holding a new password (422 with the reason when it is weak).
StrongPassword = Annotated[str, Field(max_length=MAX_PASSWORD_CHARS), AfterValidator(_strong)]


def hash_password(password: str) -> str:
    """The Argon2id PHC string of ``password`` (``$argon2id$v=19$m=...``)."""
    return _hasher.hash(password)


def verify_password(password_hash: str, password: str) -> bool:
    """True when ``password`` matches ``password_hash``; False for a wrong or unusable hash."""
    try:
        return _hasher.verify(password_hash, password)
    except (VerificationError, InvalidHashError):
        return False


def needs_rehash(password_hash: str) -> bool:
    """True when the hash was made with other parameters than today's."""
    try:
        return _hasher.check_needs_rehash(password_hash)
    except InvalidHashError:
        return True


@cache
def dummy_password_hash() -> str:
    """A hash to verify against when the e-mail address is unknown, so that an unknown
    address takes as long to refuse as a wrong password (no oracle of who exists)."""
    return hash_password(secrets.token_urlsafe(16))


def sha256_hex(value: str) -> str:
    """SHA-256 of ``value`` (UTF-8) as 64 hex digits."""
    return hashlib.sha256(value.encode("utf-8")).hexdigest()


def same_secret(a: str, b: str) -> bool:
    """Constant-time comparison of two secrets."""
    return hmac.compare_digest(a.encode("utf-8"), b.encode("utf-8"))


@dataclass(frozen=True)
class NewApiKey:
    """A freshly made key: ``key`` is shown once; ``prefix`` and ``key_hash`` are stored."""

    key: str
    prefix: str
    key_hash: str


def new_api_key() -> NewApiKey:
    """A new random API key ``vm_<12 hex>_<43 url-safe characters>``."""
    prefix = secrets.token_hex(_PREFIX_HEX // 2)
    key = f"{API_KEY_PREFIX}{prefix}_{secrets.token_urlsafe(32)}"
    return NewApiKey(key=key, prefix=prefix, key_hash=sha256_hex(key))


def split_api_key(key: str) -> str | None:
    """The prefix of a well-formed key, or None when ``key`` cannot be one of ours."""
    if not key.startswith(API_KEY_PREFIX) or len(key) > 200:
        return None
    prefix, sep, secret = key[len(API_KEY_PREFIX):].partition("_")
    if not sep or len(prefix) != _PREFIX_HEX or not secret:
        return None
    if any(c not in "0123456789abcdef" for c in prefix):
        return None
    return prefix


def new_session_token() -> str:
    """A random session token for the ``vm_session`` cookie (256 bits)."""
    return secrets.token_urlsafe(32)


def csrf_token(secret_key: str, session_token: str) -> str:
    """The CSRF token that belongs to a session: HMAC-SHA256(secret key, token), hex."""
    return hmac.new(secret_key.encode("utf-8"), session_token.encode("utf-8"),
                    hashlib.sha256).hexdigest()
