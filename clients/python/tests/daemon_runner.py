"""Runs the real uvdar-rx binary for the Python client's integration tests (the Python twin
of tests/daemon_process.hpp): a config written to a temporary file, the log captured, the
daemon killed with the test (PR_SET_PDEATHSIG) and stopped at the end."""

import ctypes
import os
import signal
import socket
import subprocess
import tempfile
import time

_PR_SET_PDEATHSIG = 1
_LIBC = ctypes.CDLL(None, use_errno=True)


def die_with_parent():
    _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


def free_udp_port():
    """A UDP port free a moment ago (another process may take it: start() retries)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Daemon:
    def __init__(self, binary, config_text, workdir):
        self.config = os.path.join(workdir, "daemon-%d.toml" % id(self))
        self.log_path = os.path.join(workdir, "daemon-%d.log" % id(self))
        with open(self.config, "w") as f:
            f.write(config_text)
        self._log = open(self.log_path, "wb")
        self.process = subprocess.Popen([binary, "--config", self.config], stdout=self._log, stderr=subprocess.STDOUT,
                                        preexec_fn=die_with_parent)

    def log(self):
        with open(self.log_path, errors="replace") as f:
            return f.read()

    def wait_for_log(self, text, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.log():
                return True
            if self.process.poll() is not None:
                return text in self.log()
            time.sleep(0.01)
        return False

    def stop(self):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self._log.close()
        return self.process.returncode


def start_serving(binary, config_for, workdir, timeout=30.0):
    """A daemon serving on a free port, as (daemon, port); raises with the log if it does not
    start. A port taken between free_udp_port() and the daemon's bind is retried."""
    for _ in range(5):
        port = free_udp_port()
        daemon = Daemon(binary, config_for(port), workdir)
        if daemon.wait_for_log("serving protocol v", timeout):
            return daemon, port
        log = daemon.log()
        daemon.stop()
        if "cannot bind UDP" not in log:
            raise RuntimeError("the daemon did not start serving within %.0f s:\n%s" % (timeout, log))
    raise RuntimeError("no free UDP port for the daemon after 5 tries")


def temp_dir():
    return tempfile.TemporaryDirectory(prefix="uvdar-py-")
