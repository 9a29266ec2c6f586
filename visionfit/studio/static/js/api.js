// The studio's JSON API, with the run's token on every call.

const params = new URLSearchParams(window.location.search);
const token = params.get("token") || sessionStorage.getItem("visionfit-studio-token") || "";
if (params.get("token")) sessionStorage.setItem("visionfit-studio-token", token);

export class ApiError extends Error {}

async function failure(response) {
  let message = `${response.status} ${response.statusText}`;
  try {
    const body = await response.json();
    if (body && body.error) message = body.error;
  } catch (_) { /* not JSON: keep the status line */ }
  return new ApiError(message);
}

async function request(path, options = {}) {
  const headers = { "X-Studio-Token": token, ...(options.headers || {}) };
  const response = await fetch(path, { ...options, headers });
  if (!response.ok) throw await failure(response);
  return response;
}

function jsonOptions(body) {
  return { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) };
}

/** GET a JSON document. */
export async function get(path) {
  return (await request(path)).json();
}

/** POST a JSON body, get JSON back. */
export async function post(path, body) {
  return (await request(path, jsonOptions(body))).json();
}

/** POST a JSON body, get a file (Blob) back. */
export async function postForBlob(path, body) {
  return (await request(path, jsonOptions(body))).blob();
}

/** Upload a file as multipart form data (field "file"). */
export async function upload(path, file) {
  const form = new FormData();
  form.append("file", file, file.name);
  return (await request(path, { method: "POST", body: form })).json();
}

/** An address with the token as a query parameter (for <img src> and the like). */
export function withToken(path) {
  return `${path}${path.includes("?") ? "&" : "?"}token=${encodeURIComponent(token)}`;
}

/** Offer a Blob (or text) to the user as a download. */
export function saveBlob(data, filename, type = "application/octet-stream") {
  const blob = data instanceof Blob ? data : new Blob([data], { type });
  const url = URL.createObjectURL(blob);
  const link = document.createElement("a");
  link.href = url;
  link.download = filename;
  document.body.appendChild(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}
