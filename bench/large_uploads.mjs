#!/usr/bin/env node
// Cheap, large images (docs/benchmarks.md, "Large uploads"): one-bit PNGs of a few KB that
// decode to 12-49 megapixels, each uploaded N times to a real shufa-server on a fresh data
// directory. Each should be answered, 201 or 422 past the budget, within 3 s. Node's own
// modules only: the PNGs are written here (zlib, a CRC table).
//
//   node bench/large_uploads.mjs [--server BIN] [--tries 3] [--budget S]
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import zlib from 'node:zlib';
import { fileURLToPath } from 'node:url';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const args = { server: path.join(root, 'build/server/shufa-server'), tries: 3, budget: '' };
for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].replace(/^--/, '')] = process.argv[i + 1];

const crcTable = Array.from({ length: 256 }, (_, n) => {
  let c = n;
  for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
  return c >>> 0;
});
function crc32(bytes) {
  let c = 0xffffffff;
  for (const b of bytes) c = crcTable[(c ^ b) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
}
function chunk(kind, data) {
  const length = Buffer.alloc(4); length.writeUInt32BE(data.length);
  const body = Buffer.concat([Buffer.from(kind, 'ascii'), data]);
  const crc = Buffer.alloc(4); crc.writeUInt32BE(crc32(body));
  return Buffer.concat([length, body, crc]);
}
/** A size x size one-bit PNG; runs(y) gives the black [x0, x1) runs of row y. */
function bilevelPng(size, runs) {
  const rowBytes = Math.ceil(size / 8);
  const cache = new Map();
  const raw = Buffer.alloc((rowBytes + 1) * size);
  for (let y = 0; y < size; y++) {
    const r = runs(y);
    const key = JSON.stringify(r);
    if (!cache.has(key)) {
      const bits = Buffer.alloc(rowBytes, 0xff);
      for (const [x0, x1] of r) for (let x = x0; x < x1; x++) bits[x >> 3] &= ~(0x80 >> (x & 7));
      cache.set(key, bits);
    }
    cache.get(key).copy(raw, y * (rowBytes + 1) + 1);
  }
  const header = Buffer.alloc(13);
  header.writeUInt32BE(size, 0); header.writeUInt32BE(size, 4); header[8] = 1;
  return Buffer.concat([Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]), chunk('IHDR', header),
    chunk('IDAT', zlib.deflateSync(raw, { level: 9 })), chunk('IEND', Buffer.alloc(0))]);
}
const plus = (size, bar) => {
  const lo = Math.floor(size / 7), hi = size - lo, mid = Math.floor(size / 2 - bar / 2);
  return (y) => (y >= mid && y < mid + bar ? [[lo, hi]] : y >= lo && y < hi ? [[mid, mid + bar]] : []);
};
const lattice = (size, line) => (y) => (y % (4 * line) < line ? [[0, size]]
  : Array.from({ length: Math.floor((size - line) / (4 * line)) + 1 }, (_, i) => [4 * line * i, 4 * line * i + line]));
const cases = [
  ['plus 7000 px, 400 px bars', bilevelPng(7000, plus(7000, 400))],
  ['plus 7000 px, 40 px bars', bilevelPng(7000, plus(7000, 40))],
  ['lattice 7000 px, 12 px lines', bilevelPng(7000, lattice(7000, 12))],
  ['plus 3500 px, 200 px bars', bilevelPng(3500, plus(3500, 200))],
];

const data = fs.mkdtempSync(path.join(os.tmpdir(), 'shufa-large-'));
const flags = ['--listen', '127.0.0.1:0', '--data', data, '--armsim-time-scale', '0'];
if (args.budget) flags.push('--decompose-budget', args.budget);
const server = spawn(args.server, flags, { stdio: ['ignore', 'pipe', 'ignore'] });
const port = await new Promise((resolve, reject) => {
  let out = '';
  server.stdout.on('data', (d) => { out += d; const m = /listening on http:\/\/127\.0\.0\.1:(\d+)/.exec(out); if (m) resolve(+m[1]); });
  server.on('exit', () => reject(new Error('the server exited')));
});
const token = fs.readFileSync(path.join(data, 'token'), 'utf8').trim();

function upload(png) {
  return new Promise((resolve, reject) => {
    const started = process.hrtime.bigint();
    const req = http.request({ host: '127.0.0.1', port, method: 'POST', path: '/api/characters',
      headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'image/png', 'Content-Length': png.length } }, (res) => {
      res.resume();
      res.on('end', () => resolve({ status: res.statusCode, s: Number(process.hrtime.bigint() - started) / 1e9 }));
    });
    req.on('error', reject);
    req.end(png);
  });
}

try {
  for (const [name, png] of cases) {
    const answers = [];
    for (let i = 0; i < +args.tries; i++) answers.push(await upload(png));
    console.log(`${name} (${Math.round(png.length / 1000)} KB): ${answers.map((a) => `${a.status} in ${a.s.toFixed(2)} s`).join(', ')}`);
  }
} finally {
  server.kill('SIGTERM');
  fs.rmSync(data, { recursive: true, force: true });
}
