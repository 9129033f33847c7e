// shufa studio: the top bar (pages, token, server health, STOP), the hash router and the keys.
import { byTestId, isTyping } from './js/dom.js';
import { get, post } from './js/api.js';
import { settings } from './js/settings.js';
import { showError, clearError, say } from './js/notify.js';
import { initDecompose } from './js/decompose.js';
import { initWrite } from './js/write.js';
import { initLabel } from './js/label.js';
import { initGestures } from './js/gestures.js';
import { initTrain } from './js/train.js';
import { initSettings } from './js/settings-page.js';
import { loadTaxonomy } from './js/strokes.js';

const HEALTH_MS = 10000;

window.addEventListener('error', (ev) => showError(ev.message || 'unexpected error', 'The page hit a bug'));
window.addEventListener('unhandledrejection', (ev) => showError(ev.reason || 'unexpected error', 'The page hit a bug'));

// The pages build their label pickers from the stroke vocabulary: it comes first.
try {
  await loadTaxonomy(get);
} catch (error) {
  showError(error, 'The stroke names did not load: reload the page');
}

const pages = {
  decompose: { section: byTestId('page-decompose'), nav: byTestId('nav-decompose'), page: initDecompose(), title: 'Decompose' },
  write: { section: byTestId('page-write'), nav: byTestId('nav-write'), page: initWrite(), title: 'Write' },
  label: { section: byTestId('page-label'), nav: byTestId('nav-label'), page: initLabel(), title: 'Label' },
  gestures: { section: byTestId('page-gestures'), nav: byTestId('nav-gestures'), page: initGestures(), title: 'Gestures' },
  train: { section: byTestId('page-train'), nav: byTestId('nav-train'), page: initTrain(), title: 'Train' },
  settings: { section: byTestId('page-settings'), nav: byTestId('nav-settings'), page: initSettings(), title: 'Settings' },
};
let activeName = null;

// ---- router: #/decompose, #/decompose/CHARACTER, #/write, #/write/JOB, #/label,
// #/gestures, #/gestures/STYLE, #/train, #/train/MODEL, #/settings
function route() {
  const m = /^#\/(decompose|write|label|gestures|train|settings)(?:\/([^/?#]*))?\/?$/.exec(location.hash || '');
  if (!m) { history.replaceState(null, '', '#/decompose'); return route(); }
  const [, name, param] = m;
  if (activeName && activeName !== name) pages[activeName].page.leave();
  for (const [n, p] of Object.entries(pages)) {
    p.section.hidden = n !== name;
    if (n === name) p.nav.setAttribute('aria-current', 'page'); else p.nav.removeAttribute('aria-current');
  }
  activeName = name;
  document.title = `${pages[name].title} · shufa`;
  pages[name].page.enter(param ? decodeURIComponent(param) : '');
}
window.addEventListener('hashchange', route);

// ---- token
const tokenInput = byTestId('token-input');
tokenInput.value = settings.token;
tokenInput.addEventListener('change', () => { settings.token = tokenInput.value; say(settings.token ? 'Token saved in this browser.' : 'Token cleared.'); });
tokenInput.addEventListener('input', () => { settings.token = tokenInput.value; });
const tokenShow = byTestId('token-show');
tokenShow.addEventListener('click', () => {
  const show = tokenInput.type === 'password';
  tokenInput.type = show ? 'text' : 'password';
  tokenShow.setAttribute('aria-pressed', String(show));
  tokenShow.textContent = show ? 'Hide' : 'Show';
});

// ---- health
const health = byTestId('health');
const healthText = byTestId('health-text');
async function checkHealth() {
  try {
    const r = await get('/api/health');
    health.dataset.state = r && r.ok ? 'ok' : 'down';
    health.title = '';
    healthText.textContent = r && r.ok ? `Server ok${r.version ? ` · ${r.version}` : ''}` : 'Server not ok';
  } catch (e) {
    health.dataset.state = 'down';
    healthText.textContent = e.status ? `Server error (${e.status})` : 'Server unreachable';
    health.title = e.message;
  }
}
checkHealth();
setInterval(checkHealth, HEALTH_MS);
window.addEventListener('online', checkHealth);

// ---- emergency stop
const stopButton = byTestId('stop-button');
let stopping = false;
async function emergencyStop() {
  if (stopping) return;
  stopping = true;
  stopButton.classList.add('pressed');
  try {
    const r = await post('/api/stop');
    const n = r && Number.isFinite(+r.stopped) ? +r.stopped : null;
    clearError();
    say(n === null ? 'STOP sent.' : `STOP sent: ${n} job${n === 1 ? '' : 's'} stopped.`, 8000);
  } catch (e) {
    showError(e, 'STOP FAILED — switch the arm off at its power switch');
  } finally {
    stopping = false;
    stopButton.classList.remove('pressed');
    pages.write.page.refresh();
  }
}
stopButton.addEventListener('click', emergencyStop);

// ---- keys: Escape is STOP everywhere; the rest goes to the page shown
document.addEventListener('keydown', (ev) => {
  if (ev.key === 'Escape') { emergencyStop(); return; }
  if (ev.defaultPrevented || isTyping(ev)) return;
  const p = activeName && pages[activeName].page;
  if (p && p.onKey && p.onKey(ev)) ev.preventDefault();
});

byTestId('error-dismiss').addEventListener('click', clearError);
byTestId('js-warning').remove();
route();
