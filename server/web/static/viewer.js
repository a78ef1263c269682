// mocast viewer: the live streams of a mocastd (WebSocket /ws, protocol 1:
// README "Web viewer"), each opened stream drawn as a 3D skeleton in one
// room, a chosen tier beside (over) the original, and live quality charts.
// State the browser test reads is mirrored in data-* attributes.
import * as THREE from './vendor/three/build/three.module.js';
import {OrbitControls} from './vendor/three/examples/jsm/controls/OrbitControls.js';
import {AvatarMesh, FrameBuffer, SkeletonModel, decodeFrames} from './avatar.js';
import {LineChart} from './chart.js';

const GROUPS = ['root_torso', 'neck_head', 'left_arm', 'left_hand', 'right_arm', 'right_hand', 'left_leg', 'right_leg'];
const GROUP_COLORS = ['#e8c547', '#c792ea', '#4fc1ff', '#89ddff', '#ff6f6f', '#ffab91', '#4cc38a', '#a5d6a7', '#ffffff'];
const VIEW_COLORS = [0xff8a3d, 0x4cc38a, 0xe05d9a, 0xe8c547];
const ORIGINAL_COLOR = 0x9ecbff;
const STATS_INTERVAL_S = 0.5;

const $ = (id) => document.getElementById(id);
const wsUrl = () => `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`;
const token = () => $('token').value;
const kbps = (bps) => (bps >= 1000 ? `${+(bps / 1000).toFixed(1)}k` : `${Math.round(bps)}`);
const db = (v) => (typeof v === 'number' ? v.toFixed(1) : v === 'inf' ? '∞' : 'n/a');

// ---- the room ----
const canvas = $('scene');
const renderer = new THREE.WebGLRenderer({canvas, antialias: true, preserveDrawingBuffer: true});
renderer.setPixelRatio(window.devicePixelRatio || 1);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x15181d);
scene.add(new THREE.HemisphereLight(0xffffff, 0x30343c, 0.9));
const sun = new THREE.DirectionalLight(0xffffff, 0.6);
sun.position.set(1, 2, 1.5);
scene.add(sun);
const camera = new THREE.PerspectiveCamera(45, 1, 0.1, 10000);
camera.position.set(0, 60, 160);
const controls = new OrbitControls(camera, canvas);
controls.target.set(0, 30, 0);
controls.enableDamping = true;
let grid = null;

// Frames every avatar of the room: called when one starts or leaves.
function frameRoom() {
  const heights = views.filter((v) => v.height).map((v) => v.height);
  if (heights.length === 0) return;
  const h = Math.max(...heights);
  const width = (views.length - 1) * 1.6 * h + h;
  const distance = Math.max(h * 2.3, width * 1.4);
  if (grid) scene.remove(grid);
  grid = new THREE.GridHelper(Math.max(h * 12, width * 3), 24, 0x3a414d, 0x262b33);
  scene.add(grid);
  camera.near = h * 0.01;
  camera.far = distance * 50;
  controls.target.set(controls.target.x, h * 0.5, controls.target.z);
  camera.position.set(controls.target.x + distance * 0.3, h * 0.9, controls.target.z + distance);
  camera.updateProjectionMatrix();
}

function resize() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.round(w * renderer.getPixelRatio()) || canvas.height !== Math.round(h * renderer.getPixelRatio())) {
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
  }
}

// ---- a subscription: decoded frames of one tier and group set ----
class Feed {
  constructor(view, {tierBps, groups, role}) {
    this.view = view;
    this.role = role;  // 'main' or 'original'
    this.request = {v: 1, op: 'subscribe', stream: view.name, tier_bps: tierBps, groups, token: token()};
    this.start = null;
    this.frames = 0;
    this.gaps = 0;
    this.closing = false;
    this.open(false);
  }

  open(wait) {
    const ws = new WebSocket(wsUrl());
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    ws.onopen = () => {
      if (this.closing) { ws.close(1000); return; }
      ws.send(JSON.stringify({...this.request, wait}));
    };
    ws.onmessage = (event) => {
      if (typeof event.data === 'string') {
        const message = JSON.parse(event.data);
        if (message.type === 'start') {
          this.start = message;
          this.model = new SkeletonModel(message.skeleton, message.num_channels);
          this.buffer = new FrameBuffer(this.model, Math.ceil(message.sample_rate_hz * 3));
          this.view.onStart(this);
        } else if (message.type === 'gap') {
          this.gaps += 1;
        }
        return;
      }
      const {frames} = decodeFrames(event.data);
      const now = performance.now();
      for (const f of frames) this.buffer.push(f.seq, f.values);
      this.frames += frames.length;
      this.latestArrival = now;
      this.view.onFrames(this);
    };
    ws.onclose = (event) => {
      if (this.closing) return;
      this.view.setStatus(`${this.role}: closed ${event.code}${event.reason ? ` (${event.reason})` : ''}`);
      // The stream ended or the server restarts: wait for it to come back.
      if (event.code === 1000 || event.code === 1001 || event.code === 1006) {
        this.retry = setTimeout(() => this.open(true), 2000);
      }
    };
  }

  close() {
    this.closing = true;
    clearTimeout(this.retry);
    if (this.ws.readyState === WebSocket.OPEN) this.ws.close(1000);
  }
}

// ---- the statistics of one stream ----
class StatsFeed {
  constructor(view) {
    this.view = view;
    this.closing = false;
    this.open();
  }

  open() {
    const ws = new WebSocket(wsUrl());
    this.ws = ws;
    ws.onopen = () => {
      if (this.closing) { ws.close(1000); return; }
      ws.send(JSON.stringify({v: 1, op: 'stats', stream: this.view.name, interval_s: STATS_INTERVAL_S, token: token()}));
    };
    ws.onmessage = (event) => this.view.onStats(JSON.parse(event.data));
    ws.onclose = () => {
      if (!this.closing) this.retry = setTimeout(() => this.open(), 2000);
    };
  }

  close() {
    this.closing = true;
    clearTimeout(this.retry);
    if (this.ws.readyState === WebSocket.OPEN) this.ws.close(1000);
  }
}

// ---- one stream in the room ----
const views = [];

class StreamView {
  constructor(info, {tierBps, compare}) {
    this.name = info.name;
    this.info = info;
    this.color = VIEW_COLORS[views.length % VIEW_COLORS.length];
    this.groups = [...info.groups];
    const tiers = info.tiers.map((t) => t.bitrate_bps);
    this.tierBps = tierBps || tiers[0];
    this.compare = compare;
    this.el = $('view-template').content.firstElementChild.cloneNode(true);
    this.el.dataset.stream = this.name;
    this.el.querySelector('.view-name').textContent = this.name;
    this.el.querySelector('.swatch').style.background = `#${this.color.toString(16).padStart(6, '0')}`;
    this.el.querySelector('.remove').onclick = () => this.remove();
    const select = this.el.querySelector('.tier');
    this.fillTiers(tiers);
    select.onchange = () => { this.tierBps = +select.value; this.resubscribe(); };
    const compareBox = this.el.querySelector('.compare');
    compareBox.checked = compare;
    compareBox.onchange = () => { this.compare = compareBox.checked; this.resubscribe(); };
    const groupsEl = this.el.querySelector('.groups');
    for (const g of info.groups) {
      const label = document.createElement('label');
      label.innerHTML = `<input type="checkbox" value="${g}" checked> ${g.replace('_', ' ')}`;
      label.querySelector('input').onchange = () => {
        this.groups = [...groupsEl.querySelectorAll('input:checked')].map((i) => i.value);
        if (this.groups.length > 0) this.resubscribe();
      };
      groupsEl.appendChild(label);
    }
    const series = [...GROUPS.filter((g) => info.groups.includes(g)), 'all'].map((name) => ({
      name, color: GROUP_COLORS[name === 'all' ? 8 : GROUPS.indexOf(name)], width: name === 'all' ? 2.2 : 1.2}));
    this.charts = {
      psnr: new LineChart(this.el.querySelector('.psnr'), {title: 'PSNR per group', unit: 'dB', series}),
      vpsnr: new LineChart(this.el.querySelector('.vpsnr'), {title: 'VPSNR per group', unit: 'dB', series}),
      rate: new LineChart(this.el.querySelector('.rate'), {title: 'bitrate', unit: 'bit/s', digits: 0, series: [
        {name: 'measured', color: '#ff8a3d', width: 2}, {name: 'target', color: '#8a93a3', dash: [4, 3]}]}),
    };
    $('views').appendChild(this.el);
    views.push(this);
    this.stats = new StatsFeed(this);
    this.subscribe();
  }

  fillTiers(tiers) {
    const select = this.el.querySelector('.tier');
    const wanted = new Set([...tiers, this.tierBps]);
    const have = [...select.options].map((o) => +o.value);
    if (have.length === wanted.size && have.every((t) => wanted.has(t))) return;
    select.innerHTML = '';
    for (const t of [...wanted].sort((a, b) => a - b)) {
      const option = document.createElement('option');
      option.value = t;
      option.textContent = `${kbps(t)} bit/s`;
      select.appendChild(option);
    }
    select.value = this.tierBps;
  }

  highestTier() { return Math.max(...this.info.tiers.map((t) => t.bitrate_bps)); }

  subscribe() {
    this.main = new Feed(this, {tierBps: this.tierBps, groups: this.groups, role: 'main'});
    this.original = this.compare && this.tierBps < this.highestTier()
      ? new Feed(this, {tierBps: 0, groups: this.groups, role: 'original'}) : null;
    this.el.dataset.tierBps = this.tierBps;
    this.el.dataset.groups = this.groups.join(',');
    this.setStatus('subscribing…');
  }

  resubscribe() {
    this.main.close();
    if (this.original) this.original.close();
    for (const mesh of [this.mainMesh, this.originalMesh]) if (mesh) mesh.dispose(scene);
    this.mainMesh = this.originalMesh = null;
    for (const chart of Object.values(this.charts)) chart.clear();
    this.subscribe();
  }

  onStart(feed) {
    const groups = feed.start.groups;
    const mesh = new AvatarMesh(scene, feed.model, feed === this.main
      ? {color: this.color, groups} : {color: ORIGINAL_COLOR, opacity: 0.45, groups});
    if (feed === this.main) {
      if (this.mainMesh) this.mainMesh.dispose(scene);
      this.mainMesh = mesh;
      this.rate = feed.start.sample_rate_hz;
      this.el.dataset.startTierBps = feed.start.tier_bps;
      this.el.dataset.startGroups = groups.join(',');
      this.setStatus(`tier ${kbps(feed.start.tier_bps)} bit/s${this.original ? ' over the original' : ''}`);
    } else {
      if (this.originalMesh) this.originalMesh.dispose(scene);
      this.originalMesh = mesh;
    }
    this.height = feed.model.height;
    if (feed === this.main) frameRoom();
    updateLegend();
  }

  onFrames(feed) {
    if (feed === this.main) this.el.dataset.frames = feed.frames;
    if (!this.anchor && feed.buffer.frames.length > 0) {
      const root = feed.model.pose(feed.buffer.frames[0].values).positions[0];
      this.anchor = [root[0], 0, root[2]];
    }
  }

  onStats(stats) {
    if (stats.type !== 'stats') return;
    const tierBps = this.main && this.main.start ? this.main.start.tier_bps : this.tierBps;
    const tier = stats.tiers.find((t) => t.bitrate_bps === tierBps);
    this.info.tiers = stats.tiers;
    this.fillTiers(stats.tiers.map((t) => t.bitrate_bps));
    if (!tier) return;
    const psnr = {}, vpsnr = {};
    for (const g of tier.groups) { psnr[g.group] = g.psnr_db; vpsnr[g.group] = g.vpsnr_db; }
    psnr.all = tier.all.psnr_db;
    vpsnr.all = tier.all.vpsnr_db;
    const t = performance.now() / 1000;
    this.charts.psnr.push(t, psnr);
    this.charts.vpsnr.push(t, vpsnr);
    this.charts.rate.push(t, {measured: tier.measured_bitrate_bps, target: tier.bitrate_bps});
    for (const chart of Object.values(this.charts)) chart.draw();
    this.el.dataset.shown = JSON.stringify({
      t_ms: Date.now(), server_time_us: stats.server_time_us, tier_bps: tier.bitrate_bps, target_bps: tier.bitrate_bps,
      measured_bps: tier.measured_bitrate_bps, psnr, vpsnr});
  }

  setStatus(text) { this.el.querySelector('.view-status').textContent = text; }

  // The playhead (a fractional sequence number): the newest frame less a
  // small delay, advancing at the stream's rate between arrivals.
  advance(nowMs, dtS) {
    const feed = this.main;
    if (!feed || !feed.buffer || feed.buffer.latest === null) return null;
    const rate = this.rate;
    const delay = Math.max(2, 0.1 * rate);
    const target = Math.min(feed.buffer.latest, feed.buffer.latest - delay + ((nowMs - feed.latestArrival) / 1000) * rate);
    if (this.playhead === undefined || Math.abs(target - this.playhead) > 0.5 * rate) {
      this.playhead = target;
    } else {
      this.playhead += dtS * rate;
      this.playhead += (target - this.playhead) * 0.05;
    }
    return this.playhead;
  }

  draw(nowMs, dtS, offset) {
    const s = this.advance(nowMs, dtS);
    if (s === null || !this.anchor) return false;
    const at = [offset[0] - this.anchor[0], 0, -this.anchor[2]];
    let drawn = false;
    for (const [feed, mesh] of [[this.main, this.mainMesh], [this.original, this.originalMesh]]) {
      if (!feed || !mesh || !feed.buffer) continue;
      const values = feed.buffer.sample(s);
      if (values) { mesh.update(values, at); drawn = true; }
    }
    return drawn;
  }

  remove() {
    this.main.close();
    if (this.original) this.original.close();
    this.stats.close();
    for (const mesh of [this.mainMesh, this.originalMesh]) if (mesh) mesh.dispose(scene);
    this.el.remove();
    views.splice(views.indexOf(this), 1);
    renderList();
    updateLegend();
    frameRoom();
  }
}

function updateLegend() {
  const hex = (c) => `#${c.toString(16).padStart(6, '0')}`;
  const items = [];
  for (const v of views) {
    const tier = v.main && v.main.start ? v.main.start.tier_bps : v.tierBps;
    items.push(`<span style="color:${hex(v.color)}">■ ${escapeHtml(v.name)} at ${kbps(tier)} bit/s</span>`);
    if (v.original && v.original.start) {
      items.push(`<span style="color:${hex(ORIGINAL_COLOR)}">■ ${escapeHtml(v.name)} original (${kbps(v.original.start.tier_bps)} bit/s)</span>`);
    }
  }
  $('legend').innerHTML = items.join('');
}

function escapeHtml(text) {
  return text.replace(/[&<>"']/g, (c) => `&#${c.charCodeAt(0)};`);
}

// ---- the stream list ----
let streams = [];
const wanted = new URLSearchParams(location.search);

function renderList() {
  const body = $('streams').querySelector('tbody');
  body.innerHTML = '';
  $('no-streams').style.display = streams.length ? 'none' : '';
  for (const s of streams) {
    const row = document.createElement('tr');
    row.dataset.stream = s.name;
    const tiers = s.tiers.map((t) => `${kbps(t.bitrate_bps)} ${db(t.all.vpsnr_db)}`).join(' · ');
    row.innerHTML = `<td></td><td>${s.sample_rate_hz} Hz</td><td class="tiers">${tiers}</td><td>${s.subscribers}</td><td></td>`;
    row.cells[0].textContent = s.name;
    const open = document.createElement('button');
    const inRoom = views.some((v) => v.name === s.name);
    open.textContent = inRoom ? 'in room' : 'view';
    open.disabled = inRoom;
    open.onclick = () => { new StreamView(s, {compare: true}); renderList(); };
    row.cells[4].appendChild(open);
    body.appendChild(row);
  }
}

function openWanted() {
  const tier = +wanted.get('tier') || 0;
  const compare = wanted.get('compare') !== '0';
  for (const name of wanted.getAll('stream')) {
    const info = streams.find((s) => s.name === name);
    if (info && !views.some((v) => v.name === name)) {
      new StreamView(info, {tierBps: tier, compare});
      renderList();
    }
  }
}

function connectList() {
  const ws = new WebSocket(wsUrl());
  ws.onopen = () => {
    $('status').textContent = `connected to ${location.host}`;
    ws.send(JSON.stringify({v: 1, op: 'list', interval_s: 1, token: token()}));
  };
  ws.onmessage = (event) => {
    const message = JSON.parse(event.data);
    if (message.type !== 'list') return;
    streams = message.streams;
    for (const v of views) {
      const info = streams.find((s) => s.name === v.name);
      if (info) v.info = info;
    }
    renderList();
    openWanted();
  };
  ws.onclose = (event) => {
    $('status').textContent = `disconnected (${event.code}${event.reason ? `: ${event.reason}` : ''}); retrying`;
    setTimeout(connectList, 2000);
  };
}

// ---- the frame loop ----
let last = performance.now();
let framesDrawn = 0;
function loop(now) {
  const dt = Math.min(0.25, (now - last) / 1000);
  last = now;
  resize();
  const layout = document.querySelector('input[name=layout]:checked').value;
  const spacing = 1.6 * Math.max(1, ...views.map((v) => v.height || 1));
  let drawn = false;
  const roots = [];
  views.forEach((v, i) => {
    const x = layout === 'side' ? (i - (views.length - 1) / 2) * spacing : 0;
    if (v.draw(now, dt, [x, 0, 0])) {
      drawn = true;
      if (v.mainMesh && v.mainMesh.rootPosition) roots.push(v.mainMesh.rootPosition);
    }
  });
  if ($('follow').checked && roots.length > 0) {
    const c = new THREE.Vector3();
    for (const r of roots) c.add(r);
    c.divideScalar(roots.length);
    const delta = new THREE.Vector3(c.x - controls.target.x, 0, c.z - controls.target.z).multiplyScalar(0.05);
    controls.target.add(delta);
    camera.position.add(delta);
  }
  controls.update();
  renderer.render(scene, camera);
  if (drawn) document.body.dataset.framesDrawn = ++framesDrawn;
  requestAnimationFrame(loop);
}

const saved = sessionStorage.getItem('mocast-token');
if (saved) $('token').value = saved;
$('token').onchange = () => sessionStorage.setItem('mocast-token', token());
window.addEventListener('resize', () => { for (const v of views) for (const c of Object.values(v.charts)) c.draw(); });
connectList();
requestAnimationFrame(loop);
