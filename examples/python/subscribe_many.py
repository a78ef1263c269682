#!/usr/bin/env python3
"""Watches several mocastd streams on one call (SubscribeMany) with decoded
delivery; prints each stream's start, gaps and end, and how many frames of
how many streams each response carried.

  PYTHONPATH=build/examples/python python3 examples/python/subscribe_many.py \
      --server 127.0.0.1:50051 --stream room1/alice --stream room1/bob
"""
import argparse

import grpc
from mocast.v1 import mocast_pb2 as pb2
from mocast.v1 import mocast_pb2_grpc as pb2_grpc

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--server", default="127.0.0.1:50051")
p.add_argument("--stream", action="append", required=True,
               help="a stream to watch; repeat it for several")
p.add_argument("--rate", type=float, default=0, help="bit/s; 0: the highest")
p.add_argument("--max-delay-ms", type=int, default=0,
               help="let the server hold frames this long to send the "
                    "streams together")
p.add_argument("--wait", action="store_true", help="wait for the streams")
args = p.parse_args()

stub = pb2_grpc.MotionServiceStub(grpc.insecure_channel(args.server))
request = pb2.SubscribeManyRequest(
    streams=[pb2.SubscribeRequest(stream=name, target_bitrate_bps=args.rate,
                                  delivery=pb2.DECODED,
                                  wait_for_stream=args.wait)
             for name in args.stream],
    max_delay_ms=args.max_delay_ms)
names = args.stream
frames = [[] for _ in names]  # sequence numbers received, per stream
gaps = [0] * len(names)
responses, entries = 0, 0
for response in stub.SubscribeMany(request):
    responses += 1
    for m in response.messages:
        entries += 1
        name = names[m.index]
        if m.HasField("end"):
            status = "OK" if m.end.code == 0 else \
                f"code {m.end.code}: {m.end.message}"
            seqs = frames[m.index]
            span = f"{seqs[0]}..{seqs[-1]}" if seqs else "-"
            print(f"end {name}: {len(seqs)} frames, sequences {span}, "
                  f"{gaps[m.index]} gaps, {status}", flush=True)
            continue
        kind = m.response.WhichOneof("kind")
        if kind == "start":
            s = m.response.start
            print(f"start {name}: tier {s.tier_bitrate_bps:.0f} bit/s, first "
                  f"sequence {s.first_sequence}", flush=True)
        elif kind == "gap":
            gaps[m.index] += 1
        elif kind == "frames":
            frames[m.index].extend(f.sequence for f in m.response.frames.frames)
print(f"done: {responses} responses carried {entries} messages", flush=True)
