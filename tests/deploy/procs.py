"""Processes and ports for the deployment tests: background processes with
their output in files, stopped at exit; bounded waits; free loopback ports."""

import os
import re
import signal
import socket
import subprocess
import time
import urllib.error
import urllib.request


class Processes:
    """Background processes, each under a time limit, all stopped by
    stop_all() (SIGTERM, then SIGKILL after 10 s)."""

    def __init__(self, log_dir):
        self.log_dir = log_dir
        self.started = []

    def start(self, name, argv, limit_s=300):
        log = os.path.join(self.log_dir, name + ".log")
        out = open(log, "w")
        proc = subprocess.Popen(["timeout", "-k", "5", str(limit_s)] + argv,
                                stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL)
        proc.log = log
        proc.name = name
        self.started.append(proc)
        return proc

    def stop(self, proc, timeout_s=10):
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        return proc.returncode

    def stop_all(self):
        for proc in reversed(self.started):
            self.stop(proc)


def read(path):
    try:
        with open(path) as f:
            return f.read()
    except OSError:
        return ""


def wait_for_line(proc, regex, limit_s):
    """The first match of regex in proc's log, within limit_s seconds."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        m = re.search(regex, read(proc.log))
        if m:
            return m
        if proc.poll() is not None:
            m = re.search(regex, read(proc.log))
            if m:
                return m
            raise RuntimeError("%s exited (%s) before printing %r:\n%s" %
                               (proc.name, proc.returncode, regex, read(proc.log)))
        time.sleep(0.1)
    raise RuntimeError("%s printed no %r within %d s:\n%s" %
                       (proc.name, regex, limit_s, read(proc.log)))


def free_port():
    """A port the OS picks for 127.0.0.1 (free when this returns)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def http_get(url, timeout_s=10):
    with urllib.request.urlopen(url, timeout=timeout_s) as response:
        return response.read().decode()


def start_mocastd(procs, mocastd, name="mocastd", extra=()):
    """mocastd on 127.0.0.1 with gRPC and metrics ports the OS picks;
    returns (process, grpc address, metrics URL)."""
    proc = procs.start(name, [mocastd, "--listen", "127.0.0.1:0",
                              "--metrics-listen", "127.0.0.1:0"] + list(extra))
    address = wait_for_line(proc, r"listening on (\S+)", 60).group(1)
    metrics = wait_for_line(proc, r"(http://\S+/metrics)", 30).group(1)
    return proc, address, metrics
