#!/usr/bin/env python3
"""Rate control against a fixed quantizer, on every development clip.

For each clip (at 30 Hz and at its own rate) runs codec_probe at a fixed
quantizer (indices 96..228 by 4: the constant-quality curve) and at target
rates, then prints for each target the rate ratio to the fixed-quantizer
curve at the same stream VPSNR (log-rate interpolation), the VPSNR, the worst
whole second after the first two against the target and the mean error after
the first second (marked when out of reach, or when a mean that counts is
outside 5 %). The last line sums up: the geometric mean of the ratios,
the seconds outside +-25 % and the means outside +-5 % (runs where the
target is out of reach are not counted).

  python3 bench/rate_control_loss.py [low-delay|block]
Environment: PROBE (default build/bench/codec_probe), BVH_DIR (default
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
PROBE = os.environ.get('PROBE', os.path.join(ROOT, 'build/bench/codec_probe'))
BVH_DIR = os.environ.get('BVH_DIR',
                         os.path.join(os.path.dirname(ROOT), 'shared/data/bvh'))
LINE = re.compile(r'rate\s+([\d.]+)\s+\(after 1 s\s+([\d.]+)\)\s+psnr\s+\S+\s+'
                  r'vpsnr\s+(\S+).*worst-second\s+([-+\d.]+)%\s+'
                  r'outside (\d+)/(\d+)(.*)')


def probe_command(clip, rate, mode):
    """codec_probe on `clip` (a file in BVH_DIR) at `rate` ('native' or Hz)."""
    cmd = [PROBE, os.path.join(BVH_DIR, clip), mode]
    if rate != 'native':
        cmd += ['--resample', rate]
    return cmd


def development_clips():
    """The BVH files of BVH_DIR, those matching CLIPS=a,b if it is set."""
    clips = sorted(f for f in os.listdir(BVH_DIR) if f.endswith('.bvh'))
    if os.environ.get('CLIPS'):
        keep = os.environ['CLIPS'].split(',')
        clips = [c for c in clips if any(k in c for k in keep)]
    return clips


def run(clip, rate, mode, targets):
    out = subprocess.run(probe_command(clip, rate, mode) + targets,
                         capture_output=True, text=True, check=True).stdout
    points = []
    for line in out.splitlines():
        m = LINE.search(line)
        if not m:
            continue
        warned = bool(m.group(7).strip())
        points.append({'bps': float(m.group(1)),
                       'after_1s': float(m.group(2)),
                       'vpsnr': float(m.group(3)),
                       'worst': float(m.group(4)),
                       'outside': 0 if warned else int(m.group(5)),
                       'seconds': 0 if warned else int(m.group(6)),
                       'warned': warned})
    return points


def rate_at(curve, vpsnr):
    curve = sorted(curve, key=lambda p: p['vpsnr'])
    for a, b in zip(curve, curve[1:]):
        if a['vpsnr'] <= vpsnr <= b['vpsnr'] and b['vpsnr'] > a['vpsnr']:
            t = (vpsnr - a['vpsnr']) / (b['vpsnr'] - a['vpsnr'])
            return math.exp(math.log(a['bps']) +
                            t * (math.log(b['bps']) - math.log(a['bps'])))
    return None


def main():
    mode = sys.argv[1] if len(sys.argv) > 1 else 'low-delay'
    clips = development_clips()
    width = max([len(c) for c in clips] + [24])
    rates = os.environ.get('RATES', '30,native').split(',')
    targets = os.environ.get('TARGETS', '1500,3000,6000,12000,24000').split(',')
    fixed = ['q%d' % i for i in range(96, 229, 4)]
    logs, outside, seconds, means_out, means = [], 0, 0, 0, 0
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        jobs = [(c, r, pool.submit(run, c, r, mode, fixed),
                 pool.submit(run, c, r, mode, targets))
                for c in clips for r in rates]
        for clip, rate, fixed_job, target_job in jobs:
            curve = fixed_job.result()
            cells = []
            for target, p in zip(targets, target_job.result()):
                reference = rate_at(curve, p['vpsnr'])
                ratio = p['bps'] / reference if reference else float('nan')
                if reference:
                    logs.append(math.log(ratio))
                outside += p['outside']
                seconds += p['seconds']
                mean_error = p['after_1s'] / float(target) - 1
                if not p['warned']:
                    means += 1
                    means_out += abs(mean_error) > 0.05
                mark = ' (out of reach)' if p['warned'] else (
                    ' (mean outside)' if abs(mean_error) > 0.05 else '')
                cells.append('%s:%.2f/%.1fdB/%+.0f%%/m%+.0f%%%s' %
                             (target, ratio, p['vpsnr'], p['worst'],
                              100 * mean_error, mark))
            print('%-*s %-6s %s' % (width, clip, rate, ' '.join(cells)),
                  flush=True)
    print('rate / fixed-quantizer rate at equal VPSNR: geometric mean %.3f '
          'over %d runs; seconds outside 25 %%: %d/%d; means outside 5 %%: '
          '%d/%d' % (math.exp(sum(logs) / len(logs)), len(logs), outside,
                     seconds, means_out, means))


if __name__ == '__main__':
    main()
