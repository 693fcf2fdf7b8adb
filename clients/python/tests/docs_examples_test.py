"""CTest PythonClient.DocsExamplesRun: every ```python block of docs/clients.md, run as it is
written (only the daemon's port 24900 replaced by the test daemon's) against the real daemon
on its built-in fake scene (drones 0 and 1 blinking signals 0, 2 and 4, 6). Each example must
print lines naming those signals; the test stops it once it has seen all four.

usage: docs_examples_test.py UVDAR_RX docs/clients.md"""

import os
import re
import subprocess
import sys
import time

from daemon_runner import die_with_parent, start_serving, temp_dir

DEADLINE_S = 60
EXPECTED_IDS = {0, 2, 4, 6}


def python_blocks(markdown):
    return re.findall(r"```python\n(.*?)```", markdown, re.S)


def run_example(code, port, work, env, index):
    if "24900" not in code:
        sys.exit("example %d does not name the daemon's port 24900: cannot point it at the test daemon" % index)
    path = os.path.join(work, "example%d.py" % index)
    with open(path, "w") as f:
        f.write(code.replace("24900", str(port)))
    out_path = path + ".out"
    with open(out_path, "w") as out:
        p = subprocess.Popen([sys.executable, path], stdout=out, stderr=subprocess.STDOUT, env=env,
                             preexec_fn=die_with_parent)
        deadline = time.monotonic() + DEADLINE_S
        seen = set()
        while time.monotonic() < deadline and p.poll() is None and seen != EXPECTED_IDS:
            with open(out_path) as again:
                text = again.read()
            seen = {int(m) for m in re.findall(r"\bid (\d+)\b", text)} & EXPECTED_IDS
            time.sleep(0.05)
        still_running = p.poll() is None
        p.kill()
        p.wait()
    with open(out_path) as again:
        text = again.read()
    lines = text.splitlines()
    print("example %d printed %d lines, e.g. %r" % (index, len(lines), lines[-1] if lines else ""))
    if not still_running:
        sys.exit("example %d exited (status %s) before printing ids %r:\n%s" % (index, p.returncode,
                                                                                 sorted(EXPECTED_IDS - seen), text))
    if seen != EXPECTED_IDS:
        sys.exit("example %d printed ids %r within %d s, expected %r:\n%s" % (index, sorted(seen), DEADLINE_S,
                                                                             sorted(EXPECTED_IDS), text[-2000:]))
    return lines


def main():
    daemon_bin, doc = sys.argv[1:3]
    with open(doc) as f:
        blocks = python_blocks(f.read())
    if not blocks:
        sys.exit("no ```python block in " + doc)
    here = os.path.dirname(os.path.abspath(__file__))
    env = dict(os.environ, PYTHONPATH=os.path.dirname(here))
    config = lambda port: '[network]\nbind = "127.0.0.1"\nport = %d\n[[camera]]\nbackend = "fake"\n' % port
    with temp_dir() as work:
        daemon, port = start_serving(daemon_bin, config, work)
        try:
            for i, code in enumerate(blocks):
                run_example(code, port, work, env, i)
        finally:
            daemon.stop()
    print("%d examples of %s ran and printed ids %r" % (len(blocks), doc, sorted(EXPECTED_IDS)))


if __name__ == "__main__":
    main()
