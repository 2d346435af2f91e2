// Talking to the REST API: JSON in and out, the CSRF header on state-changing requests,
// and every failure turned into an ApiError whose message is the server's words.

export class ApiError extends Error {
  constructor(status, message, body) {
    super(message);
    this.status = status;
    this.body = body;
  }
}

const UNSAFE = new Set(["POST", "PUT", "PATCH", "DELETE"]);

export function cookie(name) {
  for (const part of document.cookie.split(";")) {
    const [key, ...rest] = part.trim().split("=");
    if (key === name) return decodeURIComponent(rest.join("="));
  }
  return "";
}

/** The message of an error body: FastAPI's "detail" as text, validation errors listed. */
export function detailText(body, status, statusText) {
  const detail = body && typeof body === "object" ? body.detail : body;
  if (typeof detail === "string" && detail) return detail;
  if (Array.isArray(detail)) {
    return detail.map((e) => {
      const where = (e.loc || []).filter((p) => p !== "body" && p !== "query").join(".");
      return where ? `${where}: ${e.msg}` : e.msg;
    }).join("; ");
  }
  if (status === 0) return "no answer from the server (is it running? is the network up?)";
  return `the server answered ${status} ${statusText || ""}`.trim();
}

function headersFor(method, extra) {
  const headers = { Accept: "application/json", ...(extra || {}) };
  if (UNSAFE.has(method)) {
    const token = cookie("vm_csrf");
    if (token) headers["X-CSRF-Token"] = token;
  }
  return headers;
}

const listeners = new Set();
/** Called with every ApiError of status 401 (the session ended). */
export function onUnauthorized(fn) { listeners.add(fn); }

/**
 * fetch() a JSON endpoint. `body` is sent as JSON unless it is FormData.
 * Resolves to the parsed body (null for 204); rejects with ApiError.
 */
export async function api(path, { method = "GET", body, query, signal, headers } = {}) {
  const url = new URL(path, location.origin);
  for (const [key, value] of Object.entries(query || {})) {
    if (value === undefined || value === null || value === "") continue;
    if (Array.isArray(value)) value.forEach((v) => url.searchParams.append(key, v));
    else url.searchParams.set(key, value);
  }
  const init = { method, headers: headersFor(method, headers), signal, credentials: "same-origin" };
  if (body instanceof FormData) init.body = body;
  else if (body !== undefined) {
    init.body = JSON.stringify(body);
    init.headers["Content-Type"] = "application/json";
  }
  let response;
  try {
    response = await fetch(url, init);
  } catch (err) {
    if (err.name === "AbortError") throw err;
    throw new ApiError(0, detailText(null, 0), null);
  }
  const type = response.headers.get("content-type") || "";
  const parsed = response.status === 204 ? null
    : type.includes("json") ? await response.json().catch(() => null) : await response.text();
  if (!response.ok) {
    const error = new ApiError(response.status, detailText(parsed, response.status, response.statusText), parsed);
    if (response.status === 401) listeners.forEach((fn) => fn(error));
    throw error;
  }
  return parsed;
}

/**
 * POST a FormData with XMLHttpRequest (fetch cannot report upload progress).
 * `onProgress(fraction)` is called as bytes go out; resolves to {status, body}.
 */
export function upload(path, form, onProgress) {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open("POST", path);
    xhr.responseType = "json";
    const token = cookie("vm_csrf");
    if (token) xhr.setRequestHeader("X-CSRF-Token", token);
    xhr.setRequestHeader("Accept", "application/json");
    xhr.upload.onprogress = (e) => { if (e.lengthComputable) onProgress(e.loaded / e.total); };
    xhr.onload = () => {
      const body = xhr.response;
      if (xhr.status >= 200 && xhr.status < 300) resolve({ status: xhr.status, body });
      else reject(new ApiError(xhr.status, detailText(body, xhr.status, xhr.statusText), body));
    };
    xhr.onerror = () => reject(new ApiError(0, detailText(null, 0), null));
    xhr.onabort = () => reject(new ApiError(0, "the upload was cancelled", null));
    xhr.send(form);
  });
}

/** A list from an endpoint that may answer a bare array or {items: [...]}. */
export function items(body) {
  if (Array.isArray(body)) return body;
  if (body && Array.isArray(body.items)) return body.items;
  return [];
}

/** True when the error means "this endpoint does not exist on this server (yet)". */
export function missing(err) {
  return err instanceof ApiError && (err.status === 404 || err.status === 405) &&
    /not found/i.test(err.message);
}
