"""Runs examples/python/subscribe_many.py against a live mocastd with two
streams published by examples/python/publish.py: one call gets every frame
0..993 of each stream once, in order, without gaps, and ends both OK.

Usage: python_many_test.py MOCASTD SOURCE_DIR
"""
import os
import sys

import harness
from harness import check

mocastd, source = sys.argv[1:3]
clip = os.path.join(source, "tests", "data", "cmu-max_131_01.bvh")
examples = os.path.join(source, "examples", "python")
python = sys.executable
env = dict(os.environ, PYTHONPATH=os.pathsep.join(
    [examples, os.environ.get("PYTHONPATH", "")]))

server, address = harness.start_mocastd(mocastd)
try:
    viewer = harness.Process(
        [python, os.path.join(examples, "subscribe_many.py"), "--server",
         address, "--stream", "room/a", "--stream", "room/b", "--wait"],
        env=env, name="subscribe_many.py")
    publishers = [harness.Process(
        [python, os.path.join(examples, "publish.py"), "--server", address,
         "--stream", name, "--tiers", "8000", "--speed", "4",
         "--wait-subscribers", "1", clip], env=env, name=f"publish {name}")
        for name in ("room/a", "room/b")]
    for publisher in publishers:
        code, out = publisher.wait(timeout_s=180)
        check(code == 0, f"{publisher.name} exit {code}")
    code, out = viewer.wait(timeout_s=120)
    check(code == 0, f"subscribe_many.py exit {code}")
    for name in ("room/a", "room/b"):
        end = [line for line in out if line.startswith(f"end {name}: ")]
        check(end == [f"end {name}: 994 frames, sequences 0..993, 0 gaps, OK"],
              f"{name}: {end}")
    check(any(line.startswith("done: ") for line in out), "done line")
finally:
    server.stop()
harness.finish()
