// Stroke vocabulary: the paper's five labels, cnchar's taxonomy, colours, and what a stroke
// shows (the teacher's label when there is one, else the classifier's).

/** The five labels of the paper; key is the number key that sets it. */
export const LABELS = [
  { id: 'horizontal', name: 'horizontal', zh: '横', key: '1', color: '#0072b2' },
  { id: 'vertical', name: 'vertical', zh: '竖', key: '2', color: '#d55e00' },
  { id: 'left-falling', name: 'left-falling', zh: '撇', key: '3', color: '#009e73' },
  { id: 'right-falling', name: 'right-falling', zh: '捺', key: '4', color: '#b0489a' },
  { id: 'point', name: 'point', zh: '点', key: '5', color: '#e69f00' },
];
export const UNKNOWN_COLOR = '#8a8a8a';

/** cnchar's stroke names; "a|b" is one type with two names, sent as written. */
export const TAXONOMY = ('点 横 竖 撇 捺 提 横折 横撇|横钩 横折钩 竖提 竖钩 竖弯钩 横折弯钩|横斜钩 撇点 撇折 '
  + '竖折|竖弯 横折提 弯钩 斜钩 横折折撇 竖折折钩 横折折|横折弯 竖折撇|竖折折 横折折折钩 横撇弯钩 卧钩').split(' ');

const LABEL_OF_TYPE = { 横: 'horizontal', 竖: 'vertical', 撇: 'left-falling', 捺: 'right-falling', 点: 'point' };
const BY_ID = Object.fromEntries(LABELS.map((l) => [l.id, l]));

export const labelInfo = (id) => BY_ID[id] || null;
export const colorOf = (label) => (BY_ID[label] ? BY_ID[label].color : UNKNOWN_COLOR);
/** The five-class label of a cnchar type or label name, or null (compound strokes). */
export const labelOfType = (t) => (BY_ID[t] ? t : LABEL_OF_TYPE[t] || null);

/** What a stroke shows: {type, label, byTeacher, teacher, at, predicted: {type, label}}. */
export function effective(stroke) {
  const predicted = { type: stroke.type ?? null, label: stroke.label ?? null };
  const t = stroke.teacher;
  if (t && typeof t === 'object') {
    const type = t.type ?? null;
    const label = t.label !== undefined ? t.label : labelOfType(type);
    return { type, label: label ?? labelOfType(type), byTeacher: true, teacher: t.teacher || '', at: t.at || '', predicted };
  }
  return { ...predicted, byTeacher: false, teacher: '', at: '', predicted };
}

export function meanWidth(stroke) {
  const w = Array.isArray(stroke.width) ? stroke.width.filter(Number.isFinite) : [];
  return w.length ? w.reduce((a, b) => a + b, 0) / w.length : null;
}

/** The point where the brush starts: the skeleton's first point, else the first of the 15. */
export function startPoint(stroke) {
  if (Array.isArray(stroke.skeleton) && stroke.skeleton.length) return stroke.skeleton[0];
  if (Array.isArray(stroke.points) && stroke.points.length) return stroke.points[0];
  return null;
}

/** Distance from p to a polyline. */
export function distToPolyline(p, pts) {
  if (!Array.isArray(pts) || !pts.length) return Infinity;
  if (pts.length === 1) return Math.hypot(p[0] - pts[0][0], p[1] - pts[0][1]);
  let best = Infinity;
  for (let i = 1; i < pts.length; i++) {
    const [ax, ay] = pts[i - 1]; const [bx, by] = pts[i];
    const dx = bx - ax; const dy = by - ay; const L = dx * dx + dy * dy;
    const t = L ? Math.max(0, Math.min(1, ((p[0] - ax) * dx + (p[1] - ay) * dy) / L)) : 0;
    best = Math.min(best, Math.hypot(p[0] - (ax + t * dx), p[1] - (ay + t * dy)));
  }
  return best;
}
