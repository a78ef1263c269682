// Publishes a BVH clip frame by frame at the clip's rate (times --speed).
//   node publish.js --server 127.0.0.1:50051 --stream demo clip.bvh
//        [--tiers 4000,16000] [--speed 1] [--wait-subscribers N] [--hold S]
const fs = require('fs');
const {client, args} = require('./mocast');

const a = args({server: '127.0.0.1:50051', stream: '', tiers: '', speed: '1',
                wait_subscribers: '0', hold: '0', _: ''});
const file = process.argv[process.argv.length - 1];

// BVH: the hierarchy as Joint messages, then the frames.
const tokens = fs.readFileSync(file, 'utf8').split(/\s+/).filter(Boolean);
const joints = [], stack = [];
let i = 0;
while (tokens[i] !== 'MOTION') {
  const t = tokens[i];
  const top = joints[stack[stack.length - 1]];
  if (t === 'ROOT' || t === 'JOINT') {
    joints.push({name: tokens[i + 1], parent: stack.length ?
                 stack[stack.length - 1] : -1, offset: [], channels: []});
    i += 2;
  } else if (t === 'End') {  // End Site { OFFSET x y z }
    top.end_site = tokens.slice(i + 4, i + 7).map(Number);
    i += 8;
  } else if (t === '{') { stack.push(joints.length - 1); ++i; }
  else if (t === '}') { stack.pop(); ++i; }
  else if (t === 'OFFSET') {
    top.offset = tokens.slice(i + 1, i + 4).map(Number); i += 4;
  } else if (t === 'CHANNELS') {
    const n = Number(tokens[i + 1]);
    top.channels = tokens.slice(i + 2, i + 2 + n)
        .map((c) => c[0] + '_' + c.slice(1).toUpperCase());  // X_POSITION
    i += 2 + n;
  } else { ++i; }
}
const numFrames = Number(tokens[i + 2]), frameTime = Number(tokens[i + 5]);
const values = tokens.slice(i + 6).map(Number);
const width = values.length / numFrames;
const frames = [];
for (let f = 0; f < numFrames; ++f) {
  frames.push(values.slice(f * width, (f + 1) * width));
}

const stub = client(a.server);
const call = stub.Publish((error, response) => {
  if (error) {
    console.error(`publish: ${error.code} ${error.details}`);
    process.exitCode = 1;
    return;
  }
  console.log(`done: ${numFrames} frames sent, ${response.frames_accepted} ` +
              'accepted by the server');
});
call.write({header: {
  stream: a.stream, skeleton: {joints}, sample_rate_hz: 1 / frameTime,
  tier_bitrates_bps: a.tiers ? a.tiers.split(',').map(Number) : [],
  reference_pose: frames[0],
}});

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
const subscribers = () => new Promise((resolve) => stub.GetStreamStats(
    {stream: a.stream}, (e, s) => resolve(e ? 0 : s.subscribers)));

(async () => {
  for (let n = 0; n < 300 && Number(a.wait_subscribers) > 0; ++n) {  // 30 s
    if (await subscribers() >= Number(a.wait_subscribers)) break;
    await sleep(100);
  }
  const start = Date.now(), speed = Number(a.speed);
  for (let seq = 0; seq < numFrames; ++seq) {
    if (speed > 0) {
      await sleep(Math.max(0, start + seq * frameTime * 1000 / speed -
                                  Date.now()));
    }
    call.write({frames: {frames: [{
      sequence: seq, capture_time_us: Date.now() * 1000, values: frames[seq],
    }]}});
  }
  console.log(`sent ${numFrames} frames`);
  await sleep(Number(a.hold) * 1000);
  call.end();
})();
