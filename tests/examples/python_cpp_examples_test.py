"""Runs examples/python/publish.py against a live mocastd with two
subscribers: examples/python/subscribe.py (decoded delivery) and
examples/cpp/subscribe (encoded delivery, decoded by libmocast_decoder).
Checks what they print against the server and each other: every frame
0..993 once and in order, no gaps, the frames accepted, GetStreamStats
(frames ingested, subscribers, the tier), the two subscribers' values equal
as float32 (the server decodes with the same decoder), and those values
within the codec's error of the clip, whose mean squared error matches the
tier's total_mse that the server reports.

Usage: python_cpp_examples_test.py MOCASTD CPP_SUBSCRIBE SOURCE_DIR WORK_DIR
"""
import os
import sys

import harness
from harness import check

mocastd, cpp_subscribe, source, work = sys.argv[1:5]
os.makedirs(work, exist_ok=True)
clip = os.path.join(source, "tests", "data", "cmu-max_131_01.bvh")
examples = os.path.join(source, "examples", "python")
python = sys.executable
env = dict(os.environ, PYTHONPATH=os.pathsep.join(
    [examples, os.environ.get("PYTHONPATH", "")]))
py_out, cpp_out = os.path.join(work, "py.txt"), os.path.join(work, "cpp.txt")

server, address = harness.start_mocastd(mocastd)
try:
    common = ["--server", address, "--stream", "demo", "--wait"]
    py_sub = harness.Process([python, os.path.join(examples, "subscribe.py"),
                              *common, "--out", py_out], env=env,
                             name="subscribe.py")
    cpp_sub = harness.Process([cpp_subscribe, *common, "--out", cpp_out],
                              name="cpp/subscribe")
    publisher = harness.Process(
        [python, os.path.join(examples, "publish.py"), "--server", address,
         "--stream", "demo", "--tiers", "16000", "--speed", "4",
         "--wait-subscribers", "2", "--hold", "3", clip],
        env=env, name="publish.py")
    check(publisher.wait_line("sent 994 frames", timeout_s=180) is not None,
          "publish.py sent every frame")
    # The stream is held open: the server's view of it is complete.
    s = harness.stats(address, "demo")
    check(s.frames_ingested == 994, f"frames ingested {s.frames_ingested}")
    check(s.subscribers == 2, f"subscribers {s.subscribers}")
    check(len(s.tiers) == 1 and s.tiers[0].bitrate_bps == 16000,
          f"tiers {[t.bitrate_bps for t in s.tiers]}")
    total_mse = s.tiers[0].all.total_mse if s.tiers else float("nan")
    code, out = publisher.wait(timeout_s=120)
    check(code == 0, f"publish.py exit {code}")
    check("done: 994 frames sent, 994 accepted by the server" in out,
          "publish.py reports 994 accepted")
    for sub in (py_sub, cpp_sub):
        code, out = sub.wait(timeout_s=120)
        check(code == 0, f"{sub.name} exit {code}")
        end = [line for line in out if line.startswith("end: ")]
        check(end and end[0].startswith(
            "end: 994 frames, sequences 0..993, 0 gaps"),
            f"{sub.name} end line {end}")
        per_second = [line for line in out if " frames, sequences " in line
                      and not line.startswith("end")]
        check(sum(int(line.split()[0]) for line in per_second) == 994,
              f"{sub.name} per-second lines add up to 994")
finally:
    server.stop()

py = harness.read_frames(py_out) if os.path.exists(py_out) else {}
cpp = harness.read_frames(cpp_out) if os.path.exists(cpp_out) else {}
check(sorted(py) == list(range(994)), "python frames 0..993")
check(sorted(cpp) == list(range(994)), "cpp frames 0..993")
check(all(len(v) == 96 for v in list(py.values()) + list(cpp.values())),
      "96 values per frame")
same = all(harness.float32(a) == harness.float32(b)
           for seq in py if seq in cpp for a, b in zip(py[seq], cpp[seq]))
check(same and py.keys() == cpp.keys(),
      "decoded delivery equals the C API's decoding of the packets")

frames, rotation = harness.read_bvh_frames(clip)
worst, sse = 0.0, 0.0
for seq, values in py.items():
    for c, (got, want) in enumerate(zip(values, frames[seq])):
        if rotation[c]:
            e = harness.wrapped(got, harness.float32(want))
            worst = max(worst, abs(e))
            sse += e * e
mse = sse / max(1, len(py))  # summed over the DOFs, as GroupQuality.mse
print(f"max rotation error {worst:.3f} deg; mse {mse:.4f} deg^2, server "
      f"total_mse {total_mse:.4f} deg^2")
check(0 < worst < 30, f"max rotation error {worst} within the codec's error")
check(abs(mse - total_mse) <= 1e-6 * total_mse,
      "the subscribers' error is the one the server measures")
harness.finish()
