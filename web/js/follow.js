// Following a job or a model while it changes: Server-Sent Events (EventSource) when the
// browser and the server have them, else (or as soon as the stream errors) polling.
import { get } from './api.js';

/**
 * follow({events, eventName, poll, pollMs, onData, isFinal, onError, onMode})
 *   events: the SSE URL ('/api/jobs/ID/events'); eventName: 'job' or 'model';
 *   poll: the GET path polled as the fallback, every pollMs;
 *   onData(obj) for every update; isFinal(obj) true ends the following;
 *   onError(err) for a failed poll (polling goes on, more slowly);
 *   onMode('events' | 'polling' | 'stopped') whenever the way of following changes.
 * Returns {stop(), mode}.
 */
export function follow({ events, eventName, poll, pollMs = 500, onData, isFinal, onError = () => {}, onMode = () => {} }) {
  let stopped = false;
  let source = null;
  let timer = 0;
  let mode = '';
  const setMode = (m) => { if (m !== mode) { mode = m; onMode(m); } };
  const stop = () => {
    if (stopped) return;
    stopped = true;
    if (source) { source.close(); source = null; }
    clearTimeout(timer);
    setMode('stopped');
  };
  const take = (obj) => {
    if (stopped || !obj || typeof obj !== 'object') return;
    onData(obj);
    if (isFinal(obj)) stop();
  };

  function startPolling() {
    if (stopped) return;
    setMode('polling');
    const tick = async () => {
      if (stopped) return;
      let wait = pollMs;
      try {
        const obj = await get(poll);
        take(obj);
      } catch (e) {
        if (stopped) return;
        onError(e);
        wait = Math.max(pollMs, 1000);
      }
      if (!stopped) timer = setTimeout(tick, wait);
    };
    tick();
  }

  if (events && typeof EventSource === 'function') {
    try {
      source = new EventSource(events);
      setMode('events');
      source.addEventListener(eventName, (ev) => {
        let obj;
        try { obj = JSON.parse(ev.data); } catch { return; }
        take(obj);
      });
      // A stream that fails (no such route, the server went away, a proxy that buffers) or
      // ends before the final event: close it (no automatic reconnects) and poll instead.
      source.addEventListener('error', () => {
        if (stopped || !source) return;
        source.close(); source = null;
        startPolling();
      });
    } catch {
      source = null;
      startPolling();
    }
  } else {
    startPolling();
  }
  return { stop, get mode() { return mode; } };
}
