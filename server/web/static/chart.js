// A small line chart on a 2D canvas: time on x (the last `spanS` seconds),
// one line per series, the y range fitted to what is shown, and a legend
// with each series' latest value (the number the page reports).
export class LineChart {
  constructor(canvas, {title, unit, series, spanS = 60, digits = 1}) {
    this.canvas = canvas;
    this.title = title;
    this.unit = unit;
    this.series = series;  // [{name, color}]
    this.spanS = spanS;
    this.digits = digits;
    this.points = new Map(series.map((s) => [s.name, []]));  // [[t_s, v]]
  }

  // values: {series name: number, "inf" or null}.
  push(tS, values) {
    for (const s of this.series) {
      const v = values[s.name];
      if (typeof v === 'number' && Number.isFinite(v)) this.points.get(s.name).push([tS, v]);
      const list = this.points.get(s.name);
      while (list.length > 0 && list[0][0] < tS - this.spanS) list.shift();
    }
    this.latest = values;
    this.now = tS;
  }

  clear() {
    for (const list of this.points.values()) list.length = 0;
    this.latest = null;
  }

  draw() {
    const c = this.canvas;
    const ratio = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(c.clientWidth * ratio));
    const h = Math.max(1, Math.round(c.clientHeight * ratio));
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
    const g = c.getContext('2d');
    g.setTransform(ratio, 0, 0, ratio, 0, 0);
    const W = c.clientWidth, H = c.clientHeight;
    g.clearRect(0, 0, W, H);
    g.fillStyle = '#181b22';
    g.fillRect(0, 0, W, H);
    const left = 34, right = 118, top = 14, bottom = 14;
    const pw = W - left - right, ph = H - top - bottom;
    let lo = Infinity, hi = -Infinity;
    for (const list of this.points.values()) for (const [, v] of list) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    if (!Number.isFinite(lo)) { lo = 0; hi = 1; }
    if (hi - lo < 1e-9) { lo -= 1; hi += 1; }
    const pad = (hi - lo) * 0.08; lo -= pad; hi += pad;
    const now = this.now ?? 0;
    const x = (t) => left + pw * (1 - (now - t) / this.spanS);
    const y = (v) => top + ph * (1 - (v - lo) / (hi - lo));
    g.font = '10px system-ui, sans-serif';
    g.fillStyle = '#8a93a3';
    g.fillText(`${this.title} (${this.unit})`, left, 10);
    g.strokeStyle = '#2c323d';
    g.lineWidth = 1;
    for (let i = 0; i <= 3; ++i) {
      const v = lo + (hi - lo) * i / 3;
      g.beginPath(); g.moveTo(left, y(v)); g.lineTo(left + pw, y(v)); g.stroke();
      g.fillText(formatTick(v), 2, y(v) + 3);
    }
    g.fillText(`-${this.spanS}s`, left, H - 2);
    g.fillText('now', left + pw - 16, H - 2);
    this.series.forEach((s, i) => {
      const list = this.points.get(s.name);
      g.strokeStyle = s.color;
      g.lineWidth = s.width ?? 1.3;
      g.setLineDash(s.dash ?? []);
      g.beginPath();
      list.forEach(([t, v], k) => (k === 0 ? g.moveTo(x(t), y(v)) : g.lineTo(x(t), y(v))));
      g.stroke();
      g.setLineDash([]);
      const v = this.latest ? this.latest[s.name] : null;
      const text = typeof v === 'number' ? v.toFixed(this.digits) : v === 'inf' ? '∞' : 'n/a';
      const rowH = Math.min(11, (H - 4) / this.series.length);
      g.fillStyle = s.color;
      g.fillText(`${s.name} ${text}`, left + pw + 6, top - 2 + rowH * (i + 0.8));
    });
  }
}

function formatTick(v) {
  const a = Math.abs(v);
  if (a >= 10000) return `${(v / 1000).toFixed(0)}k`;
  if (a >= 1000) return `${(v / 1000).toFixed(1)}k`;
  return v.toFixed(a >= 100 ? 0 : 1);
}
