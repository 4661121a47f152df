// The REST client: every call of the dashboard goes through here. It adds the API token when one
// is known, in the Authorization header (never a cookie: the dashboard sets none, so no other
// site's page can make the browser send it), turns problem+json answers into ApiError, and tells
// the app when the server is unreachable, asks for a token, or refuses what the token's role may
// not do (403). A 429 (the server's rate limit) is retried after the
// Retry-After it gives, up to MAX_RETRIES times; a caller that shows progress passes onRetry to
// show the wait.
import type { Problem } from "./types";

const TOKEN_KEY = "campos.token";
const MAX_RETRIES = 5;            // 429s retried per call before the error reaches the caller
const DEFAULT_RETRY_S = 1;        // when a 429 has no usable Retry-After
const MAX_RETRY_S = 60;           // a longer Retry-After is waited for this long

// What a call may add: onRetry(waitMs, attempt) is told before each wait for a 429 (attempt 1 is
// the first retry).
export interface CallOptions {
  onRetry?: (waitMs: number, attempt: number) => void;
}

// The wait a 429 asks for, in ms: Retry-After as seconds or as an HTTP date (RFC 9110 10.2.3).
export function retryAfterMs(header: string | null, now = Date.now()): number {
  let seconds = DEFAULT_RETRY_S;
  const text = (header ?? "").trim();
  if (/^\d+$/.test(text)) {
    seconds = Number(text);
  } else if (text) {
    const at = Date.parse(text);
    if (Number.isFinite(at)) seconds = Math.max(0, (at - now) / 1000);
  }
  return Math.min(seconds, MAX_RETRY_S) * 1000;
}

const sleep = (ms: number) => new Promise<void>((resolve) => setTimeout(resolve, ms));

export class ApiError extends Error {
  readonly status: number;  // HTTP status; 0 when the server could not be reached
  readonly problem: Problem;
  constructor(status: number, problem: Problem) {
    super(ApiError.describe(status, problem));
    this.status = status;
    this.problem = problem;
  }
  static describe(status: number, p: Problem): string {
    if (status === 0) return p.detail ?? "campos is unreachable";
    let text = p.title ?? `HTTP ${status}`;
    if (p.detail) text += `: ${p.detail}`;
    const fields = (p.errors ?? []).filter((e) => e.detail && !(p.detail ?? "").includes(e.detail));
    if (fields.length > 0) {
      text += " (" + fields.map((e) => (e.field ? `${e.field}: ${e.detail}` : e.detail)).join("; ") + ")";
    }
    return text;
  }
}

type Listener = () => void;

export class Api {
  private unauthorizedListeners: Listener[] = [];
  private forbiddenListeners: Listener[] = [];
  private reachabilityListeners: ((reachable: boolean) => void)[] = [];
  private retryListeners: ((path: string, waitMs: number, attempt: number) => void)[] = [];
  reachable = true;
  retries = 0;  // 429s retried since the page loaded (tests read it)

  get token(): string {
    return localStorage.getItem(TOKEN_KEY) ?? "";
  }
  set token(value: string) {
    if (value) localStorage.setItem(TOKEN_KEY, value);
    else localStorage.removeItem(TOKEN_KEY);
  }

  onUnauthorized(f: Listener): void {
    this.unauthorizedListeners.push(f);
  }
  onForbidden(f: Listener): void {
    this.forbiddenListeners.push(f);
  }
  onReachability(f: (reachable: boolean) => void): void {
    this.reachabilityListeners.push(f);
  }
  // Told of every 429 wait, whichever view made the call.
  onRetry(f: (path: string, waitMs: number, attempt: number) => void): void {
    this.retryListeners.push(f);
  }

  private setReachable(r: boolean): void {
    if (r === this.reachable) return;
    this.reachable = r;
    for (const f of this.reachabilityListeners) f(r);
  }

  headers(extra: Record<string, string> = {}): Record<string, string> {
    const h: Record<string, string> = { ...extra };
    if (this.token) h["Authorization"] = `Bearer ${this.token}`;
    return h;
  }

  // A fetch that reports reachability and errors; resolves to the Response when 2xx. A 429 is
  // retried after its Retry-After, MAX_RETRIES times at most (the rate limiter refuses before the
  // request is handled, so a retried POST is not applied twice).
  async raw(method: string, path: string, body?: unknown, accept = "application/json", options: CallOptions = {}): Promise<Response> {
    const headers = this.headers({ Accept: accept });
    let payload: string | undefined;
    if (body !== undefined) {
      headers["Content-Type"] = "application/json";
      payload = JSON.stringify(body);
    }
    let res: Response;
    for (let attempt = 1; ; attempt++) {
      try {
        res = await fetch(path, { method, headers, body: payload, cache: "no-store" });
      } catch {
        this.setReachable(false);
        throw new ApiError(0, { detail: "campos is unreachable: check that the server runs and the network" });
      }
      this.setReachable(true);
      if (res.status !== 429 || attempt > MAX_RETRIES) break;
      // A little jitter, so that the calls a limit refused together do not come back together.
      const wait = retryAfterMs(res.headers.get("Retry-After")) + Math.random() * 250;
      await res.body?.cancel();
      this.retries++;
      options.onRetry?.(wait, attempt);
      for (const f of this.retryListeners) f(path, wait, attempt);
      await sleep(wait);
    }
    if (res.ok) return res;
    let problem: Problem = { title: res.statusText };
    try {
      const text = await res.text();
      if (text) problem = JSON.parse(text) as Problem;
    } catch {
      // not JSON: keep the status text
    }
    if (res.status === 401) for (const f of this.unauthorizedListeners) f();
    if (res.status === 403) for (const f of this.forbiddenListeners) f();
    throw new ApiError(res.status, problem);
  }

  async get<T>(path: string, options: CallOptions = {}): Promise<T> {
    return (await (await this.raw("GET", path, undefined, "application/json", options)).json()) as T;
  }
  async send<T>(method: "POST" | "PUT" | "PATCH" | "DELETE", path: string, body?: unknown): Promise<T | null> {
    const res = await this.raw(method, path, body);
    if (res.status === 204) return null;
    const text = await res.text();
    return text ? (JSON.parse(text) as T) : null;
  }
  async blob(path: string, accept: string, options: CallOptions = {}): Promise<Blob> {
    return await (await this.raw("GET", path, undefined, accept, options)).blob();
  }
}

export const api = new Api();
