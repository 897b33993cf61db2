// The evo.v1 API over evod's HTTP mapping (proto/evo/v1/HTTP.md): unary calls
// as JSON, server streams as newline-delimited JSON read with a streaming
// fetch. The API token travels only in the Authorization header; it is kept in
// this tab's sessionStorage, never in a URL or a cookie.

const TOKEN_KEY = 'evo.token';

export function token() {
  return sessionStorage.getItem(TOKEN_KEY) || '';
}

export function setToken(value) {
  if (value) sessionStorage.setItem(TOKEN_KEY, value);
  else sessionStorage.removeItem(TOKEN_KEY);
}

// A failed call: the gRPC status the server answered with.
export class ApiError extends Error {
  constructor(code, status, message, httpStatus) {
    super(message);
    this.code = code;          // google.rpc.Code number
    this.status = status;      // "NOT_FOUND", ...
    this.httpStatus = httpStatus;
  }
  toString() {
    return `${this.status}: ${this.message}`;
  }
}

function headers() {
  const h = {'Content-Type': 'application/json'};
  const t = token();
  if (t) h['Authorization'] = `Bearer ${t}`;
  return h;
}

function url(method) {
  return `/api/evo.v1.Evo/${method}`;
}

async function errorOf(response) {
  let body = null;
  try {
    body = await response.json();
  } catch (e) {
    // Not JSON: keep the HTTP status alone.
  }
  if (body && typeof body.message === 'string') {
    return new ApiError(body.code, body.status, body.message, response.status);
  }
  return new ApiError(2, 'UNKNOWN', `HTTP ${response.status}`, response.status);
}

// POSTs a request to an evo.v1 method: the response if it is 2xx, else
// throws the ApiError it carries.
async function post(method, request, signal) {
  const response = await fetch(url(method), {
    method: 'POST',
    headers: headers(),
    body: JSON.stringify(request),
    signal,
    credentials: 'omit',
    cache: 'no-store',
  });
  if (!response.ok) throw await errorOf(response);
  return response;
}

// One unary call: resolves to the response message (protobuf JSON mapping).
export async function call(method, request = {}, {signal} = {}) {
  return (await post(method, request, signal)).json();
}

// A server stream: calls onMessage(message) for each one, resolves when the
// stream ends cleanly, rejects with an ApiError (or the fetch's own error, or
// an AbortError when `signal` aborts).
export async function stream(method, request, onMessage, {signal} = {}) {
  const response = await post(method, request, signal);
  const reader = response.body.getReader();
  const decoder = new TextDecoder();
  let buffered = '';
  for (;;) {
    const {value, done} = await reader.read();
    if (done) break;
    buffered += decoder.decode(value, {stream: true});
    let newline;
    while ((newline = buffered.indexOf('\n')) >= 0) {
      const line = buffered.slice(0, newline).trim();
      buffered = buffered.slice(newline + 1);
      if (!line) continue;  // keep-alive
      const item = JSON.parse(line);
      if (item.error) {
        const e = item.error;
        throw new ApiError(e.code, e.status, e.message, 200);
      }
      onMessage(item.result);
    }
  }
}

// "populations/7" -> 7; "7" -> 7.
export function idOf(name) {
  const slash = String(name).lastIndexOf('/');
  return Number(String(name).slice(slash + 1));
}

// int64 fields arrive as strings in protobuf's JSON mapping.
export function num(value) {
  return value === undefined || value === null ? 0 : Number(value);
}
