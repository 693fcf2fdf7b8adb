"""CTest PythonClient.ReplayEndsWithEndOfStream: the asyncio client on the real daemon
replaying a recording it made of its fake scene (two frames cut out: a gap), as fast as
possible. Every recorded frame arrives in order, the gap is flagged on the frame after it,
the end-of-stream message names the last frame and the count, and the daemon exits 0.

usage: replay_test.py UVDAR_RX"""

import asyncio
import os
import sys
import time

import uvdar

from daemon_runner import start_serving, temp_dir

DEADLINE_S = 30
RECORD_FRAMES = 80


def record(daemon_bin, work):
    rec = os.path.join(work, "recording")
    config = lambda port: ('[network]\nbind = "127.0.0.1"\nport = %d\n[[camera]]\nbackend = "fake"\nrecord = "%s"\n'
                           % (port, rec))
    daemon, _ = start_serving(daemon_bin, config, work)
    csv = os.path.join(rec, "frames.csv")
    deadline = time.monotonic() + DEADLINE_S
    try:
        while time.monotonic() < deadline:
            if os.path.exists(csv) and open(csv).read().count("\n") > RECORD_FRAMES + 1:
                break
            time.sleep(0.05)
        else:
            sys.exit("the daemon did not record %d frames within %d s:\n%s" % (RECORD_FRAMES, DEADLINE_S, daemon.log()))
    finally:
        daemon.stop()
    with open(csv) as f:
        lines = f.read().splitlines()
    header, rows = lines[0], lines[1:1 + RECORD_FRAMES]
    del rows[40:42]  # two frames lost: the replay must flag the gap
    with open(csv, "w") as f:
        f.write("\n".join([header] + rows) + "\n")
    return rec, [int(r.split(",")[0]) for r in rows]


async def replay(port):
    reports, end = [], None
    async with uvdar.aio.connect("127.0.0.1", port, lease_ms=5000) as client:
        while end is None:
            event = await client.poll(DEADLINE_S)
            if event is None:
                sys.exit("nothing from the replaying daemon for %d s (%d reports so far)" % (DEADLINE_S, len(reports)))
            if isinstance(event, uvdar.FrameReport):
                reports.append(event)
            elif isinstance(event, uvdar.EndOfStream):
                end = event
        return reports, end, client.stats


def main():
    daemon_bin = sys.argv[1]
    with temp_dir() as work:
        rec, seqs = record(daemon_bin, work)
        config = lambda port: ('[daemon]\nwait_for_subscriber = true\n[network]\nbind = "127.0.0.1"\nport = %d\n'
                               '[[camera]]\nbackend = "replay"\n[camera.replay]\npath = "%s"\nspeed = 0\n' % (port, rec))
        daemon, port = start_serving(daemon_bin, config, work)
        try:
            reports, end, stats = asyncio.run(replay(port))
            deadline = time.monotonic() + DEADLINE_S
            while daemon.process.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
            code = daemon.process.poll()
        finally:
            daemon.stop()
    got = [r.trigger_seq for r in reports]
    print("replayed %d frames (seq %d..%d), end of stream %r, %r" % (len(got), got[0], got[-1], end, stats))
    problems = []
    if got != seqs:
        problems.append("frames %r, recorded %r" % (got, seqs))
    expected_gaps = [b for a, b in zip(seqs, seqs[1:]) if b != a + 1]
    gaps = [r.trigger_seq for r in reports if r.gap_before]
    if gaps != expected_gaps:
        problems.append("gap flags on %r, expected on %r" % (gaps, expected_gaps))
    if (end.camera_id, end.last_seq, end.frames) != (0, seqs[-1], len(seqs)):
        problems.append("end of stream %r, expected camera 0, last_seq %d, %d frames" % (end, seqs[-1], len(seqs)))
    ids = {t.signal_id for r in reports for t in r.targets if t.signal_id >= 0}
    if ids != {0, 2, 4, 6}:
        problems.append("decoded ids %r, the fake scene blinks 0, 2, 4, 6" % sorted(ids))
    if (stats.lost_datagrams, stats.malformed, stats.incomplete_frames) != (0, 0, 0):
        problems.append("losses %r" % stats)
    if code != 0:
        problems.append("the daemon exited %r after the end of stream, not 0" % code)
    if problems:
        sys.exit("\n".join(problems))


if __name__ == "__main__":
    main()
