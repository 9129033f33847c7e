// Settings kept in localStorage (token, teacher name, layer toggles, write options, current
// character). Storage may be unavailable (private mode): then the values live in memory.
const PREFIX = 'shufa.';
const memory = new Map();

function read(key) {
  try { const v = localStorage.getItem(PREFIX + key); return v === null ? memory.get(key) ?? null : v; }
  catch { return memory.get(key) ?? null; }
}
function write(key, value) {
  memory.set(key, value);
  try {
    if (value === null || value === undefined) localStorage.removeItem(PREFIX + key);
    else localStorage.setItem(PREFIX + key, value);
  } catch { /* memory only */ }
}

export const settings = {
  get token() { return read('token') || ''; },
  set token(v) { write('token', v ? String(v).trim() : null); },
  get teacher() { return read('teacher') || ''; },
  set teacher(v) { write('teacher', v ? String(v) : null); },
  get characterId() { return read('character') || ''; },
  set characterId(v) { write('character', v || null); },
  getJSON(key, fallback) {
    const v = read(key);
    if (v === null) return fallback;
    try { return JSON.parse(v); } catch { return fallback; }
  },
  setJSON(key, value) { write(key, JSON.stringify(value)); },
};
