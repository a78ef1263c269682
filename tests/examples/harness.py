"""Shared parts of the examples' tests: a live mocastd on a loopback port
the OS picks, processes with bounded waits, the stream's statistics from the
server (GetStreamStats through the generated Python stubs), and the bundled
clip. Needs /usr/bin/python3 (Debian's grpcio) and PYTHONPATH holding the
stubs (build/examples/python)."""
import math
import os
import queue
import subprocess
import sys
import threading
import time

import grpc
from mocast.v1 import mocast_pb2 as pb2
from mocast.v1 import mocast_pb2_grpc as pb2_grpc

failures = []


def check(condition, what):
    if not condition:
        failures.append(what)
        print(f"FAILED: {what}", flush=True)


def finish():
    if failures:
        print(f"{len(failures)} checks failed", flush=True)
        sys.exit(1)
    print("all checks passed", flush=True)


class Process:
    """A child process whose stdout lines are collected on a thread."""

    def __init__(self, argv, env=None, name=None):
        self.name = name or os.path.basename(argv[0])
        self.lines = queue.Queue()
        self.output = []
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True,
                                     env=env)
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))

    def wait_line(self, prefix, timeout_s=60):
        """The first new line starting with `prefix`, or None after
        timeout_s."""
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            try:
                line = self.lines.get(timeout=0.2)
            except queue.Empty:
                if self.proc.poll() is not None and self.lines.empty():
                    return None
                continue
            self.output.append(line)
            print(f"[{self.name}] {line}", flush=True)
            if line.startswith(prefix):
                return line
        return None

    def wait(self, timeout_s=120):
        """Waits for the exit; returns (exit code, every line)."""
        try:
            code = self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = None
        self.wait_line("\0", timeout_s=2)  # drain
        return code, self.output

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()


def start_mocastd(mocastd, *flags):
    server = Process([mocastd, "--listen", "127.0.0.1:0",
                      "--metrics-listen", "", "--subscriber-queue", "60",
                      *flags], name="mocastd")
    line = server.wait_line("mocastd listening on ", timeout_s=60)
    if line is None:
        server.stop()
        raise SystemExit("mocastd did not start")
    return server, line.split()[-1]


def stats(address, stream):
    stub = pb2_grpc.MotionServiceStub(grpc.insecure_channel(address))
    return stub.GetStreamStats(pb2.GetStreamStatsRequest(stream=stream),
                               timeout=30)


def read_bvh_frames(path):
    """The frames of a BVH file and which columns are rotations."""
    tokens = open(path).read().split()
    rotation = [t.endswith("rotation") for t in tokens[:tokens.index("MOTION")]
                if t.endswith("position") or t.endswith("rotation")]
    i = tokens.index("MOTION")
    n = int(tokens[i + 2])
    values = list(map(float, tokens[i + 6:]))
    width = len(values) // n
    return [values[f * width:(f + 1) * width] for f in range(n)], rotation


def wrapped(a, b):
    """a - b for angles in degrees, into [-180, 180)."""
    return (a - b + 180.0) % 360.0 - 180.0


def read_frames(path):
    """{sequence: [values]} of a subscriber's --out file."""
    frames = {}
    for line in open(path):
        fields = line.split()
        frames[int(fields[0])] = [float(v) for v in fields[1:]]
    return frames


def float32(x):
    import struct
    return struct.unpack("f", struct.pack("f", x))[0]


def is_finite(x):
    return math.isfinite(x)
