// The live stream: one WebSocket to /api/v1/stream, reconnected with backoff when it drops, and the
// state the views draw from: the targets of the last positions message, each target's trail of
// the last seconds, and every camera's state.
import { api } from "./api";
import type { CameraState, StreamMessage, StreamTarget } from "./types";

export interface TrailPoint { t: number; x: number; y: number }

export interface CameraLive { id: number; name: string; state: CameraState; error: string; time: number }

export type StreamStatus = "connecting" | "open" | "closed" | "unauthorized";

type Listener = () => void;

export class LiveStream {
  targets: StreamTarget[] = [];
  trails = new Map<number, TrailPoint[]>();
  cameras = new Map<number, CameraLive>();
  status: StreamStatus = "closed";
  statusDetail = "";
  lastTime = 0;         // time of the last positions message (Unix ms)
  lastReceived = 0;     // when it arrived, by this browser's clock (ms)
  messages = 0;         // positions messages received
  trailSeconds = 10;

  private ws: WebSocket | null = null;
  private retryMs = 500;
  private retryTimer: number | undefined;
  private listeners = new Set<Listener>();
  private statusListeners = new Set<Listener>();
  private stopped = true;
  private forgetTimer: number | undefined;

  // Positions older than this (by arrival), or a stream that is not open, are stale: the views
  // grey them. After FORGET_MS without the stream they are dropped.
  static readonly STALE_MS = 3000;
  static readonly FORGET_MS = 15000;

  get stale(): boolean {
    return this.status !== "open" || Date.now() - this.lastReceived > LiveStream.STALE_MS;
  }

  // f runs after every positions or camera message.
  subscribe(f: Listener): () => void {
    this.listeners.add(f);
    return () => this.listeners.delete(f);
  }
  onStatus(f: Listener): () => void {
    this.statusListeners.add(f);
    return () => this.statusListeners.delete(f);
  }

  start(): void {
    this.stopped = false;
    this.connect();
  }

  stop(): void {
    this.stopped = true;
    window.clearTimeout(this.retryTimer);
    this.ws?.close(1000);
    this.ws = null;
  }

  // Reconnects now (after a new token, say).
  restart(): void {
    this.stop();
    this.retryMs = 500;
    this.start();
  }

  private setStatus(s: StreamStatus, detail = ""): void {
    const was = this.status;
    this.status = s;
    this.statusDetail = detail;
    if (s === "open") {
      window.clearTimeout(this.forgetTimer);
      this.forgetTimer = undefined;
    } else if (was === "open" || this.forgetTimer === undefined) {
      // Down: what was last seen goes stale now, and is forgotten if the stream stays down.
      window.clearTimeout(this.forgetTimer);
      this.forgetTimer = window.setTimeout(() => this.forget(), LiveStream.FORGET_MS);
    }
    for (const f of this.statusListeners) f();
  }

  // Drops the targets and trails of a stream that stayed down; camera states become unknown.
  private forget(): void {
    this.forgetTimer = undefined;
    if (this.status === "open") return;
    this.targets = [];
    this.trails.clear();
    for (const f of this.listeners) f();
    for (const f of this.statusListeners) f();
  }

  private connect(): void {
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    let url = `${proto}//${location.host}/api/v1/stream`;
    if (api.token) url += `?token=${encodeURIComponent(api.token)}`;
    this.setStatus("connecting");
    const ws = new WebSocket(url);
    this.ws = ws;
    let opened = false;
    ws.onopen = () => {
      opened = true;
      this.retryMs = 500;
      this.setStatus("open");
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data === "string") this.handle(JSON.parse(ev.data) as StreamMessage);
    };
    ws.onclose = (ev) => {
      if (this.ws !== ws) return;
      this.ws = null;
      if (this.stopped) return;
      if (!opened) {
        // A refused upgrade: a plain GET of the stream's URL says why. A 401 (a token is needed)
        // opens the token prompt through the Api; the 400 of a plain GET means it was not that.
        api.raw("GET", "/api/v1/stream").catch(() => undefined);
      }
      const why = ev.code === 1008 ? `closed by the server: ${ev.reason || "policy"}` :
        ev.code === 1001 ? "the server is shutting down" : opened ? "connection lost" : "cannot connect";
      this.setStatus("closed", why);
      this.retryTimer = window.setTimeout(() => this.connect(), this.retryMs);
      this.retryMs = Math.min(this.retryMs * 2, 10000);
    };
  }

  private handle(m: StreamMessage): void {
    if (m.type === "positions") {
      this.messages++;
      this.lastTime = m.time;
      this.lastReceived = Date.now();
      this.targets = m.targets;
      const horizon = m.time - this.trailSeconds * 1000;
      for (const t of m.targets) {
        let trail = this.trails.get(t.id);
        if (!trail) this.trails.set(t.id, (trail = []));
        trail.push({ t: m.time, x: t.x, y: t.y });
      }
      for (const [id, trail] of this.trails) {
        while (trail.length > 0 && trail[0].t < horizon) trail.shift();
        if (trail.length === 0) this.trails.delete(id);
      }
    } else if (m.type === "camera") {
      if (m.state === "deleted") this.cameras.delete(m.camera);
      else this.cameras.set(m.camera, { id: m.camera, name: m.name, state: m.state, error: m.error, time: m.time });
    } else {
      return;
    }
    for (const f of this.listeners) f();
  }
}

export const stream = new LiveStream();
