// Prints a stream's statistics from WatchStats: frames ingested,
// subscribers, and per tier the measured rate and the quality (PSNR and
// VPSNR over the window and since the start, dB).
//   node watch.js --server 127.0.0.1:50051 --stream demo [--interval 1]
//        [--count N]
const {client, args} = require('./mocast');

const a = args({server: '127.0.0.1:50051', stream: '', interval: '1',
                count: '0'});
const call = client(a.server).WatchStats(
    {stream: a.stream, interval_s: Number(a.interval)});
const dB = (x) => (x === undefined || x === null ? 'NaN' : x.toFixed(4));
let seen = 0;
call.on('data', (s) => {
  console.log(`stats: ${s.stream}, ${s.frames_ingested} frames ingested, ` +
              `${s.subscribers} subscribers`);
  for (const t of s.tiers) {
    console.log(`  tier ${t.bitrate_bps} bit/s: measured ` +
                `${t.measured_bitrate_bps.toFixed(1)} bit/s, ` +
                `${t.subscribers} subscribers, psnr ${dB(t.all.psnr_db)} dB, ` +
                `vpsnr ${dB(t.all.vpsnr_db)} dB, total psnr ` +
                `${dB(t.all.total_psnr_db)} dB, total vpsnr ` +
                `${dB(t.all.total_vpsnr_db)} dB`);
  }
  if (++seen === Number(a.count)) call.cancel();
});
call.on('error', (e) => {
  if (e.code === 1) return;  // CANCELLED: we asked for --count messages
  console.error(`watch: ${e.code} ${e.details}`);
  process.exitCode = 1;
});
call.on('end', () => console.log(`end: ${seen} stats messages`));
