"""Authentication of protocol 1.2 datagrams with the swarm key (docs/protocol.md,
"Authentication (1.2)"), in the standard library only: the Python twin of protocol/auth.cpp.

A sealed datagram has header flag bit 1 and ends with a 44-byte trailer: key id (4 bytes),
the sender's stream session (8) and an HMAC-SHA-512-256 tag (32: the first 32 bytes of
HMAC-SHA-512, libsodium's crypto_auth) over every byte before the tag.
"""

from __future__ import annotations

import enum
import errno
import hashlib
import hmac
import os
import stat
import struct
from typing import Tuple

from .wire import AUTH_TRAILER_SIZE, FLAG_AUTHENTICATED, HEADER_SIZE, MAX_DATAGRAM, Header

KEY_SIZE = 32
TAG_SIZE = 32
_KEY_ID_LABEL = b"uvdar key id"
_TRAILER_HEAD = struct.Struct("<IQ")  # key id, session
DEFAULT_KEY_PATH = "/etc/uvdar-rx/swarm.key"


def _tag(key: bytes, data) -> bytes:
    return hmac.new(key, data, hashlib.sha512).digest()[:TAG_SIZE]


class AuthKey:
    """The 32-byte swarm key and its id: the first 4 bytes (little-endian) of
    HMAC-SHA-512-256(key, "uvdar key id"). The id tells a wrong key from a forged tag in the
    counters; it is not secret and proves nothing."""

    __slots__ = ("bytes", "id")

    def __init__(self, key: bytes):
        key = bytes(key)
        if len(key) != KEY_SIZE:
            raise ValueError("a swarm key is %d bytes, not %d" % (KEY_SIZE, len(key)))
        self.bytes = key
        self.id = struct.unpack_from("<I", _tag(key, _KEY_ID_LABEL))[0]

    def __repr__(self) -> str:  # never the key itself
        return "AuthKey(id=0x%08x)" % self.id


class KeyFileError(ValueError):
    """A key file that cannot be used; the message names the file and says what to do."""


def key_generation_hint(path: str) -> str:
    return ("generate one with: uvdar-rx --generate-key %s  (or: (umask 077; od -An -vtx1 -N32 /dev/urandom | "
            "tr -d ' \\n' > %s))" % (path, path))


def parse_key_text(text: str, path: str) -> AuthKey:
    """64 hex digits (either case), optionally followed by a newline; KeyFileError otherwise."""
    text = text.rstrip("\r\n ")
    if len(text) != 2 * KEY_SIZE:
        raise KeyFileError("%s: a key file holds 64 hex digits (a 32-byte key), this one holds %d characters; %s" % (
            path, len(text), key_generation_hint(path)))
    for i, c in enumerate(text):
        if c not in "0123456789abcdefABCDEF":
            raise KeyFileError("%s: character %d is not a hex digit (a key file holds 64 hex digits); %s" % (
                path, i + 1, key_generation_hint(path)))
    return AuthKey(bytes.fromhex(text))


def load_key_file(path: str) -> AuthKey:
    """Reads and checks a key file as uvdar-rx and uvdar-listen do: a regular file (no
    symlink), no permission bits for group or other (mode 0600 or stricter), 64 hex digits.
    KeyFileError with uvdar-listen's texts otherwise."""
    if not path:
        raise KeyFileError("no key file given; " + key_generation_hint(DEFAULT_KEY_PATH))
    try:
        fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC | os.O_NOFOLLOW)
    except OSError as e:
        raise KeyFileError("%s: cannot open the key file (%s); %s" % (
            path, e.strerror, key_generation_hint(path) if e.errno == errno.ENOENT
            else "check its path and that this user may read it")) from None
    limit = 2 * KEY_SIZE + 7  # room for a line ending and some spaces, as uvdar-rx allows
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError("%s: the key file is not a regular file" % path)
        if st.st_mode & 0o077:
            raise KeyFileError("%s: the key file is accessible to group or other users (mode %04o); anyone who reads "
                               "it can forge reports: run chmod 600 %s (owner root, or the daemon's user)" % (
                                   path, stat.S_IMODE(st.st_mode), path))
        if st.st_size > limit:
            raise KeyFileError("%s: a key file holds 64 hex digits (a 32-byte key), this one is %d bytes; %s" % (
                path, st.st_size, key_generation_hint(path)))
        raw = os.read(fd, limit)
    except OSError as e:
        raise KeyFileError("%s: %s" % (path, e.strerror)) from None
    finally:
        os.close(fd)
    return parse_key_text(raw.decode("latin-1"), path)


def as_key(key) -> AuthKey:
    """An AuthKey from an AuthKey or 32 bytes."""
    return key if isinstance(key, AuthKey) else AuthKey(key)


def seal(datagram: bytes, key: AuthKey, session: int) -> bytes:
    """The datagram with the trailer appended: flag bit 1 set, the length field counting the
    trailer, key id, session and the tag over everything before the tag."""
    total = len(datagram) + AUTH_TRAILER_SIZE
    if len(datagram) < HEADER_SIZE or total > MAX_DATAGRAM:
        raise ValueError("cannot seal a datagram of %d bytes (at most %d with the trailer)" % (len(datagram),
                                                                                            MAX_DATAGRAM))
    d = bytearray(datagram)
    d[7] |= FLAG_AUTHENTICATED
    struct.pack_into("<H", d, 8, total)
    d += _TRAILER_HEAD.pack(key.id, session & 0xFFFFFFFFFFFFFFFF)
    d += _tag(key.bytes, d)
    return bytes(d)


class AuthResult(enum.Enum):
    OK = "ok"
    UNAUTHENTICATED = "no authentication trailer"
    WRONG_KEY = "sealed with another key"  # a trailer made with another key id
    BAD_TAG = "bad tag"  # our key id but the tag does not match: forged or corrupted


def verify(header: Header, datagram: bytes, key: AuthKey) -> Tuple[AuthResult, int]:
    """Checks a datagram that wire.parse_header accepted: (result, the sender's session; 0
    unless OK)."""
    if not header.flags & FLAG_AUTHENTICATED or len(header.trailer) != AUTH_TRAILER_SIZE \
            or len(datagram) != header.length:
        return AuthResult.UNAUTHENTICATED, 0
    key_id, session = _TRAILER_HEAD.unpack_from(header.trailer)
    # The tag decides; the key id only names the failure when the tag is wrong.
    if not hmac.compare_digest(_tag(key.bytes, memoryview(datagram)[:-TAG_SIZE]), header.trailer[-TAG_SIZE:]):
        return (AuthResult.BAD_TAG if key_id == key.id else AuthResult.WRONG_KEY), 0
    return AuthResult.OK, session


class ReplayWindow:
    """A sliding window over one sender's (session, sequence) pairs, as IPsec's (RFC 4303
    3.4.3): the highest sequence number accepted and a bitmap of the 64 below it. Sequence
    numbers compare in serial-number arithmetic (RFC 1982), so the window survives wrap-around.
    The caller decides when a new session is acceptable; a session change resets the window."""

    WIDTH = 64

    def __init__(self):
        self.has_session = False
        self.session = 0
        self._have_seq = False
        self._highest = 0
        self._bitmap = 0  # bit i: highest - i was seen

    def reset(self, session: int) -> None:
        """Forgets everything and expects `session` (no sequence number seen yet)."""
        self.has_session = True
        self.session = session
        self._have_seq = False
        self._bitmap = 0

    def clear(self) -> None:
        self.has_session = self._have_seq = False

    def accept(self, seq: int) -> bool:
        """True if `seq` of the current session was not seen and is not older than the
        window; it is then marked as seen."""
        seq &= 0xFFFFFFFF
        if not self._have_seq:
            self._have_seq = True
            self._highest = seq
            self._bitmap = 1
            return True
        ahead = (seq - self._highest) & 0xFFFFFFFF
        if ahead >= 0x80000000:
            ahead -= 1 << 32  # as int32: behind
        if ahead > 0:
            self._bitmap = 0 if ahead >= self.WIDTH else (self._bitmap << ahead) & 0xFFFFFFFFFFFFFFFF
            self._bitmap |= 1
            self._highest = seq
            return True
        behind = -ahead
        if behind >= self.WIDTH:
            return False
        bit = 1 << behind
        if self._bitmap & bit:
            return False
        self._bitmap |= bit
        return True


__all__ = ["AuthKey", "AuthResult", "KeyFileError", "ReplayWindow", "KEY_SIZE", "as_key", "key_generation_hint",
           "load_key_file", "parse_key_text", "seal", "verify"]
