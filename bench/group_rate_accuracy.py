#!/usr/bin/env python3
"""Per-group targets on every development clip: does each group hold its own?

For each clip (at 30 Hz and at its own rate), each joint group and each
target, codes that group alone at that target (codec_probe with GROUPRATES
and MGROUPS, the length known as `mocast encode` tells the encoder) and
prints the group's mean rate after the first second against the target
(its payload bytes and a length byte each, what the group's rate controller
counts), the seconds after the first two outside 25 % (counted on the whole
packets, whose masks and flags add a byte or three) and whether the target
was reported out of reach (groups a skeleton lacks are skipped). The last
line sums up: the means outside 5 % and
the seconds outside 25 % of the runs within reach.

  python3 bench/group_rate_accuracy.py [low-delay|block]
Environment: PROBE (default build/bench/codec_probe), BVH_DIR (default
../shared/data/bvh), CLIPS=a,b (substrings), RATES=30,native,
TARGETS=500,2000,8000, JOINT_GROUPS=left_arm,... (default all eight;
not GROUPS, which bash keeps for itself).
"""
import concurrent.futures
import os
import re
import subprocess
import sys

from rate_control_loss import development_clips, probe_command

GROUPS = ['root_torso', 'neck_head', 'left_arm', 'left_hand', 'right_arm',
          'right_hand', 'left_leg', 'right_leg']
TOTAL = re.compile(r'outside (\d+)/(\d+)(.*)')
GROUP = re.compile(r'^\s+(\w+)\s+target\s+\d+\s+after 1 s\s+([\d.]+)')


def run(clip, rate, mode, group, target):
    env = dict(os.environ, GROUPRATES='%s=%s' % (group, target),
               MGROUPS=group, LENGTH='1')
    done = subprocess.run(probe_command(clip, rate, mode) + [target],
                          capture_output=True, text=True, env=env)
    if done.returncode != 0 and 'none of the selected groups' in (
            done.stdout + done.stderr):
        return None  # the skeleton has no such group
    done.check_returncode()
    out = done.stdout
    result = {'warned': False, 'outside': 0, 'seconds': 0, 'bps': None}
    for line in out.splitlines():
        m = TOTAL.search(line)
        if m and line.startswith('target'):
            result['outside'] = int(m.group(1))
            result['seconds'] = int(m.group(2))
            result['warned'] = bool(m.group(3).strip())
        m = GROUP.match(line)
        if m:
            result['bps'] = float(m.group(2))
    return result


def main():
    mode = sys.argv[1] if len(sys.argv) > 1 else 'low-delay'
    clips = development_clips()
    width = max([len(c) for c in clips] + [24])
    rates = os.environ.get('RATES', '30,native').split(',')
    targets = os.environ.get('TARGETS', '500,2000,8000').split(',')
    groups = os.environ.get('JOINT_GROUPS', ','.join(GROUPS)).split(',')
    runs = means_out = outside = seconds = reported = 0
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        jobs = [(c, r, g, [pool.submit(run, c, r, mode, g, t)
                           for t in targets])
                for c in clips for r in rates for g in groups]
        for clip, rate, group, results in jobs:
            cells = []
            for target, job in zip(targets, results):
                p = job.result()
                if p is None:
                    break
                error = p['bps'] / float(target) - 1
                if p['warned']:
                    reported += 1
                    mark = ' (out of reach)'
                else:
                    runs += 1
                    means_out += abs(error) > 0.05
                    outside += p['outside']
                    seconds += p['seconds']
                    mark = ' (mean outside)' if abs(error) > 0.05 else ''
                cells.append('%s:%+.1f%%/%d/%d%s' % (
                    target, 100 * error, p['outside'], p['seconds'], mark))
            if cells:
                print('%-*s %-6s %-10s %s' % (width, clip, rate, group,
                                              '  '.join(cells)), flush=True)
    print('%d runs within reach (%d reported out of reach): means outside '
          '5 %%: %d; seconds outside 25 %%: %d/%d' %
          (runs, reported, means_out, outside, seconds))


if __name__ == '__main__':
    main()
