#!/usr/bin/env node
// STOP and health under a crowd (docs/benchmarks.md, "STOP under a crowd"): a real
// shufa-server on a fresh data directory, 64 kept-alive clients polling GET /api/health every
// 50 ms and 16 open event streams, then N tries of POST /api/stop and GET /api/health, each
// on a fresh connection; median and worst latency in ms. Node's own modules only.
//
//   node bench/stop_latency.mjs [--server BIN] [--pollers 64] [--streams 16] [--tries 20]
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const args = { server: path.join(root, 'build/server/shufa-server'), pollers: 64, streams: 16, tries: 20 };
for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].replace(/^--/, '')] = process.argv[i + 1];
const pollers = +args.pollers, streams = +args.streams, tries = +args.tries;

const data = fs.mkdtempSync(path.join(os.tmpdir(), 'shufa-stop-'));
const server = spawn(args.server, ['--listen', '127.0.0.1:0', '--data', data, '--armsim-time-scale', '0'], { stdio: ['ignore', 'pipe', 'ignore'] });
const port = await new Promise((resolve, reject) => {
  let out = '';
  server.stdout.on('data', (d) => { out += d; const m = /listening on http:\/\/127\.0\.0\.1:(\d+)/.exec(out); if (m) resolve(+m[1]); });
  server.on('exit', () => reject(new Error('the server exited')));
});
const token = fs.readFileSync(path.join(data, 'token'), 'utf8').trim();

function request(method, route, { agent, body, headers = {} } = {}) {
  return new Promise((resolve, reject) => {
    const started = process.hrtime.bigint();
    const req = http.request({ host: '127.0.0.1', port, method, path: route, agent, headers }, (res) => {
      res.resume();
      res.on('end', () => resolve({ status: res.statusCode, ms: Number(process.hrtime.bigint() - started) / 1e6 }));
    });
    req.on('error', reject);
    req.end(body);
  });
}

const png = fs.readFileSync(path.join(root, 'assets/samples/yong.png'));
const boundary = 'shufa';
const upload = Buffer.concat([Buffer.from(`--${boundary}\r\nContent-Disposition: form-data; name="image"; filename="yong.png"\r\nContent-Type: image/png\r\n\r\n`), png, Buffer.from(`\r\n--${boundary}--\r\n`)]);
const auth = { Authorization: `Bearer ${token}` };
const character = await new Promise((resolve) => {
  const req = http.request({ host: '127.0.0.1', port, method: 'POST', path: '/api/characters', headers: { ...auth, 'Content-Type': `multipart/form-data; boundary=${boundary}` } }, (res) => {
    let text = ''; res.on('data', (d) => { text += d; }); res.on('end', () => resolve(JSON.parse(text).id));
  });
  req.end(upload);
});
const job = await new Promise((resolve) => {
  const req = http.request({ host: '127.0.0.1', port, method: 'POST', path: '/api/jobs', headers: { ...auth, 'Content-Type': 'application/json' } }, (res) => {
    let text = ''; res.on('data', (d) => { text += d; }); res.on('end', () => resolve(JSON.parse(text).id));
  });
  req.end(JSON.stringify({ character }));
});

let running = true;
const crowd = [];
for (let i = 0; i < pollers; i++) {
  const agent = new http.Agent({ keepAlive: true, maxSockets: 1 });
  crowd.push((async () => { while (running) { await request('GET', '/api/health', { agent }).catch(() => {}); await new Promise((r) => setTimeout(r, 50)); } agent.destroy(); })());
}
const open = [];
for (let i = 0; i < streams; i++) {
  open.push(http.get({ host: '127.0.0.1', port, path: `/api/jobs/${job}/events` }, (res) => res.resume()));
}
await new Promise((r) => setTimeout(r, 2000));

const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s[Math.floor(s.length / 2)]; };
const stops = [], healths = [];
for (let i = 0; i < tries; i++) {
  const fresh = new http.Agent({ keepAlive: false });
  const stop = await request('POST', '/api/stop', { agent: fresh, body: '{}', headers: { ...auth, 'Content-Type': 'application/json' } });
  const health = await request('GET', '/api/health', { agent: fresh });
  if (stop.status !== 200 || health.status !== 200) throw new Error(`STOP ${stop.status}, health ${health.status}`);
  stops.push(stop.ms); healths.push(health.ms);
  await new Promise((r) => setTimeout(r, 100));
}
running = false;
for (const s of open) s.destroy();
await Promise.all(crowd);
server.kill('SIGTERM');
fs.rmSync(data, { recursive: true, force: true });
const fmt = (xs) => `median ${median(xs).toFixed(1)} ms, worst ${Math.max(...xs).toFixed(1)} ms`;
console.log(JSON.stringify({ pollers, streams, tries, stop_ms: { median: median(stops), worst: Math.max(...stops) }, health_ms: { median: median(healths), worst: Math.max(...healths) } }));
console.log(`STOP: ${fmt(stops)}; health: ${fmt(healths)} (${pollers} kept-alive pollers, ${streams} open streams)`);
process.exit(0);
