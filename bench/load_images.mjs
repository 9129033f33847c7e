// The images bench/server_load.mjs uploads, made on the spot (nothing is committed but the
// bundled sample): six Jun Da top-3,500 characters at 160 x 160 from `shufa corpus`, and one
// photo-like 1000 x 1000 page (a 640 px Kai glyph on paper with grain, uneven light and a
// shadow, rotated, blurred, noisy), all PNG. Node's own modules only (zlib for PNG).
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import zlib from 'node:zlib';

// Rank, character, corpus file: outline renderings and Kai glyphs, 4 to 19 strokes.
export const kCharacters = [
  { rank: 1, character: '的', file: 'input.png' },
  { rank: 20, character: '国', file: 'font.png' },
  { rank: 65, character: '法', file: 'font.png' },
  { rank: 189, character: '海', file: 'input.png' },
  { rank: 282, character: '书', file: 'input.png' },
  { rank: 687, character: '警', file: 'font.png' },
];
export const kPhoto = { rank: 189, character: '海', page_px: 1000, glyph_px: 640 };

const pad = (rank) => String(rank).padStart(4, '0');

/// Decodes an 8-bit greyscale, non-interlaced PNG (what `shufa corpus` writes).
export function decodeGreyPng(bytes) {
  if (bytes.readUInt32BE(0) !== 0x89504e47) throw new Error('not a PNG');
  let at = 8;
  let width = 0;
  let height = 0;
  const idat = [];
  while (at < bytes.length) {
    const length = bytes.readUInt32BE(at);
    const type = bytes.toString('latin1', at + 4, at + 8);
    if (type === 'IHDR') {
      width = bytes.readUInt32BE(at + 8);
      height = bytes.readUInt32BE(at + 12);
      if (bytes[at + 16] !== 8 || bytes[at + 17] !== 0 || bytes[at + 20] !== 0) {
        throw new Error('only 8-bit greyscale, non-interlaced PNGs');
      }
    } else if (type === 'IDAT') {
      idat.push(bytes.subarray(at + 8, at + 8 + length));
    }
    at += 12 + length;
  }
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const pixels = new Uint8Array(width * height);
  for (let y = 0; y < height; ++y) {
    const filter = raw[y * (width + 1)];
    for (let x = 0; x < width; ++x) {
      const value = raw[y * (width + 1) + 1 + x];
      const a = x > 0 ? pixels[y * width + x - 1] : 0;
      const b = y > 0 ? pixels[(y - 1) * width + x] : 0;
      const c = x > 0 && y > 0 ? pixels[(y - 1) * width + x - 1] : 0;
      let predicted = 0;
      if (filter === 1) predicted = a;
      else if (filter === 2) predicted = b;
      else if (filter === 3) predicted = (a + b) >> 1;
      else if (filter === 4) {
        const p = a + b - c;
        const pa = Math.abs(p - a);
        const pb = Math.abs(p - b);
        const pc = Math.abs(p - c);
        predicted = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      }
      pixels[y * width + x] = (value + predicted) & 255;
    }
  }
  return { width, height, pixels };
}

const crcTable = (() => {
  const table = new Uint32Array(256);
  for (let n = 0; n < 256; ++n) {
    let c = n;
    for (let k = 0; k < 8; ++k) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
    table[n] = c >>> 0;
  }
  return table;
})();

function chunk(type, data) {
  const head = Buffer.alloc(8);
  head.writeUInt32BE(data.length, 0);
  head.write(type, 4, 'latin1');
  let crc = 0xffffffff;
  for (const byte of Buffer.concat([head.subarray(4), data])) {
    crc = crcTable[(crc ^ byte) & 255] ^ (crc >>> 8);
  }
  const tail = Buffer.alloc(4);
  tail.writeUInt32BE((crc ^ 0xffffffff) >>> 0, 0);
  return Buffer.concat([head, data, tail]);
}

/// Encodes 8-bit RGB pixels (width * height * 3) as a PNG.
export function encodeRgbPng(width, height, rgb) {
  const raw = Buffer.alloc((width * 3 + 1) * height);
  for (let y = 0; y < height; ++y) {
    raw[y * (width * 3 + 1)] = 0;
    Buffer.from(rgb.buffer, rgb.byteOffset + y * width * 3, width * 3).copy(
      raw,
      y * (width * 3 + 1) + 1,
    );
  }
  const ihdr = Buffer.alloc(13);
  ihdr.writeUInt32BE(width, 0);
  ihdr.writeUInt32BE(height, 4);
  ihdr[8] = 8;
  ihdr[9] = 2;
  return Buffer.concat([
    Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]),
    chunk('IHDR', ihdr),
    chunk('IDAT', zlib.deflateSync(raw, { level: 6 })),
    chunk('IEND', Buffer.alloc(0)),
  ]);
}

function seeded(seed) {
  let state = seed >>> 0;
  const uniform = () => {
    state = (state + 0x6d2b79f5) >>> 0;
    let t = state;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
  const gaussian = () => Math.sqrt(-2 * Math.log(uniform() + 1e-12)) * Math.cos(2 * Math.PI * uniform());
  return { uniform, gaussian };
}

function blurPlane(plane, width, height, sigma) {
  const radius = Math.ceil(3 * sigma);
  const kernel = [];
  let sum = 0;
  for (let i = -radius; i <= radius; ++i) {
    kernel.push(Math.exp((-i * i) / (2 * sigma * sigma)));
    sum += kernel[kernel.length - 1];
  }
  for (let i = 0; i < kernel.length; ++i) kernel[i] /= sum;
  const clampIndex = (v, n) => (v < 0 ? 0 : v >= n ? n - 1 : v);
  const tmp = new Float32Array(plane.length);
  for (let y = 0; y < height; ++y)
    for (let x = 0; x < width; ++x) {
      let v = 0;
      for (let i = -radius; i <= radius; ++i)
        v += kernel[i + radius] * plane[y * width + clampIndex(x + i, width)];
      tmp[y * width + x] = v;
    }
  const out = new Float32Array(plane.length);
  for (let y = 0; y < height; ++y)
    for (let x = 0; x < width; ++x) {
      let v = 0;
      for (let i = -radius; i <= radius; ++i)
        v += kernel[i + radius] * tmp[clampIndex(y + i, height) * width + x];
      out[y * width + x] = v;
    }
  return out;
}

/// A photo-like page: the glyph (dark ink on white, glyph x glyph) at a fixed spot on a
/// page x page sheet of cream paper with fibre grain, a light gradient to 45% and a soft
/// shadow edge, rotated 3 degrees, Gaussian blur sigma 1.5, Gaussian noise sigma 12.
export function photoPage(glyph, page = 1000, seed = 1) {
  const random = seeded(seed);
  const ox = Math.round((page - glyph.width) * 0.45);
  const oy = Math.round((page - glyph.height) * 0.4);
  const angle = (3 * Math.PI) / 180;
  const cos = Math.cos(angle);
  const sin = Math.sin(angle);
  const ink = new Float32Array(page * page);  // 0 paper .. 1 ink, rotated about the centre
  const centre = page / 2;
  for (let y = 0; y < page; ++y)
    for (let x = 0; x < page; ++x) {
      const sx = cos * (x - centre) + sin * (y - centre) + centre - ox;
      const sy = -sin * (x - centre) + cos * (y - centre) + centre - oy;
      const x0 = Math.floor(sx);
      const y0 = Math.floor(sy);
      if (x0 < 0 || y0 < 0 || x0 + 1 >= glyph.width || y0 + 1 >= glyph.height) continue;
      const fx = sx - x0;
      const fy = sy - y0;
      const at = (xx, yy) => 1 - glyph.pixels[yy * glyph.width + xx] / 255;
      ink[y * page + x] =
        (1 - fy) * ((1 - fx) * at(x0, y0) + fx * at(x0 + 1, y0)) +
        fy * ((1 - fx) * at(x0, y0 + 1) + fx * at(x0 + 1, y0 + 1));
    }
  const grain = new Float32Array(page * page);
  for (let i = 0; i < grain.length; ++i) grain[i] = random.gaussian();
  const fibre = blurPlane(grain, page, page, 2.5);
  const paper = [238, 228, 205];
  const inkColour = [34, 28, 24];
  const planes = [0, 1, 2].map(() => new Float32Array(page * page));
  for (let y = 0; y < page; ++y)
    for (let x = 0; x < page; ++x) {
      const i = y * page + x;
      const light = 1 - 0.55 * (x / page) * (0.6 + 0.4 * (y / page));
      const shadow = 1 - 0.25 / (1 + Math.exp(-(x + 0.3 * y - 0.82 * page) / 25));
      for (let c = 0; c < 3; ++c) {
        const base = paper[c] + 40 * fibre[i];
        const v = base * (1 - ink[i]) + inkColour[c] * ink[i];
        planes[c][i] = v * light * shadow;
      }
    }
  const rgb = new Uint8Array(page * page * 3);
  for (let c = 0; c < 3; ++c) {
    const blurred = blurPlane(planes[c], page, page, 1.5);
    for (let i = 0; i < blurred.length; ++i) {
      const v = blurred[i] + 12 * random.gaussian();
      rgb[i * 3 + c] = v < 0 ? 0 : v > 255 ? 255 : Math.round(v);
    }
  }
  return encodeRgbPng(page, page, rgb);
}

/// Writes the images into dir with `shufa` (the CLI binary) and returns their descriptions:
/// { path, name, character, rank, width, height, bytes }.
export function makeLoadImages(shufaBinary, dir, { photo = true } = {}) {
  fs.mkdirSync(dir, { recursive: true });
  const top = Math.max(...kCharacters.map((c) => c.rank));
  const corpus160 = path.join(dir, 'corpus-160');
  execFileSync(shufaBinary, ['corpus', '--out', corpus160, '--top', String(top)], {
    stdio: 'ignore',
  });
  const images = [];
  for (const c of kCharacters) {
    const name = `${pad(c.rank)}-${c.file.replace('.png', '')}-160.png`;
    const target = path.join(dir, name);
    fs.copyFileSync(path.join(corpus160, pad(c.rank), c.file), target);
    images.push({ path: target, name, character: c.character, rank: c.rank, width: 160, height: 160 });
  }
  if (photo) {
    const corpusBig = path.join(dir, `corpus-${kPhoto.glyph_px}`);
    execFileSync(
      shufaBinary,
      ['corpus', '--out', corpusBig, '--top', String(kPhoto.rank), '--size', String(kPhoto.glyph_px)],
      { stdio: 'ignore' },
    );
    const glyph = decodeGreyPng(fs.readFileSync(path.join(corpusBig, pad(kPhoto.rank), 'font.png')));
    const name = `${pad(kPhoto.rank)}-photo-${kPhoto.page_px}.png`;
    const target = path.join(dir, name);
    fs.writeFileSync(target, photoPage(glyph, kPhoto.page_px));
    images.push({
      path: target,
      name,
      character: kPhoto.character,
      rank: kPhoto.rank,
      width: kPhoto.page_px,
      height: kPhoto.page_px,
    });
  }
  for (const image of images) image.bytes = fs.statSync(image.path).size;
  return images;
}
