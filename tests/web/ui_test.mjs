// Real-browser test of the web UI (docs/ui.md): starts shufa-server on a free loopback port
// with a fresh data directory and the built-in arm simulator, drives Debian's chromium through
// playwright-core, and checks what a user sees: health, upload, layers, stroke details,
// labelling (checked over HTTP too), plan, write until done, and STOP.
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

let server = null;
let browser = null;
let dataDir = null;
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

async function startServer() {
  check(fs.existsSync(SERVER), `shufa-server exists (${SERVER})`);
  dataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'shufa-webui-'));
  const port = await freePort();
  server = spawn(SERVER, ['--listen', `127.0.0.1:${port}`, '--data', dataDir, '--armsim-time-scale', '0.05',
    '--web', path.join(ROOT, 'web')], { stdio: ['ignore', 'pipe', 'pipe'] });
  let out = '';
  const listening = new Promise((resolve, reject) => {
    server.stdout.on('data', (d) => { out += d; serverLog.push(String(d)); if (/listening on/.test(out)) resolve(); });
    server.stderr.on('data', (d) => serverLog.push(String(d)));
    server.on('exit', (code, sig) => reject(new CheckFailed(`shufa-server exited early (${code ?? sig})`)));
    server.on('error', reject);
  });
  const timer = new Promise((_, reject) => setTimeout(() => reject(new CheckFailed('shufa-server did not print "listening on" within 30 s')), T));
  await Promise.race([listening, timer]);
  const base = `http://127.0.0.1:${port}`;
  log(`server up at ${base}, data ${dataDir}`);
  const token = (await waitFor(() => fs.existsSync(path.join(dataDir, 'token')) && fs.readFileSync(path.join(dataDir, 'token'), 'utf8').trim(), 'DATA/token'));
  return { base, token };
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
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  const tid = (id) => page.locator(`[data-testid="${id}"]`);
  const attr = (id, name) => tid(id).getAttribute(name);
  const text = async (id) => (await tid(id).textContent() || '').trim();
  const noErrors = (where) => {
    check(pageErrors.length === 0, `no page errors ${where}${pageErrors.length ? `: ${pageErrors.join(' | ')}` : ''}`);
    check(consoleErrors.length === 0, `no console errors ${where}${consoleErrors.length ? `: ${consoleErrors.join(' | ')}` : ''}`);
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
  await tid('dispatch-button').click();
  await waitFor(async () => ['running', 'paused', 'done'].includes(await attr('job-state', 'data-state')), 'the job to start');
  check(true, `Write dispatched (state ${await attr('job-state', 'data-state')})`);
  const final = await waitFor(async () => { const st = await attr('job-state', 'data-state'); return ['done', 'failed', 'cancelled'].includes(st) && st; }, 'the job to end', 60_000);
  check(final === 'done', `the job reached done (UI says "${await text('job-state')}"${final !== 'done' ? `, error "${await text('job-error')}"` : ''})`);
  check(/100\s*%/.test(await text('job-progress-text')), `progress shows 100% ("${await text('job-progress-text')}")`);
  check(await tid('dispatch-button').isDisabled(), 'Write is disabled once done');

  // ---- reopening the job without the layout kept in the browser: the cell comes from board.cells
  await page.evaluate(() => localStorage.removeItem('shufa.jobLayouts'));
  await page.reload({ waitUntil: 'load' });
  await waitFor(async () => (await attr('job-state', 'data-state')) === 'done', 'the reopened job shows done');
  await waitFor(async () => (await tid('board-svg').locator('[data-testid^="board-stroke-"]').count()) === 5, 'the reopened board draws 5 strokes');
  const cellsAgain = await tid('board-svg').evaluate((svg) => [...svg.querySelectorAll('.cell-label')].map((t) => t.textContent));
  check(cellsAgain.length === 1 && cellsAgain[0].startsWith('(0, 0) mm · 80 mm'), `reopened, the board draws the server's cell, not a guess ("${cellsAgain.join(' | ')}")`);
  noErrors('after reopening the job');

  // ---- STOP
  const stopped = page.waitForResponse((r) => r.request().method() === 'POST' && r.url().endsWith('/api/stop'));
  await tid('stop-button').click();
  const sres = await stopped;
  check(sres.status() === 200, `STOP sent POST /api/stop -> ${sres.status()}`);
  await waitFor(async () => /STOP sent/.test(await text('status-message')), 'the status line to report STOP');
  check(true, `the UI reports STOP ("${await text('status-message')}")`);
  check(!(await tid('error-banner').isVisible()), 'no error banner');
  noErrors('at the end');
}

let failed = false;
try {
  await main();
  log('PASS: all web UI checks passed');
} catch (e) {
  failed = true;
  console.error(`FAIL: ${e instanceof CheckFailed ? e.message : (e && e.stack) || e}`);
  if (serverLog.length) console.error(`--- shufa-server output ---\n${serverLog.join('').slice(-4000)}`);
} finally {
  if (browser) await browser.close().catch(() => {});
  if (server && server.exitCode === null) {
    const gone = new Promise((r) => server.once('exit', r));
    server.kill('SIGTERM');
    const t = setTimeout(() => server.kill('SIGKILL'), 5000);
    await gone; clearTimeout(t);
  }
  if (dataDir) fs.rmSync(dataDir, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);
