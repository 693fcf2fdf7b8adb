"""Datagrams built by hand from the tables of docs/protocol.md (field by field, at the
documented offsets), independently of uvdar.wire's encoders, so that a test decoding them
checks the decoder against the document rather than against itself."""

import struct

MAGIC = b"UVDR"


def header(mtype, body_len, seq=0, flags=0, minor=4, major=1, header_length=16, extra_header=b""):
    length = header_length + body_len
    h = bytearray(header_length)
    h[0:4] = MAGIC
    h[4] = major
    h[5] = minor
    h[6] = mtype
    h[7] = flags
    struct.pack_into("<H", h, 8, length)
    struct.pack_into("<H", h, 10, header_length)
    struct.pack_into("<I", h, 12, seq)
    h[16:16 + len(extra_header)] = extra_header
    return bytes(h)


def datagram(mtype, body, seq=0, flags=0, **kw):
    return header(mtype, len(body), seq, flags, **kw) + bytes(body)


def sealed(raw, key, session, key_id=None):
    """`raw` with the authentication trailer of docs/protocol.md appended by hand: flag bit 1,
    the length counting the 44 trailer bytes, key id, session, and the tag computed as the
    document's Python lines compute it. key_id: another id than the key's (a forger's)."""
    import hmac
    d = bytearray(raw)
    d[7] |= 2
    struct.pack_into("<H", d, 8, len(raw) + 44)
    if key_id is None:
        key_id = int.from_bytes(hmac.new(key, b"uvdar key id", "sha512").digest()[:4], "little")
    d += struct.pack("<IQ", key_id, session)
    return bytes(d + hmac.new(key, bytes(d), "sha512").digest()[:32])


def put(buf, offset, fmt, value):
    struct.pack_into("<" + fmt, buf, offset, value)


def target_record(track=7, signal=3, target=1, confidence=0.75, x=12.5, y=-3.25, bc=(0.1, 0.2, 0.9),
                  bb=(0.9, -0.1, 0.2), peak=4000, flags=1, age=42, size=52):
    r = bytearray(size)
    put(r, 0, "I", track)
    put(r, 4, "h", signal)
    put(r, 6, "h", target)
    put(r, 8, "f", confidence)
    put(r, 12, "f", x)
    put(r, 16, "f", y)
    for i, v in enumerate(bc):
        put(r, 20 + 4 * i, "f", v)
    for i, v in enumerate(bb):
        put(r, 32 + 4 * i, "f", v)
    put(r, 44, "H", peak)
    put(r, 46, "H", flags)
    put(r, 48, "I", age)
    return bytes(r)


def frame_body(records, camera=2, part_index=0, part_count=1, total=None, flags=1, trigger_seq=123456789012,
               t_mono=1111, t_real=-2222, t_delivered=3333, t_sent=4444, body_header_size=56, record_size=52,
               targets_in_part=None):
    b = bytearray(body_header_size)
    put(b, 0, "H", body_header_size)
    put(b, 2, "H", camera)
    b[4] = part_index
    b[5] = part_count
    put(b, 6, "H", len(records) if targets_in_part is None else targets_in_part)
    put(b, 8, "H", record_size)
    put(b, 10, "H", len(records) if total is None else total)
    put(b, 12, "I", flags)
    put(b, 16, "Q", trigger_seq)
    put(b, 24, "q", t_mono)
    put(b, 32, "q", t_real)
    put(b, 40, "q", t_delivered)
    put(b, 48, "q", t_sent)
    return bytes(b) + b"".join(r.ljust(record_size, b"\xee") for r in records)


def camera_record(size=104, camera=5, state=2, rate=59.5, base=1000):
    r = bytearray(size)
    put(r, 0, "H", camera)
    r[2] = state
    put(r, 4, "f", rate)
    for i in range(8):  # frames .. points_truncated
        put(r, 8 + 8 * i, "Q", base + i)
    put(r, 72, "I", 9)  # active_tracks
    if size >= 104:
        put(r, 76, "I", 11)  # reopens
        put(r, 80, "I", 12)  # usb_resets
        put(r, 88, "Q", 13)  # frames_without_edge
        put(r, 96, "Q", 14)  # edges_without_frame
    return bytes(r)


def status_body(records, record_size=104, body_header_size=32, camera_count=None):
    b = bytearray(body_header_size)
    put(b, 0, "H", body_header_size)
    put(b, 2, "H", len(records) if camera_count is None else camera_count)
    put(b, 4, "H", record_size)
    put(b, 6, "H", 3)  # subscribers
    put(b, 8, "H", 8)  # max_subscribers
    put(b, 12, "I", 77)  # uptime_s
    put(b, 16, "Q", 5)  # malformed_datagrams
    if body_header_size >= 32:
        put(b, 24, "Q", 6)  # auth_rejects (1.2)
    return bytes(b) + b"".join(records)
