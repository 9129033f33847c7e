// The Settings page: the controller the server drives (GET/PUT /api/controller; "builtin" is
// the built-in simulator), a connection test (POST /api/controller/test), and arm files
// (GET/POST/DELETE /api/arms), and the Machine panel (machine.js).
import { h, clear, byTestId } from './dom.js';
import { machinePanel } from './machine.js';
import { get, put, post, del } from './api.js';
import { showError, clearError, say } from './notify.js';

const fmtDeg = (pos) => (Array.isArray(pos) && pos.length
  ? pos.map((d, i) => `J${i + 1} ${Number.isFinite(+d) ? (+d).toFixed(1) : '?'}°`).join(', ') : '—');

export function initSettings() {
  const el = (id) => byTestId(id);
  const form = el('controller-form');
  const urlInput = el('controller-url');
  const saveButton = el('controller-save');
  const builtinButton = el('controller-use-builtin');
  const reloadButton = el('controller-reload');
  const curUrl = el('controller-current-url');
  const kind = el('controller-kind');
  const connected = el('controller-connected');
  const state = el('controller-state');
  const position = el('controller-position');
  const testButton = el('controller-test');
  const testResult = el('controller-test-result');

  let controller = null;
  let busy = false;
  let edited = false;

  urlInput.addEventListener('input', () => { edited = true; });

  async function load() {
    try {
      controller = await get('/api/controller');
      render(true);
    } catch (e) { showError(e, 'Controller'); }
  }
  function render(fillInput = false) {
    const c = controller || {};
    curUrl.textContent = c.url || '—';
    kind.textContent = controller ? (c.builtin ? 'built-in simulator' : 'external controller') : '—';
    kind.dataset.builtin = String(!!c.builtin);
    connected.textContent = c.busy === undefined ? '—' : c.busy ? 'yes, a job is running' : 'no';
    state.textContent = c.state || (c.busy === undefined ? '—' : c.busy ? 'busy' : 'idle');
    position.textContent = fmtDeg(c.position_deg);
    if (fillInput && controller && (!edited || document.activeElement !== urlInput)) {
      urlInput.value = c.builtin ? 'builtin' : c.url || '';
      edited = false;
    }
    saveButton.disabled = busy;
    builtinButton.disabled = busy;
    testButton.disabled = busy;
  }

  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    const url = urlInput.value.trim();
    if (!url) { showError('Enter a controller URL, or builtin.', 'Controller'); urlInput.focus(); return; }
    busy = true; render();
    try {
      controller = await put('/api/controller', { json: { url } });
      clearError();
      edited = false;
      say(url === 'builtin' ? 'Using the built-in simulator.' : `Controller set to ${url}.`);
      render(true);
    } catch (e) { showError(e, 'Controller'); } finally { busy = false; render(); }
  });
  builtinButton.addEventListener('click', () => { urlInput.value = 'builtin'; edited = true; form.requestSubmit(); });
  reloadButton.addEventListener('click', () => { edited = false; load(); });

  testButton.addEventListener('click', async () => {
    busy = true; render();
    testResult.dataset.state = 'busy';
    clear(testResult).append(h('p', {}, 'Testing the connection…'));
    try {
      const r = await post('/api/controller/test');
      clearError();
      clear(testResult);
      const row = (k, v, id) => [h('dt', {}, k), h('dd', { 'data-testid': id }, v)];
      if (r && r.ok) {
        testResult.dataset.state = 'ok';
        testResult.append(
          h('p', {}, h('span', { class: 'icon', 'aria-hidden': 'true' }, '✓'), ' ', h('strong', { 'data-testid': 'test-verdict' }, 'Connection ok'), r.url ? ` · ${r.url}` : ''),
          h('dl', { class: 'summary' },
            row('Build', r.build || '—', 'test-build'),
            row('RX buffer', Number.isFinite(+r.rx_buffer) && r.rx_buffer !== null ? `${r.rx_buffer} bytes` : '—', 'test-rx-buffer'),
            row('State', r.state || '—', 'test-state'),
            row('Position', fmtDeg(r.position_deg), 'test-position'),
            row('Latency', Number.isFinite(+r.latency_ms) && r.latency_ms !== null ? `${(+r.latency_ms).toFixed(1)} ms` : '—', 'test-latency')));
      } else {
        testResult.dataset.state = 'fail';
        testResult.append(
          h('p', {}, h('span', { class: 'icon', 'aria-hidden': 'true' }, '✗'), ' ', h('strong', { 'data-testid': 'test-verdict' }, 'Connection failed'), r && r.url ? ` · ${r.url}` : ''),
          h('p', { class: 'message', 'data-testid': 'test-error' }, (r && r.error) || 'no reason given'));
      }
    } catch (e) {
      testResult.dataset.state = 'fail';
      clear(testResult).append(h('p', { 'data-testid': 'test-error' }, 'The test could not run.'));
      showError(e, 'Test connection');
    } finally { busy = false; render(); load(); }
  });

  const arms = initArms(el);
  const machine = machinePanel(el('machine-settings'), 'machine-settings');
  function enter() { load(); arms.load(); machine.start(); }
  function leave() { machine.stop(); }

  render();
  return { enter, leave };
}

/** The arm files panel: the list (built-in and own), adding a file, deleting an own one. */
function initArms(el) {
  const list = el('arm-list');
  const form = el('arm-form');
  const fileInput = el('arm-file');
  const nameInput = el('arm-name');
  const limits = (a) => (Array.isArray(a.limits_deg)
    ? a.limits_deg.map(([lo, hi], i) => `J${i + 1} ${Math.round(lo)}…${Math.round(hi)}°`).join(', ') : '');

  async function load() {
    try {
      const { arms = [] } = await get('/api/arms');
      clear(list);
      for (const a of arms) {
        const item = h('li', { 'data-testid': 'arm-item', 'data-name': a.name, 'data-builtin': String(!!a.builtin) },
          h('strong', {}, a.name), ' ', h('span', { class: 'muted' }, a.builtin ? '(built-in)' : '(yours)'),
          h('div', { class: 'small-text' }, `${a.joints} joints · ${limits(a)}`),
          a.description ? h('div', { class: 'muted small-text' }, a.description) : '');
        if (!a.builtin) {
          const remove = h('button', { type: 'button', class: 'small', 'data-testid': 'arm-delete',
            'aria-label': `Delete arm ${a.name}` }, 'Delete');
          remove.addEventListener('click', async () => {
            if (!confirm(`Delete the arm file ${a.name}? Jobs planned for it can no longer be written.`)) return;
            try { await del(`/api/arms/${encodeURIComponent(a.name)}`); say(`Arm ${a.name} deleted.`); load(); } catch (e) { showError(e, 'Arms'); }
          });
          item.append(remove);
        }
        list.append(item);
      }
    } catch (e) { showError(e, 'Arms'); }
  }

  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    const file = fileInput.files && fileInput.files[0];
    if (!file) { showError('Choose an arm file (.json) first.', 'Arms'); fileInput.focus(); return; }
    let arm;
    try { arm = JSON.parse(await file.text()); } catch (e) { showError(`${file.name} is not JSON: ${e.message}`, 'Arms'); return; }
    if (!arm || typeof arm !== 'object' || Array.isArray(arm)) { showError(`${file.name} is not an arm file (a JSON object).`, 'Arms'); return; }
    const name = nameInput.value.trim() || file.name.replace(/\.json$/i, '').replace(/[^A-Za-z0-9_-]/g, '-').slice(0, 64);
    try {
      const kept = await post('/api/arms', { json: { ...arm, name } });
      clearError();
      say(`Arm ${kept.name} added (${kept.joints} joints).`);
      form.reset();
      load();
    } catch (e) { showError(e, 'Arms'); }
  });
  return { load };
}
