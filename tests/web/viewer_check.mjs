// Drives Debian's headless Chromium (puppeteer-core) against a live
// mocastd's web viewer and checks what a person would look at: the
// skeleton is drawn, it moves, the charts show the server's numbers (the
// numbers shown are printed as SHOWN lines for the caller to compare with
// GetStreamStats), tier and groups change while playing, and no console
// error. Run by tests/server/web_browser_test.cc:
//   node viewer_check.mjs URL STREAM OUT_DIR
// Prints CHECK/SHOWN/FAIL lines; exit status 0 when every check passed.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import puppeteer from 'puppeteer-core';

const [url, stream, outDir] = process.argv.slice(2);
const chromium = process.env.MOCAST_CHROMIUM || '/usr/bin/chromium';
const failures = [];
const check = (ok, what) => {
  console.log(`${ok ? 'CHECK' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
  return ok;
};
const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

// Polls `probe` in the page every 100 ms, at most `seconds`.
async function waitFor(page, what, seconds, probe, ...args) {
  for (let i = 0; i < seconds * 10; ++i) {
    if (await page.evaluate(probe, ...args)) return check(true, what);
    await sleep(100);
  }
  return check(false, `${what} (not within ${seconds} s)`);
}

// The scene canvas, 160 x 95, as RGBA bytes.
const scenePixels = (page) => page.evaluate(() => {
  const source = document.getElementById('scene');
  const small = document.createElement('canvas');
  small.width = 160;
  small.height = 95;
  const g = small.getContext('2d');
  g.drawImage(source, 0, 0, small.width, small.height);
  return Array.from(g.getImageData(0, 0, small.width, small.height).data);
});

const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'mocast-chromium-'));
const browser = await puppeteer.launch({
  executablePath: chromium,
  headless: true,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader', '--disable-quic',
    '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync',
    `--user-data-dir=${profile}`],
});
try {
  const page = await browser.newPage();
  await page.setViewport({width: 1280, height: 760});
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('requestfailed', (r) => errors.push(`request failed: ${r.url()}`));
  await page.goto(`${url}?stream=${encodeURIComponent(stream)}&tier=4000`, {waitUntil: 'load', timeout: 60000});

  const view = `.view[data-stream="${stream}"]`;
  await waitFor(page, 'the stream is listed', 60, (s) => !!document.querySelector(`#streams tr[data-stream="${s}"]`), stream);
  await waitFor(page, 'frames arrive and are drawn', 60, (v) => {
    const el = document.querySelector(v);
    return el && +el.dataset.frames > 0 && +(document.body.dataset.framesDrawn || 0) > 3;
  }, view);
  await waitFor(page, 'the charts show statistics', 60, (v) => !!document.querySelector(v)?.dataset.shown, view);

  // The skeleton is drawn: the canvas is not all background (21, 24, 29).
  const a = await scenePixels(page);
  let drawnPixels = 0;
  for (let i = 0; i < a.length; i += 4) {
    if (Math.abs(a[i] - 21) + Math.abs(a[i + 1] - 24) + Math.abs(a[i + 2] - 29) > 60) ++drawnPixels;
  }
  check(drawnPixels > 40, `the skeleton is drawn (${drawnPixels} of ${a.length / 4} pixels off the background)`);
  // Two pictures 0.5 s apart differ: it moves.
  await page.screenshot({path: path.join(outDir, 'viewer_0.png')});
  await sleep(500);
  await page.screenshot({path: path.join(outDir, 'viewer_1.png')});
  const b = await scenePixels(page);
  let changed = 0;
  for (let i = 0; i < a.length; i += 4) {
    if (Math.abs(a[i] - b[i]) + Math.abs(a[i + 1] - b[i + 1]) + Math.abs(a[i + 2] - b[i + 2]) > 30) ++changed;
  }
  check(changed > 10, `the skeleton moves (${changed} pixels changed in 0.5 s)`);
  const shot0 = fs.readFileSync(path.join(outDir, 'viewer_0.png'));
  const shot1 = fs.readFileSync(path.join(outDir, 'viewer_1.png'));
  check(!shot0.equals(shot1), 'two screenshots 0.5 s apart differ');

  // The numbers the charts show, for the caller to compare.
  let last = '';
  for (let i = 0; i < 40; ++i) {
    const shown = await page.evaluate((v) => document.querySelector(v).dataset.shown, view);
    if (shown !== last) console.log(`SHOWN ${shown}`);
    last = shown;
    await sleep(150);
  }
  await page.screenshot({path: path.join(outDir, 'viewer.png')});

  // Tier and groups changed while playing: the page subscribes again.
  const framesBefore = await page.evaluate((v) => +document.querySelector(v).dataset.frames, view);
  await page.select(`${view} .tier`, '16000');
  await waitFor(page, 'a new tier while playing', 60, (v) => {
    const el = document.querySelector(v);
    return el.dataset.startTierBps === '16000' && +el.dataset.frames > 0;
  }, view);
  await page.click(`${view} .groups input[value="left_leg"]`);
  await waitFor(page, 'a group subset while playing', 60, (v) => {
    const el = document.querySelector(v);
    return el.dataset.startGroups && !el.dataset.startGroups.split(',').includes('left_leg') &&
      el.dataset.startGroups.split(',').includes('right_leg') && +el.dataset.frames > 0;
  }, view);
  await waitFor(page, 'the charts follow the new tier', 60,
      (v) => JSON.parse(document.querySelector(v).dataset.shown).tier_bps === 16000, view);
  console.log(`frames before the change ${framesBefore}`);

  check(errors.length === 0, `no console error${errors.length ? `: ${errors.join(' | ')}` : ''}`);
} finally {
  await browser.close();
  fs.rmSync(profile, {recursive: true, force: true});
}
process.exit(failures.length === 0 ? 0 : 1);
