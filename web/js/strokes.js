// Stroke vocabulary: the paper's five labels, cnchar's taxonomy, colours, and what a stroke
// shows (the teacher's label when there is one, else the classifier's).

// The vocabulary itself is the engine's (GET /api/taxonomy, loaded once by loadTaxonomy
// before the pages are built); only how each class looks and which key sets it live here.
const LOOK = {
  horizontal: { key: '1', color: '#0072b2' },
  vertical: { key: '2', color: '#d55e00' },
  'left-falling': { key: '3', color: '#009e73' },
  'right-falling': { key: '4', color: '#b0489a' },
  point: { key: '5', color: '#e69f00' },
};
export const UNKNOWN_COLOR = '#8a8a8a';

/** The five classes of the paper, {id, name, zh, key, color}, in the API's order. */
export const LABELS = [];
/** cnchar's stroke names, most frequent first; "a|b" is one type with two names, sent as written. */
export const TAXONOMY = [];
const LABEL_OF_TYPE = {};
const BY_ID = {};

/** Fills LABELS and TAXONOMY from the server's taxonomy ({classes, types}). */
export function setTaxonomy(taxonomy) {
  const classes = (taxonomy && Array.isArray(taxonomy.classes)) ? taxonomy.classes : [];
  const types = (taxonomy && Array.isArray(taxonomy.types)) ? taxonomy.types : [];
  LABELS.splice(0, LABELS.length, ...classes.map((c, i) => ({
    id: c.name, name: c.name, zh: c.primitive, key: (LOOK[c.name] || {}).key || String(i + 1), color: (LOOK[c.name] || {}).color || UNKNOWN_COLOR,
  })));
  TAXONOMY.splice(0, TAXONOMY.length, ...types.map((t) => t.name));
  for (const k of Object.keys(LABEL_OF_TYPE)) delete LABEL_OF_TYPE[k];
  for (const t of types) if (t.class) LABEL_OF_TYPE[t.name] = t.class;
  for (const k of Object.keys(BY_ID)) delete BY_ID[k];
  for (const l of LABELS) BY_ID[l.id] = l;
}

/** GET /api/taxonomy into LABELS and TAXONOMY; throws when the server does not answer. */
export async function loadTaxonomy(get) {
  setTaxonomy(await get('/api/taxonomy'));
}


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
