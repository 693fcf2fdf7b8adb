"""CTest PythonClient.AuthenticatesWithTheRealDaemon: the real uvdar-rx with [auth] key_file
(a key file of mode 0600, as tests/daemon_auth_test.cpp writes it), its fake camera seeing
25 drones (split reports). At the same time:
- `python3 -m uvdar listen --json --key-file K` and `uvdar-listen --json --key-file K` must
  get reports and print the same line for every frame both received, with nothing rejected;
- `python3 -m uvdar listen --json` without a key must be refused with reason 4 (uvdar-listen's
  message) and print no report;
- with another key it must print no report and say that the daemon refused its tag;
- a key file readable by others is refused with the same error text as uvdar-listen's.

usage: compare_auth.py UVDAR_RX UVDAR_LISTEN"""

import os
import re
import signal
import subprocess
import sys
import time

from compare_with_listen import by_seq, config_for as grid_config
from daemon_runner import die_with_parent, start_serving, temp_dir

FRAMES = 200  # each keyed client's --count
MIN_COMMON = 100
TIMEOUT_S = 90
REFUSED_AUTH = "refused (the daemon requires authentication: run with --key-file); retrying"


def write_key_file(path, key_hex, mode=0o600):
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode)
    with os.fdopen(fd, "w") as f:
        f.write(key_hex + "\n")
    os.chmod(path, mode)  # whatever the umask


def read(path):
    with open(path) as f:
        return f.read()


def wait_for_text(path, text, process, timeout=TIMEOUT_S):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and process.poll() is None:
        if text in read(path):
            return True
        time.sleep(0.02)
    return text in read(path)


def main():
    daemon_bin, listen_bin = sys.argv[1:3]
    here = os.path.dirname(os.path.abspath(__file__))
    env = dict(os.environ, PYTHONPATH=os.path.dirname(here))
    py_listen = [sys.executable, "-m", "uvdar", "listen"]
    with temp_dir() as work:
        key = os.path.join(work, "swarm.key")
        other = os.path.join(work, "other.key")
        loose = os.path.join(work, "loose.key")
        write_key_file(key, os.urandom(32).hex())
        write_key_file(other, os.urandom(32).hex())
        write_key_file(loose, os.urandom(32).hex(), 0o644)

        # The same checks, the same words, before any daemon is involved.
        errs = []
        for cmd in ([listen_bin], py_listen):
            r = subprocess.run(cmd + ["--key-file", loose], env=env, capture_output=True, text=True, timeout=60)
            errs.append((r.returncode, r.stderr.split(": ", 1)[-1]))
        if errs[0] != errs[1] or errs[0][0] != 2 or "chmod 600" not in errs[0][1]:
            sys.exit("a key file of mode 0644: uvdar-listen %r, python %r" % tuple(errs))

        def config(port):
            return grid_config(port) + '[auth]\nkey_file = "%s"\n' % key

        daemon, port = start_serving(daemon_bin, config, work)
        procs = {}
        try:
            def start(name, cmd, extra):
                out, err = (open(os.path.join(work, "%s.%s" % (name, x)), "w+") for x in ("out", "err"))
                procs[name] = (subprocess.Popen(cmd + ["--port", str(port), "--json"] + extra, stdout=out, stderr=err,
                                                env=env, preexec_fn=die_with_parent), out.name, err.name)

            # The refused ones first: they run until the keyed ones are done (a long --duration
            # is only a bound), so they look for reports for as long as reports are sent.
            start("keyless", py_listen, ["--duration", str(3 * TIMEOUT_S)])
            start("wrongkey", py_listen, ["--key-file", other, "--duration", str(3 * TIMEOUT_S)])
            start("py", py_listen, ["--key-file", key, "--count", str(FRAMES), "--duration", str(TIMEOUT_S)])
            if not wait_for_text(procs["py"][2], "subscribed", procs["py"][0]):
                sys.exit("python3 -m uvdar listen --key-file did not subscribe within %d s:\n%s\ndaemon log:\n%s" % (
                    TIMEOUT_S, read(procs["py"][2]), daemon.log()))
            start("cpp", [listen_bin], ["--key-file", key, "--count", str(FRAMES), "--duration", str(TIMEOUT_S)])
            for name in ("py", "cpp"):
                procs[name][0].wait(TIMEOUT_S)
            if not wait_for_text(procs["keyless"][2], REFUSED_AUTH, procs["keyless"][0]):
                sys.exit("the keyless client was not refused with reason 4:\n" + read(procs["keyless"][2]))
            for name in ("keyless", "wrongkey"):
                procs[name][0].send_signal(signal.SIGTERM)
                procs[name][0].wait(TIMEOUT_S)
        finally:
            for p, _, _ in procs.values():
                if p.poll() is None:
                    p.kill()
                    p.wait()
            daemon.stop()
        out = {name: (p.returncode, read(o), read(e)) for name, (p, o, e) in procs.items()}

    for name in ("py", "cpp"):
        rc, text, err = out[name]
        if rc != 0:
            sys.exit("%s with the key exited %d:\n%s" % (name, rc, err))
        m = re.search(r"rejected: unauthenticated (\d+)  wrong key (\d+)  bad tag (\d+)  replayed (\d+)  "
                      r"\(daemon refusals: authentication (\d+)\)", err)
        if not m or any(int(x) for x in m.groups()):
            sys.exit("%s with the key should reject nothing and be refused never, its stderr:\n%s" % (name, err))
    if out["py"][2].count("rejected:") != 1 or out["cpp"][2].count("rejected:") != 1:
        sys.exit("both print their reject counts once at exit")
    cpp_lines, py_lines = by_seq(out["cpp"][1], "uvdar-listen"), by_seq(out["py"][1], "python3 -m uvdar")
    common = sorted(set(cpp_lines) & set(py_lines))
    print("keyed: uvdar-listen %d frames, python %d, common %d" % (len(cpp_lines), len(py_lines), len(common)))
    if len(common) < MIN_COMMON:
        sys.exit("only %d frames in common (need %d)" % (len(common), MIN_COMMON))
    differing = [k for k in common if cpp_lines[k] != py_lines[k]]
    for k in differing[:3]:
        print("frame %r differs:\n  uvdar-listen: %s\n  python:       %s" % (k, cpp_lines[k], py_lines[k]))
    if differing:
        sys.exit("%d of %d common frames differ" % (len(differing), len(common)))
    split = sum(1 for k in common if cpp_lines[k].count('"track"') > 20)
    if split < MIN_COMMON // 2:
        sys.exit("too few split reports (%d) to say much" % split)

    rc, text, err = out["keyless"]
    print("keyless: exit %d, %d report lines, stderr:\n%s" % (rc, len(text.splitlines()), err.strip()))
    if text or rc != 1 or REFUSED_AUTH not in err or "subscribed\n" in err:
        sys.exit("the keyless client must be refused (reason 4) and get no report")
    if not re.search(r"daemon refusals: authentication [1-9]", err):
        sys.exit("the keyless client must count the refusals at exit")
    rc, text, err = out["wrongkey"]
    print("wrong key: exit %d, %d report lines, stderr:\n%s" % (rc, len(text.splitlines()), err.strip()))
    if text or rc != 1 or "is --key-file the daemon's key?" not in err or "subscribed\n" in err:
        sys.exit("the client with another key must get no report and say the daemon refused its tag")
    print("identical: %d frames (%d split); keyless and wrong-key clients got nothing" % (len(common), split))


if __name__ == "__main__":
    main()
