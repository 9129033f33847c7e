// A stroke's 15 points drawn small: an SVG fitted to the points' box (y down), the path as a
// line, the points as dots and the first point marked (where the brush starts).
import { s, pointsAttr } from './dom.js';

/** Usable [x, y] pairs of pts (others dropped). */
export function cleanPoints(pts) {
  return (Array.isArray(pts) ? pts : [])
    .filter((p) => Array.isArray(p) && Number.isFinite(+p[0]) && Number.isFinite(+p[1]))
    .map((p) => [+p[0], +p[1]]);
}

/** The box [x0, y0, x1, y1] of pts, or null. */
export function bounds(pts) {
  if (!pts.length) return null;
  let x0 = Infinity; let y0 = Infinity; let x1 = -Infinity; let y1 = -Infinity;
  for (const [x, y] of pts) { x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y); }
  return [x0, y0, x1, y1];
}

/** shapeSvg(points, {size, label, testid, color}) -> <svg role="img"> of the points. */
export function shapeSvg(points, { size = 72, label = 'stroke shape', testid, color = '#1d1d1f' } = {}) {
  const pts = cleanPoints(points);
  const svg = s('svg', {
    class: 'shape', width: size, height: size, viewBox: '0 0 100 100', role: 'img',
    'aria-label': `${label}, ${pts.length} points`, 'data-testid': testid, 'data-points': pts.length,
  });
  svg.append(s('rect', { x: 0.5, y: 0.5, width: 99, height: 99, rx: 6, class: 'shape-bg' }));
  const b = bounds(pts);
  if (!b) return svg;
  const span = Math.max(b[2] - b[0], b[3] - b[1]) || 1;
  const k = 80 / span;
  const ox = 50 - ((b[0] + b[2]) / 2) * k; const oy = 50 - ((b[1] + b[3]) / 2) * k;
  const view = pts.map(([x, y]) => [ox + x * k, oy + y * k]);
  svg.append(s('polyline', { points: pointsAttr(view), class: 'shape-line', stroke: color }));
  view.forEach(([x, y], i) => svg.append(s('circle', { cx: x, cy: y, r: i === 0 ? 4.2 : 2.4, class: i === 0 ? 'shape-start' : 'shape-dot', fill: i === 0 ? color : undefined })));
  return svg;
}
