"""CTest PythonClient.MatchesUvdarListenLineByLine: the real daemon on its fake camera (25
drones in view: over 20 tracks, so every frame report is split into parts), uvdar-listen
--json and `python3 -m uvdar listen --json` subscribed to it at the same time. For every
frame both received, the two lines must be identical, character for character. Then the
library decodes one of the daemon's status reports, which must show this run's camera.

usage: compare_with_listen.py UVDAR_RX UVDAR_LISTEN"""

import json
import os
import subprocess
import sys
import time

import uvdar

from daemon_runner import die_with_parent, start_serving, temp_dir

FRAMES = 240  # each client's --count; the two start a few frames apart
MIN_COMMON = 150
CLIENT_TIMEOUT_S = 90


def config_for(port):
    lines = ["[network]", 'bind = "127.0.0.1"', "port = %d" % port, "status_interval_ms = 200",
             "[[camera]]", 'backend = "fake"', "[camera.fake]"]
    k = 0
    for i in range(5):
        for j in range(5):  # a 5 x 5 grid of drones, turned 45 deg so that two LEDs of each show
            lines += ["[[camera.fake.transmitter]]", "distance_m = %.1f" % (7.0 + 0.3 * ((i + j) % 3)),
                      "lateral_m = %.1f" % (-3.2 + 1.6 * i), "height_m = %.1f" % (-1.6 + 0.8 * j),
                      "heading_deg = 45.0", "signals = [%s]" % ", ".join(str((4 * k + m) % 28) for m in range(4))]
            k += 1
    return "\n".join(lines) + "\n"


def wait_for_text(path, text, process):
    deadline = time.monotonic() + CLIENT_TIMEOUT_S
    while time.monotonic() < deadline and process.poll() is None:
        with open(path) as f:
            if text in f.read():
                return True
        time.sleep(0.02)
    return False


def first_status(port):
    """The first status report the daemon sends a library client (every 200 ms here)."""
    with uvdar.Client("127.0.0.1", port, lease_ms=5000) as client:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            event = client.poll(0.5)
            if isinstance(event, uvdar.StatusReport):
                return event
    sys.exit("no status report within 30 s")


def check_status(status):
    """The daemon's own status datagram, decoded: what this run must show."""
    print("status:", status)
    c = status.cameras[0] if status.cameras else None
    problems = [what for what, ok in [
        ("one camera", status.header.camera_count == 1 and len(status.cameras) == 1),
        ("max_subscribers 8 (the default)", status.header.max_subscribers == 8),
        ("a subscriber: this client", status.header.subscribers >= 1),
        ("camera 0 streaming", c is not None and c.camera_id == 0 and c.state == uvdar.CameraState.STREAMING),
        # The measured rate of delivered frames: about the 60 Hz trigger, less on a loaded
        # machine where frames are dropped (seen at 15 Hz beside the bench), and briefly more
        # when frames held up by a stall arrive in a burst.
        ("a frame rate within (0, 120] Hz", c is not None and 0 < c.frame_rate_hz <= 120),
        ("frames and triggers counted", c is not None and 0 < c.frames <= c.triggers),
        ("over 20 tracks", c is not None and c.active_tracks > 20),
        ("no reopen, no USB reset, no unpaired frame or edge",
         c is not None and (c.reopens, c.usb_resets, c.frames_without_edge, c.edges_without_frame) == (0, 0, 0, 0)),
    ] if not ok]
    if problems:
        sys.exit("the status report does not show: " + "; ".join(problems))


def by_seq(text, who):
    lines = {}
    for line in text.splitlines():
        j = json.loads(line)  # both must print JSON
        key = (j["camera"], j["seq"])
        if key in lines:
            sys.exit("%s printed frame %r twice" % (who, key))
        lines[key] = line
    return lines


def main():
    daemon_bin, listen_bin = sys.argv[1:3]
    here = os.path.dirname(os.path.abspath(__file__))
    env = dict(os.environ, PYTHONPATH=os.path.dirname(here))
    with temp_dir() as work:
        daemon, port = start_serving(daemon_bin, config_for, work)
        try:
            args = ["--port", str(port), "--json", "--count", str(FRAMES), "--duration", "60"]
            # Files, not pipes: a client blocked on a full pipe would lose datagrams meanwhile.
            outputs = {name: (open(os.path.join(work, name + ".out"), "w+"), open(os.path.join(work, name + ".err"), "w+"))
                       for name in ("cpp", "py")}
            # Python first, uvdar-listen once it is subscribed: Python starts slower (a loaded
            # machine can take seconds to import), and the two should overlap on most frames.
            py = subprocess.Popen([sys.executable, "-m", "uvdar", "listen"] + args, stdout=outputs["py"][0],
                                  stderr=outputs["py"][1], env=env, preexec_fn=die_with_parent)
            if not wait_for_text(outputs["py"][1].name, "subscribed", py):
                sys.exit("python3 -m uvdar listen did not subscribe within %d s" % CLIENT_TIMEOUT_S)
            cpp = subprocess.Popen([listen_bin] + args, stdout=outputs["cpp"][0], stderr=outputs["cpp"][1],
                                   preexec_fn=die_with_parent)
            cpp.wait(CLIENT_TIMEOUT_S)
            py.wait(CLIENT_TIMEOUT_S)
            (cpp_out, cpp_err), (py_out, py_err) = [[f.seek(0) or f.read() for f in outputs[n]] for n in ("cpp", "py")]
            for files in outputs.values():
                for f in files:
                    f.close()
            status = first_status(port)
        finally:
            daemon.stop()
        if cpp.returncode != 0 or py.returncode != 0:
            sys.exit("uvdar-listen exited %d (%s), python3 -m uvdar exited %d (%s)\ndaemon log:\n%s" % (
                cpp.returncode, cpp_err.strip(), py.returncode, py_err.strip(), daemon.log()))
    check_status(status)
    cpp_lines, py_lines = by_seq(cpp_out, "uvdar-listen"), by_seq(py_out, "python3 -m uvdar")
    common = sorted(set(cpp_lines) & set(py_lines))
    print("uvdar-listen: %d frames %r..%r; python: %d frames %r..%r; common: %d" % (
        len(cpp_lines), min(cpp_lines), max(cpp_lines), len(py_lines), min(py_lines), max(py_lines), len(common)))
    if len(common) < MIN_COMMON:
        sys.exit("only %d frames in common (need %d): the two clients did not see one stream" % (len(common),
                                                                                                 MIN_COMMON))
    differing = [key for key in common if cpp_lines[key] != py_lines[key]]
    for key in differing[:3]:
        print("frame %r differs:\n  uvdar-listen: %s\n  python:       %s" % (key, cpp_lines[key], py_lines[key]))
    if differing:
        sys.exit("%d of %d common frames differ" % (len(differing), len(common)))
    # What was compared must be worth comparing: split reports, decoded IDs, bearings.
    split = sum(1 for key in common if len(json.loads(cpp_lines[key])["targets"]) > 20)
    decoded = sum(1 for key in common if any(t["id"] is not None for t in json.loads(cpp_lines[key])["targets"]))
    print("identical: %d frames, %d of them split over several datagrams, %d with decoded IDs" % (
        len(common), split, decoded))
    if split < MIN_COMMON // 2 or decoded < MIN_COMMON // 2:
        sys.exit("too few split reports (%d) or decoded frames (%d) to say much" % (split, decoded))


if __name__ == "__main__":
    main()
