// The server's JSON API (docs/api.md). The token (for a non-loopback server) comes
// from the page's own URL and goes with every request; the server also sets a cookie.

const token = new URLSearchParams(location.search).get("token") ?? "";

export class ApiError extends Error {
  constructor(
    public status: number,
    message: string,
  ) {
    super(message);
  }
}

function headers(json: boolean): HeadersInit {
  const h: Record<string, string> = {};
  if (token) h["Authorization"] = `Bearer ${token}`;
  if (json) h["Content-Type"] = "application/json";
  return h;
}

export async function get<T = any>(path: string): Promise<T> {
  const r = await fetch(path, { headers: headers(false), cache: "no-store" });
  const body = await r.json().catch(() => ({ error: `HTTP ${r.status}` }));
  if (!r.ok) throw new ApiError(r.status, body.error ?? `HTTP ${r.status}`);
  return body as T;
}

export async function post<T = any>(path: string, body: unknown = {}, method = "POST"): Promise<T> {
  const r = await fetch(path, { method, headers: headers(true), body: JSON.stringify(body) });
  const reply = await r.json().catch(() => ({ error: `HTTP ${r.status}` }));
  if (!r.ok) throw new ApiError(r.status, reply.error ?? `HTTP ${r.status}`);
  return reply as T;
}

// A download link that carries the token when one is needed.
export function withToken(path: string): string {
  return token ? `${path}${path.includes("?") ? "&" : "?"}token=${encodeURIComponent(token)}` : path;
}

export function liveUrl(): string {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  const base = new URL("api/live", location.href.split("?")[0].replace(/[^/]*$/, ""));
  return withToken(`${proto}//${base.host}${base.pathname}`);
}
