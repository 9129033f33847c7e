// The error banner (role=alert) and the short status line (role=status).
import { byTestId } from './dom.js';

let statusTimer = 0;

/** Show an error plainly. context: what was being done ("Upload"), err: Error or string. */
export function showError(err, context = '') {
  const banner = byTestId('error-banner');
  const text = byTestId('error-text');
  const msg = typeof err === 'string' ? err : (err && err.message) || String(err);
  text.textContent = context ? `${context}: ${msg}` : msg;
  banner.hidden = false;
  if (err && typeof err === 'object' && err.status) banner.dataset.status = String(err.status);
  else delete banner.dataset.status;
  if (err instanceof Error && err.name !== 'ApiError') console.error(context, err);
}

export function clearError() {
  byTestId('error-banner').hidden = true;
  byTestId('error-text').textContent = '';
}

/** A short message in the status line, cleared after a few seconds. */
export function say(msg, ms = 5000) {
  const el = byTestId('status-message');
  el.textContent = msg;
  clearTimeout(statusTimer);
  if (ms) statusTimer = setTimeout(() => { el.textContent = ''; }, ms);
}
