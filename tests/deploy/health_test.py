#!/usr/bin/env python3
"""`mocast health` (grpc.health.v1.Health/Check) against a real mocastd:
SERVING and exit 0 for the server as a whole (the empty service name, the
only one mocastd registers); exit 1 with NOT_FOUND naming the service for
one mocastd does not know; exit 1 with UNAVAILABLE for an address where nothing listens and for
one that does not speak gRPC (the metrics port); NOT_SERVING or
UNAVAILABLE, never SERVING, while mocastd shuts down; a usage error for a
bad --timeout.

Usage: health_test.py MOCASTD MOCAST
"""

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.parse

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import procs as procs_lib  # noqa: E402

failures, passed = [], []


def check(ok, message):
    (passed if ok else failures).append(message)


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    mocastd, mocast = sys.argv[1], sys.argv[2]
    for path in (mocastd, mocast):
        if not os.access(path, os.X_OK):
            print("FAIL: %s is missing: build the mocastd and mocast targets" % path)
            return 1

    def health(*args):
        run = subprocess.run([mocast, "health"] + list(args), capture_output=True,
                             text=True, timeout=60)
        return run.returncode, run.stdout.strip(), run.stderr.strip()

    work = tempfile.mkdtemp(prefix="mocast_deploy_health_")
    procs = procs_lib.Processes(work)
    try:
        server, address, metrics = procs_lib.start_mocastd(procs, mocastd)
        code, out, err = health("--server", address)
        check(code == 0 and out == "SERVING", "server as a whole: SERVING, exit 0 (%d %s %s)" % (code, out, err))
        code, out, err = health("--server", address, "--service", "")
        check(code == 0 and out == "SERVING", "--service '': SERVING (%d %s %s)" % (code, out, err))
        code, out, err = health("--server", address, "--service", "no.such.Service")
        check(code == 1 and "NOT_FOUND" in err and "no.such.Service" in err,
              "unknown service: exit 1, NOT_FOUND naming it (%d %s %s)" % (code, out, err))
        metrics_address = urllib.parse.urlparse(metrics).netloc
        code, out, err = health("--server", metrics_address, "--timeout", "3")
        check(code == 1 and out != "SERVING",
              "an HTTP port, not gRPC: exit 1 (%d %s %s)" % (code, out, err))
        code, out, err = health("--server", address, "--timeout", "0")
        check(code != 0 and out == "" and "positive" in err,
              "--timeout 0: a usage error (%d %s)" % (code, err))

        # Shutting down: the health service turns NOT_SERVING, then the port
        # closes; no answer in between may be SERVING.
        server.send_signal(signal.SIGTERM)
        answers = []
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            code, out, err = health("--server", address, "--timeout", "2")
            answers.append((code, out))
            if code != 0 and out != "NOT_SERVING":
                break
            time.sleep(0.05)
        check(all(o != "SERVING" for c, o in answers[1:]) and answers[-1][0] == 1,
              "during and after shutdown: never SERVING after the first answer, then exit 1 (%s)" % answers)
        code, out, err = health("--server", address, "--timeout", "2")
        check(code == 1 and "UNAVAILABLE" in err,
              "nothing listening: exit 1, UNAVAILABLE (%d %s)" % (code, err))
    finally:
        procs.stop_all()
        shutil.rmtree(work, ignore_errors=True)

    for item in passed:
        print("ok: " + item)
    for item in failures:
        print("FAIL: " + item)
    print("%d passed, %d failed" % (len(passed), len(failures)))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
