#!/usr/bin/env python3
"""Subscribes to a mocastd stream with decoded delivery; prints each second
the frames received and their sequence numbers, and gaps.

  PYTHONPATH=build/examples/python python3 examples/python/subscribe.py \
      --server 127.0.0.1:50051 --stream demo --rate 16000
"""
import argparse
import time

import grpc
from mocast.v1 import mocast_pb2 as pb2
from mocast.v1 import mocast_pb2_grpc as pb2_grpc

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--server", default="127.0.0.1:50051")
p.add_argument("--stream", required=True)
p.add_argument("--rate", type=float, default=0, help="bit/s; 0: the highest")
p.add_argument("--groups", default="", help="e.g. left_arm,right_arm")
p.add_argument("--wait", action="store_true", help="wait for the stream")
p.add_argument("--out", help="write 'sequence value value ...' lines here")
args = p.parse_args()

stub = pb2_grpc.MotionServiceStub(grpc.insecure_channel(args.server))
request = pb2.SubscribeRequest(
    stream=args.stream, target_bitrate_bps=args.rate,
    groups=[g for g in args.groups.split(",") if g],
    delivery=pb2.DECODED, wait_for_stream=args.wait)
out = open(args.out, "w") if args.out else None
total, first, last, window, gaps = 0, None, None, [], 0
tick = time.time() + 1
for message in stub.Subscribe(request):
    kind = message.WhichOneof("kind")
    if kind == "start":
        s = message.start
        print(f"start: {s.header.stream}, tier {s.tier_bitrate_bps:.0f} bit/s, "
              f"groups {','.join(s.groups)}, first sequence "
              f"{s.first_sequence}", flush=True)
    elif kind == "gap":
        gaps += 1
        print(f"gap: {message.gap.frames_skipped} frames skipped, resuming at "
              f"{message.gap.resume_sequence}", flush=True)
    elif kind == "frames":
        for f in message.frames.frames:
            window.append(f.sequence)
            first = f.sequence if first is None else first
            last = f.sequence
            total += 1
            if out:
                out.write(f"{f.sequence} {' '.join(map(repr, f.values))}\n")
    if time.time() >= tick and window:
        print(f"{len(window)} frames, sequences {window[0]}..{window[-1]}",
              flush=True)
        window, tick = [], time.time() + 1
if window:
    print(f"{len(window)} frames, sequences {window[0]}..{window[-1]}")
print(f"end: {total} frames, sequences {first}..{last}, {gaps} gaps",
      flush=True)
