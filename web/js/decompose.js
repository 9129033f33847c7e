// The Decompose page: upload (drop, file, camera, paste), the overlay viewer, the stroke list,
// the stroke details, labelling (keys 1-5, the cnchar picker, Ctrl+Z) and earlier characters.
import { h, clear, byTestId, fmtDate } from './dom.js';
import { get, post, put, isId } from './api.js';
import { settings } from './settings.js';
import { showError, clearError, say } from './notify.js';
import { Overlay, LAYERS } from './overlay.js';
import { LABELS, TAXONOMY, colorOf, effective, meanWidth, labelInfo, UNKNOWN_COLOR } from './strokes.js';
import { cameraAvailable, capturePhoto } from './camera.js';
import { current, setCharacter, loadCharacter, strokesOf } from './state.js';

/** The label to show: one of the five, 'other' for a type outside them, else 'unknown'. */
const labelText = (e) => e.label || (e.type ? 'other' : 'unknown');
const MAX_BYTES = 20 * 1024 * 1024;
const HISTORY_PAGE = 20;
const ACCEPTED = ['image/png', 'image/jpeg', 'image/bmp', 'image/x-ms-bmp', 'image/tiff', 'image/webp'];

export function initDecompose() {
  const el = (id) => byTestId(id);
  const dropZone = el('drop-zone');
  const fileInput = el('file-input');
  const fileButton = el('file-button');
  const cameraButton = el('camera-button');
  const uploadStatus = el('upload-status');
  const stage = el('viewer');
  const empty = el('viewer-empty');
  const viewerNote = el('viewer-note');
  const charSelect = el('character-select');
  const charSelectWrap = el('character-select-wrap');
  const list = el('stroke-list');
  const count = el('stroke-count');
  const details = el('stroke-details');
  const teacherInput = el('teacher-input');
  const fiveBox = el('label-five');
  const picker = el('label-picker');
  const undoButton = el('undo-button');
  const labelStatus = el('label-status');
  const labelNote = el('label-note');
  const historyList = el('history-list');
  const historyMore = el('history-more');
  const historyRefresh = el('history-refresh');
  const goWrite = el('go-write');

  let charIndex = 0; // which character of the image
  let selected = null;
  let uploading = false;
  let historyOffset = 0;
  let labelQueue = Promise.resolve();
  const undoStack = [];

  // ---- viewer and layer toggles
  const overlay = new Overlay(stage, {
    onSelect: (i) => select(i, { scroll: true }),
    onImageError: () => {
      viewerNote.textContent = 'This browser cannot show the uploaded image (its format); the binary layer is shown instead.';
      viewerNote.hidden = false;
      overlay.setVisible('binary', true);
      const cb = el('layer-binary'); if (cb) cb.checked = true;
    },
  });
  const saved = settings.getJSON('layers', {});
  const toggles = el('layer-toggles');
  for (const layer of LAYERS) {
    const on = saved[layer.id] ?? layer.on;
    overlay.setVisible(layer.id, on);
    const cb = h('input', { type: 'checkbox', 'data-testid': `layer-${layer.id}`, 'data-layer': layer.id, checked: on });
    cb.addEventListener('change', () => {
      overlay.setVisible(layer.id, cb.checked);
      settings.setJSON('layers', { ...settings.getJSON('layers', {}), [layer.id]: cb.checked });
    });
    toggles.append(h('label', { class: 'toggle' }, cb, h('span', {}, layer.name)));
  }
  const legend = el('label-legend');
  for (const l of LABELS) legend.append(h('li', {}, h('span', { class: 'swatch', style: { background: l.color } }), `${l.key} ${l.name}`));
  legend.append(h('li', {}, h('span', { class: 'swatch', style: { background: UNKNOWN_COLOR } }), 'other / unknown'));

  // ---- the label controls
  const fiveButtons = LABELS.map((l) => h('button', {
    type: 'button', class: 'label-button', 'data-testid': `label-set-${l.id}`, 'data-type': l.id,
    style: { '--c': l.color }, onclick: () => saveLabel(l.zh), title: `Key ${l.key}`,
  }, h('kbd', {}, l.key), ` ${l.name} `, h('span', { lang: 'zh' }, l.zh)));
  fiveBox.append(...fiveButtons);
  const typeButtons = TAXONOMY.map((t, i) => h('button', {
    type: 'button', class: 'type-button', lang: 'zh', 'data-testid': `label-type-${i}`, 'data-type': t,
    onclick: () => saveLabel(t),
  }, t.replace('|', ' | ')));
  picker.append(...typeButtons);
  teacherInput.value = settings.teacher;
  teacherInput.addEventListener('input', () => { settings.teacher = teacherInput.value.trim(); });
  undoButton.addEventListener('click', () => undo());

  // ---- upload: file picker, drop, camera, paste
  fileButton.addEventListener('click', () => fileInput.click());
  fileInput.addEventListener('change', () => {
    if (fileInput.files && fileInput.files[0]) upload(fileInput.files[0], fileInput.files[0].name);
    fileInput.value = '';
  });
  dropZone.addEventListener('click', () => fileInput.click());
  dropZone.addEventListener('keydown', (ev) => {
    if (ev.key === 'Enter' || ev.key === ' ') { ev.preventDefault(); fileInput.click(); }
  });
  for (const zone of [dropZone, stage]) {
    zone.addEventListener('dragover', (ev) => { ev.preventDefault(); dropZone.classList.add('dragging'); });
    zone.addEventListener('dragleave', () => dropZone.classList.remove('dragging'));
    zone.addEventListener('drop', (ev) => {
      ev.preventDefault(); dropZone.classList.remove('dragging');
      const f = ev.dataTransfer && ev.dataTransfer.files && ev.dataTransfer.files[0];
      if (f) upload(f, f.name); else showError('Drop an image file (PNG, JPEG, BMP, TIFF or WebP).');
    });
  }
  // A file dropped elsewhere must not make the browser leave the studio.
  window.addEventListener('dragover', (ev) => ev.preventDefault());
  window.addEventListener('drop', (ev) => ev.preventDefault());
  if (cameraAvailable()) {
    cameraButton.hidden = false;
    cameraButton.addEventListener('click', async () => {
      try {
        const blob = await capturePhoto();
        if (blob) upload(blob, 'camera.png');
      } catch (e) { showError(e, 'Camera'); }
    });
  } else {
    cameraButton.remove();
  }
  document.addEventListener('paste', (ev) => {
    if (!active) return;
    const f = Array.from(ev.clipboardData?.files || []).find((x) => x.type.startsWith('image/'));
    if (f) { ev.preventDefault(); upload(f, 'pasted image'); }
  });

  async function upload(blob, name) {
    if (uploading) { say('A photo is being decomposed; wait for it to finish.'); return; }
    if (blob.type && !ACCEPTED.includes(blob.type)) {
      showError(`${name} is not an image the server reads (PNG, JPEG, BMP, TIFF or WebP).`, 'Upload');
      return;
    }
    if (blob.size > MAX_BYTES) { showError(`${name} is over 20 MB.`, 'Upload'); return; }
    if (blob.size === 0) { showError(`${name} is empty.`, 'Upload'); return; }
    uploading = true;
    dropZone.setAttribute('aria-busy', 'true');
    dropZone.classList.add('busy');
    fileButton.disabled = true; if (cameraButton.isConnected) cameraButton.disabled = true;
    uploadStatus.textContent = `Decomposing ${name}…`;
    uploadStatus.dataset.state = 'busy';
    try {
      const form = new FormData();
      form.append('image', blob, blob.name || (blob.type === 'image/png' ? 'image.png' : 'image'));
      const c = await post('/api/characters', { body: form });
      clearError();
      undoStack.length = 0;
      setCharacter(c);
      charIndex = 0; selected = null;
      render();
      const nc = Array.isArray(c.characters) ? c.characters.length : 1;
      uploadStatus.textContent = nc > 1
        ? `${name}: ${nc} characters, ${c.characters.map((x) => (x.strokes || []).length).join(' + ')} strokes.`
        : `${name}: ${strokesOf(c).length} strokes found.`;
      uploadStatus.dataset.state = 'done';
      history.replaceState(null, '', `#/decompose/${c.id}`);
      loadHistory(true);
    } catch (e) {
      uploadStatus.textContent = `${name} could not be decomposed.`;
      uploadStatus.dataset.state = 'error';
      showError(e, 'Upload');
    } finally {
      uploading = false;
      dropZone.removeAttribute('aria-busy');
      dropZone.classList.remove('busy');
      fileButton.disabled = false; if (cameraButton.isConnected) cameraButton.disabled = false;
    }
  }

  // ---- earlier characters
  historyRefresh.addEventListener('click', () => loadHistory(true));
  historyMore.addEventListener('click', () => loadHistory(false));
  async function loadHistory(reset) {
    if (reset) historyOffset = 0;
    try {
      const r = await get(`/api/characters?limit=${HISTORY_PAGE}&offset=${historyOffset}`);
      const items = Array.isArray(r.characters) ? r.characters : [];
      if (reset) clear(historyList);
      for (const c of items) historyList.append(historyItem(c));
      historyOffset += items.length;
      historyMore.hidden = items.length < HISTORY_PAGE;
      if (reset && !items.length) historyList.append(h('li', { class: 'muted' }, 'None yet.'));
      markHistory();
    } catch (e) { showError(e, 'Earlier characters'); }
  }
  function historyItem(c) {
    const img = h('img', { src: c.image, alt: '', loading: 'lazy', width: 48, height: 48 });
    img.addEventListener('error', () => img.classList.add('broken'));
    return h('li', {}, h('a', {
      href: `#/decompose/${c.id}`, class: 'history-item', 'data-testid': `history-${c.id}`, 'data-id': c.id,
    }, img, h('span', { class: 'meta' }, h('span', {}, fmtDate(c.created_at)), h('span', { class: 'muted' }, `${c.strokes ?? '?'} strokes · ${c.id.slice(0, 6)}`))));
  }
  function markHistory() {
    const id = current.character && current.character.id;
    for (const a of historyList.querySelectorAll('a[data-id]')) {
      if (a.dataset.id === id) a.setAttribute('aria-current', 'true'); else a.removeAttribute('aria-current');
    }
  }

  // ---- rendering
  charSelect.addEventListener('change', () => { charIndex = +charSelect.value; selected = null; render(); });

  function strokes() { return strokesOf(current.character, charIndex); }
  const canLabel = () => !!current.character && charIndex === 0;

  function render() {
    const c = current.character;
    viewerNote.hidden = true;
    goWrite.hidden = !c;
    if (!c) {
      empty.hidden = false; overlay.svg.hidden = true;
      clear(list); count.textContent = ''; renderDetails(); renderLabelPanel(); markHistory();
      return;
    }
    empty.hidden = true; overlay.svg.hidden = false;
    const chars = Array.isArray(c.characters) ? c.characters : [];
    charSelectWrap.hidden = chars.length <= 1;
    if (chars.length > 1) {
      clear(charSelect);
      chars.forEach((ch, k) => charSelect.append(h('option', { value: k, selected: k === charIndex }, `Character ${k + 1} (${(ch.strokes || []).length} strokes)`)));
    }
    const boxes = chars.length > 1 ? [chars[charIndex].box].filter(Array.isArray) : [];
    overlay.show(c, strokes(), boxes);
    renderList();
    overlay.select(selected);
    renderDetails();
    renderLabelPanel();
    markHistory();
  }

  function confBar(conf) {
    const ok = Number.isFinite(conf);
    const pct = ok ? Math.round(conf * 100) : null;
    return h('span', { class: 'conf', title: ok ? `confidence ${pct}%` : 'no confidence' },
      h('span', { class: 'bar', 'aria-hidden': 'true' }, h('span', { style: { width: `${ok ? pct : 0}%` } })),
      h('span', { class: 'pct' }, ok ? `${pct}%` : '–'));
  }

  function renderList() {
    const st = strokes();
    clear(list);
    count.textContent = `(${st.length})`;
    st.forEach((stroke, i) => {
      const e = effective(stroke);
      list.append(h('li', {}, h('button', {
        type: 'button', class: 'stroke-item', 'data-testid': `stroke-${i}`, 'data-index': i,
        'aria-pressed': String(i === selected), 'data-label': e.label || 'unknown',
        'aria-label': `Stroke ${i + 1}: ${e.type || 'unknown type'}, ${e.label || 'no label'}${e.byTeacher ? ', labelled by the teacher' : ''}`,
        onclick: () => select(i),
      },
      h('span', { class: 'num', style: { background: colorOf(e.label) } }, String(i + 1)),
      h('span', { class: 'type', lang: 'zh' }, e.type || '?'),
      h('span', { class: 'label' }, labelText(e), e.byTeacher ? h('span', { class: 'badge', title: `labelled by ${e.teacher}`, 'data-testid': `stroke-${i}-teacher` }, '✎') : null),
      confBar(stroke.confidence))));
    });
  }

  function renderDetails() {
    clear(details);
    const st = strokes();
    const stroke = selected !== null ? st[selected] : null;
    if (!stroke) {
      details.append(h('p', { class: 'muted' }, current.character ? 'Select a stroke in the list or on the drawing.' : 'No character yet.'));
      return;
    }
    const e = effective(stroke);
    const mw = meanWidth(stroke);
    const row = (k, v, id) => [h('dt', {}, k), h('dd', { 'data-testid': id }, v)];
    details.append(
      h('h3', {}, `Stroke ${selected + 1} of ${st.length}`),
      h('dl', {},
        row('Type', h('span', { lang: 'zh', class: 'big-type' }, e.type || 'unknown'), 'detail-type'),
        row('Label', h('span', {}, h('span', { class: 'swatch', style: { background: colorOf(e.label) } }), e.label || (e.type ? 'other (not one of the five)' : 'unknown')), 'detail-label'),
        row('Confidence', confBar(stroke.confidence), 'detail-confidence'),
        row('Skeleton points', String((stroke.skeleton || []).length), 'detail-skeleton-points'),
        row('Mean width', mw === null ? '–' : `${mw.toFixed(1)} px`, 'detail-mean-width'),
        e.byTeacher ? row('Teacher', `${e.teacher || '?'}${e.at ? `, ${fmtDate(e.at)}` : ''}`, 'detail-teacher') : null,
        e.byTeacher ? row('Classifier said', h('span', {}, h('span', { lang: 'zh' }, e.predicted.type || '?'), ` (${e.predicted.label || 'no label'})`), 'detail-predicted') : null));
  }

  function renderLabelPanel() {
    const st = strokes();
    const stroke = selected !== null ? st[selected] : null;
    const enabled = !!stroke && canLabel();
    const e = stroke ? effective(stroke) : null;
    for (const b of fiveButtons) {
      b.disabled = !enabled;
      b.setAttribute('aria-pressed', String(!!e && e.byTeacher && e.label === b.dataset.type));
    }
    for (const b of typeButtons) {
      b.disabled = !enabled;
      b.setAttribute('aria-pressed', String(!!e && e.type === b.dataset.type));
    }
    undoButton.disabled = !undoStack.length;
    labelNote.textContent = !current.character ? 'Decompose a character first.'
      : !canLabel() ? 'Only the strokes of the first character of an image can be labelled.'
        : !stroke ? 'Select a stroke, then press 1-5 or pick its type.' : `Stroke ${selected + 1}: press 1-5 or pick a type; it is saved at once.`;
  }

  function select(i, { scroll = false, focus = false } = {}) {
    const st = strokes();
    selected = i === null || i === undefined || !st[i] ? null : i;
    overlay.select(selected);
    for (const b of list.querySelectorAll('.stroke-item')) b.setAttribute('aria-pressed', String(+b.dataset.index === selected));
    const btn = selected !== null ? list.querySelector(`[data-index="${selected}"]`) : null;
    if (btn && scroll) btn.scrollIntoView({ block: 'nearest' });
    if (btn && focus) btn.focus();
    renderDetails();
    renderLabelPanel();
  }

  // ---- labelling
  function saveLabel(type, { isUndo = false, target = null } = {}) {
    const c = current.character;
    const idx = target ? target.index : selected;
    const charId = target ? target.charId : c && c.id;
    if (!charId || idx === null || idx === undefined) return Promise.resolve();
    if (!target && !canLabel()) { showError('Only the strokes of the first character of an image can be labelled.', 'Label'); return Promise.resolve(); }
    const teacher = teacherInput.value.trim();
    if (!teacher) {
      showError('Enter your name in the Teacher field before labelling.', 'Label');
      teacherInput.focus();
      return Promise.resolve();
    }
    labelQueue = labelQueue.then(async () => {
      const here = current.character && current.character.id === charId ? current.character : null;
      const stroke = here ? here.strokes[idx] : null;
      const apiIndex = stroke && Number.isInteger(stroke.index) ? stroke.index : idx;
      const before = stroke ? effective(stroke) : null;
      if (!isUndo && before && before.byTeacher && before.type === (labelInfo(type) ? labelInfo(type).zh : type) && before.teacher === teacher) {
        say(`Stroke ${idx + 1} already has that label.`); return;
      }
      labelStatus.textContent = `Saving stroke ${idx + 1}…`;
      try {
        const updated = await put(`/api/characters/${charId}/strokes/${apiIndex}/label`, { json: { type, teacher } });
        if (!isUndo && before) {
          const prev = before.type || before.label;
          undoStack.push({ charId, index: idx, prev, was: before });
          if (undoStack.length > 100) undoStack.shift();
        }
        if (stroke && updated && typeof updated === 'object') {
          Object.assign(stroke, updated);
          // The first character's strokes are also listed under characters[0].
          const twin = here.characters && here.characters[0] && here.characters[0].strokes && here.characters[0].strokes[idx];
          if (twin && twin !== stroke) twin.teacher = stroke.teacher;
        }
        clearError();
        const shown = stroke ? effective(stroke) : null;
        labelStatus.textContent = `${isUndo ? 'Undone: ' : ''}stroke ${idx + 1} is ${shown ? shown.type || shown.label : type} (${teacher}).`;
        if (here === current.character && charIndex === 0) { renderList(); overlay.recolor(); select(selected); }
      } catch (e) {
        labelStatus.textContent = `Stroke ${idx + 1} was not saved.`;
        showError(e, 'Label');
      }
      renderLabelPanel();
    });
    return labelQueue;
  }

  function undo() {
    const last = undoStack.pop();
    if (!last) { say('Nothing to undo.'); return; }
    if (!last.prev) { say('The earlier label is not known; nothing to re-send.'); renderLabelPanel(); return; }
    // The API keeps every label and the latest wins: undo re-sends the one shown before.
    saveLabel(last.prev, { isUndo: true, target: { charId: last.charId, index: last.index } });
  }

  // ---- keys (called by app.js while this page is shown)
  function onKey(ev) {
    if (ev.altKey) return false;
    if ((ev.ctrlKey || ev.metaKey) && !ev.shiftKey && ev.key.toLowerCase() === 'z') { undo(); return true; }
    if (ev.ctrlKey || ev.metaKey) return false;
    const l = LABELS.find((x) => x.key === ev.key);
    if (l) {
      if (selected === null) { say('Select a stroke first (click it, or use the list).'); return true; }
      saveLabel(l.zh); return true; // sent as cnchar's name (横), so the teacher's type is a real type
    }
    const inList = ev.target instanceof Element && list.contains(ev.target);
    const n = strokes().length;
    if (n && (ev.key === 'ArrowDown' || ev.key === 'ArrowUp') && (inList || ev.target === document.body)) {
      const step = ev.key === 'ArrowDown' ? 1 : -1;
      const focused = inList ? ev.target.closest('[data-index]') : null;
      const base = focused ? +focused.dataset.index : selected;
      const next = base === null ? (step > 0 ? 0 : n - 1) : Math.min(n - 1, Math.max(0, base + step));
      select(next, { scroll: true, focus: inList }); return true;
    }
    return false;
  }

  let active = false;
  async function enter(id) {
    active = true;
    if (document.activeElement !== teacherInput) teacherInput.value = settings.teacher; // the Label page shares it
    if (historyList.childElementCount === 0) loadHistory(true);
    const want = id || (!current.character && settings.characterId) || '';
    if (want && (!current.character || current.character.id !== want)) {
      if (!isId(want)) { showError(`"${want}" is not a character id.`); render(); return; }
      stage.setAttribute('aria-busy', 'true');
      try { await loadCharacter(want); charIndex = 0; selected = null; undoStack.length = 0; } catch (e) {
        if (e.status === 404) settings.characterId = '';
        showError(e, 'Open character');
      } finally { stage.removeAttribute('aria-busy'); }
      render();
    } else if (!overlay.svg.isConnected || !list.childElementCount || !current.character) {
      render();
    } else {
      overlay.rescale();
    }
  }
  function leave() { active = false; }

  render();
  return { enter, leave, onKey };
}
