// The current character, shared by the pages (its id is kept in localStorage).
import { get } from './api.js';
import { settings } from './settings.js';

const listeners = new Set();
export const current = { character: null };

export function setCharacter(c) {
  current.character = c || null;
  settings.characterId = c ? c.id : '';
  for (const f of listeners) f(current.character);
}

export async function loadCharacter(id) {
  const c = await get(`/api/characters/${encodeURIComponent(id)}`);
  setCharacter(c);
  return c;
}

export function onCharacter(f) { listeners.add(f); return () => listeners.delete(f); }

/** The strokes of character k of an image (the top-level strokes are the first's). */
export function strokesOf(c, k = 0) {
  if (!c) return [];
  if (k === 0 || !Array.isArray(c.characters) || !c.characters[k]) return c.strokes || [];
  return c.characters[k].strokes || [];
}
