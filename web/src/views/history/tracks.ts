// What the history view reads and holds: the pages of GET /api/v1/tracks/points, the tracks they
// make once loaded (as columns, indexed by id and by minute), and the pure helpers over times and
// tracks that the view's parts share.
import { classOf, type ObjectClass } from "../../classes";
import { lineGroup } from "./faint_lines";

const ALIVE_BUCKET_MS = 60_000; // the replay's index: the tracks alive in each minute

// One track of a page of GET /api/v1/tracks/points.
export interface TrackPoints {
  id: number;
  start_ms: number;
  end_ms: number | null;
  last_ms: number;
  point_count: number;
  class?: string;          // ObjectClass (classes.ts); none from an older server
  cameras: number[];
  t0_ms: number;
  dt_ms: number[];
  x: number[];
  y: number[];
}
export interface PointsPage {
  from_ms: number;
  to_ms: number;
  step_ms: number;
  points: number;
  tracks: TrackPoints[];
  next_cursor: string | null;
}

// One track as loaded: what the server says of it and its points in the window, as columns.
export interface LoadedTrack {
  id: number;
  start: number;           // the track's first and last stored point, Unix ms
  last: number;
  end: number | null;      // when it ended; null while live
  stored: number;          // points stored for it (before the window and decimation)
  cls: ObjectClass;        // what it is
  cameras: number[];
  t: number[];             // Unix ms, ascending
  x: number[];             // metres
  y: number[];
  bbox: [number, number, number, number];  // of the loaded points
}

// What a load gives: the window asked for and the tracks found in it.
export interface LoadResult {
  from: number;
  to: number;
  camera: number | null;
  classes: ObjectClass[] | null;  // the classes asked for; null: every class
  step: number;            // the server's decimation step, ms (0: every point)
  tracks: LoadedTrack[];   // ascending id
  points: number;
  first: number;           // the earliest and latest point, NaN when there is none
  last: number;
  complete: boolean;       // false while pages are still coming (or when the load failed)
}

// The window of the inputs, checked; classes null: every class.
export interface TimeWindow { from: number; to: number; camera: number | null; classes: ObjectClass[] | null }

// Two digits, zero-padded.
export function pad2(n: number): string {
  return String(n).padStart(2, "0");
}

// A time as a datetime-local input takes it: "YYYY-MM-DDTHH:MM:SS" in the browser's time zone.
export function toLocalInput(ms: number): string {
  const d = new Date(ms);
  return `${d.getFullYear()}-${pad2(d.getMonth() + 1)}-${pad2(d.getDate())}T${pad2(d.getHours())}:${pad2(d.getMinutes())}:${pad2(d.getSeconds())}`;
}

// The Unix ms of a datetime-local value read as the browser's local time; null when it is not one.
export function fromLocalInput(value: string): number | null {
  const m = /^(\d{4})-(\d{2})-(\d{2})T(\d{2}):(\d{2})(?::(\d{2})(?:\.(\d{1,3}))?)?$/.exec(value.trim());
  if (!m) return null;
  const [year, month, day, hour, minute] = [1, 2, 3, 4, 5].map((i) => Number(m[i]));
  const second = m[6] ? Number(m[6]) : 0;
  const milli = m[7] ? Number(m[7].padEnd(3, "0")) : 0;
  const d = new Date(year, month - 1, day, hour, minute, second, milli);
  // Reject overflowing fields (2024-02-31); a time skipped by a DST change moves an hour, as browsers do.
  if (Number.isNaN(d.getTime()) || d.getMonth() !== month - 1 || d.getDate() !== day) return null;
  return d.getTime();
}

// A local date "YYYY-MM-DD".
export function localDate(ms: number): string {
  const d = new Date(ms);
  return `${d.getFullYear()}-${pad2(d.getMonth() + 1)}-${pad2(d.getDate())}`;
}

// A local time "HH:MM:SS" (with tenths when asked), preceded by the date when withDate.
export function localTime(ms: number, withDate: boolean, tenths = false): string {
  const d = new Date(ms);
  let text = `${pad2(d.getHours())}:${pad2(d.getMinutes())}:${pad2(d.getSeconds())}`;
  if (tenths) text += `.${Math.floor(d.getMilliseconds() / 100)}`;
  return withDate ? `${localDate(ms)} ${text}` : text;
}

// A duration in words: "15 min", "1 h 30 min", "42 s".
export function duration(ms: number): string {
  const s = Math.round(ms / 1000);
  if (s < 120) return `${s} s`;
  const min = Math.round(s / 60);
  if (min < 120) return `${min} min`;
  const hours = Math.floor(min / 60), rest = min % 60;
  return rest ? `${hours} h ${rest} min` : `${hours} h`;
}

// The query of a window: from, to and the camera and class filters.
export function windowQuery(w: TimeWindow): string {
  let q = `from=${w.from}&to=${w.to}`;
  if (w.camera !== null) q += `&camera=${w.camera}`;
  if (w.classes !== null) q += `&class=${w.classes.join(",")}`;
  return q;
}

// The index of the last sample at or before t; -1 when t is before the first.
export function lastAtOrBefore(times: ArrayLike<number>, t: number): number {
  let lo = 0, hi = times.length - 1, found = -1;
  while (lo <= hi) {
    const mid = (lo + hi) >> 1;
    if (times[mid] <= t) {
      found = mid;
      lo = mid + 1;
    } else {
      hi = mid - 1;
    }
  }
  return found;
}

// Whether the track has a point at or before t and one at or after it.
export function aliveAt(tr: LoadedTrack, t: number): boolean {
  const n = tr.t.length;
  return n > 0 && tr.t[0] <= t && t <= tr.t[n - 1];
}

// The position at time t, linear between the neighbouring points; the track must be alive at t.
export function positionAt(tr: LoadedTrack, t: number): [number, number] {
  const i = lastAtOrBefore(tr.t, t);
  if (i < 0) return [tr.x[0], tr.y[0]];
  if (i >= tr.t.length - 1 || tr.t[i + 1] === tr.t[i]) return [tr.x[i], tr.y[i]];
  const f = (t - tr.t[i]) / (tr.t[i + 1] - tr.t[i]);
  return [tr.x[i] + f * (tr.x[i + 1] - tr.x[i]), tr.y[i] + f * (tr.y[i + 1] - tr.y[i])];
}

// The track's path from t0 to t1 (both clamped to the track): interpolated ends, samples between.
export function pathBetween(tr: LoadedTrack, t0: number, t1: number): [number, number][] {
  const n = tr.t.length;
  const a = Math.max(t0, tr.t[0]), b = Math.min(t1, tr.t[n - 1]);
  if (a > b) return [];
  const out: [number, number][] = [positionAt(tr, a)];
  for (let i = lastAtOrBefore(tr.t, a) + 1; i < n && tr.t[i] < b; i++) out.push([tr.x[i], tr.y[i]]);
  out.push(positionAt(tr, b));
  return out;
}

// The target of a Link header's rel="next", or null.
export function nextLink(header: string | null): string | null {
  if (!header) return null;
  for (const part of header.split(/,(?=\s*<)/)) {
    const m = /<([^>]*)>\s*;(.*)$/.exec(part.trim());
    if (m && /\brel\s*=\s*"?([^";]*\s)?next(\s[^";]*)?"?/i.test(m[2])) return m[1];
  }
  return null;
}

// The box [min x, min y, max x, max y] of the tracks' loaded points; not finite when there is none.
export function boundsOf(tracks: LoadedTrack[]): [number, number, number, number] {
  let minX = Infinity, minY = Infinity, maxX = -Infinity, maxY = -Infinity;
  for (const tr of tracks) {
    minX = Math.min(minX, tr.bbox[0]);
    minY = Math.min(minY, tr.bbox[1]);
    maxX = Math.max(maxX, tr.bbox[2]);
    maxY = Math.max(maxY, tr.bbox[3]);
  }
  return [minX, minY, maxX, maxY];
}

// The window loaded so far, which the view's parts share: the loader fills it page by page; the
// list, the replay and the heatmap read it. It owns the tracks by id and the replay's index of the
// tracks alive in each minute. Used on the page's (only) thread.
export class LoadedWindow {
  result: LoadResult | null = null;
  byId = new Map<number, LoadedTrack>();
  alive = new Map<number, LoadedTrack[]>();  // minute -> the tracks with a point span over it

  // The tracks whose loaded points may span time t (those of its minute): to be checked with aliveAt.
  aliveNear(t: number): LoadedTrack[] {
    return this.alive.get(Math.floor(t / ALIVE_BUCKET_MS)) ?? [];
  }

  // Forgets every track; r (the load starting now, or null) becomes the result.
  reset(r: LoadResult | null): void {
    this.result = r;
    this.byId = new Map();
    this.alive = new Map();
  }

  // Adds a page's tracks to the result (a track cut by the page before continues); returns the
  // new pieces of line [x0, y0, x1, y1, ...] by hue group, to be drawn.
  ingest(page: PointsPage): Map<number, number[][]> {
    const r = this.result;
    const pieces = new Map<number, number[][]>();
    if (!r) return pieces;
    for (const tp of page.tracks) {
      let tr = this.byId.get(tp.id);
      const continues = tr !== undefined;
      if (!tr) {
        tr = { id: tp.id, start: tp.start_ms, last: tp.last_ms, end: tp.end_ms, stored: tp.point_count, cls: classOf(tp), cameras: tp.cameras,
          t: [], x: [], y: [], bbox: [Infinity, Infinity, -Infinity, -Infinity] };
        this.byId.set(tp.id, tr);
        r.tracks.push(tr);
      }
      const piece: number[] = continues && tr.t.length > 0 ? [tr.x[tr.x.length - 1], tr.y[tr.y.length - 1]] : [];
      for (let i = 0; i < tp.dt_ms.length; i++) {
        const t = tp.t0_ms + tp.dt_ms[i], x = tp.x[i], y = tp.y[i];
        tr.t.push(t);
        tr.x.push(x);
        tr.y.push(y);
        piece.push(x, y);
        const b = tr.bbox;
        if (x < b[0]) b[0] = x;
        if (y < b[1]) b[1] = y;
        if (x > b[2]) b[2] = x;
        if (y > b[3]) b[3] = y;
      }
      r.points += tp.dt_ms.length;
      r.first = Number.isFinite(r.first) ? Math.min(r.first, tr.t[0]) : tr.t[0];
      r.last = Number.isFinite(r.last) ? Math.max(r.last, tr.t[tr.t.length - 1]) : tr.t[tr.t.length - 1];
      // The replay's index: the minutes this piece spans.
      const a = Math.floor((continues ? tp.t0_ms : tr.t[0]) / ALIVE_BUCKET_MS);
      const z = Math.floor(tr.t[tr.t.length - 1] / ALIVE_BUCKET_MS);
      for (let m = a; m <= z; m++) {
        const list = this.alive.get(m);
        if (!list) this.alive.set(m, [tr]);
        else if (list[list.length - 1] !== tr) list.push(tr);
      }
      if (piece.length > 2) {
        const g = lineGroup(tp.id, tr.cls);
        const group = pieces.get(g);
        if (group) group.push(piece);
        else pieces.set(g, [piece]);
      }
    }
    return pieces;
  }
}
