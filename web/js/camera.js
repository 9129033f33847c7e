// Camera capture: getUserMedia -> <video> in a dialog -> canvas snapshot -> PNG blob.
import { byTestId } from './dom.js';

/** False where the browser has no camera API (or the page is not a secure context). */
export function cameraAvailable() {
  return !!(navigator.mediaDevices && typeof navigator.mediaDevices.getUserMedia === 'function');
}

/** Opens the camera dialog; resolves with a PNG Blob, or null when cancelled. */
export async function capturePhoto() {
  const dialog = byTestId('camera-dialog');
  const video = byTestId('camera-video');
  const snap = byTestId('camera-snap');
  const cancel = byTestId('camera-cancel');
  let stream;
  try {
    stream = await navigator.mediaDevices.getUserMedia({
      video: { facingMode: { ideal: 'environment' }, width: { ideal: 1920 }, height: { ideal: 1080 } }, audio: false,
    });
  } catch (e) {
    const why = e && e.name === 'NotAllowedError' ? 'permission was refused'
      : e && e.name === 'NotFoundError' ? 'no camera was found' : (e && e.message) || 'it could not be opened';
    throw new Error(`The camera cannot be used: ${why}.`);
  }
  video.srcObject = stream;
  try { await video.play(); } catch { /* autoplay of a muted stream is allowed; ignore */ }
  dialog.showModal();
  snap.disabled = false;
  snap.focus();
  return new Promise((resolve, reject) => {
    const done = (value, err) => {
      snap.removeEventListener('click', onSnap);
      cancel.removeEventListener('click', onCancel);
      dialog.removeEventListener('close', onCancel);
      for (const t of stream.getTracks()) t.stop();
      video.srcObject = null;
      if (dialog.open) dialog.close();
      if (err) reject(err); else resolve(value);
    };
    const onCancel = () => done(null);
    const onSnap = () => {
      const w = video.videoWidth; const h = video.videoHeight;
      if (!w || !h) { done(null, new Error('The camera has not delivered a picture yet; try again.')); return; }
      const canvas = document.createElement('canvas');
      canvas.width = w; canvas.height = h;
      canvas.getContext('2d').drawImage(video, 0, 0, w, h);
      snap.disabled = true;
      canvas.toBlob((blob) => (blob ? done(blob) : done(null, new Error('The snapshot could not be encoded.'))), 'image/png');
    };
    snap.addEventListener('click', onSnap);
    cancel.addEventListener('click', onCancel);
    dialog.addEventListener('close', onCancel);
  });
}
