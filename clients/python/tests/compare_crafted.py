"""CTest PythonClient.MatchesUvdarListenOnCraftedReports: a fake daemon (tests/fake_daemon.py)
streams frame reports no camera would produce to uvdar-listen --json and to
`python3 -m uvdar listen --json` at once: floats from random bit patterns (NaN, infinities,
denormals, the largest floats, -0), unknown and negative IDs, the largest counters, negative
times, up to 70 targets split over 4 datagrams of at most 20 (protocol 1.2), drones (1.3)
and messages of both framings (1.4). Both must print
the same lines. Twice: unsealed, then sealed with a swarm key both clients are given
(--key-file), where both must also reject nothing.

usage: compare_crafted.py UVDAR_LISTEN"""

import math
import os
import random
import struct
import subprocess
import sys
import time

from uvdar import wire
from uvdar.wire import DroneRecord, EndOfStream, FrameReportHeader, MessageRecord, TargetRecord

from daemon_runner import die_with_parent, temp_dir
from fake_daemon import FakeDaemon

FRAMES = 300
DEADLINE_S = 60


def crafted_float(rng):
    special = [math.nan, math.inf, -math.inf, -0.0, 0.0, 3.4028234663852886e38, -3.4028234663852886e38,
               1.401298464324817e-45, 0.0005, 0.0625, 0.9995, 1.0, -1.0, 1e-7, 123456.789]
    if rng.random() < 0.3:
        return rng.choice(special)
    if rng.random() < 0.5:
        return struct.unpack("<f", struct.pack("<I", rng.getrandbits(32)))[0]
    return struct.unpack("<f", struct.pack("<f", rng.uniform(-1000, 1000)))[0]


def crafted_frame(rng, seq):
    # Around the part boundaries of 1.2 (20 targets a part, room for the auth trailer): a 1.2
    # receiver drops a part of more (uvdar-listen's decoder holds 20), which a 1.1-shaped part of
    # 21 targets was: uvdar-listen printed only the frames of 20 targets or fewer.
    n = rng.choice([0, 1, 4, 19, 20, 21, 40, 41, 70, rng.randrange(70)])
    header = FrameReportHeader(rng.choice([0, 1, 65535]), 0, 1, 0, 0, rng.choice([0, 1, 0xFFFFFFFF, 2]),
                               rng.choice([seq, seq + 2 ** 63, 2 ** 64 - FRAMES + seq]),
                               rng.choice([0, -1, 2 ** 63 - 1, -2 ** 63, rng.getrandbits(62)]),
                               rng.choice([0, -1, 2 ** 63 - 1, -2 ** 63, rng.getrandbits(62)]), 0, 0)
    targets = [TargetRecord(rng.choice([0, 2 ** 32 - 1, rng.getrandbits(32)]),
                            rng.choice([-1, -32768, 32767, 0, rng.randrange(-40, 40)]),
                            rng.choice([-1, -2, 32767, 0, rng.randrange(-40, 40)]),
                            crafted_float(rng), crafted_float(rng), crafted_float(rng),
                            tuple(crafted_float(rng) for _ in range(3)), tuple(crafted_float(rng) for _ in range(3)),
                            rng.getrandbits(16), rng.getrandbits(16), rng.getrandbits(32)) for _ in range(n)]
    # 1.3's drones block: in the room the records leave, and in parts of drones alone.
    m = rng.choice([0, 0, 1, 3, 12, 13, 30])
    drones = [DroneRecord(rng.choice([-1, 0, 32767, rng.randrange(40)]), rng.getrandbits(16), rng.getrandbits(16),
                          rng.getrandbits(8), tuple(crafted_float(rng) for _ in range(3)),
                          tuple(crafted_float(rng) for _ in range(3)), tuple(crafted_float(rng) for _ in range(9)),
                          tuple(crafted_float(rng) for _ in range(9)), crafted_float(rng), crafted_float(rng))
              for _ in range(m)]
    # 1.4's messages block: both framings, a framing and a UVDAR kind no sender defines yet,
    # every byte value; after the drones, and in a part of their own.
    k = rng.choice([0, 0, 1, 2, 5, 16])
    messages = [MessageRecord(rng.choice([0, 1, 1, 7]), rng.getrandbits(8), rng.choice([-1, 0, 32767, -32768]),
                              rng.getrandbits(16), rng.getrandbits(8), rng.choice([0, 1, 2, 9]), rng.getrandbits(32),
                              crafted_float(rng), crafted_float(rng), rng.getrandbits(8),
                              bytes(rng.getrandbits(8) for _ in range(rng.randrange(9))),
                              *(rng.getrandbits(8) for _ in range(5)))
                for _ in range(k)]
    return wire.encode_frame_report(0, header, targets, drones, messages, rng.getrandbits(16))


def count_lines(f):
    with open(f.name) as again:
        return again.read().count("\n")  # whole lines only


def wait_for_lines(outs, n):
    """Paces the sender by the slower client (a socket buffer overflowing on a loaded
    machine would be the test's fault, not the clients')."""
    deadline = time.monotonic() + DEADLINE_S
    while time.monotonic() < deadline:
        if all(count_lines(f) >= n for f in outs.values()):
            return True
        time.sleep(0.005)
    return False


def run(listen_bin, key_hex):
    """One pass: every frame to both clients; returns their lines."""
    here = os.path.dirname(os.path.abspath(__file__))
    env = dict(os.environ, PYTHONPATH=os.path.dirname(here))
    rng = random.Random(2026)
    daemon = FakeDaemon(lease_ms=30000, key=bytes.fromhex(key_hex) if key_hex else None)
    with temp_dir() as work:
        outs = {n: open(os.path.join(work, n), "w+") for n in ("cpp", "py")}
        errs = {n: open(os.path.join(work, n + ".err"), "w+") for n in ("cpp", "py")}
        args = ["--port", str(daemon.port), "--json", "--duration", str(DEADLINE_S)]
        if key_hex:
            key_file = os.path.join(work, "swarm.key")
            with os.fdopen(os.open(key_file, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600), "w") as f:
                f.write(key_hex + "\n")
            args += ["--key-file", key_file]
        clients = [subprocess.Popen([listen_bin] + args, stdout=outs["cpp"], stderr=errs["cpp"],
                                    preexec_fn=die_with_parent),
                   subprocess.Popen([sys.executable, "-m", "uvdar", "listen"] + args, stdout=outs["py"],
                                    stderr=errs["py"], env=env, preexec_fn=die_with_parent)]
        try:
            if not daemon.wait(lambda d: len(d.subscribers) == 2, DEADLINE_S):
                sys.exit("both clients did not subscribe within %d s" % DEADLINE_S)
            for seq in range(FRAMES):
                daemon.send(crafted_frame(rng, seq))
                if seq % 20 == 19 and not wait_for_lines(outs, seq + 1):
                    sys.exit("the clients printed %r lines of %d frames sent within %d s" % (
                        [count_lines(f) for f in outs.values()], seq + 1, DEADLINE_S))
            daemon.send([wire.encode(0, EndOfStream(0, FRAMES - 1, FRAMES))])
            codes = [c.wait(DEADLINE_S) for c in clients]
        finally:
            for c in clients:
                if c.poll() is None:
                    c.kill()
            daemon.close()
        cpp, py = [(outs[n].seek(0), outs[n].read().splitlines())[1] for n in ("cpp", "py")]
        cpp_err, py_err = [(errs[n].seek(0), errs[n].read())[1] for n in ("cpp", "py")]
        for f in list(outs.values()) + list(errs.values()):
            f.close()
    what = "sealed" if key_hex else "unsealed"
    if codes != [0, 0]:
        sys.exit("%s: exit codes uvdar-listen %d, python %d (0: end of stream)" % ((what,) + tuple(codes)))
    if key_hex:
        for name, err in (("uvdar-listen", cpp_err), ("python", py_err)):
            if "rejected: unauthenticated 0  wrong key 0  bad tag 0  replayed 0  (daemon refusals: authentication 0)" \
                    not in err:
                sys.exit("%s: %s rejected something:\n%s" % (what, name, err))
    if len(cpp) != FRAMES or len(py) != FRAMES:
        sys.exit("%s: uvdar-listen printed %d lines, python %d, of %d frames sent" % (what, len(cpp), len(py), FRAMES))
    differing = [i for i in range(FRAMES) if cpp[i] != py[i]]
    for i in differing[:3]:
        print("frame %d differs:\n  uvdar-listen: %s\n  python:       %s" % (i, cpp[i], py[i]))
    if differing:
        sys.exit("%s: %d of %d lines differ" % (what, len(differing), FRAMES))
    nulls = sum(line.count("null") for line in cpp)
    print("%s: %d crafted frames, identical lines (%d nulls among them)" % (what, FRAMES, nulls))
    return cpp


def main():
    listen_bin = sys.argv[1]
    plain = run(listen_bin, "")
    sealed = run(listen_bin, os.urandom(32).hex())
    if sealed != plain:
        sys.exit("the same frames printed differently sealed and unsealed")


if __name__ == "__main__":
    main()
