// Who is signed in: GET /api/v1/auth/me, log in and out, role checks.

import { api, ApiError } from "./api.js";

const RANK = { viewer: 0, operator: 1, admin: 2 };
let current = null; // {id, email, role, via} or null when nobody (not even anonymously) may read

export async function refreshSession() {
  try {
    current = await api("/api/v1/auth/me");
  } catch (err) {
    if (!(err instanceof ApiError) || err.status !== 401) throw err;
    current = null;
  }
  return current;
}

export function session() { return current; }

export function signedIn() { return Boolean(current && current.via !== "anonymous"); }

/** True when the current principal has at least `role` (viewer < operator < admin). */
export function atLeast(role) {
  return Boolean(current && RANK[current.role] >= RANK[role]);
}

export async function login(email, password) {
  current = await api("/api/v1/auth/login", { method: "POST", body: { email, password } });
  await refreshSession();
  return current;
}

export async function logout() {
  try {
    await api("/api/v1/auth/logout", { method: "POST" });
  } finally {
    await refreshSession().catch(() => { current = null; });
  }
}
