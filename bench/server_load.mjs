#!/usr/bin/env node
// Load benchmark for shufa-server: C concurrent clients for D seconds, each
// sending one request after another, with per-request latency and the server's memory (RSS)
// sampled every second. Node's own modules only.
//
//   node bench/server_load.mjs [--clients 8] [--seconds 30] [--route upload|status]
//                              [--url http://127.0.0.1:8080 [--pid PID] [--token T]]
//                              [--server BIN]
//                              [--shufa BIN] [--images a.png,b.png] [--no-photo]
//                              [--time-scale 0] [--no-keep-alive] [--out FILE] [--keep]
//
// Without --url it starts a real shufa-server (--listen 127.0.0.1:0 --no-auth
// --armsim-time-scale 0) on a fresh temporary data directory and stops it at the end. With
// --url it targets a running server (with --pid its RSS is sampled; a server with a token
// needs --token). Each client keeps its connection open (HTTP keep-alive, as browsers do)
// unless --no-keep-alive. Routes:
//   upload: POST /api/characters, multipart field "image", the images in turn;
//   status: GET /api/jobs/{id} and GET /api/characters/{id} alternately on ids made first
//           (each image uploaded once, one job planned per character).
// Images: by default the bundled sample (永, 440 x 440) and those of bench/load_images.mjs:
// six Jun Da top-3,500 characters at 160 x 160 and a photo-like 1000 x 1000 page. The server
// decomposes as many images at once as it has cores (at most 4), first come first served.
import { execFileSync, spawn } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

import { makeLoadImages } from './load_images.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '..');

function parseArgs(argv) {
  const options = {
    clients: 8,
    seconds: 30,
    route: 'upload',
    url: '',
    pid: 0,
    token: '',
    server: path.join(root, 'build/server/shufa-server'),
    shufa: path.join(root, 'build/tools/shufa'),
    images: [],
    photo: true,
    timeScale: 0,
    out: '',
    keep: false,
    keepAlive: true,
  };
  for (let i = 2; i < argv.length; ++i) {
    const arg = argv[i];
    const value = () => {
      if (i + 1 >= argv.length) throw new Error(`${arg} needs a value`);
      return argv[++i];
    };
    if (arg === '--clients') options.clients = Number(value());
    else if (arg === '--seconds') options.seconds = Number(value());
    else if (arg === '--route') options.route = value();
    else if (arg === '--url') options.url = value().replace(/\/$/, '');
    else if (arg === '--pid') options.pid = Number(value());
    else if (arg === '--token') options.token = value();
    else if (arg === '--server') options.server = path.resolve(value());
    else if (arg === '--shufa') options.shufa = path.resolve(value());
    else if (arg === '--images') options.images = value().split(',').filter(Boolean);
    else if (arg === '--no-photo') options.photo = false;
    else if (arg === '--time-scale') options.timeScale = Number(value());
    else if (arg === '--out') options.out = path.resolve(value());
    else if (arg === '--keep') options.keep = true;
    else if (arg === '--no-keep-alive') options.keepAlive = false;
    else if (arg === '--help' || arg === '-h') {
      console.log(fs.readFileSync(fileURLToPath(import.meta.url), 'utf8').split('\nimport')[0]);
      process.exit(0);
    } else throw new Error(`unknown option ${arg} (see --help)`);
  }
  if (!(options.clients >= 1) || !Number.isInteger(options.clients))
    throw new Error('--clients needs a whole number >= 1');
  if (!(options.seconds > 0)) throw new Error('--seconds needs a number > 0');
  if (!['upload', 'status'].includes(options.route))
    throw new Error('--route is upload or status');
  return options;
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
const nowMs = () => Number(process.hrtime.bigint()) / 1e6;

/// One HTTP request on the given agent: { status, body, ms } or { error, ms }.
function request(agent, base, method, route, { headers = {}, body = null, timeoutMs = 120000 } = {}) {
  const url = new URL(route, base);
  const started = nowMs();
  return new Promise((resolve) => {
    const req = http.request(
      { agent, method, hostname: url.hostname, port: url.port, path: url.pathname + url.search, headers },
      (res) => {
        const chunks = [];
        res.on('data', (chunk) => chunks.push(chunk));
        res.on('end', () =>
          resolve({ status: res.statusCode, body: Buffer.concat(chunks), ms: nowMs() - started }),
        );
        res.on('error', (error) => resolve({ error: error.code || error.message, ms: nowMs() - started }));
      },
    );
    req.setTimeout(timeoutMs, () => req.destroy(Object.assign(new Error('timeout'), { code: 'TIMEOUT' })));
    req.on('error', (error) => resolve({ error: error.code || error.message, ms: nowMs() - started }));
    if (body) req.end(body);
    else req.end();
  });
}

function multipart(fieldName, fileName, bytes) {
  const boundary = `----shufa-load-${Math.random().toString(16).slice(2)}`;
  const head = Buffer.from(
    `--${boundary}\r\nContent-Disposition: form-data; name="${fieldName}"; filename="${fileName}"\r\n` +
      `Content-Type: application/octet-stream\r\n\r\n`,
  );
  const tail = Buffer.from(`\r\n--${boundary}--\r\n`);
  return {
    body: Buffer.concat([head, bytes, tail]),
    contentType: `multipart/form-data; boundary=${boundary}`,
  };
}

function rssMb(pid) {
  try {
    const match = /VmRSS:\s+(\d+) kB/.exec(fs.readFileSync(`/proc/${pid}/status`, 'utf8'));
    return match ? Number(match[1]) / 1024 : null;
  } catch {
    return null;
  }
}

/// The process's user + system CPU seconds (/proc/PID/stat fields 14 and 15).
function cpuSeconds(pid) {
  try {
    const stat = fs.readFileSync(`/proc/${pid}/stat`, 'utf8');
    const fields = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
    return (Number(fields[11]) + Number(fields[12])) / 100;  // USER_HZ is 100 on Linux
  } catch {
    return null;
  }
}

/// All CPUs' busy seconds so far (/proc/stat: user nice system irq softirq steal).
function machineBusySeconds() {
  try {
    const fields = fs.readFileSync('/proc/stat', 'utf8').split('\n')[0].trim().split(/\s+/).slice(1).map(Number);
    return (fields[0] + fields[1] + fields[2] + fields[5] + fields[6] + fields[7]) / 100;
  } catch {
    return null;
  }
}

function threads(pid) {
  try {
    const match = /Threads:\s+(\d+)/.exec(fs.readFileSync(`/proc/${pid}/status`, 'utf8'));
    return match ? Number(match[1]) : null;
  } catch {
    return null;
  }
}

function percentile(sorted, p) {
  if (!sorted.length) return null;
  const rank = Math.ceil((p / 100) * sorted.length);
  return sorted[Math.min(sorted.length - 1, Math.max(0, rank - 1))];
}

const round = (value, digits = 1) =>
  value === null || value === undefined ? null : Number(value.toFixed(digits));

function latencySummary(values) {
  const sorted = [...values].sort((a, b) => a - b);
  const mean = sorted.length ? sorted.reduce((s, v) => s + v, 0) / sorted.length : null;
  return {
    count: sorted.length,
    p50_ms: round(percentile(sorted, 50)),
    p90_ms: round(percentile(sorted, 90)),
    p99_ms: round(percentile(sorted, 99)),
    max_ms: round(sorted.length ? sorted[sorted.length - 1] : null),
    mean_ms: round(mean),
  };
}

/// Least-squares slope of y over x, in y units per x unit.
function slope(points) {
  if (points.length < 2) return null;
  const n = points.length;
  const mx = points.reduce((s, p) => s + p[0], 0) / n;
  const my = points.reduce((s, p) => s + p[1], 0) / n;
  let sxy = 0;
  let sxx = 0;
  for (const [x, y] of points) {
    sxy += (x - mx) * (y - my);
    sxx += (x - mx) * (x - mx);
  }
  return sxx > 0 ? sxy / sxx : null;
}

async function startServer(options, dataDir, logFile) {
  const log = fs.openSync(logFile, 'w');
  const child = spawn(
    options.server,
    ['--listen', '127.0.0.1:0', '--data', dataDir, '--no-auth', '--armsim-time-scale', String(options.timeScale)],
    { cwd: root, stdio: ['ignore', 'pipe', log] },
  );
  fs.closeSync(log);
  let stdout = '';
  const url = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`no "listening on" line in 30 s: ${stdout}`)), 30000);
    child.stdout.on('data', (chunk) => {
      stdout += chunk;
      const match = /listening on (http:\/\/[^\s/]+)\//.exec(stdout);
      if (match) {
        clearTimeout(timer);
        resolve(match[1]);
      }
    });
    child.on('exit', (code, signal) => {
      clearTimeout(timer);
      reject(new Error(`shufa-server exited (${code ?? signal}) before listening: ${stdout}`));
    });
  });
  child.stdout.resume();
  return { child, url };
}

async function waitForHealth(base, seconds = 30) {
  const agent = new http.Agent({ keepAlive: false });
  const deadline = nowMs() + seconds * 1000;
  while (nowMs() < deadline) {
    const result = await request(agent, base, 'GET', '/api/health', { timeoutMs: 2000 });
    if (result.status === 200) return JSON.parse(result.body);
    await sleep(100);
  }
  throw new Error(`${base}/api/health did not answer 200 in ${seconds} s`);
}

async function main() {
  const options = parseArgs(process.argv);
  const uptimeBefore = execFileSync('uptime', { encoding: 'utf8' }).trim();
  const scratch = fs.mkdtempSync(path.join(os.tmpdir(), 'shufa-load-'));
  const authHeaders = options.token ? { Authorization: `Bearer ${options.token}` } : {};

  // The images.
  let images;
  if (options.images.length) {
    images = options.images.map((file) => ({
      path: path.resolve(file),
      name: path.basename(file),
      bytes: fs.statSync(file).size,
    }));
  } else {
    const sample = path.join(root, 'assets/samples/yong.png');
    images = [
      { path: sample, name: 'assets/samples/yong.png', character: '永', rank: 842, width: 440, height: 440, bytes: fs.statSync(sample).size },
      ...makeLoadImages(options.shufa, path.join(scratch, 'images'), { photo: options.photo }),
    ];
  }
  for (const image of images) image.data = fs.readFileSync(image.path);

  // The server.
  let server = null;
  let base = options.url;
  let pid = options.pid;
  const dataDir = path.join(scratch, 'data');
  const logFile = path.join(scratch, 'server.log');
  if (!base) {
    server = await startServer(options, dataDir, logFile);
    base = server.url;
    pid = server.child.pid;
  }
  const health = await waitForHealth(base);
  let serverExit = null;
  if (server) server.child.on('exit', (code, signal) => (serverExit = { code, signal }));

  // Ids for the status route.
  const seed = { characters: [], jobs: [] };
  if (options.route === 'status') {
    const agent = new http.Agent({ keepAlive: true, maxSockets: 1 });
    for (const image of images) {
      const form = multipart('image', image.name, image.data);
      const result = await request(agent, base, 'POST', '/api/characters', {
        headers: { ...authHeaders, 'Content-Type': form.contentType, 'Content-Length': form.body.length },
        body: form.body,
      });
      if (result.status !== 201) throw new Error(`seeding upload ${image.name}: ${result.status ?? result.error}`);
      const id = JSON.parse(result.body).id;
      seed.characters.push(id);
      const job = await request(agent, base, 'POST', '/api/jobs', {
        headers: { ...authHeaders, 'Content-Type': 'application/json' },
        body: JSON.stringify({ character: id }),
      });
      if (job.status !== 201) throw new Error(`seeding job for ${id}: ${job.status ?? job.error}`);
      seed.jobs.push(JSON.parse(job.body).id);
    }
    agent.destroy();
  }

  // Samples: RSS, CPU, threads, every second.
  const started = nowMs();
  const samples = [];
  const cpuStart = pid ? cpuSeconds(pid) : null;
  const machineStart = machineBusySeconds();
  const sample = () => {
    if (!pid) return;
    samples.push({ t_s: round((nowMs() - started) / 1000, 2), rss_mb: round(rssMb(pid), 1), threads: threads(pid) });
  };
  sample();
  const sampler = setInterval(sample, 1000);

  // The clients.
  const deadline = started + options.seconds * 1000;
  const records = [];  // { t_s (end), ms, ok, status|error, kind }
  const clientCpuStart = process.cpuUsage();
  const runClient = async (index) => {
    const agent = new http.Agent({ keepAlive: options.keepAlive, maxSockets: 1 });
    let n = index;
    while (nowMs() < deadline) {
      let result;
      let kind;
      if (options.route === 'upload') {
        const image = images[n % images.length];
        kind = image.name;
        const form = multipart('image', image.name, image.data);
        result = await request(agent, base, 'POST', '/api/characters', {
          headers: { ...authHeaders, 'Content-Type': form.contentType, 'Content-Length': form.body.length },
          body: form.body,
        });
      } else {
        const which = n % (2 * seed.jobs.length);
        const i = which >> 1;
        kind = which % 2 === 0 ? 'GET /api/jobs/{id}' : 'GET /api/characters/{id}';
        const route = which % 2 === 0 ? `/api/jobs/${seed.jobs[i]}` : `/api/characters/${seed.characters[i]}`;
        result = await request(agent, base, 'GET', route);
      }
      ++n;
      records.push({
        t_s: (nowMs() - started) / 1000,
        ms: result.ms,
        ok: result.status >= 200 && result.status < 300,
        outcome: result.error ? `error ${result.error}` : String(result.status),
        kind,
      });
    }
    agent.destroy();
  };
  await Promise.all(Array.from({ length: options.clients }, (_, i) => runClient(i)));
  const elapsedS = (nowMs() - started) / 1000;
  clearInterval(sampler);
  sample();
  const cpuEnd = pid ? cpuSeconds(pid) : null;
  const clientCpu = process.cpuUsage(clientCpuStart);
  const machineEnd = machineBusySeconds();

  // After the load: is the server still answering, and how many characters does it hold?
  const after = await request(new http.Agent({ keepAlive: false }), base, 'GET', '/api/health', { timeoutMs: 10000 });
  let storedCharacters = null;
  let dataDirMb = null;
  if (server) {
    try {
      storedCharacters = fs.readdirSync(path.join(dataDir, 'characters')).length;
      dataDirMb = round(Number(execFileSync('du', ['-sk', dataDir], { encoding: 'utf8' }).split('\t')[0]) / 1024, 1);
    } catch {
      storedCharacters = 0;
    }
  }

  // Stop our server; look at its log for anything but the access log.
  let stop = null;
  let logSummary = null;
  if (server) {
    if (!serverExit) {
      const exited = new Promise((resolve) => server.child.on('exit', (code, signal) => resolve({ code, signal })));
      server.child.kill('SIGTERM');
      stop = await Promise.race([exited, sleep(10000).then(() => null)]);
      if (!stop) {
        server.child.kill('SIGKILL');
        stop = { code: null, signal: 'SIGKILL (no exit 10 s after SIGTERM)' };
      }
    } else {
      stop = { ...serverExit, note: 'the server had exited during the run' };
    }
    const lines = fs.readFileSync(logFile, 'utf8').split('\n').filter(Boolean);
    const access = /^(GET|POST|PUT|DELETE|PATCH|HEAD|OPTIONS) \S+ \d+$/;
    const other = lines.filter((line) => !access.test(line));
    logSummary = { lines: lines.length, other_lines: other.length, other_first: other.slice(0, 10) };
  }

  // The report.
  const outcomes = {};
  for (const r of records) outcomes[r.outcome] = (outcomes[r.outcome] || 0) + 1;
  const byKind = {};
  for (const r of records) (byKind[r.kind] ||= []).push(r.ms);
  const timeline = [];
  for (const r of records) {
    const second = Math.floor(r.t_s);
    timeline[second] ||= { t_s: second, done: 0, errors: 0, max_ms: 0 };
    timeline[second].done += 1;
    if (!r.ok) timeline[second].errors += 1;
    timeline[second].max_ms = Math.max(timeline[second].max_ms, round(r.ms));
  }
  const rss = samples.map((s) => s.rss_mb).filter((v) => v !== null);
  const rssPoints = samples.filter((s) => s.rss_mb !== null).map((s) => [s.t_s / 60, s.rss_mb]);
  const warm = rssPoints.filter((p) => p[0] * 60 >= options.seconds / 4);
  const report = {
    tool: 'bench/server_load.mjs',
    date: new Date().toISOString(),
    route: options.route,
    routes:
      options.route === 'upload'
        ? ['POST /api/characters (multipart "image")']
        : ['GET /api/jobs/{id}', 'GET /api/characters/{id}'],
    clients: options.clients,
    seconds: options.seconds,
    keep_alive: options.keepAlive,
    elapsed_s: round(elapsedS, 2),
    server: {
      url: base,
      started_here: Boolean(server),
      binary: server ? options.server : null,
      flags: server ? `--listen 127.0.0.1:0 --data TMP --no-auth --armsim-time-scale ${options.timeScale}` : null,
      version: health.version ?? null,
      pid: pid || null,
      answered_after: after.status ?? after.error,
      stop,
      log: logSummary,
      stored_characters: storedCharacters,
      data_dir_mb: dataDirMb,
      note: 'uploads are decomposed one per core at once (at most 4), in the order they came',
    },
    machine: {
      cpus: os.cpus().length,
      cpu_model: os.cpus()[0]?.model ?? null,
      memory_gib: round(os.totalmem() / 2 ** 30, 1),
      uptime_before: uptimeBefore,
      uptime_after: execFileSync('uptime', { encoding: 'utf8' }).trim(),
      // CPU the rest of the machine used during the run (all cores busy minus this server
      // and this client), in cores: near 0 on a quiet machine.
      others_cores_busy:
        machineStart !== null && cpuStart !== null
          ? round(
              (machineEnd - machineStart - (cpuEnd - cpuStart) - (clientCpu.user + clientCpu.system) / 1e6) /
                elapsedS,
              2,
            )
          : null,
      node: process.version,
    },
    images: images.map(({ data, path: p, ...rest }) => rest),
    seed: options.route === 'status' ? seed : undefined,
    requests: records.length,
    errors: records.filter((r) => !r.ok).length,
    outcomes,
    requests_per_s: round(records.length / elapsedS, 2),
    latency: latencySummary(records.map((r) => r.ms)),
    latency_by_kind: Object.fromEntries(Object.entries(byKind).map(([k, v]) => [k, latencySummary(v)])),
    rss_mb: rss.length
      ? {
          first: rss[0],
          max: Math.max(...rss),
          last: rss[rss.length - 1],
          slope_mb_per_min: round(slope(rssPoints), 2),
          slope_after_first_quarter_mb_per_min: round(slope(warm), 2),
        }
      : null,
    server_cpu: cpuStart !== null && cpuEnd !== null
      ? { seconds: round(cpuEnd - cpuStart, 2), cores_busy: round((cpuEnd - cpuStart) / elapsedS, 2) }
      : null,
    client_cpu_s: round((clientCpu.user + clientCpu.system) / 1e6, 2),
    threads: samples.length ? { first: samples[0].threads, max: Math.max(...samples.map((s) => s.threads ?? 0)) } : null,
    timeline: timeline.filter(Boolean),
    rss_samples: samples,
  };
  const text = JSON.stringify(report, null, 1);
  if (options.out) {
    fs.mkdirSync(path.dirname(options.out), { recursive: true });
    fs.writeFileSync(options.out, `${text}\n`);
  }
  const { timeline: _t, rss_samples: _s, ...brief } = report;
  console.log(JSON.stringify(brief, null, 1));
  if (!options.keep) fs.rmSync(scratch, { recursive: true, force: true });
  else console.error(`kept ${scratch}`);
  if (after.status !== 200) process.exitCode = 1;
}

main().catch((error) => {
  console.error(`server_load: ${error.message}`);
  process.exit(1);
});
