// The Train page: train a stroke classifier (POST /api/models) and follow it (its Server-Sent
// Events, else polling every 500 ms): stage, progress, cross-validation accuracy and confusion
// matrix; the models (GET /api/models) with Activate; the datasets with export and import.
import { h, clear, byTestId, fmtDate } from './dom.js';
import { get, post, isId } from './api.js';
import { settings } from './settings.js';
import { showError, clearError, say } from './notify.js';
import { follow } from './follow.js';

const POLL_MS = 500;
const LIVE = ['queued', 'training'];
const STATE_TEXT = { queued: 'Queued', training: 'Training', done: 'Done', failed: 'Failed', cancelled: 'Cancelled' };
const pct = (x) => `${(Math.round(x * 1000) / 10).toFixed(1)}%`;

export function initTrain() {
  const el = (id) => byTestId(id);
  const form = el('train-form');
  const nameInput = el('train-name');
  const cInput = el('train-c');
  const gammaInput = el('train-gamma');
  const foldsInput = el('train-folds');
  const datasetBox = el('train-datasets');
  const submit = el('train-submit');
  const modelId = el('train-model-id');
  const modelName = el('train-model-name');
  const stateEl = el('train-state');
  const progress = el('train-progress');
  const stage = el('train-stage');
  const trainTime = el('train-time');
  setInterval(() => renderTime(), 1000); // the elapsed time runs on between updates
  const cancelButton = el('train-cancel');
  const activateButton = el('train-activate');
  const errorEl = el('train-error');
  const strokesEl = el('train-strokes');
  const classesEl = el('train-classes');
  const accuracyEl = el('train-accuracy');
  const confusionWrap = el('train-confusion-wrap');
  const modelList = el('model-list');
  const modelsRefresh = el('models-refresh');
  const datasetList = el('dataset-list');
  const importForm = el('dataset-import-form');
  const importFile = el('dataset-import-file');
  const importName = el('dataset-import-name');
  const importClasses = el('dataset-import-classes');
  const importButton = el('dataset-import-button');
  const importStatus = el('dataset-import-status');

  let model = null; // the model shown
  let activeId = null; // GET /api/models' active
  let follower = null;
  let followGen = 0;
  let busy = false;
  let active = false;
  let datasets = [];
  let cancelling = ''; // the model a cancel was sent for (its solver step finishes first)

  const opts = settings.getJSON('trainOptions', {});
  if (opts.labels) form.querySelector(`input[name="train-labels"][value="${opts.labels === 'five' ? 'five' : 'full'}"]`).checked = true;
  if (opts.base) form.querySelector(`input[name="train-base"][value="${opts.base === 'none' ? 'none' : 'corpus'}"]`).checked = true;
  if (Number.isFinite(opts.c)) cInput.value = opts.c;
  if (Number.isFinite(opts.gamma)) gammaInput.value = opts.gamma;
  if (Number.isFinite(opts.folds)) foldsInput.value = opts.folds;

  // ---- datasets
  async function loadDatasets() {
    try {
      const r = await get('/api/datasets');
      datasets = Array.isArray(r.datasets) ? r.datasets : [];
    } catch (e) {
      showError(e, 'Datasets');
      datasets = [];
    }
    renderDatasets();
  }
  function renderDatasets() {
    const chosen = new Set(opts.datasets || ['teacher']);
    const before = new Set([...datasetBox.querySelectorAll('input[type=checkbox]')].filter((x) => x.checked).map((x) => x.value));
    const keep = before.size ? before : chosen;
    clear(datasetBox).append(h('legend', {}, 'Datasets'));
    if (!datasets.length) datasetBox.append(h('p', { class: 'muted small-text' }, 'No datasets (the server did not list any).'));
    for (const d of datasets) {
      datasetBox.append(h('label', { class: 'toggle' },
        h('input', { type: 'checkbox', value: d.id, 'data-testid': `train-dataset-${d.id}`, checked: keep.has(d.id) }),
        h('span', {}, `${d.name || d.id} `, h('span', { class: 'muted' }, `(${d.strokes ?? '?'} strokes)`))));
    }
    clear(datasetList);
    if (!datasets.length) datasetList.append(h('li', { class: 'muted' }, 'None.'));
    for (const d of datasets) {
      const file = (d.name || d.id).replace(/[^\w.-]+/g, '_');
      datasetList.append(h('li', { 'data-testid': `dataset-${d.id}`, 'data-id': d.id, class: 'dataset-item' },
        h('span', {}, h('strong', {}, d.name || d.id), h('span', { class: 'muted small-text' }, ` ${d.strokes ?? '?'} strokes${d.created_at ? ` · ${fmtDate(d.created_at)}` : ''}`)),
        h('span', { class: 'downloads' }, 'Export: ',
          h('a', { href: `/api/datasets/${encodeURIComponent(d.id)}?format=json`, download: `${file}.json`, 'data-testid': `dataset-${d.id}-json`, 'aria-label': `Download ${d.name || d.id} as JSON` }, 'JSON'),
          ' · ',
          h('a', { href: `/api/datasets/${encodeURIComponent(d.id)}?format=libsvm`, download: `${file}.libsvm`, 'data-testid': `dataset-${d.id}-libsvm`, 'aria-label': `Download ${d.name || d.id} as libsvm text` }, 'libsvm'))));
    }
  }

  importForm.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    const f = importFile.files && importFile.files[0];
    if (!f) { showError('Choose a dataset file first.', 'Import dataset'); importFile.focus(); return; }
    const form = new FormData();
    form.append('file', f, f.name);
    if (importName.value.trim()) form.append('name', importName.value.trim());
    const cls = importClasses.value.trim();
    if (cls) {
      let list;
      if (cls.startsWith('[')) {
        try { list = JSON.parse(cls); } catch { list = null; }
        if (!Array.isArray(list) || !list.every((x) => typeof x === 'string')) { showError('Classes: a JSON array of type names, or names separated by spaces.', 'Import dataset'); importClasses.focus(); return; }
      } else list = cls.split(/[\s,]+/).filter(Boolean);
      form.append('classes', JSON.stringify(list));
    }
    importButton.disabled = true;
    importStatus.textContent = `Importing ${f.name}…`;
    try {
      const d = await post('/api/datasets', { body: form });
      clearError();
      importStatus.textContent = `Imported ${d.name || d.id}: ${d.strokes ?? '?'} strokes.`;
      importForm.reset();
      await loadDatasets();
    } catch (e) {
      importStatus.textContent = `${f.name} was not imported.`;
      showError(e, 'Import dataset');
    } finally { importButton.disabled = false; }
  });

  // ---- training
  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    const labels = form.querySelector('input[name="train-labels"]:checked').value;
    const base = form.querySelector('input[name="train-base"]:checked').value;
    const c = +cInput.value; const gamma = +gammaInput.value; const folds = +foldsInput.value;
    if (!(c > 0) || !(gamma > 0)) { showError('C and gamma must be positive numbers.', 'Train'); return; }
    if (!Number.isInteger(folds) || folds < 0 || folds > 20) { showError('The folds must be a whole number from 0 to 20.', 'Train'); foldsInput.focus(); return; }
    const chosen = [...datasetBox.querySelectorAll('input[type=checkbox]')].filter((x) => x.checked).map((x) => x.value);
    if (!chosen.length && base === 'none') { showError('Choose a dataset, or the corpus as the base: there is nothing to train on.', 'Train'); return; }
    const body = { labels, c, gamma, folds, base, datasets: chosen };
    if (nameInput.value.trim()) body.name = nameInput.value.trim();
    Object.assign(opts, { labels, base, c, gamma, folds, datasets: chosen });
    settings.setJSON('trainOptions', opts);
    busy = true; renderModel();
    try {
      const m = await post('/api/models', { json: body });
      clearError();
      setModel(m);
      if (location.hash !== `#/train/${m.id}`) history.replaceState(null, '', `#/train/${m.id}`);
      say('Training started.');
      loadModels();
    } catch (e) {
      showError(e, 'Train');
    } finally { busy = false; renderModel(); }
  });

  function setModel(m) {
    stopFollow();
    model = m;
    renderModel();
    if (model && LIVE.includes(model.state)) startFollow();
  }
  function startFollow() {
    stopFollow();
    if (!model || !active) return;
    const gen = followGen;
    const id = model.id;
    follower = follow({
      events: `/api/models/${id}/events`, eventName: 'model', poll: `/api/models/${id}`, pollMs: POLL_MS,
      onData: (m) => {
        if (gen !== followGen || !model || (m.id && m.id !== id)) return;
        const was = model.state;
        model = { ...model, ...m };
        renderModel();
        if (LIVE.includes(was) && !LIVE.includes(model.state)) {
          loadModels();
          say(model.state === 'done' ? `Model trained${model.cv && Number.isFinite(+model.cv.accuracy) ? `: ${pct(+model.cv.accuracy)} in cross-validation` : ''}.` : `Training ${model.state}.`);
        }
      },
      isFinal: (m) => !!m.state && !LIVE.includes(m.state),
      onError: (e) => { if (gen === followGen) showError(e, 'Model status'); },
      onMode: (mode) => { if (gen === followGen) progress.dataset.follow = mode; },
    });
  }
  function stopFollow() {
    followGen++;
    if (follower) { follower.stop(); follower = null; }
    progress.dataset.follow = 'stopped';
  }

  cancelButton.addEventListener('click', async () => {
    if (!model) return;
    const id = model.id;
    busy = true; renderModel();
    try {
      const m = await post(`/api/models/${id}/cancel`);
      clearError();
      if (model && model.id === id && m && typeof m === 'object') { model = { ...model, ...m }; }
      cancelling = id;
      say('Cancel sent; the solver finishes its current step first.');
    } catch (e) { showError(e, 'Cancel training'); } finally { busy = false; renderModel(); }
  });
  activateButton.addEventListener('click', () => { if (model) activate(model.id); });

  async function activate(id) {
    if (busy) return;
    busy = true; renderModel();
    try {
      const m = await post(`/api/models/${encodeURIComponent(id)}/activate`);
      clearError();
      activeId = id;
      if (model && model.id === id && m && typeof m === 'object') model = { ...model, ...m, active: true };
      say(id === 'default' ? 'The build\'s model is used again for new decompositions.' : 'Activated: new decompositions use this model.');
      await loadModels();
    } catch (e) { showError(e, 'Activate'); } finally { busy = false; renderModel(); }
  }

  // ---- the models
  modelsRefresh.addEventListener('click', () => { loadModels(); loadDatasets(); });
  async function loadModels() {
    try {
      const r = await get('/api/models');
      activeId = r.active || null;
      renderModels(Array.isArray(r.models) ? r.models : []);
      renderModel();
    } catch (e) { showError(e, 'Models'); }
  }
  function renderModels(models) {
    clear(modelList);
    if (!models.some((m) => m.id === 'default')) models = [...models, { id: 'default', name: "The build's model", state: 'done' }];
    for (const m of models) {
      const isActive = m.id === activeId || (!!m.active && !activeId);
      const st = m.state || 'done';
      const acc = m.cv && Number.isFinite(+m.cv.accuracy) ? pct(+m.cv.accuracy) : null;
      modelList.append(h('li', {
        class: ['model-item', isActive && 'active'], 'data-testid': `model-${m.id}`, 'data-id': m.id,
        'data-active': String(isActive), 'data-state': st, 'aria-current': isActive ? 'true' : undefined,
      },
      h('div', { class: 'meta' },
        h('span', {}, h('strong', {}, m.name || (m.id === 'default' ? "The build's model" : m.id.slice(0, 8))),
          isActive ? h('span', { class: 'badge active-badge', 'data-testid': `model-${m.id}-active` }, 'active') : null),
        h('span', { class: 'muted small-text' }, [m.id === 'default' ? 'default' : m.id.slice(0, 8), STATE_TEXT[st] || st,
          acc ? `CV ${acc}` : null, Number.isFinite(+m.strokes) && m.strokes !== null ? `${m.strokes} strokes` : null,
          m.created_at ? fmtDate(m.created_at) : null].filter(Boolean).join(' · '))),
      h('div', { class: 'row tight' },
        m.id !== 'default' ? h('a', { href: `#/train/${m.id}`, class: 'button small', 'data-testid': `model-${m.id}-show`, 'aria-label': `Show model ${m.name || m.id}` }, 'Show') : null,
        h('button', {
          type: 'button', class: 'small', 'data-testid': `model-${m.id}-activate`, disabled: isActive || st !== 'done',
          'aria-label': `Activate ${m.name || m.id}`, onclick: () => activate(m.id),
        }, isActive ? 'Active' : 'Activate'))));
    }
  }

  /** "0:12 elapsed · about 0:30 left" from the model's start and progress; the total once done. */
  function renderTime() {
    const m = model;
    const started = m && m.created_at ? Date.parse(m.created_at) : NaN;
    if (!m || !Number.isFinite(started) || m.state === 'queued') { trainTime.textContent = ''; return; }
    const fmt = (s) => { const t = Math.max(0, Math.round(s)); return `${Math.floor(t / 60)}:${String(t % 60).padStart(2, '0')}`; };
    const finished = m.finished_at ? Date.parse(m.finished_at) : NaN;
    if (!LIVE.includes(m.state)) {
      trainTime.textContent = Number.isFinite(finished) ? `took ${fmt((finished - started) / 1000)}` : '';
      return;
    }
    const elapsed = (Date.now() - started) / 1000;
    const p = Number.isFinite(+m.progress) ? +m.progress : 0;
    // The stages do not take equal time: the estimate is the elapsed time per share so far.
    const left = p >= 0.05 ? ` · about ${fmt(elapsed * (1 - p) / p)} left` : '';
    trainTime.textContent = `${fmt(elapsed)} elapsed${left}`;
  }

  // ---- rendering the model shown
  function renderModel() {
    const m = model;
    const st = m ? m.state : null;
    submit.disabled = busy;
    const stopping = !!m && cancelling === m.id && LIVE.includes(st);
    cancelButton.disabled = busy || !m || !LIVE.includes(st) || stopping;
    cancelButton.textContent = stopping ? 'Cancelling…' : 'Cancel training';
    const isActive = !!m && (m.id === activeId || (activeId === null && !!m.active));
    activateButton.disabled = busy || !m || st !== 'done' || isActive;
    activateButton.textContent = isActive ? 'Active' : 'Activate this model';
    modelId.textContent = m ? m.id : '—';
    modelName.textContent = m && m.name ? m.name : '';
    stateEl.textContent = st ? STATE_TEXT[st] || st : '—';
    stateEl.dataset.state = st || 'none';
    const p = m && Number.isFinite(+m.progress) ? Math.max(0, Math.min(1, +m.progress)) : 0;
    progress.value = st === 'done' ? 1 : p;
    progress.setAttribute('aria-valuetext', `${Math.round(progress.value * 100)}%`);
    stage.textContent = !m ? 'Set the options and press Train.'
      : `${Math.round(progress.value * 100)}%${m.stage ? ` · ${m.stage}` : ''}`;
    renderTime();
    errorEl.textContent = m && m.error ? m.error : '';
    errorEl.hidden = !(m && m.error);
    strokesEl.textContent = m && Number.isFinite(+m.strokes) && m.strokes !== null ? String(m.strokes) : '—';
    classesEl.textContent = m && Array.isArray(m.classes) && m.classes.length ? `${m.classes.length}: ${m.classes.join(' ')}` : '—';
    classesEl.setAttribute('lang', 'zh');
    const cv = m && m.cv;
    accuracyEl.textContent = cv && Number.isFinite(+cv.accuracy) ? `${pct(+cv.accuracy)}${cv.folds ? ` (${cv.folds} folds)` : ''}`
      : st === 'done' ? 'no cross-validation (folds 0 or 1)' : '—';
    renderConfusion(cv && cv.confusion);
  }

  let confusionShown = null;
  function renderConfusion(cf) {
    if (cf === confusionShown) return;
    confusionShown = cf;
    clear(confusionWrap);
    if (!cf || !Array.isArray(cf.classes) || !Array.isArray(cf.counts)) return;
    const cls = cf.classes;
    const table = h('table', { class: 'confusion', 'data-testid': 'train-confusion' },
      h('caption', {}, 'Confusion matrix (cross-validation): rows are the true type, columns the predicted type.'),
      h('thead', {}, h('tr', {}, h('td', { class: 'corner' }, 'truth ↓ predicted →'),
        cls.map((c) => h('th', { scope: 'col', lang: 'zh' }, c)))),
      h('tbody', {}, cls.map((c, r) => {
        const row = Array.isArray(cf.counts[r]) ? cf.counts[r] : [];
        const max = Math.max(1, ...row.map((x) => +x || 0));
        return h('tr', {}, h('th', { scope: 'row', lang: 'zh' }, c), cls.map((_, k) => {
          const n = +row[k] || 0;
          return h('td', {
            class: [k === r && 'diag', n === 0 && 'zero'], 'data-testid': `confusion-${r}-${k}`,
            style: n && k !== r ? { background: `rgba(192, 25, 30, ${(0.08 + 0.3 * n / max).toFixed(3)})` } : undefined,
            title: k === r ? `${c}: right ${n}` : `${c} taken for ${cls[k]}: ${n}`,
          }, String(n));
        }));
      })));
    confusionWrap.append(table, h('p', { class: 'muted small-text' }, 'Counts of strokes; the shaded diagonal is what was classified right.'));
  }

  async function enter(id) {
    active = true;
    renderModel();
    loadDatasets();
    loadModels();
    if (id) {
      if (!isId(id)) { showError(`"${id}" is not a model id.`); return; }
      if (!model || model.id !== id) {
        try { setModel(await get(`/api/models/${id}`)); } catch (e) { showError(e, 'Open model'); }
      } else if (LIVE.includes(model.state)) startFollow();
    } else if (model && LIVE.includes(model.state)) startFollow();
  }
  function leave() { active = false; stopFollow(); }

  return { enter, leave };
}
