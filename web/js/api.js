// The REST API client (docs/api.md). Every failure becomes an ApiError whose message is the
// server's {"error": ...} text (or a plain description when there is none).
import { settings } from './settings.js';

export class ApiError extends Error {
  constructor(status, message, method, path, data = null) {
    super(message);
    this.name = 'ApiError';
    this.status = status;
    this.method = method;
    this.path = path;
    this.data = data; // the error's JSON body: {"error": ..., "remedy": ...}
  }
}

export async function api(method, path, { json, body, signal } = {}) {
  const headers = { Accept: 'application/json' };
  if (method !== 'GET' && method !== 'HEAD') {
    const token = settings.token;
    if (token) headers.Authorization = `Bearer ${token}`;
  }
  let payload = body;
  if (json !== undefined) {
    headers['Content-Type'] = 'application/json';
    payload = JSON.stringify(json);
  }
  let res;
  try {
    res = await fetch(path, { method, headers, body: payload, signal, cache: 'no-store' });
  } catch (e) {
    if (e && e.name === 'AbortError') throw e;
    throw new ApiError(0, 'Cannot reach the shufa server. Is it running?', method, path);
  }
  const text = await res.text();
  let data = null;
  if (text) { try { data = JSON.parse(text); } catch { data = undefined; } }
  if (!res.ok) {
    let msg = data && typeof data.error === 'string' && data.error
      ? data.error
      : `${res.status} ${res.statusText || 'error'}${data === undefined && text && !/^\s*</.test(text) ? `: ${text.slice(0, 160)}` : ''}`;
    if (res.status === 401) {
      msg += settings.token ? ' (the token in the top bar was refused)' : ' (enter the server token in the top bar)';
    }
    throw new ApiError(res.status, msg, method, path, data || null);
  }
  if (data === undefined) throw new ApiError(res.status, 'The server answered with something that is not JSON.', method, path);
  return data;
}

export const get = (path, opts) => api('GET', path, opts);
export const post = (path, opts) => api('POST', path, opts);
export const put = (path, opts) => api('PUT', path, opts);
export const del = (path, opts) => api('DELETE', path, opts);

/** Ids are 16 lowercase hex characters. */
export const isId = (s) => typeof s === 'string' && /^[0-9a-f]{16}$/.test(s);
