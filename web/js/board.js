// The 2D board view of a planned job: an SVG in board millimetres (u right, v down), the cell
// of each character, each stroke's points_mm as segments whose width follows depth_mm,
// numbered in writing order, and the first point that failed preflight.
import { s, clear } from './dom.js';
import { colorOf, labelOfType } from './strokes.js';

// The width the pen writes at each point is the server's (width_mm, by the arm's pen curve); a
// job planned before widths were sent draws a thin even line.
const UNKNOWN_WIDTH_MM = 0.8;
const widthAt = (widths, j) => (Number.isFinite(widths[j]) ? widths[j] : UNKNOWN_WIDTH_MM);

export class Board {
  constructor(host) {
    this.svg = s('svg', { class: 'board', 'data-testid': 'board-svg', role: 'img', 'aria-label': 'Board, nothing planned', viewBox: '0 0 100 100', preserveAspectRatio: 'xMidYMid meet' });
    host.append(this.svg);
    this.segments = []; this.total = 0;
  }

  /** job: the API's job; layout: the layout it was planned with (or null). */
  show(job, layout) {
    clear(this.svg);
    this.segments = []; this.total = 0;
    const strokes = (job && job.board && Array.isArray(job.board.strokes)) ? job.board.strokes : [];
    const bad = job && ((job.preflight && job.preflight.board_mm) || job.board_mm);
    const cellMm = layout && Number.isFinite(+layout.cell_mm) ? +layout.cell_mm : 80;
    // Cells: from the API when it sends them, else the layout for the first character and a
    // square of the cell size centred on the ink of the others.
    const byChar = new Map();
    for (const st of strokes) {
      const k = st.character ?? 0;
      if (!byChar.has(k)) byChar.set(k, []);
      byChar.get(k).push(...(st.points_mm || []));
    }
    const cells = [];
    if (job && job.board && Array.isArray(job.board.cells)) {
      for (const c of job.board.cells) if (Array.isArray(c) && c.length >= 3) cells.push([c[0], c[1], c[2], c[3] ?? c[2]]);
    } else {
      for (const [k, pts] of [...byChar.entries()].sort((a, b) => a[0] - b[0])) {
        if (k === 0 && layout && Array.isArray(layout.at)) { cells.push([+layout.at[0], +layout.at[1], cellMm, cellMm]); continue; }
        // Estimated: the placement centres each character's ink in its cell.
        if (!pts.length) continue;
        const us = pts.map((p) => p[0]); const vs = pts.map((p) => p[1]);
        const cu = (Math.min(...us) + Math.max(...us)) / 2; const cv = (Math.min(...vs) + Math.max(...vs)) / 2;
        cells.push([cu - cellMm / 2, cv - cellMm / 2, cellMm, cellMm, true]);
      }
    }
    if (!strokes.length && !cells.length && layout && Array.isArray(layout.at)) cells.push([+layout.at[0], +layout.at[1], cellMm, cellMm]);

    // The view: every cell, point and the failed point, with a margin.
    let u0 = Infinity; let v0 = Infinity; let u1 = -Infinity; let v1 = -Infinity;
    const grow = (u, v) => { if (Number.isFinite(u) && Number.isFinite(v)) { u0 = Math.min(u0, u); v0 = Math.min(v0, v); u1 = Math.max(u1, u); v1 = Math.max(v1, v); } };
    for (const c of cells) { grow(c[0], c[1]); grow(c[0] + c[2], c[1] + c[3]); }
    for (const st of strokes) for (const p of st.points_mm || []) grow(p[0], p[1]);
    if (Array.isArray(bad)) grow(bad[0], bad[1]);
    if (!Number.isFinite(u0)) { u0 = 0; v0 = 0; u1 = cellMm; v1 = cellMm; }
    const size = Math.max(u1 - u0, v1 - v0, 10);
    const m = size * 0.08;
    this.svg.setAttribute('viewBox', `${(u0 - m).toFixed(2)} ${(v0 - m).toFixed(2)} ${(u1 - u0 + 2 * m).toFixed(2)} ${(v1 - v0 + 2 * m).toFixed(2)}`);
    const unit = size / 100; // marker sizes follow the drawing

    const gCells = s('g', { class: 'cells' });
    for (const [u, v, w, hgt, guessed] of cells) {
      gCells.append(
        s('rect', { x: u, y: v, width: w, height: hgt, class: 'cell', 'stroke-width': unit * 0.5 }),
        s('line', { x1: u + w / 2, y1: v, x2: u + w / 2, y2: v + hgt, class: 'guide', 'stroke-width': unit * 0.25 }),
        s('line', { x1: u, y1: v + hgt / 2, x2: u + w, y2: v + hgt / 2, class: 'guide', 'stroke-width': unit * 0.25 }),
        s('line', { x1: u, y1: v, x2: u + w, y2: v + hgt, class: 'guide diag', 'stroke-width': unit * 0.2 }),
        s('line', { x1: u + w, y1: v, x2: u, y2: v + hgt, class: 'guide diag', 'stroke-width': unit * 0.2 }),
        s('text', { x: u, y: v - unit * 1.5, class: 'cell-label', 'font-size': unit * 3.2 }, `${guessed ? '≈ ' : ''}(${fmt(u)}, ${fmt(v)}) mm · ${fmt(w)} mm cell`));
    }
    this.svg.append(gCells);

    const gInk = s('g', { class: 'ink' });
    const gNum = s('g', { class: 'numbers' });
    strokes.forEach((st, i) => {
      const pts = st.points_mm || []; const wid = Array.isArray(st.width_mm) ? st.width_mm : [];
      const g = s('g', { class: 'board-stroke', 'data-testid': `board-stroke-${i}`, 'data-type': st.type || '' });
      g.append(s('title', {}, `Stroke ${i + 1}${st.type ? `: ${st.type}` : ''}`));
      for (let j = 1; j < pts.length; j++) {
        const w = (widthAt(wid, j - 1) + widthAt(wid, j)) / 2;
        const len = Math.hypot(pts[j][0] - pts[j - 1][0], pts[j][1] - pts[j - 1][1]);
        const seg = s('line', { x1: pts[j - 1][0], y1: pts[j - 1][1], x2: pts[j][0], y2: pts[j][1], 'stroke-width': w.toFixed(3) });
        g.append(seg);
        this.total += len;
        this.segments.push({ el: seg, end: this.total });
      }
      if (pts.length === 1) g.append(s('circle', { cx: pts[0][0], cy: pts[0][1], r: widthAt(wid, 0) / 2 }));
      gInk.append(g);
      if (pts.length) {
        // The number sits just before the stroke's start, as in a copybook.
        const r = unit * 2.6;
        let [u, v] = pts[0];
        const far = pts.find((p) => Math.hypot(p[0] - pts[0][0], p[1] - pts[0][1]) > r);
        if (far) {
          const dx = far[0] - pts[0][0]; const dy = far[1] - pts[0][1]; const L = Math.hypot(dx, dy);
          u -= dx / L * r * 1.1; v -= dy / L * r * 1.1;
        }
        gNum.append(s('g', { class: 'board-number', transform: `translate(${u} ${v})`, 'data-testid': `board-number-${i}` },
          s('circle', { r, fill: colorOf(labelOfType(st.type)) }),
          s('text', { 'font-size': r * 1.25, 'text-anchor': 'middle', 'dominant-baseline': 'central' }, String(i + 1))));
      }
    });
    this.svg.append(gInk, gNum);

    if (Array.isArray(bad) && job && job.preflight && job.preflight.ok === false) {
      const [u, v] = bad; const r = unit * 4;
      this.svg.append(s('g', { class: 'bad-point', 'data-testid': 'preflight-marker', transform: `translate(${u} ${v})` },
        s('circle', { r, 'stroke-width': unit * 0.8 }),
        s('line', { x1: -r, y1: -r, x2: r, y2: r, 'stroke-width': unit * 0.8 }),
        s('line', { x1: -r, y1: r, x2: r, y2: -r, 'stroke-width': unit * 0.8 }),
        // The label goes toward the middle of the view so that it is never cut off.
        s('text', { x: u > (u0 + u1) / 2 ? -r * 1.3 : r * 1.3, y: v > (v0 + v1) / 2 ? -r * 1.3 : r * 2.2, 'text-anchor': u > (u0 + u1) / 2 ? 'end' : 'start', 'font-size': unit * 3.4, 'stroke-width': unit * 0.9 }, `(${fmt(u)}, ${fmt(v)}) mm`)));
    }
    if (!strokes.length && !cells.length) {
      this.svg.append(s('text', { x: (u0 + u1) / 2, y: (v0 + v1) / 2, 'text-anchor': 'middle', class: 'board-empty', 'font-size': unit * 4.5 }, 'Plan a job to see it on the board'));
    }
    this.svg.setAttribute('aria-label', strokes.length
      ? `Board: ${strokes.length} strokes in ${cells.length} cell${cells.length === 1 ? '' : 's'}` : 'Board, nothing planned');
  }

  /** Marks the part written so far (progress 0..1, approximately: by path length). */
  setProgress(p, writing) {
    this.svg.classList.toggle('writing', !!writing);
    const done = Math.max(0, Math.min(1, +p || 0)) * this.total;
    for (const seg of this.segments) seg.el.classList.toggle('done', seg.end <= done + 1e-9);
  }
}

function fmt(x) { return Number.isFinite(+x) ? String(Math.round(+x * 10) / 10) : '?'; }
