// The Label page: a teacher's work list (GET /api/labeling): the strokes without a teacher
// label, least confident first, one at a time: its mask over the character, the classifier's
// type and confidence; keys 1-5 or the picker label it (PUT .../strokes/{i}/label) and move on;
// S skips; Ctrl+Z undoes the last label (see undo()).
import { h, s, clear, byTestId } from './dom.js';
import { get, put } from './api.js';
import { settings } from './settings.js';
import { showError, clearError, say } from './notify.js';
import { LABELS, TAXONOMY, labelOfType, colorOf } from './strokes.js';

const LIMIT = 50;
const MASK_COLOR = '#b8332b';
const keyOf = (it) => `${it.character}:${it.index}`;

export function initLabel() {
  const el = (id) => byTestId(id);
  const progress = el('labeling-progress');
  const progressText = el('labeling-progress-text');
  const teacherInput = el('labeling-teacher');
  const refreshButton = el('labeling-refresh');
  const restartButton = el('labeling-restart');
  const queueText = el('labeling-queue');
  const view = el('labeling-view');
  const empty = el('labeling-empty');
  const which = el('labeling-which');
  const typeEl = el('labeling-type');
  const labelEl = el('labeling-label');
  const confEl = el('labeling-confidence');
  const fiveBox = el('labeling-five');
  const picker = el('labeling-picker');
  const skipButton = el('labeling-skip');
  const undoButton = el('labeling-undo');
  const status = el('labeling-status');

  let counts = null; // {total, labelled} as the server last said
  let items = []; // the strokes still to show, after cur
  let cur = null; // the stroke shown
  let curNote = '';
  const skipped = new Set();
  const done = new Set(); // labelled in this session (a list fetched meanwhile may still hold them)
  const undoStack = [];
  let queue = Promise.resolve();
  let pending = 0;
  let loading = null;
  let saves = 0; // labels saved so far
  let active = false;
  let imageToken = 0;

  // ---- the view: the character's image with the stroke's mask tinted on top
  const svg = s('svg', {
    class: 'overlay labeling-svg', 'data-testid': 'labeling-svg', role: 'img', viewBox: '0 0 1 1',
    preserveAspectRatio: 'xMidYMid meet', 'aria-label': 'The stroke to label', hidden: true,
  });
  svg.append(s('defs', {}, s('filter', { id: 'labeling-tint', x: 0, y: 0, width: 1, height: 1, 'color-interpolation-filters': 'sRGB' },
    s('feColorMatrix', { type: 'matrix', values: `0 0 0 0 ${0xb8 / 255}  0 0 0 0 ${0x33 / 255}  0 0 0 0 ${0x2b / 255}  .8 0 0 0 0` }))));
  const photo = s('image', { x: 0, y: 0, width: 1, height: 1, preserveAspectRatio: 'none', class: 'labeling-photo', 'data-testid': 'labeling-photo' });
  const mask = s('image', { x: 0, y: 0, width: 1, height: 1, preserveAspectRatio: 'none', filter: 'url(#labeling-tint)', class: 'labeling-mask', 'data-testid': 'labeling-mask' });
  svg.append(photo, mask);
  view.append(svg);
  const openLink = h('a', { href: '#/decompose', 'data-testid': 'labeling-open', class: 'small-text' }, 'Open this character in Decompose');
  view.after(h('p', { class: 'labeling-links' }, openLink));

  // ---- controls
  const fiveButtons = LABELS.map((l) => h('button', {
    type: 'button', class: 'label-button', 'data-testid': `labeling-set-${l.id}`, 'data-type': l.zh,
    style: { '--c': l.color }, onclick: () => label(l.zh), title: `Key ${l.key}`,
  }, h('kbd', {}, l.key), ` ${l.name} `, h('span', { lang: 'zh' }, l.zh)));
  fiveBox.append(...fiveButtons);
  const typeButtons = TAXONOMY.map((t, i) => h('button', {
    type: 'button', class: 'type-button', lang: 'zh', 'data-testid': `labeling-type-${i}`, 'data-type': t,
    onclick: () => label(t),
  }, t.replace('|', ' | ')));
  picker.append(...typeButtons);
  teacherInput.value = settings.teacher;
  teacherInput.addEventListener('input', () => { settings.teacher = teacherInput.value.trim(); });
  refreshButton.addEventListener('click', () => load());
  restartButton.addEventListener('click', () => { skipped.clear(); load(); });
  skipButton.addEventListener('click', () => skip());
  undoButton.addEventListener('click', () => undo());

  // ---- the work list
  function load() {
    if (loading) return loading;
    loading = (async () => {
      view.setAttribute('aria-busy', 'true');
      const gen = saves;
      let again = false;
      try {
        const r = await get(`/api/labeling?limit=${LIMIT}`);
        // A label saved while this was on its way: this answer may not count it; ask again.
        again = gen !== saves;
        counts = { total: +r.total || 0, labelled: +r.labelled || 0 };
        const curKey = cur ? keyOf(cur) : null;
        items = (Array.isArray(r.next) ? r.next : [])
          .filter((it) => it && it.character && Number.isInteger(it.index))
          .filter((it) => !skipped.has(keyOf(it)) && !done.has(keyOf(it)) && keyOf(it) !== curKey);
        if (!cur) next();
      } catch (e) {
        showError(e, 'Work list');
      } finally {
        view.removeAttribute('aria-busy');
        loading = null;
        render();
      }
      if (again) await load();
    })();
    return loading;
  }

  function next() {
    cur = items.shift() || null;
    curNote = '';
  }

  function teacher() {
    const t = teacherInput.value.trim();
    if (!t) {
      showError('Enter your name in the Teacher field before labelling.', 'Label');
      teacherInput.focus();
      return null;
    }
    return t;
  }

  /** Sends one label; resolves with true when it was saved. */
  function send(item, type, who) {
    pending++;
    const p = queue.then(async () => {
      try {
        await put(`/api/characters/${item.character}/strokes/${item.index}/label`, { json: { type, teacher: who } });
        saves++;
        clearError();
        return true;
      } catch (e) {
        showError(e, 'Label');
        return false;
      } finally {
        pending--;
      }
    });
    queue = p.then(() => {}, () => {});
    return p;
  }

  async function label(type) {
    if (!cur) { say('Nothing to label.'); return; }
    const who = teacher();
    if (!who) return;
    const item = cur;
    const entry = { item, type };
    const wasUndone = !!item.undone;
    done.add(keyOf(item));
    undoStack.push(entry);
    if (undoStack.length > 100) undoStack.shift();
    next();
    render();
    status.textContent = `Saving ${describe(item)} as ${type}…`;
    const ok = await send(item, type, who);
    if (ok) {
      if (counts && !wasUndone) counts.labelled = Math.min(counts.total, counts.labelled + 1);
      item.undone = false;
      status.textContent = `Saved: ${describe(item)} is ${type} (${who}).`;
    } else {
      // Put it back in front, as it was.
      done.delete(keyOf(item));
      const k = undoStack.indexOf(entry); if (k >= 0) undoStack.splice(k, 1);
      if (cur) items.unshift(cur);
      cur = item;
      status.textContent = `${describe(item)} was not saved.`;
    }
    if (!pending) await load();
    render();
  }

  function skip() {
    if (!cur) { say('Nothing to skip.'); return; }
    const item = cur;
    skipped.add(keyOf(item));
    next();
    status.textContent = `Skipped ${describe(item)}.`;
    render();
    if (items.length < 5 && !pending) load(); // fetch more before the list runs out
  }

  // Undo: the stroke had no teacher label before (the work list holds only such strokes), and the
  // API cannot delete one, so undo labels it with the classifier's own type and shows it again.
  async function undo() {
    const last = undoStack.pop();
    if (!last) { say('Nothing to undo.'); render(); return; }
    const { item } = last;
    if (!item.type) {
      say('The classifier gave this stroke no type; there is nothing to go back to.');
      render();
      return;
    }
    const who = teacher();
    if (!who) { undoStack.push(last); return; }
    status.textContent = `Undoing ${describe(item)}…`;
    const ok = await send(item, item.type, who);
    if (!ok) { undoStack.push(last); status.textContent = 'The undo was not saved.'; render(); return; }
    if (cur && keyOf(cur) !== keyOf(item)) items.unshift(cur);
    cur = item;
    item.undone = true;
    curNote = `Undone: it now carries the classifier's type, ${item.type}, as your label. Label it again or skip it.`;
    status.textContent = `Undone: ${describe(item)} is back to ${item.type}.`;
    render();
  }

  function describe(it) { return `stroke ${it.index + 1} of ${it.character.slice(0, 6)}`; }

  // ---- rendering
  function render() {
    const n = counts ? counts.total : 0;
    const k = counts ? counts.labelled : 0;
    progress.max = Math.max(1, n);
    progress.value = k;
    progress.setAttribute('aria-valuetext', counts ? `${k} of ${n} strokes labelled` : 'not known yet');
    progressText.textContent = counts ? `${k} / ${n} labelled${n ? ` (${Math.round((100 * k) / n)}%)` : ''}` : '—';
    progressText.dataset.labelled = String(k);
    progressText.dataset.total = String(n);
    queueText.textContent = counts ? `${items.length + (cur ? 1 : 0)} in this list${skipped.size ? `, ${skipped.size} skipped` : ''}.` : '';
    restartButton.hidden = !skipped.size;
    undoButton.disabled = !undoStack.length;
    skipButton.disabled = !cur;
    for (const b of [...fiveButtons, ...typeButtons]) {
      b.disabled = !cur;
      b.toggleAttribute('data-predicted', !!cur && b.dataset.type === cur.type);
      if (cur && b.dataset.type === cur.type) b.setAttribute('aria-description', "the classifier's guess");
      else b.removeAttribute('aria-description');
    }
    if (!cur) {
      svg.toggleAttribute('hidden', true); empty.hidden = false;
      empty.textContent = !counts ? 'Loading the work list…'
        : !n ? 'No characters yet: decompose a photo first.'
          : skipped.size ? 'Only skipped strokes are left. Show them again, or refresh.'
            : 'Every stroke has a teacher label.';
      which.textContent = '—'; typeEl.textContent = '—'; labelEl.textContent = ''; clear(confEl).append('—');
      delete view.dataset.character; delete view.dataset.index;
      openLink.hidden = true;
      return;
    }
    svg.toggleAttribute('hidden', false); empty.hidden = true;
    view.dataset.character = cur.character;
    view.dataset.index = String(cur.index);
    openLink.hidden = false;
    openLink.href = `#/decompose/${cur.character}`;
    which.textContent = `${cur.index + 1} of character ${cur.character.slice(0, 6)}${curNote ? ` — ${curNote}` : ''}`;
    typeEl.textContent = cur.type || 'unknown';
    const l = cur.label || labelOfType(cur.type);
    clear(labelEl).append(h('span', { class: 'swatch', style: { background: colorOf(l) } }), l || (cur.type ? 'other (not one of the five)' : 'no label'));
    const c = +cur.confidence;
    clear(confEl).append(Number.isFinite(c)
      ? h('span', { class: 'conf' }, h('span', { class: 'bar', 'aria-hidden': 'true' }, h('span', { style: { width: `${Math.round(c * 100)}%` } })), h('span', { class: 'pct' }, `${Math.round(c * 100)}%`))
      : '–');
    showImages(cur);
  }

  let shownKey = '';
  async function showImages(it) {
    const key = keyOf(it);
    if (key === shownKey) return;
    shownKey = key;
    const token = ++imageToken;
    svg.setAttribute('aria-label', `Stroke ${it.index + 1} of character ${it.character.slice(0, 6)}, shown in red over the character`);
    photo.setAttribute('href', it.image || `/api/characters/${it.character}/image`);
    mask.setAttribute('href', it.mask || '');
    // The viewBox is the image's size in pixels; the mask covers the same frame.
    try {
      const img = new Image();
      img.src = it.image || `/api/characters/${it.character}/image`;
      await img.decode();
      if (token !== imageToken) return;
      const w = img.naturalWidth || 1; const hh = img.naturalHeight || 1;
      svg.setAttribute('viewBox', `0 0 ${w} ${hh}`);
      for (const im of [photo, mask]) { im.setAttribute('width', w); im.setAttribute('height', hh); }
    } catch {
      if (token !== imageToken) return;
      // The photo cannot be shown (TIFF in Chrome): the mask alone, in its own size.
      try {
        const m = new Image(); m.src = it.mask; await m.decode();
        if (token !== imageToken) return;
        svg.setAttribute('viewBox', `0 0 ${m.naturalWidth} ${m.naturalHeight}`);
        for (const im of [photo, mask]) { im.setAttribute('width', m.naturalWidth); im.setAttribute('height', m.naturalHeight); }
      } catch { /* nothing to draw */ }
    }
  }

  // ---- keys (called by app.js while this page is shown)
  function onKey(ev) {
    if (ev.altKey) return false;
    if ((ev.ctrlKey || ev.metaKey) && !ev.shiftKey && ev.key.toLowerCase() === 'z') { undo(); return true; }
    if (ev.ctrlKey || ev.metaKey) return false;
    const l = LABELS.find((x) => x.key === ev.key);
    if (l) { label(l.zh); return true; } // sent as cnchar's name (竖), as the Decompose page does
    if (ev.key === 's' || ev.key === 'S') { skip(); return true; }
    return false;
  }

  function enter() {
    active = true;
    if (document.activeElement !== teacherInput) teacherInput.value = settings.teacher;
    load();
  }
  function leave() { active = false; }

  render();
  return { enter, leave, onKey };
}
