"""`python3 -m uvdar listen`: the Python twin of uvdar-listen (same options, same --json lines)."""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import time
from typing import Dict, List, Optional

from .auth import KeyFileError, load_key_file
from .client import Client
from .json_lines import frame_report_json
from .session import ClientStats
from .wire import DEFAULT_PORT, CameraState, EndOfStream, FrameReport, Refused, RefuseReason, StatusReport, Subscribed

PROG = "uvdar listen"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python3 -m uvdar", description="Clients of a uvdar-rx daemon (protocol v1).")
    sub = p.add_subparsers(dest="command", required=True)
    listen = sub.add_parser(
        "listen", help="subscribe and print the decoded LED IDs and bearings (like uvdar-listen)",
        description="Subscribes to a uvdar-rx daemon (protocol v1) and prints the decoded LED IDs and bearings. "
                    "Exit status: 0 on end of stream, count or duration reached; 1 if nothing was received.")
    listen.add_argument("--host", default="127.0.0.1", help="daemon address (default 127.0.0.1)")
    listen.add_argument("--port", type=int, default=DEFAULT_PORT, help="daemon port (default %d)" % DEFAULT_PORT)
    listen.add_argument("--json", action="store_true",
                        help="one JSON object per frame report on stdout, the same lines as uvdar-listen --json")
    listen.add_argument("--count", type=int, default=-1, help="exit after N frame reports")
    listen.add_argument("--duration", type=float, default=-1, help="exit after S seconds")
    listen.add_argument("--listen-only", action="store_true",
                        help="do not subscribe; receive a static destination on --listen-port")
    listen.add_argument("--listen-port", type=int, default=0, help="local UDP port (default: any)")
    listen.add_argument("--multicast", default="", metavar="GROUP",
                        help="join an IPv4 multicast group (with --listen-only)")
    listen.add_argument("--key-file", metavar="PATH",
                        help="the swarm key (the daemon's [auth] key_file): seal requests, accept only datagrams "
                             "sealed with it; rejects are counted (shown in the table, and on stderr at exit)")
    return p


def _state_name(state) -> str:
    return state.name.lower() if isinstance(state, CameraState) else "unknown"


def _rejects(st: ClientStats) -> str:
    return ("rejected: unauthenticated %d  wrong key %d  bad tag %d  replayed %d  (daemon refusals: authentication %d)\n"
            % (st.rejected_unauthenticated, st.rejected_wrong_key, st.rejected_bad_tag, st.rejected_replayed,
               st.auth_refusals))


def _refusal(reason) -> str:
    if reason == RefuseReason.FULL:
        return "daemon has no free subscriber slot"
    if reason == RefuseReason.AUTH_REQUIRED:
        return "the daemon requires authentication: run with --key-file"
    return "bad cookie"


def _print_table(latest: Dict[int, FrameReport], status: Optional[StatusReport], st: ClientStats) -> None:
    out: List[str] = ["\x1b[H\x1b[2J", "uvdar listen   datagrams %d  lost %d  malformed %d\n" % (
        st.datagrams, st.lost_datagrams, st.malformed), _rejects(st)]
    if status is not None:
        for c in status.cameras:
            out.append("camera %d: %s  %.1f fps  frames %d  drops %d/%d/%d  bad %d  missed triggers %d  reopens %d  "
                       "unpaired frames/edges %d/%d\n" % (
                           c.camera_id, _state_name(c.state), c.frame_rate_hz, c.frames, c.drops_capture,
                           c.drops_detect, c.drops_report, c.bad_frames, c.missed_triggers, c.reopens,
                           c.frames_without_edge, c.edges_without_frame))
    for cam in sorted(latest):
        r = latest[cam]
        out.append("\ncamera %d  seq %d  %d targets\n" % (cam, r.trigger_seq, len(r.targets)))
        out.append("  track   id  drone   conf        x        y   azimuth  elevation  peak   age\n")
        for t in r.targets:
            # Azimuth/elevation in the body frame (x forward, y left, z up): what an operator reads.
            az = math.degrees(math.atan2(t.bearing_body[1], t.bearing_body[0]))
            el = math.degrees(math.asin(min(1.0, max(-1.0, t.bearing_body[2])))) if math.isfinite(
                t.bearing_body[2]) else math.nan
            ident = "%3d" % t.signal_id if t.signal_id >= 0 else "  ?"
            drone = "%5d" % t.target_id if t.target_id >= 0 else "    ?"
            out.append("  %5d  %s  %s  %5.2f  %7.2f  %7.2f  %8.2f  %9.2f  %4d  %4d%s\n" % (
                t.track_id, ident, drone, t.confidence, t.x, t.y, az, el, t.peak, t.age_frames,
                "  (off)" if t.predicted else ""))
    sys.stdout.write("".join(out))
    sys.stdout.flush()


def listen(args: argparse.Namespace) -> int:
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    key = None
    if args.key_file is not None:
        try:
            key = load_key_file(args.key_file)
        except KeyFileError as e:
            print("%s: --key-file %s" % (PROG, e), file=sys.stderr)
            return 2
    try:
        client = Client(args.host, args.port, subscribe=not args.listen_only, listen_port=args.listen_port,
                        multicast_group=args.multicast, key=key)
    except OSError as e:
        print("%s: %s" % (PROG, e), file=sys.stderr)
        return 1
    if not args.listen_only:
        print("%s: subscribing to %s:%d ..." % (PROG, args.host, args.port), file=sys.stderr)
    tty = not args.json and os.isatty(1)
    start = last_draw = time.monotonic()
    latest: Dict[int, FrameReport] = {}
    status: Optional[StatusReport] = None
    reports = 0
    rc = 1
    try:
        while not stop:
            if args.duration >= 0 and time.monotonic() - start >= args.duration:
                rc = 0 if reports > 0 else 1
                break
            event = client.poll(0.1)
            if isinstance(event, FrameReport):
                reports += 1
                if args.json:
                    sys.stdout.write(frame_report_json(event) + "\n")
                    sys.stdout.flush()
                else:
                    latest[event.camera_id] = event
                if 0 <= args.count <= reports:
                    rc = 0
                    break
            elif isinstance(event, StatusReport):
                status = event
            elif isinstance(event, EndOfStream):
                print("%s: end of stream (camera %d, %d frames)" % (PROG, event.camera_id, event.frames),
                      file=sys.stderr)
                rc = 0
                break
            elif isinstance(event, Subscribed):
                print("%s: subscribed" % PROG, file=sys.stderr)
            elif isinstance(event, Refused):
                print("%s: refused (%s); retrying" % (PROG, _refusal(event.reason)), file=sys.stderr)
            now = time.monotonic()
            if not args.json and now - last_draw > (0.1 if tty else 1.0):
                last_draw = now
                _print_table(latest, status, client.stats)
    except BrokenPipeError:  # the reader went away (| head): nothing left to do
        sys.stderr.close()
    if stop:
        rc = 0 if reports > 0 else 1
    st = client.stats
    if key is not None or st.auth_refusals:
        try:
            sys.stderr.write("%s: %s" % (PROG, _rejects(st)))
            if key is not None and st.auth_refusals:
                sys.stderr.write("%s: the daemon refused our requests' tag: is --key-file the daemon's key?\n" % PROG)
            sys.stderr.flush()
        except (ValueError, OSError):
            pass  # stderr closed after a broken pipe
    client.unsubscribe()
    client.close()
    return rc


def main(argv: Optional[List[str]] = None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "listen":
        return listen(args)
    return 2


__all__ = ["main"]
