#!/usr/bin/env python3
"""Where the rate controller's loss goes, on every development clip.

Runs build/bench/codec_oracle (see the comment at its top) on each clip at
30 Hz and at its own rate, at the targets, and prints per column the
geometric mean over the runs of the rate relative to the fixed-quantizer
curve at equal stream VPSNR: an oracle holding every second within 25 %,
the same without the rule, a per-second plan from the previous second
(and the seconds it leaves outside 25 %), the encoder's rate control, and
one index per second spending the encoder's bits of that second. Runs out
of reach, or where a ratio is undefined, are not counted.

  python3 bench/rate_control_oracle.py [low-delay|block]
Environment: ORACLE (default build/bench/codec_oracle), BVH_DIR (default
../shared/data/bvh), CLIPS=a,b (substrings), RATES=30,native,
TARGETS=1500,3000,6000,12000,24000.
"""
import concurrent.futures
import math
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ORACLE = os.environ.get('ORACLE',
                        os.path.join(ROOT, 'build/bench/codec_oracle'))
BVH_DIR = os.environ.get('BVH_DIR',
                         os.path.join(os.path.dirname(ROOT), 'shared/data/bvh'))
LINE = re.compile(r'^\s*(\d+)\s+(\S+) \(\s*\S+ dB\)(\*?)\s+(\S+)\s+(\S+) '
                  r'\(\s*(\d+)/\s*(\d+) out\)\s+(\S+) \(\s*\S+ dB\)\s+(\S+)'
                  r'(.*)$')
COLUMNS = ['oracle', 'free', 'previous', 'encoder', 'its seconds']


def run(clip, rate, mode, targets):
    cmd = [ORACLE, os.path.join(BVH_DIR, clip), mode]
    if rate != 'native':
        cmd += ['--resample', rate]
    out = subprocess.run(cmd + targets, capture_output=True, text=True,
                         check=True).stdout
    rows = []
    for line in out.splitlines():
        m = LINE.match(line)
        if not m:
            continue
        rows.append({'ratios': [float(m.group(i)) for i in (2, 4, 5, 8, 9)],
                     'infeasible': bool(m.group(3)),
                     'outside': int(m.group(6)),
                     'promised': int(m.group(7)),
                     'out_of_reach': 'out of reach' in m.group(10)})
    return rows


def main():
    mode = sys.argv[1] if len(sys.argv) > 1 else 'low-delay'
    if not os.path.isdir(BVH_DIR):
        sys.exit('no development clips in %s (set BVH_DIR)' % BVH_DIR)
    clips = sorted(f for f in os.listdir(BVH_DIR) if f.endswith('.bvh'))
    if os.environ.get('CLIPS'):
        keep = os.environ['CLIPS'].split(',')
        clips = [c for c in clips if any(k in c for k in keep)]
    width = max([len(c) for c in clips] + [24])
    rates = os.environ.get('RATES', '30,native').split(',')
    targets = os.environ.get('TARGETS', '1500,3000,6000,12000,24000').split(',')
    logs = [[] for _ in COLUMNS]
    outside = promised = infeasible = 0
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        jobs = [(c, r, pool.submit(run, c, r, mode, targets))
                for c in clips for r in rates]
        for clip, rate, job in jobs:
            cells = []
            for target, row in zip(targets, job.result()):
                cells.append('%s:%s' % (target, '/'.join(
                    '%.2f' % x for x in row['ratios'])))
                ratios = row['ratios']
                if row['out_of_reach'] or not all(
                        x > 0 and math.isfinite(x) for x in ratios):
                    continue
                for i, x in enumerate(ratios):
                    logs[i].append(math.log(x))
                outside += row['outside']
                promised += row['promised']
                infeasible += row['infeasible']
            print('%-*s %-6s %s' % (width, clip, rate, ' '.join(cells)),
                  flush=True)
    n = len(logs[0])
    print('geometric mean over %d runs (rate / fixed-quantizer rate at equal '
          'VPSNR):' % n)
    for name, values in zip(COLUMNS, logs):
        print('  %-12s %.3f' % (name, math.exp(sum(values) / max(n, 1))))
    print('previous-second plan: %d of %d seconds outside 25 %%; oracle '
          'without a choice within 25 %% in %d runs' %
          (outside, promised, infeasible))


if __name__ == '__main__':
    main()
