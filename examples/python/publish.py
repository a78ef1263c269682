#!/usr/bin/env python3
"""Publishes a BVH clip to mocastd frame by frame, at the clip's rate.

  PYTHONPATH=build/examples/python python3 examples/python/publish.py \
      --server 127.0.0.1:50051 --stream demo tests/data/cmu-max_131_01.bvh
"""
import argparse
import time

import grpc
from mocast.v1 import mocast_pb2 as pb2
from mocast.v1 import mocast_pb2_grpc as pb2_grpc

from bvh import read_bvh

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("bvh")
p.add_argument("--server", default="127.0.0.1:50051")
p.add_argument("--stream", required=True)
p.add_argument("--tiers", default="", help="bit/s, comma-separated")
p.add_argument("--speed", type=float, default=1.0, help="0: as fast as taken")
p.add_argument("--wait-subscribers", type=int, default=0,
               help="send the first frame once the stream has N subscribers")
p.add_argument("--hold", type=float, default=0,
               help="seconds to keep the stream open after the last frame")
args = p.parse_args()

joints, frame_time, frames = read_bvh(args.bvh, pb2)
channel = grpc.insecure_channel(args.server)
stub = pb2_grpc.MotionServiceStub(channel)


def requests():
    yield pb2.PublishRequest(header=pb2.StreamHeader(
        stream=args.stream, skeleton=pb2.Skeleton(joints=joints),
        sample_rate_hz=1.0 / frame_time,
        tier_bitrates_bps=[float(t) for t in args.tiers.split(",") if t],
        reference_pose=frames[0]))
    for _ in range(300):  # at most 30 s
        if args.wait_subscribers <= 0:
            break
        try:
            stats = stub.GetStreamStats(
                pb2.GetStreamStatsRequest(stream=args.stream), timeout=5)
            if stats.subscribers >= args.wait_subscribers:
                break
        except grpc.RpcError:
            pass  # the stream is not there yet
        time.sleep(0.1)
    start = time.time()
    for seq, values in enumerate(frames):
        if args.speed > 0:  # real time: frame n leaves at n * frame_time
            time.sleep(max(0.0, start + seq * frame_time / args.speed
                           - time.time()))
        frame = pb2.Frame(sequence=seq, capture_time_us=int(time.time() * 1e6),
                          values=values)
        yield pb2.PublishRequest(frames=pb2.FrameBatch(frames=[frame]))
        if seq % round(1 / frame_time) == 0:
            print(f"sent {seq + 1} frames", flush=True)
    print(f"sent {len(frames)} frames", flush=True)
    time.sleep(args.hold)


response = stub.Publish(requests())
print(f"done: {len(frames)} frames sent, "
      f"{response.frames_accepted} accepted by the server", flush=True)
