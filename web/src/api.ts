// The REST client: every call of the dashboard goes through here. It adds the API token when one
// is known, turns problem+json answers into ApiError, and tells the app when the server is
// unreachable or asks for a token.
import type { Problem } from "./types";

const TOKEN_KEY = "campos.token";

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
  private reachabilityListeners: ((reachable: boolean) => void)[] = [];
  reachable = true;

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
  onReachability(f: (reachable: boolean) => void): void {
    this.reachabilityListeners.push(f);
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

  // A fetch that reports reachability and errors; resolves to the Response when 2xx.
  async raw(method: string, path: string, body?: unknown, accept = "application/json"): Promise<Response> {
    const headers = this.headers({ Accept: accept });
    let payload: string | undefined;
    if (body !== undefined) {
      headers["Content-Type"] = "application/json";
      payload = JSON.stringify(body);
    }
    let res: Response;
    try {
      res = await fetch(path, { method, headers, body: payload, cache: "no-store" });
    } catch {
      this.setReachable(false);
      throw new ApiError(0, { detail: "campos is unreachable: check that the server runs and the network" });
    }
    this.setReachable(true);
    if (res.ok) return res;
    let problem: Problem = { title: res.statusText };
    try {
      const text = await res.text();
      if (text) problem = JSON.parse(text) as Problem;
    } catch {
      // not JSON: keep the status text
    }
    if (res.status === 401) for (const f of this.unauthorizedListeners) f();
    throw new ApiError(res.status, problem);
  }

  async get<T>(path: string): Promise<T> {
    return (await (await this.raw("GET", path)).json()) as T;
  }
  async send<T>(method: "POST" | "PUT" | "PATCH" | "DELETE", path: string, body?: unknown): Promise<T | null> {
    const res = await this.raw(method, path, body);
    if (res.status === 204) return null;
    const text = await res.text();
    return text ? (JSON.parse(text) as T) : null;
  }
  async blob(path: string, accept: string): Promise<Blob> {
    return await (await this.raw("GET", path, undefined, accept)).blob();
  }
}

export const api = new Api();
