"""Runs examples/js against a live mocastd: publish.js sends the bundled clip
to a subscriber started first (subscribe.js, decoded delivery), then holds
the stream open while watch.js prints WatchStats. Checks subscribe.js's
frames and sequence numbers (0..993 once, no gaps), publish.js's count of
frames accepted, and that watch.js's numbers (frames ingested, subscribers,
the tier's rate and total PSNR / VPSNR) are those of GetStreamStats.

Usage: js_examples_test.py MOCASTD NODE SOURCE_DIR
"""
import os
import re
import sys

import harness
from harness import check

mocastd, node, source = sys.argv[1:4]
js = os.path.join(source, "examples", "js")
clip = os.path.join(source, "tests", "data", "cmu-max_131_01.bvh")

server, address = harness.start_mocastd(mocastd)
try:
    sub = harness.Process([node, os.path.join(js, "subscribe.js"), "--server",
                           address, "--stream", "demo", "--wait"],
                          name="subscribe.js")
    publisher = harness.Process(
        [node, os.path.join(js, "publish.js"), "--server", address, "--stream",
         "demo", "--tiers", "8000", "--speed", "4", "--wait-subscribers", "1",
         "--hold", "6", clip], name="publish.js")
    check(publisher.wait_line("sent 994 frames", timeout_s=180) is not None,
          "publish.js sent every frame")
    watch = harness.Process([node, os.path.join(js, "watch.js"), "--server",
                             address, "--stream", "demo", "--interval", "0.5",
                             "--count", "2"], name="watch.js")
    code, watched = watch.wait(timeout_s=60)
    # Still held open, no frame since: the server's numbers stand still.
    s = harness.stats(address, "demo")
    check(code == 0, f"watch.js exit {code}")
    check("end: 2 stats messages" in watched, "watch.js got 2 messages")
    stats_lines = [line for line in watched if line.startswith("stats: ")]
    tier_lines = [line for line in watched if line.startswith("  tier ")]
    check(len(stats_lines) == 2 and len(tier_lines) == 2,
          "a stats line and a tier line per message")
    if stats_lines and tier_lines and s.tiers:
        t = s.tiers[0]
        check(stats_lines[-1] == f"stats: demo, {s.frames_ingested} frames "
              f"ingested, {s.subscribers} subscribers",
              f"watch.js stats line matches GetStreamStats "
              f"({s.frames_ingested} frames, {s.subscribers} subscribers)")
        m = re.search(r"tier (\S+) bit/s: .* total psnr (\S+) dB, total "
                      r"vpsnr (\S+) dB", tier_lines[-1])
        check(m is not None, "tier line parses")
        if m:
            check(float(m.group(1)) == t.bitrate_bps, "tier rate")
            check(m.group(2) == f"{t.all.total_psnr_db:.4f}",
                  f"total psnr {m.group(2)} vs {t.all.total_psnr_db:.4f}")
            check(m.group(3) == f"{t.all.total_vpsnr_db:.4f}",
                  f"total vpsnr {m.group(3)} vs {t.all.total_vpsnr_db:.4f}")
            check(20 < t.all.total_psnr_db < 100, "a plausible PSNR")
    check(s.frames_ingested == 994, f"frames ingested {s.frames_ingested}")
    code, out = publisher.wait(timeout_s=120)
    check(code == 0, f"publish.js exit {code}")
    check("done: 994 frames sent, 994 accepted by the server" in out,
          "publish.js reports 994 accepted")
    code, out = sub.wait(timeout_s=120)
    check(code == 0, f"subscribe.js exit {code}")
    check("end: 994 frames, sequences 0..993, 0 gaps" in out,
          "subscribe.js got frames 0..993 without gaps")
    per_second = [line for line in out if " frames, sequences " in line
                  and not line.startswith("end")]
    check(sum(int(line.split()[0]) for line in per_second) == 994,
          "per-second lines add up to 994")
finally:
    server.stop()
harness.finish()
