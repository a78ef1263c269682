// Subscribes to a stream with decoded delivery and prints each second the
// frames received and their sequence numbers, and gaps.
//   node subscribe.js --server 127.0.0.1:50051 --stream demo [--rate 16000]
//        [--groups left_arm,right_arm] [--wait]
const {client, args} = require('./mocast');

const a = args({server: '127.0.0.1:50051', stream: '', rate: '0', groups: '',
                wait: false});
const call = client(a.server).Subscribe({
  stream: a.stream, target_bitrate_bps: Number(a.rate),
  groups: a.groups ? a.groups.split(',') : [], delivery: 'DECODED',
  wait_for_stream: a.wait,
});
let total = 0, gaps = 0, first = null, last = null, window = [];
const flush = () => {
  if (window.length === 0) return;
  console.log(`${window.length} frames, sequences ${window[0]}..` +
              `${window[window.length - 1]}`);
  window = [];
};
const timer = setInterval(flush, 1000);
call.on('data', (m) => {
  if (m.kind === 'start') {
    const s = m.start;
    console.log(`start: ${s.header.stream}, tier ${s.tier_bitrate_bps} bit/s, ` +
                `groups ${s.groups.join(',')}, first sequence ` +
                `${s.first_sequence}`);
  } else if (m.kind === 'gap') {
    ++gaps;
    console.log(`gap: ${m.gap.frames_skipped} frames skipped, resuming at ` +
                `${m.gap.resume_sequence}`);
  } else if (m.kind === 'frames') {
    for (const f of m.frames.frames) {
      if (first === null) first = f.sequence;
      last = f.sequence;
      window.push(f.sequence);
      ++total;
    }
  }
});
call.on('error', (e) => {
  clearInterval(timer);
  console.error(`subscribe: ${e.code} ${e.details}`);
  process.exitCode = 1;
});
call.on('end', () => {
  clearInterval(timer);
  flush();
  console.log(`end: ${total} frames, sequences ${first}..${last}, ` +
              `${gaps} gaps`);
});
