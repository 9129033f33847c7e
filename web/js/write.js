// The Write page: plan a job for the current character (style, arm, cell), show its preflight,
// duration, lines and the board, dispatch it, follow it (its Server-Sent Events, else polling
// every 300 ms), pause/resume/cancel; the Preview panel (preview.js) shows the planned job in 3D
// and on paper, and the arm live while it writes. A refused dispatch offers what fixes it
// (lift and park, declare the pose, set the controller's rates, unlock); a stopped job resumes
// from a stroke; the Machine panel (machine.js) and the earlier jobs sit beside it.
import { h, clear, byTestId } from './dom.js';
import { get, post, isId } from './api.js';
import { settings } from './settings.js';
import { showError, clearError, say } from './notify.js';
import { current, loadCharacter, onCharacter, strokesOf } from './state.js';
import { Board } from './board.js';
import { follow } from './follow.js';
import { initPreview } from './preview.js';
import { machinePanel } from './machine.js';

const POLL_MS = 300;
const LIVE = ['running', 'paused'];
const DISPATCHABLE = ['planned', 'cancelled', 'failed'];
const STATE_TEXT = {
  planned: 'Planned', running: 'Writing', paused: 'Paused', done: 'Done', failed: 'Failed', cancelled: 'Cancelled',
};

export function initWrite() {
  const el = (id) => byTestId(id);
  const charBox = el('write-character');
  const form = el('plan-form');
  const styleSelect = el('style-select');
  const styleDesc = el('style-description');
  const armSelect = el('arm-select');
  const armDesc = el('arm-description');
  const cellInput = el('cell-input');
  const atU = el('at-u');
  const atV = el('at-v');
  const planButton = el('plan-button');
  const preflight = el('preflight');
  const duration = el('plan-duration');
  const lines = el('plan-lines');
  const boardHost = el('board-view');
  const dispatchButton = el('dispatch-button');
  const pauseButton = el('pause-button');
  const resumeButton = el('resume-button');
  const cancelButton = el('cancel-button');
  const stateEl = el('job-state');
  const progress = el('job-progress');
  const progressText = el('job-progress-text');
  const position = el('job-position');
  const jobError = el('job-error');
  const jobId = el('job-id');
  const refusal = el('dispatch-refusal');
  const resumeStroke = el('resume-stroke');
  const resumeStrokeButton = el('resume-stroke-button');
  const jobTime = el('job-time');
  const jobList = el('job-list');
  const machine = machinePanel(el('machine-write'), 'machine-write', { armName: () => (job && job.arm) || armSelect.value });

  const board = new Board(boardHost);
  const preview = initPreview();
  let job = null;
  let catalogs = null;
  let follower = null;
  let pollGen = 0;
  let busy = false;
  let active = false;
  let shownBoard = null;

  const opts = settings.getJSON('writeOptions', {});
  cellInput.value = opts.cell_mm ?? 80;
  atU.value = opts.at ? opts.at[0] : 0;
  atV.value = opts.at ? opts.at[1] : 0;
  const layouts = settings.getJSON('jobLayouts', {});

  // ---- styles and arms
  async function loadCatalogs() {
    if (catalogs) return;
    const [styles, arms] = await Promise.allSettled([get('/api/styles'), get('/api/arms')]);
    catalogs = { styles: [], arms: [] };
    if (styles.status === 'fulfilled') catalogs.styles = styles.value.styles || [];
    else showError(styles.reason, 'Styles');
    if (arms.status === 'fulfilled') catalogs.arms = arms.value.arms || [];
    else showError(arms.reason, 'Arms');
    fill(styleSelect, catalogs.styles, opts.style, (x) => x.name);
    fill(armSelect, catalogs.arms, opts.arm, (x) => `${x.name}${x.joints ? ` (${x.joints} joints)` : ''}`);
    describe();
    if (styles.status !== 'fulfilled' || arms.status !== 'fulfilled') catalogs = null; // retry next time
  }
  function fill(select, items, want, text) {
    clear(select);
    if (!items.length) select.append(h('option', { value: '' }, 'server default'));
    for (const it of items) select.append(h('option', { value: it.name, selected: it.name === want }, text(it)));
  }
  function describe() {
    const st = catalogs && catalogs.styles.find((x) => x.name === styleSelect.value);
    styleDesc.textContent = st ? st.description || '' : '';
    const arm = catalogs && catalogs.arms.find((x) => x.name === armSelect.value);
    armDesc.textContent = arm ? arm.description || '' : '';
  }
  styleSelect.addEventListener('change', describe);
  armSelect.addEventListener('change', describe);

  // ---- the character being written
  function renderCharacter() {
    clear(charBox);
    const c = current.character;
    if (!c) {
      charBox.append(h('p', {}, 'No character yet. ', h('a', { href: '#/decompose' }, 'Decompose a photo first'), '.'));
      return;
    }
    const img = h('img', { src: c.image, alt: 'The character to write', width: 96, height: 96 });
    img.addEventListener('error', () => img.classList.add('broken'));
    const n = (c.characters && c.characters.length) || 1;
    charBox.append(img, h('div', {},
      h('p', {}, n > 1 ? `${n} characters, ${c.characters.reduce((t, x) => t + (x.strokes || []).length, 0)} strokes` : `${strokesOf(c).length} strokes`),
      h('p', { class: 'muted' }, h('code', {}, c.id)),
      h('p', {}, h('a', { href: `#/decompose/${c.id}` }, 'Back to its strokes'))));
  }
  onCharacter(() => { if (active) { renderCharacter(); renderJob(); } });

  // ---- planning
  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    const c = current.character;
    if (!c) { showError('Decompose or open a character first.', 'Plan'); return; }
    const cell = +cellInput.value; const u = +atU.value; const v = +atV.value;
    if (!Number.isFinite(cell) || cell < 10 || cell > 1000) { showError('The cell size must be between 10 and 1000 mm.', 'Plan'); cellInput.focus(); return; }
    if (!Number.isFinite(u) || !Number.isFinite(v)) { showError('The cell position must be two numbers (mm).', 'Plan'); return; }
    const layout = { cell_mm: cell, at: [u, v], column: false };
    const body = { character: c.id, layout };
    if (styleSelect.value) body.style = styleSelect.value;
    if (armSelect.value) body.arm = armSelect.value;
    settings.setJSON('writeOptions', { style: styleSelect.value, arm: armSelect.value, cell_mm: cell, at: [u, v] });
    busy = true; renderButtons();
    planButton.textContent = 'Planning…';
    try {
      const j = await post('/api/jobs', { json: body });
      clearError();
      layouts[j.id] = layout;
      const keep = Object.keys(layouts).slice(-50);
      settings.setJSON('jobLayouts', Object.fromEntries(keep.map((k) => [k, layouts[k]])));
      setJob(j);
      if (location.hash !== `#/write/${j.id}`) location.hash = `#/write/${j.id}`;
      say(j.preflight && j.preflight.ok ? 'Planned; preflight passed.' : 'Planned, but the preflight failed.');
    } catch (e) {
      showError(e, 'Plan');
    } finally {
      busy = false; planButton.textContent = 'Plan'; renderButtons();
    }
  });

  function setJob(j) {
    stopPoll();
    job = j; shownBoard = null;
    renderJob();
    if (job && LIVE.includes(job.state)) startPoll();
  }
  function merge(j) {
    if (!job || !j || j.id && j.id !== job.id) return;
    const board0 = job.board; const pre0 = job.preflight;
    job = { ...job, ...j };
    if (!j.board) job.board = board0;
    if (!j.preflight) job.preflight = pre0;
  }

  // ---- the robot
  dispatchButton.addEventListener('click', () => dispatch({}));
  resumeStrokeButton.addEventListener('click', () => {
    const k = Math.round(+resumeStroke.value);
    if (!Number.isFinite(k) || k < 1 || (job && job.strokes && k > job.strokes)) { showError(`The stroke to resume from is 1 to ${job && job.strokes ? job.strokes : '?'}.`, 'Resume'); return; }
    dispatch({ from_stroke: k });
  });

  /** Dispatch, or show why not with the action that fixes it. */
  async function dispatch(body) {
    if (!job) return;
    const id = job.id;
    hideRefusal();
    busy = true; renderButtons();
    try {
      const r = await post(`/api/jobs/${id}/dispatch`, { json: body });
      clearError();
      if (job && job.id === id) { merge(r); renderJob(); }
      say(body.from_stroke ? `Writing from stroke ${body.from_stroke}.` : 'Writing started.');
    } catch (e) {
      if (e.status === 409 && e.data && e.data.remedy) showRefusal(e, body);
      else showError(e, 'Write');
      refresh();
    } finally {
      busy = false; renderButtons();
      if (job && job.id === id && LIVE.includes(job.state)) startPoll();
      loadJobs();
    }
  }
  function hideRefusal() { clear(refusal); refusal.hidden = true; delete refusal.dataset.remedy; }
  function showRefusal(e, body) {
    clear(refusal);
    refusal.hidden = false;
    refusal.dataset.remedy = e.data.remedy;
    const fix = (label, testid, fn) => h('button', { type: 'button', class: 'small primary', 'data-testid': testid, onclick: fn }, label);
    const then = (fn, again) => async () => { if (await fn()) { hideRefusal(); if (again) dispatch(body); } };
    const actions = {
      park: [fix('Lift pen and park', 'refusal-park', then(() => machine.park(), false))],
      'set-pose': [fix('The arm is at home: declare it', 'refusal-set-home', then(() => machine.run('set-pose', { home: true }, 'Declared at the home pose.'), true))],
      configure: [fix('Set the controller from the arm file', 'refusal-configure', then(() => machine.configure(), true)),
        h('button', { type: 'button', class: 'small', 'data-testid': 'refusal-allow-slow', onclick: () => { hideRefusal(); dispatch({ ...body, allow_slow: true }); } }, 'Write anyway, slower')],
      unlock: [fix('Unlock', 'refusal-unlock', then(() => machine.run('unlock', {}, null), true))],
    }[e.data.remedy] || [];
    refusal.append(h('p', { 'data-testid': 'refusal-message' }, e.message), h('div', { class: 'row tight' }, actions));
    if (e.data.remedy === 'park' && job && job.last_acked_stroke > 0) {
      refusal.append(h('p', { class: 'muted small-text' }, `Or resume from stroke ${job.last_acked_stroke} (set above).`));
    }
  }
  pauseButton.addEventListener('click', () => act('pause', 'Pause'));
  resumeButton.addEventListener('click', () => act('resume', 'Resume'));
  cancelButton.addEventListener('click', () => act('cancel', 'Cancel'));
  async function act(what, name) {
    if (!job) return;
    const id = job.id;
    busy = true; renderButtons();
    try {
      const r = await post(`/api/jobs/${id}/${what}`);
      clearError();
      if (job && job.id === id) { merge(r); renderJob(); }
      if (what === 'dispatch') say('Writing started.');
    } catch (e) {
      showError(e, name);
      refresh();
    } finally {
      busy = false; renderButtons();
      if (job && job.id === id && LIVE.includes(job.state)) startPoll();
    }
  }

  // ---- following: the job's Server-Sent Events, polling every 300 ms when they fail
  function startPoll() {
    stopPoll();
    if (!job || !active) return;
    const gen = pollGen;
    const id = job.id;
    follower = follow({
      events: `/api/jobs/${id}/events`, eventName: 'job', poll: `/api/jobs/${id}`, pollMs: POLL_MS,
      onData: (j) => { if (gen === pollGen && job && job.id === id) { merge(j); renderJob(); } },
      isFinal: (j) => { const end = !!j.state && !LIVE.includes(j.state); if (end) { loadJobs(); machine.refresh(); } return end; },
      onError: (e) => { if (gen === pollGen) showError(e, 'Job status'); },
      onMode: (m) => { if (gen === pollGen) progress.dataset.follow = m; },
    });
  }
  function stopPoll() {
    pollGen++;
    if (follower) { follower.stop(); follower = null; }
    progress.dataset.follow = 'stopped';
  }

  /** Fetch the job now (after STOP, or an error), then keep polling if it is live. */
  async function refresh() {
    if (!job) return;
    try {
      const j = await get(`/api/jobs/${job.id}`);
      merge(j); renderJob();
      if (LIVE.includes(job.state)) startPoll();
    } catch (e) { showError(e, 'Job status'); }
  }

  // ---- rendering
  function renderButtons() {
    const st = job ? job.state : null;
    planButton.disabled = busy || !current.character;
    dispatchButton.disabled = busy || !job || !DISPATCHABLE.includes(st) || !(job.preflight && job.preflight.ok);
    resumeStrokeButton.disabled = busy || !job || (st !== 'cancelled' && st !== 'failed') || !(job.preflight && job.preflight.ok);
    pauseButton.disabled = busy || st !== 'running';
    resumeButton.disabled = busy || st !== 'paused';
    cancelButton.disabled = busy || !LIVE.includes(st);
  }

  function renderJob() {
    renderButtons();
    jobId.textContent = job ? job.id : '—';
    clear(preflight);
    if (!job) {
      preflight.dataset.state = 'none';
      preflight.append(h('p', { class: 'muted' }, current.character ? 'Choose a style, an arm and a cell, then Plan.' : 'Nothing planned.'));
      duration.textContent = '—'; lines.textContent = '—';
    } else {
      const pf = job.preflight || {};
      if (pf.ok) {
        preflight.dataset.state = 'ok';
        preflight.append(h('p', {}, h('span', { class: 'icon', 'aria-hidden': 'true' }, '✓'), ' Preflight passed: the arm can write this.'));
      } else {
        preflight.dataset.state = 'fail';
        const bad = pf.board_mm || job.board_mm;
        preflight.append(
          h('p', {}, h('span', { class: 'icon', 'aria-hidden': 'true' }, '✗'), ' Preflight failed; this job cannot be written.'),
          h('p', { 'data-testid': 'preflight-message', class: 'message' }, pf.message || 'no reason given'),
          Array.isArray(bad) ? h('p', { class: 'muted' }, `The first offending point, (${bad.map((x) => Math.round(x * 10) / 10).join(', ')}) mm, is marked on the board. Try a smaller cell or another position.`) : null);
      }
      duration.textContent = Number.isFinite(+job.duration_s) ? fmtDuration(+job.duration_s) : '—';
      lines.textContent = Number.isFinite(+job.lines) ? String(job.lines) : '—';
    }
    // Board: redraw only when the plan changes.
    const b = job ? job.board : null;
    if (b !== shownBoard || !job) {
      shownBoard = b;
      board.show(job, job ? layouts[job.id] || null : null);
    }
    preview.update(job);
    const st = job ? job.state : null;
    stateEl.textContent = st ? STATE_TEXT[st] || st : '—';
    stateEl.dataset.state = st || 'none';
    const p = job && Number.isFinite(+job.progress) ? Math.max(0, Math.min(1, +job.progress)) : 0;
    progress.value = p;
    progress.setAttribute('aria-valuetext', `${Math.round(p * 100)}%`);
    progressText.textContent = job ? progressLine(job, p) : '';
    jobTime.textContent = job ? timeLine(job) : '';
    if (job && (st === 'cancelled' || st === 'failed') && document.activeElement !== resumeStroke) {
      resumeStroke.value = Math.max(1, +job.last_acked_stroke || 1);
      if (job.strokes) resumeStroke.max = job.strokes;
    }
    board.setProgress(p, !!st && st !== 'planned');
    clear(position);
    const pos = job && Array.isArray(job.position_deg) ? job.position_deg : [];
    position.append(h('caption', {}, 'Joint positions'));
    if (pos.length) {
      position.append(h('tr', {}, pos.map((_, i) => h('th', { scope: 'col' }, `J${i + 1}`))),
        h('tr', {}, pos.map((d, i) => h('td', { 'data-testid': `joint-${i + 1}` }, Number.isFinite(+d) ? `${(+d).toFixed(1)}°` : '?'))));
    } else {
      position.append(h('tr', {}, h('td', { class: 'muted' }, 'not known yet')));
    }
    const err = job && job.error;
    jobError.textContent = err ? `Controller: ${err}` : '';
    jobError.hidden = !err;
  }

  async function loadJobs() {
    try {
      const r = await get('/api/jobs');
      clear(jobList);
      jobList.append(h('caption', { class: 'visually-hidden' }, 'Earlier jobs'),
        h('tr', {}, ['Job', 'State', 'When', 'Reached', 'Time'].map((x) => h('th', { scope: 'col' }, x))));
      for (const j of (r.jobs || []).slice(0, 10)) {
        jobList.append(h('tr', { 'data-testid': `job-row-${j.id}`, 'data-state': j.state },
          h('td', {}, h('a', { href: `#/write/${j.id}` }, h('code', {}, j.id.slice(0, 6)))),
          h('td', {}, STATE_TEXT[j.state] || j.state),
          h('td', {}, j.updated_at ? new Date(j.updated_at).toLocaleTimeString() : ''),
          h('td', {}, reachedText(j)),
          h('td', {}, j.elapsed_s ? fmtDuration(+j.elapsed_s) : '')));
      }
    } catch (e) { /* the list is a convenience: the job itself shows errors */ }
  }

  async function enter(id) {
    active = true;
    preview.enter();
    machine.start();
    loadJobs();
    renderCharacter();
    renderJob();
    loadCatalogs().catch((e) => showError(e, 'Styles and arms'));
    if (id) {
      if (!isId(id)) { showError(`"${id}" is not a job id.`); return; }
      if (!job || job.id !== id) {
        try {
          const j = await get(`/api/jobs/${id}`);
          setJob(j);
        } catch (e) { showError(e, 'Open job'); setJob(null); return; }
      } else if (LIVE.includes(job.state)) startPoll();
      if (job && isId(job.character) && (!current.character || current.character.id !== job.character)) {
        try { await loadCharacter(job.character); } catch (e) { showError(e, 'The job\'s character'); }
      }
    } else {
      if (job && current.character && job.character !== current.character.id) setJob(null);
      if (!current.character && settings.characterId) {
        try { await loadCharacter(settings.characterId); } catch (e) { if (e.status === 404) settings.characterId = ''; showError(e, 'Open character'); }
      }
      if (job && LIVE.includes(job.state)) startPoll();
    }
    renderCharacter();
    renderJob();
  }
  function leave() { active = false; stopPoll(); preview.leave(); machine.stop(); }

  return { enter, leave, refresh, get job() { return job; } };
}

/** "40% · stroke 2 of 5 · line 120 of 424": nothing about lines before the first is sent. */
function progressLine(job, p) {
  const parts = [`${Math.round(p * 100)}%`];
  if (job.state !== 'planned') {
    const reached = reachedText(job);
    if (reached) parts.push(reached);
  }
  return parts.join(' · ');
}
function reachedText(job) {
  const total = +job.lines_total || +job.lines || 0;
  const acked = Number.isFinite(+job.last_acked_line) ? +job.last_acked_line + 1 : 0;
  const parts = [];
  if (+job.last_acked_stroke > 0 && job.strokes) parts.push(`stroke ${job.last_acked_stroke} of ${job.strokes}`);
  if (acked > 0 && total) parts.push(`line ${Math.min(acked, total)} of ${total}`);
  return parts.join(' · ');
}
/** "0:05 elapsed · 0:03 left" while or after it runs. */
function timeLine(job) {
  if (job.state === 'planned' || !Number.isFinite(+job.elapsed_s)) return '';
  const clock = (s) => { const t = Math.max(0, Math.round(+s)); return `${Math.floor(t / 60)}:${String(t % 60).padStart(2, '0')}`; };
  const left = LIVE.includes(job.state) ? ` · ${clock(job.remaining_s)} left` : '';
  return `${clock(job.elapsed_s)} elapsed${left}`;
}

function fmtDuration(s) {
  if (s < 60) return `${s.toFixed(1)} s`;
  const m = Math.floor(s / 60);
  return `${m} min ${Math.round(s - 60 * m)} s`;
}
