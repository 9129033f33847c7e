// The decomposition viewer: the input image with overlay layers in an SVG whose user units
// are input pixels (viewBox 0 0 W H), scaled to fit. Markers keep a constant size on screen.
import { s, clear, pointsAttr } from './dom.js';
import { LABELS, UNKNOWN_COLOR, colorOf, effective, startPoint, distToPolyline } from './strokes.js';

export const LAYERS = [
  { id: 'image', name: 'Photo', on: true },
  { id: 'binary', name: 'Binary', on: false },
  { id: 'contours', name: 'Contours', on: false },
  { id: 'candidates', name: 'Corner candidates', on: false },
  { id: 'cross-corners', name: 'Cross-corners', on: false },
  { id: 'strokes', name: 'Strokes', on: true },
  { id: 'skeletons', name: 'Skeletons', on: true },
  { id: 'points', name: '15 points', on: false },
  { id: 'order', name: 'Order numbers', on: true },
];
// Drawing order, bottom to top ('selection' is always shown).
const STACK = ['image', 'binary', 'strokes', 'selection', 'contours', 'skeletons', 'points', 'candidates', 'cross-corners', 'order'];
const BINARY_INK = '#1f3a5f';
const HIT_SIZE = 640; // masks are kept at most this large for hit tests

function rgb01(hex) {
  const n = parseInt(hex.slice(1), 16);
  return [(n >> 16) & 255, (n >> 8) & 255, n & 255].map((v) => (v / 255).toFixed(4));
}
function tintFilter(id, hex) {
  const [r, g, b] = rgb01(hex);
  // The mask's grey level becomes the alpha; the colour is fixed.
  return s('filter', { id, x: 0, y: 0, width: 1, height: 1, 'color-interpolation-filters': 'sRGB' },
    s('feColorMatrix', { type: 'matrix', values: `0 0 0 0 ${r}  0 0 0 0 ${g}  0 0 0 0 ${b}  1 0 0 0 0` }));
}
const filterFor = (label) => (LABELS.some((l) => l.id === label) ? `url(#tint-${label})` : 'url(#tint-unknown)');

export class Overlay {
  /** host: element to draw in; onSelect(index|null) when a stroke is clicked. */
  constructor(host, { onSelect, onImageError } = {}) {
    this.onSelect = onSelect || (() => {});
    this.onImageError = onImageError || (() => {});
    this.W = 1; this.H = 1; this.k = 1;
    this.strokes = []; this.hit = []; this.selected = null; this.loadToken = 0;
    this.visible = Object.fromEntries(LAYERS.map((l) => [l.id, l.on]));
    this.svg = s('svg', {
      class: 'overlay', 'data-testid': 'overlay', role: 'img', 'aria-label': 'Decomposed character',
      preserveAspectRatio: 'xMidYMid meet', viewBox: '0 0 1 1',
    });
    const defs = s('defs', {},
      tintFilter('tint-binary', BINARY_INK), tintFilter('tint-unknown', UNKNOWN_COLOR),
      LABELS.map((l) => tintFilter(`tint-${l.id}`, l.color)));
    this.svg.append(defs);
    this.groups = {};
    for (const id of STACK) {
      const g = s('g', { 'data-layer': id, 'data-testid': `overlay-${id}`, class: `layer layer-${id}` });
      this.groups[id] = g; this.svg.append(g);
    }
    host.append(this.svg);
    this.ro = new ResizeObserver(() => this.rescale());
    this.ro.observe(this.svg);
    this.svg.addEventListener('click', (ev) => {
      const p = this.toImage(ev);
      if (!p) return;
      const i = this.hitTest(p);
      if (i !== null) this.onSelect(i);
    });
    this.svg.addEventListener('pointermove', (ev) => {
      if (ev.pointerType !== 'mouse') return;
      const p = this.toImage(ev);
      this.svg.style.cursor = p && this.hitTest(p) !== null ? 'pointer' : '';
    });
    this.applyVisibility();
  }

  setVisible(id, on) { this.visible[id] = !!on; this.applyVisibility(); }
  applyVisibility() {
    for (const [id, g] of Object.entries(this.groups)) {
      if (id === 'selection') continue;
      g.style.display = this.visible[id] ? '' : 'none';
    }
    // Coloured masks read better over a faded photo.
    this.svg.classList.toggle('strokes-on', !!this.visible.strokes);
  }

  /** Draw a decomposition: data = the API's character, strokes = those to show (one character). */
  show(data, strokes, boxes = []) {
    const W = data.input?.width || 1; const H = data.input?.height || 1;
    this.W = W; this.H = H; this.strokes = strokes; this.selected = null;
    this.svg.setAttribute('viewBox', `0 0 ${W} ${H}`);
    this.svg.setAttribute('aria-label', `Decomposed character, ${strokes.length} strokes`);
    for (const g of Object.values(this.groups)) clear(g);
    const G = this.groups;
    const st = data.stages || {};

    const img = s('image', { href: data.image, x: 0, y: 0, width: W, height: H, preserveAspectRatio: 'none', 'data-testid': 'overlay-photo' });
    img.addEventListener('error', () => this.onImageError());
    G.image.append(img);
    if (st.binary) G.binary.append(s('image', { href: st.binary, x: 0, y: 0, width: W, height: H, preserveAspectRatio: 'none', filter: 'url(#tint-binary)' }));

    for (const c of st.contours || []) {
      const pts = Array.isArray(c) ? c : c.points;
      if (!pts || pts.length < 2) continue;
      G.contours.append(s('polygon', { points: pointsAttr(pts), class: c.hole ? 'contour hole' : 'contour', 'vector-effect': 'non-scaling-stroke' }));
    }
    for (const c of st.candidates || []) {
      const [x, y] = c.point || c;
      const g = s('g', { class: c.cross_corner ? 'candidate cross' : 'candidate' });
      for (const e of c.tangent_ends || []) g.append(s('line', { x1: x, y1: y, x2: e[0], y2: e[1], class: 'tangent', 'vector-effect': 'non-scaling-stroke' }));
      g.append(s('circle', { cx: x, cy: y, 'data-r': 4.5, class: 'candidate-dot', 'vector-effect': 'non-scaling-stroke' }));
      G.candidates.append(g);
    }
    for (const p of st.cross_corners || []) {
      G['cross-corners'].append(s('circle', { cx: p[0], cy: p[1], 'data-r': 5.5, class: 'cross-corner', 'vector-effect': 'non-scaling-stroke' }));
    }
    for (const b of boxes) {
      G.selection.append(s('rect', { x: b[0], y: b[1], width: b[2], height: b[3], class: 'char-box', 'vector-effect': 'non-scaling-stroke' }));
    }
    this.selectionGroup = s('g', { class: 'selection-outline' });
    G.selection.append(this.selectionGroup);

    strokes.forEach((stroke, i) => {
      const label = effective(stroke).label;
      if (stroke.mask) {
        G.strokes.append(s('image', {
          href: stroke.mask, x: 0, y: 0, width: W, height: H, preserveAspectRatio: 'none',
          filter: filterFor(label), class: 'mask', 'data-index': i, 'data-testid': `mask-${i}`,
        }));
      }
      const sk = stroke.skeleton || [];
      if (sk.length > 1) {
        G.skeletons.append(s('polyline', { points: pointsAttr(sk), class: 'skeleton', 'data-index': i, stroke: colorOf(label), 'vector-effect': 'non-scaling-stroke' }));
      }
      const pg = s('g', { class: 'points', 'data-index': i });
      for (const p of stroke.points || []) pg.append(s('circle', { cx: p[0], cy: p[1], 'data-r': 2.6, stroke: colorOf(label), 'vector-effect': 'non-scaling-stroke' }));
      G.points.append(pg);
      const sp = startPoint(stroke);
      if (sp) {
        const badge = s('g', { class: 'order-badge', 'data-index': i, 'data-x': sp[0], 'data-y': sp[1], 'data-testid': `order-${i}` },
          s('circle', { r: 10, fill: colorOf(label) }),
          s('text', { x: 0, y: 0, 'text-anchor': 'middle', 'dominant-baseline': 'central' }, String(i + 1)));
        G.order.append(badge);
      }
    });
    this.rescale();
    this.loadHitMasks(strokes);
  }

  /** Update colours after a label change. */
  recolor() {
    this.strokes.forEach((stroke, i) => {
      const label = effective(stroke).label; const col = colorOf(label);
      for (const el of this.svg.querySelectorAll(`[data-index="${i}"]`)) {
        if (el.classList.contains('mask')) el.setAttribute('filter', filterFor(label));
        else if (el.classList.contains('skeleton')) el.setAttribute('stroke', col);
        else if (el.classList.contains('points')) for (const c of el.children) c.setAttribute('stroke', col);
        else if (el.classList.contains('order-badge')) el.firstChild.setAttribute('fill', col);
      }
    });
  }

  select(i) {
    this.selected = i;
    this.svg.classList.toggle('has-selection', i !== null);
    for (const el of this.svg.querySelectorAll('[data-index]')) el.classList.toggle('selected', i !== null && +el.dataset.index === i);
    clear(this.selectionGroup);
    const stroke = i !== null ? this.strokes[i] : null;
    if (stroke && Array.isArray(stroke.contour) && stroke.contour.length > 2) {
      this.selectionGroup.append(
        s('polygon', { points: pointsAttr(stroke.contour), class: 'sel-halo', 'vector-effect': 'non-scaling-stroke' }),
        s('polygon', { points: pointsAttr(stroke.contour), class: 'sel-line', 'vector-effect': 'non-scaling-stroke' }));
    }
    // Keep the selected skeleton and badge on top of the others.
    if (stroke) for (const el of this.svg.querySelectorAll(`.skeleton[data-index="${i}"], .order-badge[data-index="${i}"]`)) el.parentNode.append(el);
  }

  /** Image pixels per screen pixel; markers are sized by it. */
  rescale() {
    const r = this.svg.getBoundingClientRect();
    if (!r.width || !r.height) return;
    const scale = Math.min(r.width / this.W, r.height / this.H);
    if (!scale) return;
    this.k = 1 / scale;
    const k = this.k;
    for (const el of this.svg.querySelectorAll('[data-r]')) el.setAttribute('r', (+el.dataset.r * k).toFixed(3));
    for (const el of this.svg.querySelectorAll('.order-badge')) {
      el.setAttribute('transform', `translate(${el.dataset.x} ${el.dataset.y}) scale(${k.toFixed(4)})`);
    }
  }

  toImage(ev) {
    const ctm = this.svg.getScreenCTM();
    if (!ctm) return null;
    const p = new DOMPoint(ev.clientX, ev.clientY).matrixTransform(ctm.inverse());
    if (p.x < 0 || p.y < 0 || p.x > this.W || p.y > this.H) return null;
    return [p.x, p.y];
  }

  /** The stroke at image point p: inside a mask (nearest skeleton wins among overlaps), else
   *  the nearest skeleton within 16 screen pixels; null when none. */
  hitTest(p) {
    const inside = [];
    this.hit.forEach((m, i) => {
      if (!m) return;
      const x = Math.floor(p[0] * m.w / this.W); const y = Math.floor(p[1] * m.h / this.H);
      if (x >= 0 && y >= 0 && x < m.w && y < m.h && m.data[y * m.w + x]) inside.push(i);
    });
    const dist = this.strokes.map((st) => distToPolyline(p, st.skeleton && st.skeleton.length ? st.skeleton : st.points));
    const pool = inside.length ? inside : dist.map((_, i) => i);
    let best = null;
    for (const i of pool) if (best === null || dist[i] < dist[best]) best = i;
    if (best === null) return null;
    if (!inside.length && !(dist[best] <= 16 * this.k)) return null;
    return best;
  }

  async loadHitMasks(strokes) {
    const token = ++this.loadToken;
    this.hit = strokes.map(() => null);
    const f = Math.min(1, HIT_SIZE / Math.max(this.W, this.H));
    const w = Math.max(1, Math.round(this.W * f)); const h = Math.max(1, Math.round(this.H * f));
    const canvas = document.createElement('canvas'); canvas.width = w; canvas.height = h;
    const ctx = canvas.getContext('2d', { willReadFrequently: true });
    for (let i = 0; i < strokes.length; i++) {
      if (!strokes[i].mask) continue;
      try {
        const img = new Image();
        img.src = strokes[i].mask;
        await img.decode();
        if (token !== this.loadToken) return;
        ctx.clearRect(0, 0, w, h);
        ctx.drawImage(img, 0, 0, w, h);
        const px = ctx.getImageData(0, 0, w, h).data;
        const data = new Uint8Array(w * h);
        for (let j = 0; j < data.length; j++) data[j] = px[j * 4] > 96 || px[j * 4 + 1] > 96 ? 1 : 0;
        this.hit[i] = { w, h, data };
      } catch { /* this stroke is hit by its skeleton only */ }
    }
  }

  destroy() { this.ro.disconnect(); this.svg.remove(); }
}
