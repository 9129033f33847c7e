// Real-browser test of the web UI (docs/ui.md): starts shufa-server on a free loopback port
// with a fresh data directory and the built-in arm simulator, drives Debian's chromium through
// playwright-core, and checks what a user sees: health, upload, layers, stroke details,
// labelling (checked over HTTP too), plan, the Preview (the 3D view's frames, camera drag,
// wheel and keys, scrubbing, Play's stream, the paper view; the live view while writing; the
// fallback without a renderer), write until done (by Server-Sent Events, and by polling when
// they fail), STOP, Settings (controller, connection test), Gestures (a mouse and
// a pen stroke recorded, listed with 15 points, deleted), Label (the work list: key 2, undo,
// skip), Train (teacher labels, 2 folds, the confusion matrix, activate) and datasets.
//
//   node tests/web/ui_test.mjs [PATH/TO/shufa-server]     (or $SHUFA_SERVER)
//   $CHROMIUM overrides /usr/bin/chromium.
// Exit status 0 when every check passes; otherwise 1 and the failing check on stderr.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');
const SERVER = process.argv[2] || process.env.SHUFA_SERVER || path.join(ROOT, 'build', 'server', 'shufa-server');
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const SAMPLE = path.join(ROOT, 'assets', 'samples', 'yong.png');
const T = 30_000; // generous: CI machines are small and busy

const servers = [];
let browser = null;
const dataDirs = [];
const serverLog = [];
const started = Date.now();

function log(msg) { console.log(`[${((Date.now() - started) / 1000).toFixed(1)} s] ${msg}`); }
class CheckFailed extends Error {}
function check(cond, msg) { if (!cond) throw new CheckFailed(msg); log(`ok: ${msg}`); }

/** Polls fn() (sync or async) until it returns something truthy; throws with desc on timeout. */
async function waitFor(fn, desc, timeout = T) {
  const end = Date.now() + timeout;
  let last;
  for (;;) {
    try { last = await fn(); if (last) return last; } catch (e) { last = e; }
    if (Date.now() > end) throw new CheckFailed(`timed out after ${timeout / 1000} s waiting for: ${desc}${last instanceof Error ? ` (${last.message})` : ''}`);
    await new Promise((r) => setTimeout(r, 100));
  }
}

function freePort() {
  return new Promise((resolve, reject) => {
    const srv = net.createServer();
    srv.on('error', reject);
    srv.listen(0, '127.0.0.1', () => { const { port } = srv.address(); srv.close(() => resolve(port)); });
  });
}

/** Starts a shufa-server on a free port with a fresh data directory; `env` adds to its
 *  environment. Every server started is stopped at the end. */
async function startServer(env = {}) {
  check(fs.existsSync(SERVER), `shufa-server exists (${SERVER})`);
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'shufa-webui-'));
  dataDirs.push(dir);
  const port = await freePort();
  const proc = spawn(SERVER, ['--listen', `127.0.0.1:${port}`, '--data', dir, '--armsim-time-scale', '0.05',
    '--web', path.join(ROOT, 'web')], { stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, ...env } });
  servers.push(proc);
  let out = '';
  const listening = new Promise((resolve, reject) => {
    proc.stdout.on('data', (d) => { out += d; serverLog.push(String(d)); if (/listening on/.test(out)) resolve(); });
    proc.stderr.on('data', (d) => serverLog.push(String(d)));
    proc.on('exit', (code, sig) => reject(new CheckFailed(`shufa-server exited early (${code ?? sig})`)));
    proc.on('error', reject);
  });
  const timer = new Promise((_, reject) => setTimeout(() => reject(new CheckFailed('shufa-server did not print "listening on" within 30 s')), T));
  await Promise.race([listening, timer]);
  const base = `http://127.0.0.1:${port}`;
  log(`server up at ${base}, data ${dir}`);
  const token = (await waitFor(() => fs.existsSync(path.join(dir, 'token')) && fs.readFileSync(path.join(dir, 'token'), 'utf8').trim(), 'DATA/token'));
  return { base, token, dir };
}

async function main() {
  const { base, token } = await startServer();
  check(/^\S{8,}$/.test(token), 'the token was written to DATA/token');

  let chromium;
  try { ({ chromium } = await import('playwright-core')); } catch (e) {
    throw new CheckFailed(`cannot load playwright-core (run tools/install-deps.sh or npm ci): ${e.message}`);
  }
  check(fs.existsSync(CHROMIUM), `chromium exists (${CHROMIUM}; apt-get install chromium, or set $CHROMIUM)`);
  browser = await chromium.launch({ executablePath: CHROMIUM, headless: true, args: ['--no-sandbox'], timeout: 60_000 });
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await context.newPage();
  page.setDefaultTimeout(T);
  const pageErrors = [];
  const consoleErrors = [];
  page.on('pageerror', (e) => pageErrors.push(e.message));
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push({ text: m.text(), url: (m.location() && m.location().url) || '' }); });
  const tid = (id) => page.locator(`[data-testid="${id}"]`);
  const attr = (id, name) => tid(id).getAttribute(name);
  const text = async (id) => (await tid(id).textContent() || '').trim();
  const noErrors = (where) => {
    check(pageErrors.length === 0, `no page errors ${where}${pageErrors.length ? `: ${pageErrors.join(' | ')}` : ''}`);
    check(consoleErrors.length === 0, `no console errors ${where}${consoleErrors.length ? `: ${consoleErrors.map((e) => `${e.text} (${e.url})`).join(' | ')}` : ''}`);
  };

  // ---- loading and health
  await page.goto(`${base}/`, { waitUntil: 'load' });
  await waitFor(async () => (await tid('js-warning').count()) === 0, 'the app to start (js-warning removed)');
  check(/#\/decompose/.test(page.url()), 'the page opens on #/decompose');
  await waitFor(async () => (await attr('health', 'data-state')) === 'ok', 'health data-state=ok');
  check(/ok/i.test(await text('health-text')), `the health text says ok ("${await text('health-text')}")`);
  check(await tid('page-decompose').isVisible() && !(await tid('page-write').isVisible()), 'Decompose is shown, Write hidden');
  noErrors('after loading');

  // ---- token and upload
  await tid('token-input').fill(token);
  await tid('token-input').press('Tab');
  check((await page.evaluate(() => localStorage.getItem('shufa.token'))) === token, 'the token is kept in localStorage');
  await tid('file-input').setInputFiles(SAMPLE);
  await waitFor(async () => (await attr('upload-status', 'data-state')) === 'done', 'upload-status data-state=done');
  await waitFor(async () => (await tid('stroke-list').locator('[data-testid^="stroke-"]:not([data-testid$="-teacher"])').count()) === 5, '5 strokes in the stroke list');
  check((await text('stroke-count')).includes('5'), `stroke-count says 5 ("${await text('stroke-count')}")`);
  const m = page.url().match(/#\/decompose\/([0-9a-f]{16})$/);
  check(!!m, `the URL names the character (${page.url()})`);
  const charId = m[1];
  check((await tid('overlay').locator('[data-testid^="mask-"]').count()) === 5, 'the overlay has 5 stroke masks');
  noErrors('after the upload');

  // ---- layers
  const skel = tid('layer-skeletons');
  if (!(await skel.isChecked())) await skel.check();
  await waitFor(() => tid('overlay-skeletons').isVisible(), 'skeletons shown with the layer on');
  await skel.uncheck();
  await waitFor(async () => !(await tid('overlay-skeletons').isVisible()), 'skeletons hidden with the layer off');
  check(true, 'toggling Skeletons off hides the skeleton layer');
  await skel.check();
  await waitFor(() => tid('overlay-skeletons').isVisible(), 'skeletons shown again');
  check(true, 'toggling Skeletons on shows it again');

  // ---- stroke details
  await tid('stroke-0').click();
  await waitFor(async () => (await attr('stroke-0', 'aria-pressed')) === 'true', 'stroke-0 aria-pressed=true');
  await waitFor(() => tid('stroke-details').isVisible(), 'stroke details shown');
  const type0 = await text('detail-type');
  check(type0.length > 0, `the details show the type ("${type0}")`);
  check(/\d/.test(await text('detail-skeleton-points')), `the details show the skeleton points ("${await text('detail-skeleton-points')}")`);
  check(/\d/.test(await text('detail-mean-width')), `the details show the mean width ("${await text('detail-mean-width')}")`);
  // Select another stroke (the one to label): stroke 2 of 永 is a vertical in the classifier's view.
  await tid('stroke-1').click();
  await waitFor(async () => (await attr('stroke-1', 'aria-pressed')) === 'true' && (await attr('stroke-0', 'aria-pressed')) !== 'true', 'stroke-1 selected, stroke-0 not');
  check(true, 'clicking another stroke moves the selection');

  // ---- label with key 1 (horizontal)
  await tid('teacher-input').fill('UI Test');
  await tid('stroke-1').click(); // focus back on the list, not a field
  const saved = page.waitForResponse((r) => r.request().method() === 'PUT' && /\/api\/characters\/[0-9a-f]+\/strokes\/1\/label$/.test(r.url()));
  await page.keyboard.press('1');
  const res = await saved;
  check(res.status() === 200, `key 1 sent PUT .../strokes/1/label -> ${res.status()}`);
  await waitFor(async () => (await tid('stroke-1-teacher').count()) > 0, 'the ✎ teacher mark on stroke 1');
  await waitFor(async () => (await attr('stroke-1', 'data-label')) === 'horizontal', 'stroke-1 data-label=horizontal');
  check(true, 'the stroke list shows the teacher label');
  const ch = await (await fetch(`${base}/api/characters/${charId}`)).json();
  const t1 = ch.strokes[1].teacher;
  check(t1 && t1.type === '横' && t1.label === 'horizontal' && t1.teacher === 'UI Test',
    `GET /api/characters/{id}: stroke 1 teacher = ${JSON.stringify(t1)}`);
  noErrors('after labelling');

  // ---- write
  await tid('nav-write').click();
  await waitFor(() => tid('page-write').isVisible(), 'the Write page');
  check(/#\/write/.test(page.url()), 'the URL is #/write');
  await waitFor(async () => (await tid('style-select').locator('option').count()) > 0 && (await tid('arm-select').locator('option').count()) > 0, 'styles and arms loaded');
  await tid('plan-button').click();
  await waitFor(async () => ['ok', 'fail'].includes(await attr('preflight', 'data-state')), 'the preflight result', 60_000);
  check((await attr('preflight', 'data-state')) === 'ok', `preflight passed ("${await text('preflight')}")`);
  check(/^[0-9a-f]{16}$/.test(await text('job-id')), `a job id is shown ("${await text('job-id')}")`);
  check(/#\/write\/[0-9a-f]{16}$/.test(page.url()), 'the URL names the job');
  check((await attr('job-state', 'data-state')) === 'planned', 'the job is planned');
  check(/\d/.test(await text('plan-lines')), `the G-code line count is shown ("${await text('plan-lines')}")`);
  check((await tid('board-svg').locator('[data-testid^="board-stroke-"]').count()) === 5, 'the board draws 5 strokes');
  const boardInfo = await tid('board-svg').evaluate((svg) => ({
    label: svg.getAttribute('aria-label'),
    cells: [...svg.querySelectorAll('.cell-label')].map((t) => t.textContent),
    widths: [...svg.querySelectorAll('.board-stroke line')].map((l) => +l.getAttribute('stroke-width')),
  }));
  check(/in 1 cell$/.test(boardInfo.label) && boardInfo.cells.length === 1 && !boardInfo.cells[0].startsWith('≈'),
    `the board draws the server's cell (${boardInfo.label}; ${boardInfo.cells.join(' | ')})`);
  const arms = (await (await fetch(`${base}/api/arms`)).json()).arms;
  const pen = arms[0].pen.width_to_depth_mm;
  const wMin = Math.min(...pen.map((p) => p[0])); const wMax = Math.max(...pen.map((p) => p[0]));
  check(boardInfo.widths.length > 0 && boardInfo.widths.every((w) => w >= Math.min(0.4, wMin) - 1e-3 && w <= wMax + 1e-3)
    && Math.max(...boardInfo.widths) > Math.min(...boardInfo.widths),
    `board stroke widths follow the arm's pen curve (${Math.min(...boardInfo.widths)}..${Math.max(...boardInfo.widths)} mm, pen ${wMin}..${wMax})`);
  check(await tid('dispatch-button').isEnabled(), 'Write is enabled');
  const jobId1 = await text('job-id');

  // ---- the Preview panel: the 3D view (a frame; drag, wheel and keys turn the camera; the
  // slider scrubs; Play streams), the paper view, and (further down) the live view and the fallback
  const planned = await (await fetch(`${base}/api/jobs/${jobId1}`)).json();
  const duration = +planned.duration_s;
  check(duration > 1, `the job's duration_s (${duration})`);
  const input = (await (await fetch(`${base}/api/characters/${charId}`)).json()).input;
  const renderInfo = await (await fetch(`${base}/api/render`)).json();
  check(typeof renderInfo.available === 'boolean', `GET /api/render answers (${JSON.stringify(renderInfo)})`);
  const query = (url) => Object.fromEntries(new URL(url, base).searchParams);
  /** The next request for /api/jobs/{id}/WHAT whose query passes pred (a CheckFailed naming desc after 10 s). */
  const previewReq = (what, desc, pred = () => true) => page.waitForRequest((r) => {
    const u = new URL(r.url());
    return u.pathname === `/api/jobs/${jobId1}/${what}` && pred(Object.fromEntries(u.searchParams));
  }, { timeout: 10_000 }).catch(() => { throw new CheckFailed(`timed out after 10 s waiting for a request: ${desc}`); });
  const shownSrc = async () => query(await attr('preview-img', 'src'));
  const imgLoaded = (id) => tid(id).evaluate((i) => i.complete && i.naturalWidth > 0);
  await waitFor(() => tid('preview-body').isVisible(), 'the Preview panel for the planned job');
  if (!renderInfo.available) {
    log(`NOTE: this server has no renderer (${renderInfo.error}): the 3D checks are skipped`);
    await waitFor(() => tid('preview-notice').isVisible(), 'the no-3D notice');
    check((await text('preview-notice')).includes(renderInfo.error), `the notice gives the server's reason ("${await text('preview-notice')}")`);
  } else {
    await waitFor(async () => /\/api\/jobs\/[0-9a-f]{16}\/(frame|stream)\?/.test(await attr('preview-img', 'src') || '') && imgLoaded('preview-img'), 'the 3D view to show a frame');
    const f0 = await shownSrc();
    check(+f0.t >= duration - 0.01 && f0.az === '230' && f0.el === '22' && f0.dist === '1250',
      `the 3D view loaded a frame of the finished writing from the default camera (${await attr('preview-img', 'src')})`);
    const [sw0, cw0] = await page.evaluate(() => [document.documentElement.scrollWidth, document.documentElement.clientWidth]);
    const vb = await tid('preview-view').boundingBox();
    const bb = await tid('board-view').boundingBox();
    check(sw0 <= cw0 && vb.width >= 300 && vb.height >= 200 && bb.height >= 140 && vb.y + vb.height <= bb.y && bb.y + bb.height <= 800,
      `at 1280x800 the 3D view (${Math.round(vb.width)}x${Math.round(vb.height)}) sits above the board (${Math.round(bb.height)} px high), all on screen`);
    check((await tid('preview-view').evaluate((v) => getComputedStyle(v).touchAction)) === 'none', 'the 3D view has touch-action: none');
    // Drag 80 px right and 32 px down: the camera turns 0.4 degrees a pixel.
    const cx = vb.x + vb.width / 2; const cy = vb.y + vb.height / 2;
    const dragFrame = previewReq('frame', 'a frame from the camera the drag turned', (p) => +p.az !== 230);
    await page.mouse.move(cx, cy);
    await page.mouse.down();
    for (let i = 1; i <= 8; i++) await page.mouse.move(cx + 10 * i, cy + 4 * i);
    await page.mouse.up();
    const d1 = query((await dragFrame).url());
    check(+d1.az < 230 && +d1.az >= 198 && +d1.el > 22, `dragging asked for a frame from a turned camera (az ${d1.az}, el ${d1.el})`);
    await waitFor(async () => { const p = await shownSrc(); return p.az === '198' && p.el === '34.8' && imgLoaded('preview-img'); }, 'the drag\'s last frame (az 198, el 34.8) shown');
    check(true, 'the newest frame of the drag is the one shown (az 198, el 34.8)');
    const wheelFrame = previewReq('frame', 'a frame zoomed by the wheel', (p) => p.dist !== '1250');
    await page.mouse.wheel(0, 100);
    const w1 = query((await wheelFrame).url());
    check(w1.dist === '1375' && w1.az === '198', `the wheel zoomed out: dist 1250 -> ${w1.dist}`);
    check((await page.evaluate(() => document.activeElement && document.activeElement.dataset.testid)) === 'preview-view', 'the view took the focus');
    const keyFrame = previewReq('frame', 'a frame turned by ArrowLeft (az 203)', (p) => p.az === '203');
    await page.keyboard.press('ArrowLeft');
    await keyFrame;
    const plusFrame = previewReq('frame', 'a frame zoomed in by + (dist 1238)', (p) => p.dist === '1238');
    await page.keyboard.press('+');
    await plusFrame;
    check(true, 'on the focused view ArrowLeft turns 5 degrees (az 203) and + zooms in (dist 1238)');
    // Pan: Shift+drag moves the camera's target (tx ty tz), not its angles.
    const panFrame = previewReq('frame', 'a frame panned by Shift+drag', (p) => p.tx !== undefined && (p.tx !== '440' || p.ty !== '40' || p.tz !== '0'));
    await page.keyboard.down('Shift');
    await page.mouse.move(cx, cy);
    await page.mouse.down();
    for (let i = 1; i <= 4; i++) await page.mouse.move(cx + 10 * i, cy + 5 * i);
    await page.mouse.up();
    await page.keyboard.up('Shift');
    const pan1 = query((await panFrame).url());
    check(pan1.az === '203' && pan1.dist === '1238' && `${pan1.tx},${pan1.ty},${pan1.tz}` !== '440,40,0',
      `Shift+drag panned the target to (${pan1.tx}, ${pan1.ty}, ${pan1.tz}) and kept az ${pan1.az}, dist ${pan1.dist}`);
    await page.waitForTimeout(300); // the drag's last frame
    const settled = (await attr('preview-view', 'data-target')).split(',').map(Number);
    const keyPan = previewReq('frame', 'a frame panned by Shift+ArrowUp', (p) => Math.abs(+p.tz - settled[2]) > 5);
    await page.keyboard.press('Shift+ArrowUp');
    const pan2 = query((await keyPan).url());
    check(Math.abs(+pan2.tz - settled[2]) < 25 && pan2.az === '203', `Shift+ArrowUp panned the target by up to 20 mm (tz ${settled[2]} -> ${pan2.tz})`);
    // (The browser may take that frame from its image cache: it is the first one again.)
    await tid('preview-reset').click();
    await waitFor(async () => { const p = await shownSrc(); return p.az === '230' && p.el === '22' && p.dist === '1250' && p.tx === '440' && p.ty === '40' && p.tz === '0' && imgLoaded('preview-img'); }, 'the default camera\'s frame');
    check(true, 'Reset view shows the default camera again (az 230, el 22, dist 1250, target 440,40,0)');
    // Scrub: click the middle of the slider.
    const sb = await tid('preview-time').boundingBox();
    const near = (p, key) => Math.abs(+p[key] - duration / 2) < duration * 0.08;
    const scrubFrame = previewReq('frame', 'a frame near the middle after scrubbing', (p) => near(p, 't'));
    const scrubInk = previewReq('ink.png', 'the ink near the middle after scrubbing', (p) => near(p, 't'));
    await page.mouse.click(sb.x + sb.width / 2, sb.y + sb.height / 2);
    const sf = query((await scrubFrame).url()); const si = query((await scrubInk).url());
    check(true, `scrubbing to the middle asked for frame?t=${sf.t} and ink.png?t=${si.t} (duration ${duration.toFixed(2)} s)`);
    const tMid = +(await tid('preview-time').inputValue());
    check(Math.abs(tMid - +sf.t) < 0.11 && (await text('preview-time-text')).startsWith(tMid.toFixed(1)), `the slider and the time say ${await text('preview-time-text')}`);
    await waitFor(async () => query(await attr('preview-ink', 'src')).t === si.t && imgLoaded('preview-ink'), 'the paper view shows the ink at that time');
    // Play at 4x from there: the stream from the slider's time; the slider runs to the end and stops.
    await tid('preview-speed').selectOption('4');
    const streamReq = previewReq('stream', 'the stream after Play');
    // (A stream's first part fires load; the play may be over before a poll would see it.)
    await tid('preview-img').evaluate((i) => {
      window.__streamShown = false;
      i.addEventListener('load', () => { if (/\/stream\?/.test(i.src) && i.naturalWidth > 0) window.__streamShown = true; });
    });
    await tid('preview-play').click();
    const s1 = query((await streamReq).url());
    check(Math.abs(+s1.from - tMid) < 0.11 && s1.speed === '4' && s1.az === '230', `Play asked for /stream?from=${s1.from}&speed=${s1.speed}`);
    check((await attr('preview-play', 'aria-pressed')) === 'true' && (await text('preview-play')) === 'Pause', 'the button reads Pause while playing');
    await waitFor(() => page.evaluate(() => window.__streamShown), 'the stream playing in the <img>');
    await waitFor(async () => +(await tid('preview-time').inputValue()) > tMid + 0.3, 'the slider to move while playing');
    check(true, 'the stream plays in the <img> and the slider moves');
    await waitFor(async () => (await attr('preview-play', 'aria-pressed')) === 'false', 'playing to stop at the end', 15_000);
    await waitFor(async () => { const p = await shownSrc(); return /\/frame\?/.test(await attr('preview-img', 'src')) && +p.t >= duration - 0.01 && imgLoaded('preview-img'); }, 'the last frame shown');
    check(+(await tid('preview-time').inputValue()) === +(await attr('preview-time', 'max')) && (await text('preview-time-text')).startsWith(`${duration.toFixed(1)} /`),
      `at the end it stopped with the slider at the end (${await text('preview-time-text')}) and showed the last frame`);
    // Space on the view plays (from the start, at the end); dragging while playing shows frames,
    // the release resumes the stream from there with the new camera; Space pauses.
    await tid('preview-speed').selectOption('1');
    await tid('preview-view').focus();
    const fromStart = previewReq('stream', 'the stream from the start at 1x after Space', (p) => p.from === '0.00' && p.speed === '1');
    await page.keyboard.press(' ');
    await fromStart;
    await page.waitForTimeout(300);
    const dragWhilePlaying = previewReq('frame', 'frames while dragging during play', (p) => +p.t > 0 && +p.t < duration && p.az !== '230');
    const resumed = previewReq('stream', 'the stream resumed after the drag (az 210)', (p) => +p.from > 0 && p.az === '210');
    await page.mouse.move(cx, cy);
    await page.mouse.down();
    for (let i = 1; i <= 5; i++) await page.mouse.move(cx + 10 * i, cy);
    await page.mouse.up();
    await dragWhilePlaying;
    const r1 = query((await resumed).url());
    check((await attr('preview-play', 'aria-pressed')) === 'true', `dragging while playing showed frames, and the release resumed the stream from ${r1.from} s with az ${r1.az}`);
    // Pausing at the very time the drag showed would reuse that frame from the browser's cache
    // and ask nothing, so let the stream move on first.
    await waitFor(async () => +(await tid('preview-time').inputValue()) > +r1.from + 0.1, 'the slider to move after the resume');
    const pausedFrame = previewReq('frame', 'a frame after Space paused', (p) => +p.t > +r1.from && +p.t < duration);
    await page.keyboard.press(' ');
    await pausedFrame;
    check((await attr('preview-play', 'aria-pressed')) === 'false', 'Space on the view paused it (a frame at the time reached)');
  }
  // The paper view: ink.png laid over the character's image, both in the input's frame.
  await waitFor(async () => (await imgLoaded('preview-ink')) && (await imgLoaded('preview-paper-image')), 'the paper view\'s images to load');
  const paperSizes = await page.evaluate(() => ['preview-paper-image', 'preview-ink'].map((id) => {
    const i = document.querySelector(`[data-testid="${id}"]`); return [i.naturalWidth, i.naturalHeight, i.getAttribute('src')];
  }));
  check(paperSizes.every(([w, hh]) => w === input.width && hh === input.height) && /\/ink\.png\?t=/.test(paperSizes[1][2]) && paperSizes[0][2] === `/api/characters/${charId}/image`,
    `the ink overlay and the character image load at the input's natural size (${paperSizes.map((x) => `${x[0]}x${x[1]}`).join(', ')}; input ${input.width}x${input.height})`);
  check((await tid('preview-ink').evaluate((i) => getComputedStyle(i).mixBlendMode)) === 'multiply', 'the ink multiplies over the image');
  await tid('preview-ink-only').check();
  await waitFor(async () => !(await tid('preview-paper-image').isVisible()) && (await tid('preview-ink').isVisible()), 'Ink only to hide the image');
  await tid('preview-ink-only').uncheck();
  await waitFor(() => tid('preview-paper-image').isVisible(), 'the image back');
  check(true, 'Ink only hides the character image and shows it again');
  noErrors('after the preview');
  const jobGets = [];
  const onJobRequest = (r) => {
    const u = new URL(r.url());
    if (r.method() === 'GET' && /^\/api\/jobs\/[0-9a-f]{16}(\/events)?$/.test(u.pathname)) jobGets.push(u.pathname);
  };
  page.on('request', onJobRequest);
  // While it runs the 3D view shows the live stream under a Live badge.
  await tid('preview-live').evaluate((b) => {
    window.__liveShown = !b.hidden;
    new MutationObserver(() => { if (!b.hidden) window.__liveShown = true; }).observe(b, { attributes: true, attributeFilter: ['hidden'] });
  });
  const liveReq = renderInfo.available ? previewReq('live', 'the live stream during dispatch') : null;
  await tid('dispatch-button').click();
  await waitFor(async () => ['running', 'paused', 'done'].includes(await attr('job-state', 'data-state')), 'the job to start');
  check(true, `Write dispatched (state ${await attr('job-state', 'data-state')})`);
  const final = await waitFor(async () => { const st = await attr('job-state', 'data-state'); return ['done', 'failed', 'cancelled'].includes(st) && st; }, 'the job to end', 60_000);
  check(final === 'done', `the job reached done (UI says "${await text('job-state')}"${final !== 'done' ? `, error "${await text('job-error')}"` : ''})`);
  check(/100\s*%/.test(await text('job-progress-text')), `progress shows 100% ("${await text('job-progress-text')}")`);
  check(await tid('dispatch-button').isDisabled(), 'Write is disabled once done');
  check(jobGets.includes(`/api/jobs/${jobId1}/events`), `the Write page opened the job's Server-Sent Events (${jobGets.join(', ') || 'no job GETs'})`);
  check(!jobGets.includes(`/api/jobs/${jobId1}`), `and did not poll GET /api/jobs/{id} while they worked (${jobGets.join(', ')})`);
  check((await attr('job-progress', 'data-follow')) === 'stopped', 'following stopped once the job was done');
  if (renderInfo.available) {
    const lq = query((await liveReq).url());
    check(lq.az === '210' && +lq.fps >= 1, `during dispatch the 3D view asked for the live stream (/live?fps=${lq.fps}&az=${lq.az})`);
    check(await page.evaluate(() => window.__liveShown), 'the Live badge was shown while the job ran');
    await waitFor(async () => (await attr('preview-view', 'data-mode')) === 'frame' && !(await tid('preview-live').isVisible()) && /\/frame\?/.test(await attr('preview-img', 'src')), 'the view back to frames once done');
    check(!(await tid('preview-play').isDisabled()) && +(await tid('preview-time').inputValue()) === +(await attr('preview-time', 'max')), 'once done: the badge gone, a frame of the end, the controls back');
  }

  // ---- the Machine panel: state and pose, jogs checked by the server, a refusal that offers
  // "Lift pen and park", the console
  await waitFor(async () => (await text('machine-write-state')) === 'Idle', 'the Machine panel to show Idle');
  check(/^J1 -?\d+\.\d{3}°, J2 .*J4 -?\d+\.\d{3}°$/.test(await text('machine-write-joints')), `it shows the joints where the job left them ("${await text('machine-write-joints')}")`);
  check(/up/.test(await text('machine-write-pen')), `the pen is up ("${await text('machine-write-pen')}")`);
  await tid('machine-write-park').click();
  await waitFor(async () => /Parked at home/.test(await text('machine-write-message')), 'Lift pen and park to end');
  check(/J1 0\.000°, J2 -60\.000°, J3 90\.000°, J4 -30\.000°/.test(await text('machine-write-joints')), `parked at home ("${await text('machine-write-joints')}")`);
  check(/built-in simulator/.test(await text('machine-write-declared')), `it says where the pose comes from ("${await text('machine-write-declared')}")`);
  await tid('machine-write-jog-joint').selectOption('1');
  await tid('machine-write-jog-step-deg').selectOption('5');
  await tid('machine-write-jog-plus').click();
  await waitFor(async () => /J1 5\.000°/.test(await text('machine-write-joints')), 'J1 jogged to 5°');
  await tid('machine-write-jog-minus').click();
  await waitFor(async () => /J1 0\.000°/.test(await text('machine-write-joints')), 'J1 jogged back to 0°');
  await tid('machine-write-jog-joint').selectOption('4');
  await tid('machine-write-jog-step-deg').selectOption('10');
  // Until the refusal: the message names joint 4 while a jog is on its way too.
  for (let i = 0; i < 8 && !/refusing the jog/.test(await text('machine-write-message')); i++) {
    const answered = page.waitForResponse((r) => /\/api\/controller\/jog$/.test(r.url()));
    await tid('machine-write-jog-plus').click();
    await answered;
  }
  // The answer can arrive before the page has shown it.
  await waitFor(async () => /refusing the jog/.test(await text('machine-write-message')), 'the jog past J4\'s limit to be refused');
  const refusal = await text('machine-write-message');
  check(/refusing the jog: .*joint 4.*45\.0/.test(refusal), `a jog past J4's limit is refused, naming it ("${refusal}")`);
  check(/J4 40\.000°/.test(await text('machine-write-joints')), `and the arm stayed at the last good step ("${await text('machine-write-joints')}")`);
  // The pen brought down onto the paper (by the API: 10 mm steps would take a while), then a
  // new job: the refusal offers to lift and park, which makes it writable again.
  const lower = await page.evaluate(async (tok) => {
    const s = await (await fetch('/api/controller/status')).json();
    const r = await fetch('/api/controller/jog', { method: 'POST', headers: { Authorization: `Bearer ${tok}`, 'Content-Type': 'application/json' },
      body: JSON.stringify({ board_mm: [0, 0, -s.tip.height_mm - 0.5], wait: true }) });
    return r.status;
  }, token);
  check(lower === 200, `the pen lowered onto the board (${lower})`);
  await tid('plan-button').click();
  await waitFor(async () => (await attr('job-state', 'data-state')) === 'planned', 'a job planned with the pen down');
  await tid('dispatch-button').click();
  await waitFor(() => tid('dispatch-refusal').isVisible(), 'the refusal');
  check((await attr('dispatch-refusal', 'data-remedy')) === 'park' && /through the board|near the board/.test(await text('refusal-message')),
    `the refusal says why and offers parking ("${await text('refusal-message')}")`);
  await tid('refusal-park').click();
  await waitFor(async () => /Parked at home/.test(await text('machine-write-message')), 'the arm parked');
  check(/J2 -60\.000°, J3 90\.000°, J4 -30\.000°/.test(await text('machine-write-joints')) && /up/.test(await text('machine-write-pen')), `parked at home, pen up ("${await text('machine-write-joints')}")`);
  check(!(await tid('dispatch-refusal').isVisible()), 'the refusal is gone');
  await tid('dispatch-button').click();
  const parkedFinal = await waitFor(async () => { const st = await attr('job-state', 'data-state'); return ['done', 'failed', 'cancelled'].includes(st) && st; }, 'the job after parking to end', 60_000);
  check(parkedFinal === 'done', `after parking the job is written (${parkedFinal})`);
  check(/stroke 5 of 5 · line (\d+) of \1/.test(await text('job-progress-text')), `the progress names the last stroke and line ("${await text('job-progress-text')}")`);
  check(/elapsed/.test(await text('job-time')), `the time is shown ("${await text('job-time')}")`);
  const parkedJob = await text('job-id');
  await waitFor(async () => (await tid(`job-row-${parkedJob}`).getAttribute('data-state')) === 'done' && (await tid('job-list').locator('tr[data-state="done"]').count()) >= 2, 'the earlier jobs listed, this one done');
  check(/stroke 5 of 5/.test(await tid(`job-row-${parkedJob}`).textContent()), `the job list shows how far it got ("${(await tid(`job-row-${parkedJob}`).textContent()).trim()}")`);
  await page.locator('[data-testid="machine-write-details"] details.console summary').click();
  await tid('machine-write-console-input').fill('$$');
  await tid('machine-write-console-input').press('Enter');
  await waitFor(async () => /\$110=/.test(await text('machine-write-console-log')), 'the console to show $$');
  await tid('machine-write-console-input').fill('G1 X10 F100');
  await tid('machine-write-console-input').press('Enter');
  await waitFor(async () => /! the console sends \$ commands/.test(await text('machine-write-console-log')), 'the console to refuse a motion line');
  // The refusals (409 jog and dispatch, 400 console) are logged by the browser as failed loads:
  // expected here, and only these.
  for (let i = consoleErrors.length - 1; i >= 0; i--) {
    if (/status of 40[09]/.test(consoleErrors[i].text) && /\/api\/(controller\/(jog|console)|jobs\/[0-9a-f]{16}\/dispatch)$/.test(consoleErrors[i].url)) consoleErrors.splice(i, 1);
  }
  noErrors('on the Machine panel');

  // ---- the same with the event stream broken: the page falls back on polling
  await page.route('**/api/jobs/*/events', (route) => route.abort());
  jobGets.length = 0;
  await tid('plan-button').click();
  await waitFor(async () => (await text('job-id')) !== jobId1 && (await attr('job-state', 'data-state')) === 'planned', 'a second job planned');
  const jobId2 = await text('job-id');
  await waitFor(() => tid('dispatch-button').isEnabled(), 'Write enabled for the second job');
  await tid('dispatch-button').click();
  const final2 = await waitFor(async () => { const st = await attr('job-state', 'data-state'); return ['done', 'failed', 'cancelled'].includes(st) && st; }, 'the second job to end (by polling)', 60_000);
  check(final2 === 'done', `with the events refused, the job still reached done on the page (${final2})`);
  check(jobGets.includes(`/api/jobs/${jobId2}/events`) && jobGets.filter((x) => x === `/api/jobs/${jobId2}`).length >= 1,
    `it tried the events, then polled GET /api/jobs/{id} (${jobGets.length} GETs)`);
  await page.unroute('**/api/jobs/*/events');
  page.off('request', onJobRequest);
  // The refused stream is logged as a console error by the browser: expected here, and only here.
  for (let i = consoleErrors.length - 1; i >= 0; i--) if (/\/api\/jobs\/[0-9a-f]{16}\/events$/.test(consoleErrors[i].url) || /ERR_FAILED/.test(consoleErrors[i].text)) consoleErrors.splice(i, 1);
  noErrors('after the polling fallback');

  // ---- reopening the job without the layout kept in the browser: the cell comes from board.cells
  await page.evaluate(() => localStorage.removeItem('shufa.jobLayouts'));
  await page.reload({ waitUntil: 'load' });
  await waitFor(async () => (await attr('job-state', 'data-state')) === 'done', 'the reopened job shows done');
  await waitFor(async () => (await tid('board-svg').locator('[data-testid^="board-stroke-"]').count()) === 5, 'the reopened board draws 5 strokes');
  const cellsAgain = await tid('board-svg').evaluate((svg) => [...svg.querySelectorAll('.cell-label')].map((t) => t.textContent));
  check(cellsAgain.length === 1 && cellsAgain[0].startsWith('(0, 0) mm · 80 mm'), `reopened, the board draws the server's cell, not a guess ("${cellsAgain.join(' | ')}")`);
  noErrors('after reopening the job');

  // ---- the Preview without a renderer: a second real server whose EGL finds no driver (as a
  // machine without Mesa's EGL), then a frame of that server answering 503
  {
    const noEgl = await startServer({ __EGL_VENDOR_LIBRARY_FILENAMES: '/nonexistent.json', __EGL_VENDOR_LIBRARY_DIRS: '/nonexistent' });
    const render2 = await (await fetch(`${noEgl.base}/api/render`)).json();
    check(render2.available === false && /EGL/.test(render2.error || ''), `GET /api/render on the server without EGL: unavailable (${render2.error})`);
    const form = new FormData();
    form.append('image', new Blob([fs.readFileSync(SAMPLE)], { type: 'image/png' }), 'yong.png');
    const uploaded = await fetch(`${noEgl.base}/api/characters`, { method: 'POST', headers: { Authorization: `Bearer ${noEgl.token}` }, body: form });
    check(uploaded.status === 201, `uploaded 永 there (${uploaded.status})`);
    const planned2 = await fetch(`${noEgl.base}/api/jobs`, {
      method: 'POST', headers: { Authorization: `Bearer ${noEgl.token}`, 'Content-Type': 'application/json' },
      body: JSON.stringify({ character: (await uploaded.json()).id }),
    });
    check(planned2.status === 201, `planned a job there (${planned2.status})`);
    const jobNoEgl = (await planned2.json()).id;
    const frame503 = await fetch(`${noEgl.base}/api/jobs/${jobNoEgl}/frame?t=1`);
    const frameBody = await frame503.json();
    check(frame503.status === 503 && /EGL/.test(frameBody.error || ''), `a frame there answers 503 naming EGL (${frame503.status}: ${frameBody.error})`);

    const page2 = await context.newPage();
    page2.setDefaultTimeout(T);
    const errors2 = [];
    page2.on('pageerror', (e) => errors2.push(e.message));
    const asked3d = [];
    page2.on('request', (r) => { if (/\/api\/jobs\/[0-9a-f]{16}\/(frame|stream|live)$/.test(new URL(r.url()).pathname)) asked3d.push(r.url()); });
    const tid2 = (id) => page2.locator(`[data-testid="${id}"]`);
    await page2.goto(`${noEgl.base}/#/write/${jobNoEgl}`, { waitUntil: 'load' });
    await waitFor(() => tid2('preview-notice').isVisible(), 'the no-3D notice on a page whose server has no renderer');
    const notice = (await tid2('preview-notice').textContent()).trim();
    check(notice.includes(render2.error), `the notice gives the server's reason ("${notice}")`);
    check(!(await tid2('preview-view').isVisible()) && !(await tid2('preview-play').isVisible()), 'the 3D view and Play are hidden');
    await waitFor(async () => (await tid2('board-svg').locator('[data-testid^="board-stroke-"]').count()) === 5, 'the board on that page');
    check(await tid2('board-svg').isVisible(), 'the 2D board view remains as the preview');
    await waitFor(() => tid2('preview-ink').evaluate((i) => i.complete && i.naturalWidth === i.ownerDocument.querySelector('[data-testid="preview-paper-image"]').naturalWidth && i.naturalWidth > 0), 'the paper view without a renderer');
    check(true, 'the paper view still works');
    check(asked3d.length === 0, `no 3D frame or stream was asked for (${asked3d.join(', ') || 'none'})`);
    // A renderer that goes away after /api/render said it was there: the page believes the
    // answer (the one thing altered here), asks the real server for a frame, gets its 503.
    await page2.route('**/api/render', (route) => route.fulfill({ json: { available: true, renderer: 'gone soon' } }));
    await page2.reload({ waitUntil: 'load' });
    await waitFor(async () => (await tid2('preview-notice').isVisible()) && /EGL/.test(await tid2('preview-notice').textContent()) && !(await tid2('preview-view').isVisible()), 'the notice after a frame answered 503');
    check(asked3d.some((u) => /\/frame/.test(u)), `the page asked the real server for a frame (${asked3d.length} asked)`);
    check(true, `a frame answering 503 hides the 3D view too ("${(await tid2('preview-notice').textContent()).trim()}")`);
    check(errors2.length === 0, `no page errors there${errors2.length ? `: ${errors2.join(' | ')}` : ''}`);
    await page2.close();
  }

  // ---- STOP
  const stopped = page.waitForResponse((r) => r.request().method() === 'POST' && r.url().endsWith('/api/stop'));
  await tid('stop-button').click();
  const sres = await stopped;
  check(sres.status() === 200, `STOP sent POST /api/stop -> ${sres.status()}`);
  await waitFor(async () => /STOP sent/.test(await text('status-message')), 'the status line to report STOP');
  check(true, `the UI reports STOP ("${await text('status-message')}")`);
  check(!(await tid('error-banner').isVisible()), 'no error banner');
  noErrors('after STOP');

  const auth = { Authorization: `Bearer ${token}` };
  const getJson = async (p) => { const r = await fetch(`${base}${p}`); if (!r.ok) throw new CheckFailed(`GET ${p} -> ${r.status} ${await r.text()}`); return r.json(); };
  const putJson = async (p, body) => {
    const r = await fetch(`${base}${p}`, { method: 'PUT', headers: { ...auth, 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
    if (!r.ok) throw new CheckFailed(`PUT ${p} -> ${r.status} ${await r.text()}`);
    return r.json();
  };

  // ---- Settings: the built-in controller, saving it, and the connection test
  await tid('nav-settings').click();
  await waitFor(() => tid('page-settings').isVisible(), 'the Settings page');
  check(/#\/settings$/.test(page.url()), 'the URL is #/settings');
  await waitFor(async () => (await text('controller-kind')) === 'built-in simulator', 'Settings shows the built-in controller');
  check((await tid('controller-url').inputValue()) === 'builtin', `the URL field says builtin ("${await tid('controller-url').inputValue()}")`);
  check(/^tcp:\/\//.test(await text('controller-current-url')), `the simulator's address is shown ("${await text('controller-current-url')}")`);
  const putCtl = page.waitForResponse((r) => r.request().method() === 'PUT' && r.url().endsWith('/api/controller'));
  await tid('controller-use-builtin').click();
  const putCtlRes = await putCtl;
  check(putCtlRes.status() === 200 && (await putCtlRes.request().postDataJSON()).url === 'builtin', `"Use the built-in simulator" sent PUT /api/controller {"url": "builtin"} -> ${putCtlRes.status()}`);
  const testCtl = page.waitForResponse((r) => r.request().method() === 'POST' && r.url().endsWith('/api/controller/test'));
  await tid('controller-test').click();
  check((await testCtl).status() === 200, 'Test connection sent POST /api/controller/test');
  await waitFor(async () => ['ok', 'fail'].includes(await attr('controller-test-result', 'data-state')), 'the test result');
  check((await attr('controller-test-result', 'data-state')) === 'ok', `the connection test is ok ("${await text('controller-test-result')}")`);
  check(/^(?!—).+/.test(await text('test-build')), `it shows the firmware build ("${await text('test-build')}")`);
  check(/^\d+ bytes$/.test(await text('test-rx-buffer')), `it shows the rx buffer ("${await text('test-rx-buffer')}")`);
  check(/^[A-Z][a-z]+/.test(await text('test-state')), `it shows the state ("${await text('test-state')}")`);
  check(/^J1 -?\d/.test(await text('test-position')), `it shows the position ("${await text('test-position')}")`);
  // Arm files: add one of our own (the paper's arm, base limited), see it listed, delete it.
  await waitFor(async () => (await tid('arm-list').locator('[data-name="paper-4dof"]').count()) === 1, 'the built-in arm listed');
  const paperArm = JSON.parse(fs.readFileSync(path.join(ROOT, 'assets', 'arms', 'paper-4dof.json'), 'utf8'));
  paperArm.joints[0].max_deg = 100;
  await tid('arm-file').setInputFiles({ name: 'ui arm.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(paperArm)) });
  const postArm = page.waitForResponse((r) => r.request().method() === 'POST' && r.url().endsWith('/api/arms'));
  await tid('arm-upload').click();
  const postArmRes = await postArm;
  check(postArmRes.status() === 201 && (await postArmRes.request().postDataJSON()).name === 'ui-arm', `Add arm sent POST /api/arms named after the file ("ui-arm") -> ${postArmRes.status()}`);
  const ownArm = tid('arm-list').locator('[data-name="ui-arm"]');
  await waitFor(async () => (await ownArm.count()) === 1, 'the new arm listed');
  check((await ownArm.getAttribute('data-builtin')) === 'false' && /J1 -120…100°/.test(await ownArm.textContent()), `it is listed as ours with its limits ("${(await ownArm.textContent()).trim()}")`);
  const armsOver = await getJson('/api/arms');
  check(armsOver.arms.some((a) => a.name === 'ui-arm' && !a.builtin), 'GET /api/arms has it');
  page.once('dialog', (d) => d.accept());
  await ownArm.getByTestId('arm-delete').click();
  await waitFor(async () => (await ownArm.count()) === 0, 'the arm gone from the list');
  check(!(await getJson('/api/arms')).arms.some((a) => a.name === 'ui-arm'), 'GET /api/arms no longer has it');
  noErrors('on Settings');

  // ---- Gestures: record one stroke with the mouse, see it stored with 15 points, delete it
  await tid('nav-gestures').click();
  await waitFor(() => tid('page-gestures').isVisible(), 'the Gestures page');
  await tid('gesture-style-input').fill('ui-test');
  await tid('gesture-style-input').press('Tab');
  await waitFor(async () => /No gestures recorded for ui-test/.test(await text('gesture-list')), 'the empty gesture list of the new style ui-test');
  await tid('gesture-set-horizontal').click();
  check((await tid('gesture-type-select').inputValue()) === '横' && (await attr('gesture-set-horizontal', 'aria-pressed')) === 'true', 'the horizontal button chose 横');
  const box = await tid('gesture-canvas').boundingBox();
  check(box && box.width > 200 && Math.abs(box.width - box.height) < 1, `the drawing area is a square (${box && `${box.width}x${box.height}`})`);
  check((await tid('gesture-canvas').evaluate((c) => getComputedStyle(c).touchAction)) === 'none', 'the drawing area has touch-action: none');
  await page.mouse.move(box.x + box.width * 0.2, box.y + box.height * 0.45);
  await page.mouse.down();
  for (let i = 1; i <= 24; i++) await page.mouse.move(box.x + box.width * (0.2 + 0.6 * i / 24), box.y + box.height * (0.45 + 0.06 * Math.sin(Math.PI * i / 24)));
  await page.mouse.up();
  await waitFor(async () => (await attr('gesture-record-status', 'data-state')) === 'recorded', 'the stroke recorded');
  const samples = +(await attr('gesture-canvas', 'data-samples'));
  check(samples >= 26, `the recording has the down, every move and the up (${samples} samples)`);
  // What the page hands to fetch (the browser does not expose a multipart body with a file to
  // the test): the form's fields, the file's name and text.
  await page.evaluate(() => {
    const orig = window.fetch;
    window.__forms = [];
    window.fetch = async (url, opts = {}) => {
      if (opts.body instanceof FormData) {
        const fields = {};
        for (const [k, v] of opts.body.entries()) fields[k] = v instanceof Blob ? { filename: v.name, text: await v.text() } : v;
        window.__forms.push({ url: String(url), method: opts.method, fields });
      }
      return orig(url, opts);
    };
  });
  const formCount = () => page.evaluate(() => window.__forms.length);
  const lastForm = () => page.evaluate(() => window.__forms[window.__forms.length - 1] || null);
  const upReq = page.waitForRequest((r) => r.method() === 'POST' && new URL(r.url()).pathname === '/api/gestures');
  const upRes = page.waitForResponse((r) => r.request().method() === 'POST' && new URL(r.url()).pathname === '/api/gestures');
  await tid('gesture-upload').click();
  await waitFor(async () => (await formCount()) === 1, 'the page to send a form');
  check(/^multipart\/form-data; boundary=/.test((await upReq).headers()['content-type'] || ''), 'the upload is multipart/form-data');
  const upForm = await lastForm();
  const field = (name) => (upForm && typeof upForm.fields[name] === 'string' ? upForm.fields[name] : null);
  const recFile = upForm && upForm.fields.file;
  check(!!recFile && recFile.filename === 'recording.json', `the file field is recording.json (${recFile && recFile.filename})`);
  const recJson = [null, recFile.text];
  const rec = JSON.parse(recJson[1]);
  const evs = rec.events || [];
  check(evs.length === samples && evs[0].type === 'pointerdown' && evs[evs.length - 1].type === 'pointerup' && evs.slice(1, -1).every((e) => e.type === 'pointermove'),
    `the recording runs pointerdown, ${evs.length - 2} pointermoves, pointerup`);
  check(evs.every((e) => ['pointerType', 'pointerId', 't', 'x', 'y', 'pressure', 'tiltX', 'tiltY'].every((k) => k in e)) && evs[0].pointerType === 'mouse',
    'every event has type, pointerType (mouse), pointerId, t, x, y, pressure, tiltX, tiltY');
  check(Math.abs(evs[0].x - box.width * 0.2) < 2 && Math.abs(evs[evs.length - 1].x - box.width * 0.8) < 2, `x is in canvas CSS pixels (${evs[0].x} .. ${evs[evs.length - 1].x} of ${box.width})`);
  check(evs.every((e, i) => i === 0 || e.t >= evs[i - 1].t), 't never goes back');
  check(field('style') === 'ui-test' && field('type') === '横', `style=${field('style')}, type=${field('type')}`);
  check(Math.abs(+field('extent') - box.width) < 0.5, `extent=${field('extent')} is the canvas's CSS size (${box.width})`);
  const upR = await upRes;
  check(upR.status() === 201, `POST /api/gestures -> ${upR.status()}`);
  const stored = await upR.json();
  check(Array.isArray(stored.points) && stored.points.length === 15, `the server answered 15 points (${stored.points && stored.points.length})`);
  await waitFor(async () => (await attr('gesture-result', 'data-points')) === '15', 'the page shows the 15-point representation');
  check((await tid('gesture-result-shape').locator('circle').count()) === 15, 'the result draws 15 points');
  const gid = stored.id;
  check(/^[0-9a-f]{16}$/.test(gid || ''), `the answer names the gesture (id ${gid})`);
  await waitFor(async () => (await tid(`gesture-${gid}`).count()) === 1, 'the new gesture in the list');
  check((await attr(`gesture-${gid}`, 'data-points')) === '15' && (await tid(`gesture-${gid}-shape`).locator('circle').count()) === 15, 'it is listed with its 15 points drawn');
  check((await attr(`gesture-${gid}`, 'data-current')) === 'true' && (await tid(`gesture-${gid}-current`).isVisible()), 'it is marked current');
  const listed = (await getJson('/api/gestures?style=ui-test')).gestures;
  check(listed.length === 1 && listed[0].id === gid && listed[0].points.length === 15 && listed[0].type === '横' && listed[0].current === true,
    `GET /api/gestures?style=ui-test: ${listed.map((g) => `${g.id} ${g.type} ${g.points.length} pts current=${g.current}`).join('; ')}`);
  await waitFor(async () => (await tid('style-strokes').locator('[data-type="横"]').count()) === 1, "the style's strokes list its 横");
  check(/Your style/.test(await text('style-info')), `the style is shown as the user's ("${await text('style-info')}")`);
  const delRes = page.waitForResponse((r) => r.request().method() === 'DELETE' && r.url().endsWith(`/api/gestures/${gid}`));
  await tid(`gesture-${gid}-delete`).click();
  check((await delRes).status() === 200, 'Delete sent DELETE /api/gestures/{id}');
  await waitFor(async () => (await tid(`gesture-${gid}`).count()) === 0, 'the gesture gone from the list');
  check(!(await getJson('/api/gestures?style=ui-test')).gestures.some((g) => g.id === gid), 'GET /api/gestures no longer lists it');

  // A pen stroke (dispatched PointerEvents, with pressure and tilt), type chosen with key 2.
  await page.keyboard.press('2');
  check((await tid('gesture-type-select').inputValue()) === '竖', 'key 2 chose 竖');
  await tid('gesture-canvas').evaluate(async (c) => {
    const r = c.getBoundingClientRect();
    const tick = () => new Promise((res) => setTimeout(res, 4)); // a pen reports every few ms
    const fire = (type, i, p) => c.dispatchEvent(new PointerEvent(type, {
      pointerId: 7, pointerType: 'pen', isPrimary: true, bubbles: true, cancelable: true, button: 0, buttons: type === 'pointerup' ? 0 : 1,
      clientX: r.left + r.width * 0.5, clientY: r.top + r.height * (0.2 + 0.6 * i / 20), pressure: p, tiltX: 15, tiltY: -5,
    }));
    fire('pointerdown', 0, 0.2);
    for (let i = 1; i <= 20; i++) { await tick(); fire('pointermove', i, 0.2 + 0.03 * i); }
    await tick();
    fire('pointerup', 20, 0);
  });
  await waitFor(async () => (await attr('gesture-record-status', 'data-state')) === 'recorded', 'the pen stroke recorded');
  const penRes = page.waitForResponse((r) => r.request().method() === 'POST' && new URL(r.url()).pathname === '/api/gestures');
  await tid('gesture-upload').click();
  await waitFor(async () => (await formCount()) === 2, 'the page to send the pen stroke');
  const penForm = await lastForm();
  const penEvs = JSON.parse(penForm.fields.file.text).events;
  check(penForm.fields.file.filename === 'recording.json' && penForm.fields.type === '竖', 'the pen stroke goes as recording.json, type 竖');
  check(penEvs.length === 22 && penEvs[0].pointerType === 'pen' && penEvs[0].pointerId === 7 && Math.max(...penEvs.map((e) => e.pressure)) > 0.7 && penEvs[1].tiltX === 15 && penEvs[1].tiltY === -5,
    `the pen's pressure and tilt are recorded (${penEvs.length} events, pressure up to ${Math.max(...penEvs.map((e) => e.pressure))})`);
  const penR = await penRes;
  check(penR.status() === 201, `the pen stroke saved -> ${penR.status()}${penR.status() !== 201 ? ` ${await penR.text()}` : ""}`);
  const penId = (await penR.json()).id;
  await waitFor(async () => (await tid(`gesture-${penId}`).count()) === 1 && (await attr(`gesture-${penId}`, 'data-type')) === '竖', 'the pen stroke listed as 竖');
  noErrors('on Gestures');

  // ---- Label: more characters, teacher labels of two types over HTTP, then the work list
  const ids = [charId];
  for (let i = 0; i < 3; i++) {
    const form = new FormData();
    form.append('image', new Blob([fs.readFileSync(SAMPLE)], { type: 'image/png' }), 'yong.png');
    const r = await fetch(`${base}/api/characters`, { method: 'POST', headers: auth, body: form });
    check(r.status === 201, `uploaded character ${i + 2} over HTTP`);
    ids.push((await r.json()).id);
  }
  for (const id of ids.slice(1)) {
    for (let k = 0; k < 4; k++) await putJson(`/api/characters/${id}/strokes/${k}/label`, { type: k % 2 ? '竖' : '横', teacher: 'HTTP' });
  }
  await tid('nav-label').click();
  await waitFor(() => tid('page-label').isVisible(), 'the Label page');
  await waitFor(async () => (await attr('labeling-progress-text', 'data-total')) === '20', 'the work list counts 20 strokes');
  const before = +(await attr('labeling-progress-text', 'data-labelled'));
  check(before === 13, `13 of them labelled (1 in Decompose, 12 over HTTP): "${await text('labeling-progress-text')}"`);
  check(/13 \/ 20/.test(await text('labeling-progress-text')) && +(await tid('labeling-progress').evaluate((p) => p.value)) === 13, 'the progress text and bar say 13 / 20');
  check((await tid('labeling-teacher').inputValue()) === 'UI Test', 'the teacher name is the one typed on Decompose');
  const work = await getJson('/api/labeling?limit=50');
  check(work.total === 20 && work.labelled === 13 && work.next.length === 7, `GET /api/labeling: ${work.labelled} / ${work.total}, ${work.next.length} to do`);
  const first = work.next[0];
  await waitFor(async () => (await attr('labeling-view', 'data-character')) === first.character && (await attr('labeling-view', 'data-index')) === String(first.index), 'the page shows the least confident stroke first');
  check(await tid('labeling-svg').isVisible(), 'the stroke is drawn');
  await waitFor(async () => (await attr('labeling-mask', 'href')) === first.mask && (await attr('labeling-photo', 'href')) === first.image, 'its mask over its character image');
  check((await text('labeling-type')) === (first.type || 'unknown'), `the classifier's type is shown (${await text('labeling-type')})`);
  check(first.type, `the classifier gave it a type (${first.type}), so Undo has one to restore`);
  const taxonomy = await getJson('/api/taxonomy');
  const offered = await page.locator('[data-testid^="labeling-type-"]').evaluateAll((bs) => bs.map((b) => b.dataset.type));
  check(JSON.stringify(offered) === JSON.stringify(taxonomy.types.map((t) => t.name)) && offered.includes('点2'),
    `the type picker offers the server's ${taxonomy.types.length} types, 点2 among them (${offered.length} offered)`);
  await tid('labeling-current').click(); // not in a field
  const put2 = page.waitForResponse((r) => r.request().method() === 'PUT' && r.url().endsWith(`/api/characters/${first.character}/strokes/${first.index}/label`));
  await page.keyboard.press('2');
  const put2Res = await put2;
  check(put2Res.status() === 200 && put2Res.request().postDataJSON().type === '竖' && put2Res.request().postDataJSON().teacher === 'UI Test', 'key 2 sent {"type": "竖", "teacher": "UI Test"}');
  await waitFor(async () => +(await attr('labeling-progress-text', 'data-labelled')) === before + 1, 'the labelled count to go up by one');
  check(/14 \/ 20/.test(await text('labeling-progress-text')), `the page says 14 / 20 ("${await text('labeling-progress-text')}")`);
  const afterLabel = (await getJson(`/api/characters/${first.character}`)).strokes[first.index].teacher;
  check(afterLabel && afterLabel.type === '竖' && afterLabel.teacher === 'UI Test', `the label reads back over HTTP (${JSON.stringify(afterLabel)})`);
  check((await getJson('/api/labeling')).labelled === 14, 'GET /api/labeling counts 14');
  const second = work.next[1];
  await waitFor(async () => (await attr('labeling-view', 'data-character')) === second.character && (await attr('labeling-view', 'data-index')) === String(second.index), 'the page moved on to the next stroke');
  // Undo: the stroke gets the classifier's type back and is shown again.
  const putU = page.waitForResponse((r) => r.request().method() === 'PUT' && r.url().endsWith(`/api/characters/${first.character}/strokes/${first.index}/label`));
  await page.keyboard.press('Control+z');
  check((await putU).request().postDataJSON().type === first.type, `Ctrl+Z re-sent the classifier's type (${first.type})`);
  await waitFor(async () => (await attr('labeling-view', 'data-character')) === first.character && (await attr('labeling-view', 'data-index')) === String(first.index), 'Undo shows that stroke again');
  await waitFor(async () => ((await getJson(`/api/characters/${first.character}`)).strokes[first.index].teacher || {}).type === first.type, 'over HTTP the stroke is back to the classifier type');
  // Label it again (key 1): the count stays 14 (it was counted once), then Skip leaves the count alone.
  const put1 = page.waitForResponse((r) => r.request().method() === 'PUT' && r.url().endsWith(`/api/characters/${first.character}/strokes/${first.index}/label`));
  await page.keyboard.press('1');
  check((await put1).request().postDataJSON().type === '横', 'key 1 re-labelled it 横');
  await waitFor(async () => (await attr('labeling-view', 'data-index')) === String(second.index) && (await attr('labeling-view', 'data-character')) === second.character, 'on to the next stroke again');
  check(+(await attr('labeling-progress-text', 'data-labelled')) === 14, 'still 14 labelled');
  await tid('labeling-skip').click();
  await waitFor(async () => !((await attr('labeling-view', 'data-character')) === second.character && (await attr('labeling-view', 'data-index')) === String(second.index)), 'Skip moved on');
  check(+(await attr('labeling-progress-text', 'data-labelled')) === 14 && (await getJson('/api/labeling')).labelled === 14, 'Skip labels nothing');
  noErrors('on Label');

  // ---- Train: teacher labels only (base none), 2 folds; follow it to done; the confusion matrix; activate
  // Cross-validation splits by character, by a hash of the id (core::foldOf, FNV-1a), so with
  // few characters one fold may get them all. Add labelled characters until each fold of 2 has
  // a character and each fold's complement both types: then both folds are trained.
  const foldOf = (c, k) => { let hh = 2166136261; for (const b of Buffer.from(c, 'utf8')) hh = Math.imul(hh ^ b, 16777619) >>> 0; return hh % k; };
  let extra = 0;
  for (;;) {
    const ds = await getJson('/api/datasets/teacher?format=json');
    const types = [new Set(), new Set()]; const chars = [new Set(), new Set()];
    for (const st of ds.strokes) { const f = foldOf(st.character, 2); types[f].add(st.type); chars[f].add(st.character); }
    if (chars[0].size && chars[1].size && types[0].size >= 2 && types[1].size >= 2) break;
    check(extra < 12, `a labelled character in each of the 2 folds after ${extra} more`);
    const form = new FormData();
    form.append('image', new Blob([fs.readFileSync(SAMPLE)], { type: 'image/png' }), 'yong.png');
    const r = await fetch(`${base}/api/characters`, { method: 'POST', headers: auth, body: form });
    const id = (await r.json()).id;
    await putJson(`/api/characters/${id}/strokes/0/label`, { type: '横', teacher: 'HTTP' });
    await putJson(`/api/characters/${id}/strokes/1/label`, { type: '竖', teacher: 'HTTP' });
    extra++;
  }
  const teacherStrokes = 14 + 2 * extra;
  check((await getJson('/api/datasets')).datasets.find((d) => d.id === 'teacher').strokes === teacherStrokes, `the teacher dataset holds ${teacherStrokes} strokes (${extra} characters added for the folds)`);
  await tid('nav-train').click();
  await waitFor(() => tid('page-train').isVisible(), 'the Train page');
  await waitFor(async () => (await tid('train-dataset-teacher').count()) === 1, 'the teacher dataset offered');
  check(await tid('train-dataset-teacher').isChecked(), 'teacher labels are chosen by default');
  await waitFor(async () => (await attr('model-default', 'data-active')) === 'true', 'the build model listed as active');
  await tid('train-name').fill('ui test model');
  await tid('train-base-none').check();
  await tid('train-labels-full').check();
  await tid('train-folds').fill('2');
  const modelGets = [];
  const onModelRequest = (r) => { const u = new URL(r.url()); if (r.method() === 'GET' && /^\/api\/models\/[0-9a-f]{16}(\/events)?$/.test(u.pathname)) modelGets.push(u.pathname); };
  page.on('request', onModelRequest);
  const postModel = page.waitForResponse((r) => r.request().method() === 'POST' && new URL(r.url()).pathname === '/api/models');
  await tid('train-submit').click();
  const pm = await postModel;
  const sent = pm.request().postDataJSON();
  check(pm.status() === 202, `Train sent POST /api/models -> ${pm.status()}`);
  check(sent.base === 'none' && sent.folds === 2 && sent.labels === 'full' && sent.c === 32 && sent.gamma === 16 && JSON.stringify(sent.datasets) === '["teacher"]' && sent.name === 'ui test model',
    `with ${JSON.stringify(sent)}`);
  const mid = (await pm.json()).id;
  check(/^[0-9a-f]{16}$/.test(mid || ''), `the model id ${mid}`);
  await waitFor(async () => (await text('train-model-id')) === mid, 'the page shows the model');
  const mfinal = await waitFor(async () => { const st = await attr('train-state', 'data-state'); return ['done', 'failed', 'cancelled'].includes(st) && st; }, 'training to end', 60_000);
  check(mfinal === 'done', `training reached done (${mfinal}${mfinal !== 'done' ? `: ${await text('train-error')}` : ''})`);
  check(+(await tid('train-progress').evaluate((p) => p.value)) === 1 && /^100%/.test(await text('train-stage')), `progress 100% ("${await text('train-stage')}")`);
  check(/^took \d+:\d\d$/.test(await text('train-time')), `the training time is shown ("${await text('train-time')}")`);
  check(modelGets.includes(`/api/models/${mid}/events`) && !modelGets.includes(`/api/models/${mid}`), `followed by its Server-Sent Events, not polling (${modelGets.join(', ')})`);
  page.off('request', onModelRequest);
  const trained = await getJson(`/api/models/${mid}`);
  check(trained.state === 'done' && trained.cv && trained.cv.confusion && trained.cv.confusion.classes.length >= 2, `GET /api/models/{id}: ${trained.state}, classes ${trained.cv && trained.cv.confusion && trained.cv.confusion.classes.join(" ")}${trained.cv ? "" : `, cv null: ${JSON.stringify(trained.cv_error ?? trained.error)}`}`);
  check((await text('train-accuracy')).startsWith(`${(Math.round(trained.cv.accuracy * 1000) / 10).toFixed(1)}%`), `CV accuracy shown ("${await text('train-accuracy')}", server ${trained.cv.accuracy})`);
  await waitFor(() => tid('train-confusion').isVisible(), 'the confusion matrix table');
  const table = await tid('train-confusion').evaluate((t) => ({
    caption: t.caption ? t.caption.textContent : '',
    cols: [...t.querySelectorAll('thead th[scope="col"]')].map((x) => x.textContent),
    rows: [...t.querySelectorAll('tbody th[scope="row"]')].map((x) => x.textContent),
    cells: [...t.querySelectorAll('tbody tr')].map((tr) => [...tr.querySelectorAll('td')].map((td) => +td.textContent)),
    diag: [...t.querySelectorAll('tbody tr')].map((tr, r) => [...tr.querySelectorAll('td')].findIndex((td) => td.classList.contains('diag')) === r),
  }));
  const cls = trained.cv.confusion.classes;
  check(/rows are the true type, columns the predicted/.test(table.caption) && JSON.stringify(table.cols) === JSON.stringify(cls) && JSON.stringify(table.rows) === JSON.stringify(cls),
    `the table's columns and rows are the classes (${table.cols.join(' ')})`);
  check(JSON.stringify(table.cells) === JSON.stringify(trained.cv.confusion.counts), `its cells are the server's counts (${JSON.stringify(table.cells)})`);
  check(table.diag.length === cls.length && table.diag.every(Boolean), 'the diagonal cells are highlighted');
  await waitFor(async () => (await tid(`model-${mid}`).count()) === 1, 'the model in the list');
  check((await attr(`model-${mid}`, 'data-active')) === 'false', 'not active yet');
  const actRes = page.waitForResponse((r) => r.request().method() === 'POST' && r.url().endsWith(`/api/models/${mid}/activate`));
  await tid(`model-${mid}-activate`).click();
  check((await actRes).status() === 200, 'Activate sent POST /api/models/{id}/activate');
  await waitFor(async () => (await attr(`model-${mid}`, 'data-active')) === 'true', 'the model marked active');
  check(await tid(`model-${mid}-active`).isVisible() && (await attr('model-default', 'data-active')) === 'false', 'it has the active mark, the build model lost it');
  check((await getJson('/api/models')).active === mid, 'GET /api/models: it is active');
  const actDefault = page.waitForResponse((r) => r.request().method() === 'POST' && r.url().endsWith('/api/models/default/activate'));
  await tid('model-default-activate').click();
  check((await actDefault).status() === 200, "the build's model activated again");
  await waitFor(async () => (await attr('model-default', 'data-active')) === 'true', 'default marked active again');
  check((await getJson('/api/models')).active === 'default', 'GET /api/models: default active');

  // ---- datasets: export the teacher labels (download link), import them back
  const dl = page.waitForEvent('download');
  await tid('dataset-teacher-libsvm').click();
  const download = await dl;
  const libsvm = fs.readFileSync(await download.path(), 'utf8').trim().split('\n');
  check(libsvm.length === teacherStrokes && libsvm.every((l) => /^\d+( \d+:\S+){1,28}$/.test(l)), `the libsvm download has ${teacherStrokes} strokes of at most 28 features (${libsvm.length} lines, ${download.suggestedFilename()})`);
  const exported = await (await fetch(`${base}${await attr('dataset-teacher-json', 'href')}`)).text();
  check(JSON.parse(exported).strokes.length === teacherStrokes, `the JSON export link serves the ${teacherStrokes} strokes`);
  await tid('dataset-import-file').setInputFiles({ name: 'teacher.json', mimeType: 'application/json', buffer: Buffer.from(exported) });
  await tid('dataset-import-name').fill('ui import');
  const impRes = page.waitForResponse((r) => r.request().method() === 'POST' && new URL(r.url()).pathname === '/api/datasets');
  await tid('dataset-import-button').click();
  const imp = await impRes;
  check(imp.status() === 201, `Import sent POST /api/datasets -> ${imp.status()}`);
  const impId = (await imp.json()).id;
  await waitFor(async () => (await tid(`dataset-${impId}`).count()) === 1 && (await tid(`train-dataset-${impId}`).count()) === 1, 'the imported dataset listed and offered for training');
  check(/ui import/.test(await text(`dataset-${impId}`)) && new RegExp(`\\b${teacherStrokes} strokes`).test(await text(`dataset-${impId}`)), `listed as "${await text(`dataset-${impId}`)}"`);
  check(!(await tid('error-banner').isVisible()), `no error banner at the end${(await tid('error-banner').isVisible()) ? ` ("${await text('error-text')}")` : ''}`);

  // ---- layout: a tablet in landscape and in portrait, every page without sideways scrolling
  for (const [w, hgt] of [[1024, 768], [820, 1180]]) {
    await page.setViewportSize({ width: w, height: hgt });
    for (const name of ['decompose', 'write', 'label', 'gestures', 'train', 'settings']) {
      await tid(`nav-${name}`).click();
      await waitFor(() => tid(`page-${name}`).isVisible(), `the ${name} page at ${w}x${hgt}`);
      const [sw, cw] = await page.evaluate(() => [document.documentElement.scrollWidth, document.documentElement.clientWidth]);
      check(sw <= cw, `${name} fits ${w}x${hgt} without sideways scrolling (${sw} <= ${cw})`);
      if (name === 'write' && renderInfo.available) {
        const v = await tid('preview-view').boundingBox(); const p = await tid('preview-paper').boundingBox();
        check(v && p && v.width >= 240 && v.height >= 150 && p.width >= 100 && v.x >= 0 && v.x + v.width <= w && p.x + p.width <= w,
          `the 3D view (${v && `${Math.round(v.width)}x${Math.round(v.height)}`}) and the paper view (${p && `${Math.round(p.width)}x${Math.round(p.height)}`}) fit ${w}x${hgt}`);
      }
      if (name === 'label') {
        const cols = await tid('page-label').evaluate((el) => getComputedStyle(el).gridTemplateColumns.split(' ').length);
        check(w > 900 ? cols === 3 : cols === 1, `Label has ${cols} column(s) at ${w} px`);
      }
    }
  }
  noErrors('at the end');
}

let failed = false;
// A check that fails while a waitForResponse() is pending leaves that promise to reject when the
// browser closes: report it, but let the cleanup below stop the server.
process.on('unhandledRejection', (e) => console.error(`(an abandoned wait: ${(e && e.message ? e.message : String(e)).split('\n')[0]})`));
try {
  await main();
  log('PASS: all web UI checks passed');
} catch (e) {
  failed = true;
  console.error(`FAIL: ${e instanceof CheckFailed ? e.message : (e && e.stack) || e}`);
  if (serverLog.length) console.error(`--- shufa-server output ---\n${serverLog.join('').slice(-4000)}`);
} finally {
  if (browser) await browser.close().catch(() => {});
  for (const server of servers) {
    if (server.exitCode !== null) continue;
    const gone = new Promise((r) => server.once('exit', r));
    server.kill('SIGTERM');
    const t = setTimeout(() => server.kill('SIGKILL'), 5000);
    await gone; clearTimeout(t);
  }
  for (const dir of dataDirs) fs.rmSync(dir, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);
