// The Machine panel (Write and Settings pages): the controller's state, the pose shufa
// believes and where that belief came from, a tip view, jogs (steps, or held keys), home,
// unlock, lift-and-park, set pose, the controller's rates from the arm file, and a console
// for $ commands with its history. Every action is the server's /api/controller/* route;
// the server checks each against the arm before anything is sent.
import { h, clear } from './dom.js';
import { get, post } from './api.js';
import { settings } from './settings.js';
import { showError, clearError, say } from './notify.js';

const POLL_MS = 1000;
const HISTORY = 50;
const JOG_STEPS_DEG = [0.1, 1, 5, 10];
const JOG_STEPS_MM = [0.5, 1, 5, 10];
const HELD_JOG_DEG = 90; // a held key jogs toward the joint's range end until it is released

const SOURCE_TEXT = {
  WPos: 'work position reported by the controller',
  'MPos - WCO': 'machine position less the work offset the controller reported',
  'MPos - $#': 'machine position less the work offset read with $#',
};

/** A Machine panel in `host`; `prefix` keeps its data-testids apart on each page. */
export function machinePanel(host, prefix, { armName = () => '' } = {}) {
  const tid = (name) => `${prefix}-${name}`;
  const field = (name) => h('dd', { 'data-testid': tid(name) }, '—');
  const stateEl = field('state');
  const jointsEl = field('joints');
  const tipEl = field('tip');
  const penEl = field('pen');
  const sourceEl = field('source');
  const declaredEl = field('declared');
  const tipView = h('div', { class: 'tip-view', 'data-testid': tid('tip-view'), role: 'img', 'aria-label': 'Where the tip is: on the board and off it' });
  const messageEl = h('p', { class: 'machine-message', 'data-testid': tid('message'), role: 'status', 'aria-live': 'polite' });

  const jointSelect = h('select', { 'data-testid': tid('jog-joint'), 'aria-label': 'Joint to jog' },
    [1, 2, 3, 4].map((j) => h('option', { value: j }, `J${j}`)));
  const degStep = h('select', { 'data-testid': tid('jog-step-deg'), 'aria-label': 'Joint step (degrees)' },
    JOG_STEPS_DEG.map((s) => h('option', { value: s, selected: s === 1 }, `${s}°`)));
  const mmStep = h('select', { 'data-testid': tid('jog-step-mm'), 'aria-label': 'Tip step (mm)' },
    JOG_STEPS_MM.map((s) => h('option', { value: s, selected: s === 1 }, `${s} mm`)));
  const jogButton = (label, testid, body, title) =>
    h('button', { type: 'button', class: 'small', 'data-testid': tid(testid), title, onclick: () => jog(body()) }, label);
  const jointJogs = h('div', { class: 'row tight', role: 'group', 'aria-label': 'Jog a joint' },
    jointSelect,
    jogButton('−', 'jog-minus', () => ({ joint: +jointSelect.value, by_deg: -degStep.value }), 'Jog the joint down'),
    jogButton('+', 'jog-plus', () => ({ joint: +jointSelect.value, by_deg: +degStep.value }), 'Jog the joint up'),
    degStep);
  const boardJogs = h('div', { class: 'row tight', role: 'group', 'aria-label': 'Jog the tip on the board' },
    jogButton('←', 'jog-u-minus', () => ({ board_mm: [-mmStep.value, 0, 0] }), 'Left on the board'),
    jogButton('→', 'jog-u-plus', () => ({ board_mm: [+mmStep.value, 0, 0] }), 'Right on the board'),
    jogButton('↑', 'jog-v-minus', () => ({ board_mm: [0, -mmStep.value, 0] }), 'Up on the board'),
    jogButton('↓', 'jog-v-plus', () => ({ board_mm: [0, +mmStep.value, 0] }), 'Down on the board'),
    jogButton('Lift', 'jog-h-plus', () => ({ board_mm: [0, 0, +mmStep.value] }), 'Away from the board'),
    jogButton('Lower', 'jog-h-minus', () => ({ board_mm: [0, 0, -mmStep.value] }), 'Toward the board'),
    mmStep);

  const action = (label, testid, fn, cls = 'small') => h('button', { type: 'button', class: cls, 'data-testid': tid(testid), onclick: fn }, label);
  const poseInputs = [1, 2, 3, 4].map((j) => h('input', { type: 'number', step: '0.001', 'data-testid': tid(`pose-j${j}`), 'aria-label': `J${j} (degrees)`, inputmode: 'decimal' }));
  const poseForm = h('form', { class: 'pose-form', 'data-testid': tid('pose-form') },
    h('span', { class: 'muted small-text' }, 'The arm is really at (°):'), ...poseInputs,
    h('button', { type: 'submit', class: 'small' }, 'Set pose'));
  poseForm.addEventListener('submit', (ev) => {
    ev.preventDefault();
    const joints = poseInputs.map((i) => +i.value);
    if (joints.some((v) => !Number.isFinite(v) || poseInputs.some((i) => i.value === ''))) { showError('Give all four joint values in degrees.', 'Set pose'); return; }
    run('set-pose', { joints_deg: joints }, 'Pose declared.');
  });

  const consoleInput = h('input', { type: 'text', 'data-testid': tid('console-input'), placeholder: '$$, $#, $G, $I, $X …', autocomplete: 'off', spellcheck: 'false', 'aria-label': 'A $ command for the controller' });
  const consoleLog = h('pre', { class: 'console-log', 'data-testid': tid('console-log'), 'aria-live': 'polite' });
  const consoleForm = h('form', { class: 'row tight console-form', 'data-testid': tid('console-form') }, consoleInput, h('button', { type: 'submit', class: 'small' }, 'Send'));
  const history = settings.getJSON('consoleHistory', []);
  let recall = history.length;
  consoleForm.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    const line = consoleInput.value.trim();
    if (!line) return;
    history.push(line);
    while (history.length > HISTORY) history.shift();
    settings.setJSON('consoleHistory', history);
    recall = history.length;
    consoleInput.value = '';
    consoleLog.textContent += `> ${line}\n`;
    try {
      const r = await post('/api/controller/console', { json: withArm({ line }) });
      consoleLog.textContent += [...(r.lines || []), r.final || ''].join('\n') + '\n';
    } catch (e) {
      consoleLog.textContent += `! ${e.message}\n`;
    }
    consoleLog.scrollTop = consoleLog.scrollHeight;
  });
  consoleInput.addEventListener('keydown', (ev) => {
    if (ev.key !== 'ArrowUp' && ev.key !== 'ArrowDown') return;
    ev.preventDefault();
    recall = Math.max(0, Math.min(history.length, recall + (ev.key === 'ArrowUp' ? -1 : 1)));
    consoleInput.value = history[recall] || '';
  });

  clear(host);
  host.classList.add('machine-panel');
  host.setAttribute('tabindex', '0');
  host.setAttribute('aria-keyshortcuts', 'ArrowLeft ArrowRight');
  host.append(
    h('dl', { class: 'summary' },
      h('dt', {}, 'State'), stateEl, h('dt', {}, 'Joints'), jointsEl, h('dt', {}, 'Tip'), tipEl,
      h('dt', {}, 'Pen'), penEl, h('dt', {}, 'Pose from'), sourceEl, h('dt', {}, 'Declared'), declaredEl),
    tipView, messageEl,
    h('div', { class: 'row tight', role: 'group', 'aria-label': 'Machine' },
      action('Lift pen and park', 'park', () => park(), 'small primary'),
      action('Home', 'home', () => run('home', {}, 'Homed.')),
      action('Unlock', 'unlock', () => run('unlock', {}, null)),
      action('Arm is at home', 'set-home', () => run('set-pose', { home: true }, 'Declared at the home pose.')),
      action('Set controller rates', 'configure', () => configure())),
    h('p', { class: 'muted small-text' }, 'Jog (hold ← → with this panel focused to jog the joint until released):'),
    jointJogs, boardJogs, poseForm,
    h('details', { class: 'console' }, h('summary', {}, 'Console'), consoleForm, consoleLog));

  let timer = null;
  let shown = false;
  let working = false;

  function withArm(body) {
    const arm = armName();
    return arm ? { ...body, arm } : body;
  }
  function fmt(x, digits = 1) { return Number.isFinite(+x) ? (+x).toFixed(digits) : '?'; }

  function render(s) {
    host.dataset.busy = s.busy ? 'yes' : 'no';
    if (s.busy) {
      stateEl.textContent = `busy (${s.job && s.job.id ? s.job.id : 'a command'})`;
      return;
    }
    stateEl.textContent = s.state || '—';
    host.dataset.state = s.state || '';
    const q = Array.isArray(s.joints_deg) ? s.joints_deg : [];
    jointsEl.textContent = q.length ? q.map((d, i) => `J${i + 1} ${fmt(d, 3)}°`).join(', ') : (s.range_problem || 'unknown');
    q.forEach((d, i) => { if (poseInputs[i] && document.activeElement !== poseInputs[i] && poseInputs[i].value === '') poseInputs[i].value = fmt(d, 3); });
    if (s.tip) {
      tipEl.textContent = `u ${fmt(s.tip.u_mm)} mm, v ${fmt(s.tip.v_mm)} mm, ${fmt(s.tip.height_mm)} mm off the board`;
      drawTip(s.tip);
    } else { tipEl.textContent = '—'; clear(tipView); }
    penEl.textContent = s.pen_down ? 'down (on or in the board)' : 'up';
    penEl.dataset.down = s.pen_down ? 'yes' : 'no';
    sourceEl.textContent = SOURCE_TEXT[s.pose_source] || s.pose_source || '—';
    const d = s.declared;
    declaredEl.textContent = d && d.how
      ? `${d.how === 'home' ? 'homed' : 'set-pose'} at ${d.at ? new Date(d.at).toLocaleString() : '?'}`
      : (s.builtin ? 'the built-in simulator powers up at home' : 'not declared since this controller was chosen');
    if (s.range_problem) messageEl.textContent = s.range_problem;
  }

  /** A side view of the tip: where it is on the board (dot) and its height (bar). */
  function drawTip(tip) {
    clear(tipView);
    const height = Math.max(-10, Math.min(120, +tip.height_mm));
    tipView.append(
      h('div', { class: 'tip-board' }, h('span', { class: 'tip-dot', style: { left: `${Math.max(0, Math.min(100, (+tip.u_mm + 50) / 4))}%`, top: `${Math.max(0, Math.min(100, (+tip.v_mm + 50) / 4))}%` } })),
      h('div', { class: 'tip-height', title: `${fmt(tip.height_mm)} mm off the board` },
        h('span', { class: ['tip-bar', tip.height_mm <= 0 ? 'down' : ''], style: { height: `${(height + 10) / 1.3}%` } })));
  }

  async function refresh() {
    try {
      const s = await get(`/api/controller/status${armName() ? `?arm=${encodeURIComponent(armName())}` : ''}`);
      render(s);
      return s;
    } catch (e) {
      stateEl.textContent = 'unreachable';
      messageEl.textContent = e.message;
      return null;
    }
  }

  async function run(what, body, done) {
    if (working) return null;
    working = true;
    try {
      const r = await post(`/api/controller/${what}`, { json: withArm(body) });
      clearError();
      const status = r.status || r;
      if (status && status.state) render(status);
      messageEl.textContent = r.warning || done || '';
      if (done) say(done);
      return r;
    } catch (e) {
      messageEl.textContent = e.message;
      showError(e, `Machine: ${what}`);
      return null;
    } finally { working = false; }
  }

  function jog(body) { return run('jog', { ...body, wait: true }, null); }

  async function configure() {
    const r = await run('configure', {}, null);
    if (r && Array.isArray(r.changes)) {
      messageEl.textContent = `Controller set from the arm file: ${r.changes.map((c) => `$${c.key} ${c.old ?? '?'} → ${c.new}`).join(', ')}`;
      say('Controller rates and accelerations set from the arm file.');
    }
    return r;
  }

  /** Lift and park: a job of the controller's; resolves once the arm is idle again. */
  async function park() {
    const r = await run('park', {}, null);
    if (!r) return false;
    messageEl.textContent = 'Lifting the pen and parking…';
    for (let i = 0; i < 600; i++) {
      await new Promise((res) => setTimeout(res, 200));
      const s = await refresh();
      if (s && !s.busy) { messageEl.textContent = s.pen_down ? 'Parking did not finish.' : 'Parked at home.'; say(messageEl.textContent); return !s.pen_down; }
    }
    return false;
  }

  // Held arrow keys jog the chosen joint toward its range end; the release cancels the jog.
  let held = null;
  host.addEventListener('keydown', (ev) => {
    if (ev.target !== host || (ev.key !== 'ArrowLeft' && ev.key !== 'ArrowRight') || ev.repeat) return;
    ev.preventDefault();
    held = ev.key;
    post('/api/controller/jog', { json: withArm({ joint: +jointSelect.value, by_deg: ev.key === 'ArrowRight' ? HELD_JOG_DEG : -HELD_JOG_DEG, clamp: true }) })
      .catch((e) => { messageEl.textContent = e.message; });
  });
  host.addEventListener('keyup', (ev) => {
    if (ev.key !== held) return;
    held = null;
    post('/api/controller/jog', { json: withArm({ cancel: true }) }).then(refresh).catch((e) => { messageEl.textContent = e.message; });
  });

  function start() {
    shown = true;
    refresh();
    clearInterval(timer);
    timer = setInterval(() => { if (shown && !working && document.visibilityState === 'visible') refresh(); }, POLL_MS);
  }
  function stop() { shown = false; clearInterval(timer); timer = null; }

  return { start, stop, refresh, park, configure, run, element: host };
}
