// The Write page's Preview panel: the planned job seen before (and while) the arm writes it.
// The 3D view is rendered by the server: one `frame` (GET /api/jobs/{id}/frame) while paused,
// scrubbing or turning the camera, the writing as an MJPEG `stream` (multipart/x-mixed-replace,
// which an <img> plays) while playing, and the `live` stream of the arm where the controller
// reports it while the job runs. The camera orbits the target: drag (or arrows) turns it, the
// wheel (or + and -) zooms. The paper view lays ink.png?t= over the character's image. Without
// a renderer (GET /api/render unavailable, or a frame answering 503) the 3D view is hidden and
// the board stays the preview; the paper view needs no GL.
import { byTestId } from './dom.js';
import { api, get, isId } from './api.js';
import { settings } from './settings.js';
import { showError } from './notify.js';

// The server's render::Camera: orbit angles, distance and the target (base frame, mm).
const DEFAULT_CAMERA = Object.freeze({ az: 230, el: 22, dist: 1250, tx: 440, ty: 40, tz: 0 });
const FOV_DEG = 40;
const KEY_PAN_MM = 20;
const SPEEDS = [0.5, 1, 2, 4];
const DEG_PER_PX = 0.4;
const KEY_DEG = 5;
const EL_MIN = -80;
const EL_MAX = 80;
const DIST_MIN = 300;
const DIST_MAX = 8000;
const ZOOM_IN = 0.9;
const ZOOM_OUT = 1.1;
const STREAM_FPS = 15;
const LIVE_FPS = 10;
const RESTART_MS = 250; // a camera change while a stream plays restarts it after this pause
const RESIZE_MS = 200;
const INK_MS = 500; // the paper view's pace while playing
const MAX_W = 1280;
const MAX_H = 960;

const clamp = (x, lo, hi) => Math.min(hi, Math.max(lo, x));
const round1 = (x) => Math.round(x * 10) / 10;
const abs = (url) => new URL(url, location.href).href;

/**
 * One <img> loaded with at most one request outstanding: while one loads, the newest URL asked
 * for waits (older ones are dropped) and goes when it has loaded or failed.
 * onFail(url) is told of a load that failed.
 */
function loader(img, onFail) {
  let busy = '';
  let want = '';
  const start = (url) => { busy = abs(url); want = ''; img.src = url; };
  const settle = (ok) => {
    if (!busy || img.src !== busy) return; // not ours: a stream's part, or an older request
    const url = busy;
    busy = '';
    if (!ok) onFail(url);
    if (want) start(want);
  };
  img.addEventListener('load', () => settle(true));
  img.addEventListener('error', () => settle(false));
  return {
    load(url) {
      if (busy) { want = abs(url) === busy ? '' : url; return; }
      if (abs(url) === img.src && img.complete && img.naturalWidth) return; // shown already
      start(url);
    },
    /** Forget what is loading (the <img> is about to show something else). */
    reset() { busy = ''; want = ''; },
  };
}

export function initPreview() {
  const el = (id) => byTestId(id);
  const middle = el('write-middle');
  const notice = el('preview-notice');
  const empty = el('preview-empty');
  const body = el('preview-body');
  const liveBadge = el('preview-live');
  const cameraText = el('preview-camera');
  const view = el('preview-view');
  const img = el('preview-img');
  const paper = el('preview-paper');
  const paperImage = el('preview-paper-image');
  const inkImg = el('preview-ink');
  const playButton = el('preview-play');
  const slider = el('preview-time');
  const timeText = el('preview-time-text');
  const speedWrap = el('preview-speed-wrap');
  const speedSelect = el('preview-speed');
  const cameraTools = el('preview-camera-tools');
  const zoomOut = el('preview-zoom-out');
  const zoomIn = el('preview-zoom-in');
  const resetButton = el('preview-reset');
  const inkOnly = el('preview-ink-only');
  const status = el('preview-status');

  const saved = settings.getJSON('preview', {});
  const cam = { ...DEFAULT_CAMERA };
  if (Number.isFinite(+saved.az)) cam.az = +saved.az;
  if (Number.isFinite(+saved.el)) cam.el = clamp(+saved.el, EL_MIN, EL_MAX);
  if (Number.isFinite(+saved.dist)) cam.dist = clamp(+saved.dist, DIST_MIN, DIST_MAX);
  for (const k of ['tx', 'ty', 'tz']) if (Number.isFinite(+saved[k])) cam[k] = clamp(+saved[k], -5000, 5000);
  let speed = SPEEDS.includes(+saved.speed) ? +saved.speed : 1;
  speedSelect.value = String(speed);
  inkOnly.checked = !!saved.inkOnly;

  let active = false;
  let job = null; // {id, character, duration} of the job shown
  let render = 'unknown'; // 'checking', 'available', 'unavailable'
  let mode = 'off'; // what the 3D <img> shows: 'off', 'frame', 'stream', 'live'
  let t = 0; // the time shown (s from the job's start)
  let playing = null; // {from, wall0} while the stream plays
  let raf = 0;
  let live = false; // the job is being written (running or paused)
  let drag = null; // {id, x, y, az, el, resume} while a pointer turns the camera
  let restartTimer = 0;
  let resizeTimer = 0;
  let wheelAcc = 0;
  let inkAt = 0; // when the paper view was last asked for while playing

  const frames = loader(img, (url) => diagnose(url, 'Preview'));
  const inks = loader(inkImg, (url) => diagnose(url, 'Paper view'));
  paperImage.addEventListener('error', () => paperImage.classList.add('broken'));
  paperImage.addEventListener('load', () => {
    paperImage.classList.remove('broken');
    if (paperImage.naturalWidth && paperImage.naturalHeight) paper.style.aspectRatio = `${paperImage.naturalWidth} / ${paperImage.naturalHeight}`;
  });
  // A stream that fails (the renderer went away): find out why from a frame.
  img.addEventListener('error', () => {
    if ((mode === 'stream' || mode === 'live') && job && img.src.includes(`/api/jobs/${job.id}/${mode === 'live' ? 'live' : 'stream'}`)) {
      const was = mode;
      mode = 'off'; view.dataset.mode = mode;
      if (was === 'stream') stopPlaying();
      diagnose(frameUrl(t), 'Preview');
    }
  });

  /** Why did an image fail? A 503 is the renderer missing: fall back on the board. */
  async function diagnose(url, context) {
    try {
      await api('GET', url);
    } catch (e) {
      if (e && e.name === 'ApiError' && e.status === 503 && context === 'Preview') { unavailable(e.message); return; }
      if (e && e.name === 'ApiError' && e.status === 200) return; // it loads now: a passing failure
      showError(e, context);
    }
  }

  // ---- the server's renderer
  async function checkRender() {
    if (render !== 'unknown') return;
    render = 'checking';
    middle.dataset.render = render;
    try {
      const r = await get('/api/render');
      if (r && r.available) available();
      else unavailable((r && r.error) || 'the server gave no reason');
    } catch (e) {
      if (e && e.status) unavailable(`GET /api/render: ${e.message}`);
      else { render = 'unknown'; middle.dataset.render = render; showError(e, 'Preview'); }
    }
  }
  function available() {
    render = 'available';
    middle.dataset.render = render;
    notice.hidden = true;
    notice.textContent = '';
    renderControls();
    if (active && job) refresh();
  }
  function unavailable(why) {
    render = 'unavailable';
    middle.dataset.render = render;
    stopPlaying();
    clearTimeout(restartTimer);
    frames.reset();
    img.removeAttribute('src');
    mode = 'off'; view.dataset.mode = mode;
    notice.textContent = `No 3D view: ${why}. The board below is the preview; the paper view still shows the ink.`;
    notice.hidden = false;
    renderControls();
    if (active && job) showInk();
  }
  const has3d = () => render === 'available';

  // ---- URLs
  function pixels() {
    const r = view.getBoundingClientRect();
    const dpr = Math.min(window.devicePixelRatio || 1, 2);
    let w = r.width * dpr; let hh = r.height * dpr;
    if (w < 16 || hh < 16) return [640, 480];
    const k = Math.min(1, MAX_W / w, MAX_H / hh);
    w = clamp(Math.round(w * k / 8) * 8, 16, 1920); hh = clamp(Math.round(hh * k / 8) * 8, 16, 1920);
    return [w, hh];
  }
  function cameraQuery() {
    const [w, hh] = pixels();
    return `az=${round1(cam.az)}&el=${round1(cam.el)}&dist=${Math.round(cam.dist)}` +
      `&tx=${Math.round(cam.tx)}&ty=${Math.round(cam.ty)}&tz=${Math.round(cam.tz)}&w=${w}&h=${hh}`;
  }
  /** t for a URL: in hundredths; the end rounded up, so that nothing is left out. */
  function tq(x) {
    return x >= job.duration - 1e-6 ? (Math.ceil(job.duration * 100) / 100).toFixed(2) : (Math.floor(x * 100) / 100).toFixed(2);
  }
  const frameUrl = (x) => `/api/jobs/${job.id}/frame?t=${tq(x)}&${cameraQuery()}`;
  const streamUrl = (x) => `/api/jobs/${job.id}/stream?from=${tq(x)}&fps=${STREAM_FPS}&speed=${speed}&${cameraQuery()}`;
  const liveUrl = () => `/api/jobs/${job.id}/live?fps=${LIVE_FPS}&${cameraQuery()}`;
  const inkUrl = (x) => `/api/jobs/${job.id}/ink.png?t=${tq(x)}`;

  // ---- what is shown
  function showFrame() {
    if (!active || !job || !has3d() || live) return;
    mode = 'frame'; view.dataset.mode = mode;
    frames.load(frameUrl(t));
  }
  function showInk() {
    if (!active || !job) return;
    inks.load(inkUrl(t));
  }
  function showStill() { showFrame(); showInk(); }
  function startStream() {
    clearTimeout(restartTimer);
    if (!active || !job || !has3d() || !playing) return;
    frames.reset();
    mode = 'stream'; view.dataset.mode = mode;
    img.src = streamUrl(playing.from);
  }
  function startLive() {
    clearTimeout(restartTimer);
    if (!active || !job || !has3d() || !live) return;
    frames.reset();
    mode = 'live'; view.dataset.mode = mode;
    img.src = liveUrl();
  }
  /** Shows what the state calls for: the live stream, the playing stream, or a still. */
  function refresh() {
    if (!active || !job) return;
    if (live) { if (mode !== 'live') startLive(); showInk(); } else if (playing) { if (mode !== 'stream') startStream(); showInk(); } else showStill();
  }

  // ---- time: play, pause, the slider
  function clock() {
    if (!playing) return t;
    return Math.min(job.duration, playing.from + (performance.now() - playing.wall0) / 1000 * speed);
  }
  function play() {
    if (!job || !has3d() || live || playing) return;
    if (t >= job.duration - 0.05) t = 0;
    playing = { from: t, wall0: performance.now() };
    inkAt = playing.wall0;
    startStream();
    showInk();
    renderControls();
    say(`Playing from ${t.toFixed(1)} s at ${speed}×.`);
    cancelAnimationFrame(raf);
    raf = requestAnimationFrame(tick);
  }
  function tick() {
    raf = 0;
    if (!playing) return;
    t = clock();
    renderTime();
    const now = performance.now();
    if (now - inkAt >= INK_MS) { inkAt = now; showInk(); } // the paper view follows, gently
    if (t >= job.duration) {
      stopPlaying();
      showStill();
      say(`The end: ${job.duration.toFixed(1)} s.`);
      return;
    }
    raf = requestAnimationFrame(tick);
  }
  function stopPlaying() {
    if (playing) { t = clock(); playing = null; }
    cancelAnimationFrame(raf); raf = 0;
    renderControls();
    renderTime();
  }
  function pause() {
    if (!playing) return;
    stopPlaying();
    showStill();
    say(`Paused at ${t.toFixed(1)} s.`);
  }
  function toggle() { if (playing) pause(); else play(); }
  /** Restarts the playing stream from the time now (a new speed or camera). */
  function restartStream() {
    if (!playing) return;
    t = clock();
    playing = { from: t, wall0: performance.now() };
    startStream();
  }

  playButton.addEventListener('click', toggle);
  slider.addEventListener('input', () => {
    if (!job || live) return;
    if (playing) { stopPlaying(); }
    t = clamp(+slider.value, 0, job.duration);
    renderTime();
    showStill();
  });
  slider.addEventListener('change', () => { if (job && !live && !playing) say(`At ${t.toFixed(1)} s.`); });
  speedSelect.addEventListener('change', () => {
    const v = +speedSelect.value;
    if (!SPEEDS.includes(v)) return;
    if (playing) t = clock();
    speed = v;
    save();
    if (playing) { playing = { from: t, wall0: performance.now() }; startStream(); say(`Playing at ${speed}×.`); }
  });

  // ---- the camera
  function cameraChanged() {
    cam.az = ((cam.az % 360) + 360) % 360;
    cam.el = clamp(cam.el, EL_MIN, EL_MAX);
    cam.dist = clamp(cam.dist, DIST_MIN, DIST_MAX);
    renderCamera();
    save();
    if (!job || !has3d()) return;
    if (drag) { if (!live) showFrame(); return; } // frames while dragging; streams resume on release
    clearTimeout(restartTimer);
    if (live) restartTimer = setTimeout(startLive, RESTART_MS);
    else if (playing) restartTimer = setTimeout(restartStream, RESTART_MS);
    else showFrame();
  }
  function zoom(k) { cam.dist *= k; cameraChanged(); }
  function orbit(dAz, dEl) { cam.az += dAz; cam.el += dEl; cameraChanged(); }
  /** Moves the target so that the scene follows the pointer by (dx, dy) CSS pixels. */
  function panBy(base, dx, dy) {
    const az = cam.az * Math.PI / 180, el = cam.el * Math.PI / 180;
    const f = [-Math.cos(el) * Math.cos(az), -Math.cos(el) * Math.sin(az), -Math.sin(el)]; // eye -> target
    const r = [-Math.sin(az), Math.cos(az), 0]; // right: forward x z
    const u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]]; // up: right x forward
    const mmPerPx = (2 * cam.dist * Math.tan(FOV_DEG * Math.PI / 360)) / Math.max(1, view.getBoundingClientRect().height);
    cam.tx = clamp(base.tx - (r[0] * dx - u[0] * dy) * mmPerPx, -5000, 5000);
    cam.ty = clamp(base.ty - (r[1] * dx - u[1] * dy) * mmPerPx, -5000, 5000);
    cam.tz = clamp(base.tz - (r[2] * dx - u[2] * dy) * mmPerPx, -5000, 5000);
    cameraChanged();
  }
  zoomIn.addEventListener('click', () => zoom(ZOOM_IN));
  zoomOut.addEventListener('click', () => zoom(ZOOM_OUT));
  resetButton.addEventListener('click', () => { Object.assign(cam, DEFAULT_CAMERA); cameraChanged(); say('The view is reset.'); });

  view.addEventListener('pointerdown', (e) => {
    // Left drag orbits; Shift+drag, the middle or the right button pans.
    if (e.button > 2 || drag || !job || !has3d()) return;
    e.preventDefault();
    view.focus({ preventScroll: true });
    try { view.setPointerCapture(e.pointerId); } catch { /* the pointer is gone */ }
    const resume = !!playing;
    if (playing) stopPlaying(); // the clock stops while the camera turns
    const pan = e.shiftKey || e.button === 1 || e.button === 2;
    drag = { id: e.pointerId, x: e.clientX, y: e.clientY, az: cam.az, el: cam.el, tx: cam.tx, ty: cam.ty, tz: cam.tz, pan, resume };
    view.classList.add('dragging');
  });
  view.addEventListener('pointermove', (e) => {
    if (!drag || e.pointerId !== drag.id) return;
    if (drag.pan) { panBy(drag, e.clientX - drag.x, e.clientY - drag.y); return; }
    cam.az = drag.az - (e.clientX - drag.x) * DEG_PER_PX;
    cam.el = clamp(drag.el + (e.clientY - drag.y) * DEG_PER_PX, EL_MIN, EL_MAX);
    cameraChanged();
  });
  const endDrag = (e) => {
    if (!drag || e.pointerId !== drag.id) return;
    const { resume } = drag;
    drag = null;
    view.classList.remove('dragging');
    if (live) startLive();
    else if (resume) play();
    else showFrame();
  };
  view.addEventListener('pointerup', endDrag);
  view.addEventListener('contextmenu', (e) => { if (job && has3d()) e.preventDefault(); }); // right-drag pans
  view.addEventListener('pointercancel', endDrag);
  view.addEventListener('lostpointercapture', endDrag);
  view.addEventListener('wheel', (e) => {
    if (!job || !has3d()) return;
    e.preventDefault();
    wheelAcc += e.deltaY * (e.deltaMode === 1 ? 33 : e.deltaMode === 2 ? 400 : 1);
    if (Math.abs(wheelAcc) < 40) return; // a trackpad's small steps add up to one
    zoom(wheelAcc > 0 ? ZOOM_OUT : ZOOM_IN);
    wheelAcc = 0;
  }, { passive: false });
  view.addEventListener('keydown', (e) => {
    if (!job || !has3d() || e.altKey || e.ctrlKey || e.metaKey) return;
    const k = e.key;
    const panKeys = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1] };
    if (e.shiftKey && panKeys[k]) {
      const mmPerPx = (2 * cam.dist * Math.tan(FOV_DEG * Math.PI / 360)) / Math.max(1, view.getBoundingClientRect().height);
      panBy({ ...cam }, panKeys[k][0] * KEY_PAN_MM / mmPerPx, panKeys[k][1] * KEY_PAN_MM / mmPerPx);
      e.preventDefault();
      return;
    }
    if (k === 'ArrowLeft') orbit(KEY_DEG, 0);
    else if (k === 'ArrowRight') orbit(-KEY_DEG, 0);
    else if (k === 'ArrowUp') orbit(0, KEY_DEG);
    else if (k === 'ArrowDown') orbit(0, -KEY_DEG);
    else if (k === '+' || k === '=') zoom(ZOOM_IN);
    else if (k === '-' || k === '_') zoom(ZOOM_OUT);
    else if (k === ' ' || k === 'Spacebar') { if (!live) toggle(); }
    else return;
    e.preventDefault();
  });
  new ResizeObserver(() => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => { if (mode === 'frame' && !playing && !drag) showFrame(); }, RESIZE_MS);
  }).observe(view);

  // ---- the paper view
  inkOnly.addEventListener('change', () => { paper.classList.toggle('ink-only', inkOnly.checked); save(); });
  paper.classList.toggle('ink-only', inkOnly.checked);

  // ---- rendering the controls
  function save() {
    settings.setJSON('preview', { az: round1(cam.az), el: round1(cam.el), dist: Math.round(cam.dist),
      tx: Math.round(cam.tx), ty: Math.round(cam.ty), tz: Math.round(cam.tz), speed, inkOnly: inkOnly.checked });
  }
  function say(msg) { status.textContent = msg; }
  function renderCamera() {
    cameraText.textContent = has3d() && job ? `az ${Math.round(cam.az)}° · el ${Math.round(cam.el)}° · ${Math.round(cam.dist)} mm` : '';
    view.dataset.az = String(round1(cam.az));
    view.dataset.el = String(round1(cam.el));
    view.dataset.dist = String(Math.round(cam.dist));
    view.dataset.target = `${Math.round(cam.tx)},${Math.round(cam.ty)},${Math.round(cam.tz)}`;
  }
  function renderTime() {
    const d = job ? job.duration : 0;
    // The slider's max is the duration rounded up to its 0.1 s step, so that the end is on it.
    slider.value = job && t >= d - 1e-6 ? slider.max : String(t);
    timeText.textContent = `${t.toFixed(1)} / ${d.toFixed(1)} s`;
    slider.setAttribute('aria-valuetext', `${t.toFixed(1)} s of ${d.toFixed(1)} s`);
  }
  function renderControls() {
    const three = render !== 'unavailable'; // shown while the check runs, so the layout keeps still
    view.hidden = !three;
    playButton.hidden = !three;
    speedWrap.hidden = !three;
    cameraTools.hidden = !three;
    playButton.textContent = playing ? 'Pause' : 'Play';
    playButton.setAttribute('aria-pressed', String(!!playing));
    playButton.disabled = !job || live || render !== 'available';
    slider.disabled = !job || live;
    speedSelect.disabled = !job || live;
    liveBadge.hidden = !(live && has3d());
    view.setAttribute('aria-label', live ? '3D view of the arm writing, live' : '3D view of the arm writing');
    renderCamera();
  }

  // ---- the job
  function previewable(j) {
    return !!j && isId(j.id) && Number.isFinite(+j.duration_s) && +j.duration_s >= 0 && !(j.preflight && j.preflight.ok === false);
  }
  /** j: the job to show (previewable), or null. */
  function setJob(j) {
    stopPlaying();
    clearTimeout(restartTimer);
    frames.reset(); inks.reset();
    img.removeAttribute('src'); inkImg.removeAttribute('src');
    mode = 'off'; view.dataset.mode = mode;
    live = false;
    job = j ? { id: j.id, character: j.character, duration: Math.max(0, +j.duration_s) } : null;
    body.hidden = !job;
    empty.hidden = !!job;
    middle.dataset.job = job ? 'yes' : 'no';
    if (job) {
      slider.max = String(Math.ceil(job.duration * 10) / 10);
      t = job.duration; // the finished character first; Play starts from the beginning
      if (isId(job.character)) paperImage.src = `/api/characters/${job.character}/image`;
      else paperImage.removeAttribute('src');
    }
    say('');
    renderTime();
    renderControls();
  }
  const isLive = (j) => !!j && (j.state === 'running' || j.state === 'paused');
  function setLive(on) {
    if (on === live) return;
    live = on;
    if (on) {
      stopPlaying();
      renderControls();
      startLive();
      if (has3d()) say('Live: the arm where the controller reports it.');
    } else {
      t = job.duration;
      renderTime();
      renderControls();
      showStill();
      say('The job has ended: the preview is back.');
    }
  }

  return {
    /** The Write page shows this job (or null), or its state changed (running and paused are live). */
    update(j) {
      const next = previewable(j) ? j.id : null;
      const changed = next !== (job ? job.id : null);
      if (changed) setJob(next ? j : null);
      if (!job) {
        empty.textContent = j && j.preflight && j.preflight.ok === false
          ? 'This plan failed its preflight: there is nothing to preview.'
          : 'Plan a job to preview it: the arm writing in 3D and the ink on paper.';
        return;
      }
      setLive(isLive(j));
      if (live) {
        // The paper view follows the writing by the share of lines acknowledged (approximately:
        // lines are not evenly spread in time).
        const p = Number.isFinite(+j.progress) ? clamp(+j.progress, 0, 1) : 0;
        t = p * job.duration;
        renderTime();
        showInk();
      }
      if (active && changed) { checkRender(); refresh(); }
    },
    enter() {
      active = true;
      if (job) { checkRender(); refresh(); }
    },
    leave() {
      active = false;
      stopPlaying();
      clearTimeout(restartTimer);
      frames.reset(); inks.reset();
      img.removeAttribute('src');
      mode = 'off'; view.dataset.mode = mode;
    },
  };
}
