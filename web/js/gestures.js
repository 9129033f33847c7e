// The Gestures page: record one stroke with a mouse, pen or finger (Pointer Events, coalesced
// samples kept), save it to a style as a Pointer Events file (POST /api/gestures, docs/gestures.md
// "Browser Pointer Events"), import a gesture file, list a style's gestures (their 15 points
// drawn small, the current one marked, Delete) and the style's strokes (GET /api/styles/{name}).
import { h, clear, byTestId, fmtDate } from './dom.js';
import { get, post, del } from './api.js';
import { settings } from './settings.js';
import { showError, clearError, say } from './notify.js';
import { LABELS, TAXONOMY, labelInfo } from './strokes.js';
import { shapeSvg, cleanPoints, bounds } from './shape.js';

const STYLE_RE = /^[A-Za-z0-9_-]{1,64}$/;
const INK = '#1d1d1f';
const POINT_COLOR = '#b8332b';

export function initGestures() {
  const el = (id) => byTestId(id);
  const styleInput = el('gesture-style-input');
  const styleList = el('gesture-style-list');
  const styleDesc = el('gesture-style-description');
  const typeSelect = el('gesture-type-select');
  const fiveBox = el('gesture-five');
  const extentInput = el('gesture-extent-input');
  const importButton = el('gesture-import-button');
  const importInput = el('gesture-import-input');
  const canvas = el('gesture-canvas');
  const uploadButton = el('gesture-upload');
  const clearButton = el('gesture-clear');
  const recordStatus = el('gesture-record-status');
  const list = el('gesture-list');
  const count = el('gesture-count');
  const refreshButton = el('gesture-refresh');
  const strokesList = el('style-strokes');
  const strokeCount = el('style-stroke-count');
  const styleInfo = el('style-info');
  const result = h('div', { class: 'gesture-result', 'data-testid': 'gesture-result', 'aria-live': 'polite', hidden: true });
  recordStatus.after(result);

  const ctx = canvas.getContext('2d');
  let styles = []; // GET /api/styles
  let events = []; // the recording: Pointer Events records, x and y in CSS pixels of the canvas
  let drawing = null; // {id, rect} while a pointer is down
  let extent = 0; // the canvas's CSS size when the recording was made
  let shown = null; // the server's 15 points for the recording, once uploaded (then it is saved)
  let busy = false;
  let active = false;
  let listGen = 0;
  let lastId = '';

  const opts = settings.getJSON('gestureOptions', {});
  styleInput.value = opts.style || '';

  // ---- type: the picker of cnchar's taxonomy and the five quick buttons
  for (const t of TAXONOMY) typeSelect.append(h('option', { value: t, lang: 'zh' }, t.replace('|', ' | ')));
  typeSelect.value = TAXONOMY.includes(opts.type) ? opts.type : '横';
  const fiveButtons = LABELS.map((l) => h('button', {
    type: 'button', class: 'label-button', 'data-testid': `gesture-set-${l.id}`, 'data-type': l.zh,
    style: { '--c': l.color }, title: `Key ${l.key}`, onclick: () => setType(l.zh),
  }, h('kbd', {}, l.key), ` ${l.name} `, h('span', { lang: 'zh' }, l.zh)));
  fiveBox.append(...fiveButtons);
  function setType(t) { typeSelect.value = t; remember(); markType(); }
  function markType() { for (const b of fiveButtons) b.setAttribute('aria-pressed', String(b.dataset.type === typeSelect.value)); }
  typeSelect.addEventListener('change', () => { remember(); markType(); });
  markType();
  function remember() { settings.setJSON('gestureOptions', { style: styleInput.value.trim(), type: typeSelect.value }); }

  // ---- style
  let styleTimer = 0;
  styleInput.addEventListener('input', () => {
    clearTimeout(styleTimer);
    styleTimer = setTimeout(styleChanged, 350);
  });
  styleInput.addEventListener('change', () => { clearTimeout(styleTimer); styleChanged(); });
  let styleShown = null;
  function styleChanged() {
    const name = styleInput.value.trim();
    if (name === styleShown) return;
    remember();
    if (active) history.replaceState(null, '', name && STYLE_RE.test(name) ? `#/gestures/${encodeURIComponent(name)}` : '#/gestures');
    reloadLists();
  }
  function styleName({ required }) {
    const name = styleInput.value.trim();
    if (!name && !required) return '';
    if (!STYLE_RE.test(name)) {
      showError(name ? `"${name}" is not a plain name: use letters, digits, - and _ (at most 64).` : 'Choose a style (an existing one or a new name).', 'Style');
      styleInput.focus();
      return null;
    }
    return name;
  }
  async function loadStyles() {
    try {
      const r = await get('/api/styles');
      styles = Array.isArray(r.styles) ? r.styles : [];
      clear(styleList);
      for (const st of styles) styleList.append(h('option', { value: st.name }, st.description || ''));
      describeStyle();
    } catch (e) { showError(e, 'Styles'); }
  }
  function describeStyle() {
    const name = styleInput.value.trim();
    const st = styles.find((x) => x.name === name);
    styleDesc.textContent = !name ? '' : st ? st.description || `${(st.types || []).length} stroke types`
      : STYLE_RE.test(name) ? 'A new style: it starts empty and writes only the types you record.'
        : 'Not a plain name: use letters, digits, - and _ (at most 64).';
  }

  // ---- recording
  canvas.addEventListener('pointerdown', (ev) => {
    if (drawing || busy) return; // one stroke at a time: a second finger is ignored
    if (ev.pointerType === 'mouse' && ev.button !== 0) return;
    ev.preventDefault();
    try { canvas.setPointerCapture(ev.pointerId); } catch { /* synthetic pointers cannot be captured */ }
    const rect = canvas.getBoundingClientRect();
    drawing = { id: ev.pointerId, rect };
    extent = Math.round(Math.max(rect.width, rect.height) * 10) / 10;
    events = [record(ev, 'pointerdown', rect)];
    shown = null; result.hidden = true;
    recordStatus.textContent = `Recording (${ev.pointerType || 'pointer'})…`;
    recordStatus.dataset.state = 'recording';
    renderButtons();
    redraw();
  });
  canvas.addEventListener('pointermove', (ev) => {
    if (!drawing || ev.pointerId !== drawing.id) return;
    ev.preventDefault();
    const samples = typeof ev.getCoalescedEvents === 'function' ? ev.getCoalescedEvents() : [];
    const from = events.length - 1;
    for (const e of samples.length ? samples : [ev]) push(record(e, 'pointermove', drawing.rect));
    drawSegments(from);
  });
  canvas.addEventListener('pointerup', (ev) => {
    if (!drawing || ev.pointerId !== drawing.id) return;
    ev.preventDefault();
    push(record(ev, 'pointerup', drawing.rect));
    drawing = null;
    finished();
  });
  const cancel = (ev) => {
    if (!drawing || ev.pointerId !== drawing.id) return;
    drawing = null; events = [];
    recordStatus.textContent = 'The stroke was interrupted (the pointer was cancelled); draw it again.';
    recordStatus.dataset.state = 'cancelled';
    renderButtons(); redraw();
  };
  canvas.addEventListener('pointercancel', cancel);
  canvas.addEventListener('lostpointercapture', (ev) => { if (drawing && ev.pointerId === drawing.id) cancel(ev); });

  function record(e, type, rect) {
    return {
      type, pointerType: e.pointerType || 'mouse', pointerId: e.pointerId, t: Math.round(e.timeStamp * 1000) / 1000,
      x: Math.round((e.clientX - rect.left) * 100) / 100, y: Math.round((e.clientY - rect.top) * 100) / 100,
      pressure: Math.round((e.pressure || 0) * 1000) / 1000, tiltX: e.tiltX || 0, tiltY: e.tiltY || 0,
    };
  }
  /** Appends a sample; t must increase (the server refuses a repeated time), and browsers round
   *  timeStamp (to 0.1 ms or coarser), so a repeated stamp is moved 1 µs after the one before. */
  function push(rec) {
    const prev = events[events.length - 1];
    if (prev && !(rec.t > prev.t)) rec.t = Math.round((prev.t + 0.001) * 1000) / 1000;
    events.push(rec);
  }
  function pathOf(evs) { return evs.map((e) => [e.x, e.y]); }
  function finished() {
    const pts = pathOf(events);
    const b = bounds(pts);
    const size = b ? Math.max(b[2] - b[0], b[3] - b[1]) : 0;
    if (events.length < 3 || size < 2) {
      events = [];
      recordStatus.textContent = 'That was a tap, not a stroke: press, draw and release.';
      recordStatus.dataset.state = 'short';
    } else {
      recordStatus.textContent = `Recorded ${events.length} samples (${events[0].pointerType}). Choose the style and type, then Save to style.`;
      recordStatus.dataset.state = 'recorded';
    }
    canvas.dataset.samples = String(events.length);
    renderButtons(); redraw();
  }

  // ---- drawing the canvas (in CSS pixels; the backing store follows devicePixelRatio)
  function fit() {
    const r = canvas.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(r.width * dpr)); const hh = Math.max(1, Math.round(r.height * dpr));
    if (canvas.width !== w || canvas.height !== hh) { canvas.width = w; canvas.height = hh; }
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    return r;
  }
  new ResizeObserver(() => redraw()).observe(canvas);
  function widthOf(e) { return 2 + 12 * (e.pointerType === 'mouse' ? 0.45 : Math.max(0.05, e.pressure)); }
  function guides(r) {
    ctx.save();
    ctx.strokeStyle = '#e3aaa4'; ctx.lineWidth = 1; ctx.setLineDash([4, 4]);
    ctx.beginPath();
    ctx.moveTo(r.width / 2, 0); ctx.lineTo(r.width / 2, r.height);
    ctx.moveTo(0, r.height / 2); ctx.lineTo(r.width, r.height / 2);
    ctx.moveTo(0, 0); ctx.lineTo(r.width, r.height);
    ctx.moveTo(r.width, 0); ctx.lineTo(0, r.height);
    ctx.stroke();
    ctx.restore();
  }
  function drawSegments(from) {
    ctx.lineCap = 'round'; ctx.lineJoin = 'round'; ctx.strokeStyle = INK;
    for (let i = Math.max(1, from); i < events.length; i++) {
      const a = events[i - 1]; const b = events[i];
      ctx.lineWidth = widthOf(b);
      ctx.beginPath(); ctx.moveTo(a.x, a.y); ctx.lineTo(b.x, b.y); ctx.stroke();
    }
  }
  function redraw() {
    const r = fit();
    ctx.clearRect(0, 0, r.width, r.height);
    guides(r);
    if (events.length) {
      if (events.length === 1) {
        ctx.fillStyle = INK; ctx.beginPath(); ctx.arc(events[0].x, events[0].y, widthOf(events[0]) / 2, 0, 2 * Math.PI); ctx.fill();
      }
      drawSegments(1);
    }
    if (shown && events.length) drawPoints(shown);
  }
  /** The server's 15 points over the drawing: their box fitted onto the drawn path's box. */
  function drawPoints(points) {
    const pts = cleanPoints(points);
    const pb = bounds(pts); const db = bounds(pathOf(events));
    if (!pb || !db) return;
    const ps = Math.max(pb[2] - pb[0], pb[3] - pb[1]) || 1;
    const ds = Math.max(db[2] - db[0], db[3] - db[1]) || 1;
    const k = ds / ps;
    const map = ([x, y]) => [(db[0] + db[2]) / 2 + (x - (pb[0] + pb[2]) / 2) * k, (db[1] + db[3]) / 2 + (y - (pb[1] + pb[3]) / 2) * k];
    ctx.save();
    ctx.strokeStyle = POINT_COLOR; ctx.fillStyle = '#fff'; ctx.lineWidth = 2;
    ctx.beginPath();
    pts.map(map).forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
    ctx.stroke();
    pts.map(map).forEach(([x, y], i) => {
      ctx.beginPath(); ctx.arc(x, y, i ? 4 : 6, 0, 2 * Math.PI);
      ctx.fillStyle = i ? '#fff' : POINT_COLOR; ctx.fill(); ctx.stroke();
    });
    ctx.restore();
  }

  // ---- saving the recording, importing a file
  const recorded = () => events.length >= 3 && events[events.length - 1].type === 'pointerup';
  function renderButtons() {
    uploadButton.disabled = busy || !recorded() || !!drawing || !!shown;
    clearButton.disabled = busy || !events.length || !!drawing;
    importButton.disabled = busy;
  }
  clearButton.addEventListener('click', () => {
    events = []; shown = null; result.hidden = true; delete canvas.dataset.samples;
    recordStatus.textContent = 'Draw a stroke in the box.'; recordStatus.dataset.state = '';
    renderButtons(); redraw();
  });
  uploadButton.addEventListener('click', async () => {
    if (!recorded()) return;
    const body = JSON.stringify({ events });
    const blob = new Blob([body], { type: 'application/json' });
    const r = await send(blob, 'recording.json', extent, 'Save gesture');
    if (r) {
      shown = Array.isArray(r.points) ? r.points : [];
      renderButtons();
      redraw();
      recordStatus.textContent = `Saved as ${r.style}'s ${r.type}: ${r.samples ?? events.length} samples became ${cleanPoints(r.points).length} points (red).`;
      recordStatus.dataset.state = 'saved';
    }
  });
  importButton.addEventListener('click', () => importInput.click());
  importInput.addEventListener('change', async () => {
    const f = importInput.files && importInput.files[0];
    importInput.value = '';
    if (!f) return;
    if (!/\.(csv|skeleton|bvh|json)$/i.test(f.name)) { showError(`${f.name}: the server reads .csv, .skeleton, .bvh and .json gesture files.`, 'Import'); return; }
    const ext = extentInput.value.trim();
    if (ext && !(+ext > 0)) { showError('The extent must be a positive number (or empty).', 'Import'); extentInput.focus(); return; }
    const r = await send(f, f.name, ext ? +ext : 0, 'Import');
    if (r) say(`${f.name}: saved as ${r.style}'s ${r.type} (${r.samples ?? '?'} samples).`);
  });

  async function send(blob, name, ext, what) {
    const style = styleName({ required: true });
    if (!style) return null;
    const type = typeSelect.value;
    const form = new FormData();
    form.append('file', blob, name);
    form.append('style', style);
    form.append('type', type);
    if (ext > 0) form.append('extent', String(ext));
    busy = true; renderButtons();
    uploadButton.setAttribute('aria-busy', 'true');
    try {
      const r = await post('/api/gestures', { body: form });
      clearError();
      lastId = r.id || '';
      showResult(r);
      remember();
      if (!styles.some((x) => x.name === style)) await loadStyles(); // a new style now exists
      reloadLists();
      return r;
    } catch (e) {
      showError(e, what);
      return null;
    } finally {
      busy = false; renderButtons();
      uploadButton.removeAttribute('aria-busy');
    }
  }
  function showResult(r) {
    clear(result);
    const pts = cleanPoints(r.points);
    const info = labelInfo(r.type);
    result.dataset.points = String(pts.length);
    if (r.id) result.dataset.id = r.id; else delete result.dataset.id;
    result.append(
      shapeSvg(pts, { size: 96, label: `The stored stroke ${r.type}`, testid: 'gesture-result-shape', color: POINT_COLOR }),
      h('div', {},
        h('p', {}, h('strong', { lang: 'zh' }, r.type), info ? ` (${info.name})` : '', ` in ${r.style}`),
        h('p', { class: 'muted small-text', 'data-testid': 'gesture-result-text' }, `${pts.length} points from ${r.samples ?? '?'} samples; the style now has ${r.types ?? '?'} types.`),
        r.id ? h('p', { class: 'muted small-text' }, 'Gesture ', h('code', {}, r.id)) : null));
    result.hidden = false;
  }

  // ---- the gestures and the style's strokes
  refreshButton.addEventListener('click', () => reloadLists());
  async function reloadLists() {
    const name = styleInput.value.trim();
    styleShown = name;
    describeStyle();
    const gen = ++listGen;
    const valid = !name || STYLE_RE.test(name);
    // Only a style GET /api/styles lists is asked for (a new name has no strokes yet).
    const known = valid && styles.some((x) => x.name === name);
    list.setAttribute('aria-busy', 'true');
    const [gs, st] = await Promise.allSettled([
      valid ? get(`/api/gestures${name ? `?style=${encodeURIComponent(name)}` : ''}`) : Promise.resolve({ gestures: [] }),
      known ? get(`/api/styles/${encodeURIComponent(name)}`) : Promise.resolve(null),
    ]);
    if (gen !== listGen) return;
    list.removeAttribute('aria-busy');
    if (gs.status === 'fulfilled') renderGestures(Array.isArray(gs.value.gestures) ? gs.value.gestures : [], name);
    else { renderGestures([], name); showError(gs.reason, 'Gestures'); }
    if (st.status === 'fulfilled') renderStyle(st.value, name, !known);
    else if (st.reason && st.reason.status === 404) renderStyle(null, name, true);
    else { renderStyle(null, name); showError(st.reason, 'Style'); }
  }

  function renderGestures(items, name) {
    clear(list);
    count.textContent = `(${items.length})`;
    if (!items.length) {
      list.append(h('li', { class: 'muted' }, name ? `No gestures recorded for ${name} yet.` : 'No gestures recorded yet.'));
      return;
    }
    for (const g of items) {
      const pts = cleanPoints(g.points);
      const info = labelInfo(g.type);
      const deleteButton = h('button', {
        type: 'button', class: 'small', 'data-testid': `gesture-${g.id}-delete`,
        'aria-label': `Delete gesture ${g.type} of ${g.style} (${g.id.slice(0, 6)})`, onclick: () => remove(g),
      }, 'Delete');
      list.append(h('li', {
        class: ['gesture-item', g.current && 'current', g.id === lastId && 'fresh'], 'data-testid': `gesture-${g.id}`,
        'data-id': g.id, 'data-current': String(!!g.current), 'data-type': g.type, 'data-points': pts.length,
      },
      shapeSvg(pts, { size: 56, label: `Gesture ${g.type}`, testid: `gesture-${g.id}-shape` }),
      h('div', { class: 'meta' },
        h('span', {}, h('strong', { lang: 'zh' }, g.type || '?'), info ? ` ${info.name}` : '', name ? '' : ` · ${g.style}`,
          g.current ? h('span', { class: 'badge current-badge', 'data-testid': `gesture-${g.id}-current`, title: "the style's stroke of this type" }, 'current') : null),
        h('span', { class: 'muted small-text' }, `${g.samples ?? '?'} samples · ${pts.length} points · ${fmtDate(g.created_at)}`),
        g.source ? h('span', { class: 'muted small-text source' }, g.source) : null),
      deleteButton));
    }
  }

  async function remove(g) {
    try {
      const r = await del(`/api/gestures/${encodeURIComponent(g.id)}`);
      clearError();
      say(`Deleted the ${g.type} gesture of ${g.style}${r && Array.isArray(r.types) ? `; the style has ${r.types.length} types` : ''}.`);
      if (g.id === lastId) lastId = '';
      reloadLists();
    } catch (e) { showError(e, 'Delete gesture'); }
  }

  function renderStyle(st, name, missing = false) {
    clear(strokesList);
    strokeCount.textContent = '';
    if (!name) { styleInfo.textContent = 'Choose a style to see its strokes.'; return; }
    if (!st) {
      styleInfo.textContent = missing ? `${name} does not exist yet: a recorded stroke creates it.` : '';
      return;
    }
    const strokes = Array.isArray(st.strokes) ? st.strokes : [];
    strokeCount.textContent = `(${strokes.length})`;
    styleInfo.textContent = `${st.builtin ? 'Built-in' : 'Your style'}${st.description ? `: ${st.description}` : ''}`;
    strokes.forEach((k, i) => {
      strokesList.append(h('li', { class: 'style-stroke', 'data-testid': `style-stroke-${i}`, 'data-type': k.type },
        shapeSvg(k.points, { size: 48, label: `${k.type}` }),
        h('span', { lang: 'zh', class: 'type' }, k.type),
        k.source ? h('span', { class: 'muted small-text source', title: k.source }, k.source) : null));
    });
  }

  // ---- keys (called by app.js while this page is shown): 1-5 choose the type
  function onKey(ev) {
    if (ev.altKey || ev.ctrlKey || ev.metaKey) return false;
    const l = LABELS.find((x) => x.key === ev.key);
    if (l) { setType(l.zh); say(`Stroke type: ${l.zh} (${l.name}).`, 2000); return true; }
    return false;
  }

  async function enter(param) {
    active = true;
    if (param && param !== styleInput.value.trim()) styleInput.value = param;
    renderButtons();
    redraw();
    await loadStyles();
    if (styleShown !== styleInput.value.trim() || !list.childElementCount) reloadLists();
  }
  function leave() { active = false; }

  return { enter, leave, onKey };
}
