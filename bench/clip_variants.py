#!/usr/bin/env python3
"""Variants of the development clips, as stand-ins for clips we do not have.

Rate control is tuned on 9 development clips; these variants change what a
tuned controller could have learned from them (the direction of time, the
speed, sensor noise, wrapping, where a clip starts) while staying human
motion, so that `rate_control_loss.py` and `group_rate_accuracy.py` can be run
on motion the code was not tuned on:

  rev    the frames in reverse order
  slow   the same frames played at 2/3 speed (frame time x 1.5)
  fast   the same frames played at 1.5 x speed (frame time / 1.5)
  noise  Gaussian noise of 0.2 degrees on every rotation channel, every
         frame (a live sensor's jitter; channels that never moved now move)
  yaw    179 degrees added to the root's first rotation channel, so that it
         wraps through +-180
  tail   the frames from 40 % of the clip on (a cut that starts mid-motion)

With --held, instead, two variants with a pose held still (input frames
that repeat the one before, exactly: a pause, a frozen source), which the
rate controller treats apart (RateController::Update's `still`):

  hold   the first frame held for 3 s before the motion
  pause  the frame at 40 % of the clip held for 3 s

  python3 bench/clip_variants.py [--held] OUT_DIR [BVH_DIR]
BVH_DIR defaults to ../shared/data/bvh; every `.bvh` there gets the six
(or two) variants `<name>.<variant>.bvh` in OUT_DIR (created).
Deterministic (seeded). Then, for example:
  BVH_DIR=OUT_DIR LENGTH=1 python3 bench/rate_control_loss.py low-delay
"""
import os
import random
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def read_bvh(path):
    with open(path) as f:
        lines = f.read().splitlines()
    motion = next(i for i, l in enumerate(lines) if l.strip() == 'MOTION')
    hierarchy = lines[:motion]
    frame_time = float(lines[motion + 2].split(':')[1])
    frames = [l.split() for l in lines[motion + 3:] if l.strip()]
    channels = []
    for l in hierarchy:
        words = l.split()
        if words and words[0] == 'CHANNELS':
            channels += words[2:]
    return hierarchy, frame_time, frames, channels


def write_bvh(path, hierarchy, frame_time, frames):
    with open(path, 'w') as f:
        f.write('\n'.join(hierarchy) + '\n')
        f.write('MOTION\nFrames: %d\nFrame Time: %.7f\n' %
                (len(frames), frame_time))
        for row in frames:
            f.write(' '.join(row) + '\n')


def fmt(x):
    return '%.5f' % x


def variants(hierarchy, frame_time, frames, channels, rng):
    rotations = [i for i, c in enumerate(channels) if c.endswith('rotation')]
    yield 'rev', frame_time, frames[::-1]
    yield 'slow', frame_time * 1.5, frames
    yield 'fast', frame_time / 1.5, frames
    noisy = []
    for row in frames:
        row = list(row)
        for i in rotations:
            row[i] = fmt(float(row[i]) + rng.gauss(0.0, 0.2))
        noisy.append(row)
    yield 'noise', frame_time, noisy
    first = rotations[0]
    turned = []
    for row in frames:
        row = list(row)
        a = float(row[first]) + 179.0
        row[first] = fmt((a + 180.0) % 360.0 - 180.0)
        turned.append(row)
    yield 'yaw', frame_time, turned
    yield 'tail', frame_time, frames[int(0.4 * len(frames)):]


def held_variants(frame_time, frames):
    held = int(round(3.0 / frame_time))
    yield 'hold', frame_time, [frames[0]] * held + frames
    at = int(0.4 * len(frames))
    yield 'pause', frame_time, frames[:at + 1] + [frames[at]] * held + frames[
        at + 1:]


def main():
    args = sys.argv[1:]
    held = '--held' in args
    args = [a for a in args if a != '--held']
    if not args:
        sys.exit(__doc__)
    out = args[0]
    src = args[1] if len(args) > 1 else os.path.join(
        os.path.dirname(ROOT), 'shared/data/bvh')
    os.makedirs(out, exist_ok=True)
    rng = random.Random(20261218)
    for name in sorted(f for f in os.listdir(src) if f.endswith('.bvh')):
        hierarchy, frame_time, frames, channels = read_bvh(
            os.path.join(src, name))
        made = (held_variants(frame_time, frames) if held else variants(
            hierarchy, frame_time, frames, channels, rng))
        for tag, t, rows in made:
            write_bvh(os.path.join(out, '%s.%s.bvh' % (name[:-4], tag)),
                      hierarchy, t, rows)


if __name__ == '__main__':
    main()
