// The history view: every stored track of a time window, read with the bulk query
// GET /api/v1/tracks/points (pages of points, decimated by the server for long windows), drawn
// as each page arrives. Every track is a faint line in its colour (on a canvas of the view's own,
// each page drawn once as it comes, so a day of tracks stays fast); a heatmap layer shows where targets spent
// their time; a replay slider (with play at 1x, 4x or 16x) shows the targets alive at its time as
// dots with their id and the last 10 s of trail; the side lists the tracks (click one, or a line
// on the map, to highlight it) and exports the window as GeoJSON, CSV or MOTChallenge rows.
// Route: #/history or #/history/<from ms>/<to ms> (the latter loads at once).
import L from "leaflet";
import { api } from "../api";
import { cameraCache } from "../cameras_cache";
import { loadSite } from "../site";
import { append, clear, errorText, h, idColour, notify } from "../ui";
import { WorldMap } from "../worldmap";
import type { View } from "./view";

const PAGE_POINTS = 20000;     // points per page of the bulk query (its default)
const FIRST_PAGE_POINTS = 5000; // a smaller first page: the first paint comes sooner
const LIST_MAX = 300;          // tracks listed on the side (all are drawn)
const EXPORT_PAGE_LIMIT = 1000; // tracks per page of the GeoJSON export (the list's maximum)
const EXPORT_MAX_TRACKS = 5000; // the GeoJSON export stops after this many tracks
const EXPORT_POINTS = 10000;   // the server's points per track in a GeoJSON export
const TRAIL_MS = 10_000;       // the strong trail behind a replayed target
const TICK_MS = 100;           // the replay's timer period
const SLIDER_STEP_MS = 100;    // the slider's resolution
const DEFAULT_WINDOW_MS = 15 * 60_000;
const MIN_FIT_M = 6;           // the smallest extent the map fits to a track
const HUES = 36;               // faint lines are grouped by their colour's hue, 10 degrees a group
const ALIVE_BUCKET_MS = 60_000; // the replay's index: the tracks alive in each minute
const PICK_PX = 8;             // a click on the map picks the nearest track this close
const HEAT_CELL_M = 0.5;       // the heatmap's grid
const HEAT_MAX_CELLS = 4_000_000; // a larger extent coarsens the grid (cell size doubles)
const HEAT_REFRESH_MS = 1000;  // while loading, the heatmap is redrawn at most this often

const FAINT = { weight: 1.5, opacity: 0.35 };
const HIGHLIGHT: L.PolylineOptions = { weight: 4, opacity: 0.95, interactive: false };

// One track of a page of GET /api/v1/tracks/points.
interface TrackPoints {
  id: number;
  start_ms: number;
  end_ms: number | null;
  last_ms: number;
  point_count: number;
  cameras: number[];
  t0_ms: number;
  dt_ms: number[];
  x: number[];
  y: number[];
}
interface PointsPage {
  from_ms: number;
  to_ms: number;
  step_ms: number;
  points: number;
  tracks: TrackPoints[];
  next_cursor: string | null;
}

// One track as loaded: what the server says of it and its points in the window, as columns.
interface LoadedTrack {
  id: number;
  start: number;           // the track's first and last stored point, Unix ms
  last: number;
  end: number | null;      // when it ended; null while live
  stored: number;          // points stored for it (before the window and decimation)
  cameras: number[];
  t: number[];             // Unix ms, ascending
  x: number[];             // metres
  y: number[];
  bbox: [number, number, number, number];  // of the loaded points
}

// What a load gives: the window asked for and the tracks found in it.
interface LoadResult {
  from: number;
  to: number;
  camera: number | null;
  step: number;            // the server's decimation step, ms (0: every point)
  tracks: LoadedTrack[];   // ascending id
  points: number;
  first: number;           // the earliest and latest point, NaN when there is none
  last: number;
  complete: boolean;       // false while pages are still coming (or when the load failed)
}

// The window of the inputs, checked.
interface TimeWindow { from: number; to: number; camera: number | null }

// A GeoJSON FeatureCollection as the export gives it; only features is touched.
interface FeatureCollection { type: string; features: unknown[]; [key: string]: unknown }

// Thrown inside a load that a newer load (or leaving the view) made pointless.
class Superseded extends Error {}

// Two digits, zero-padded.
function pad2(n: number): string {
  return String(n).padStart(2, "0");
}

// A time as a datetime-local input takes it: "YYYY-MM-DDTHH:MM:SS" in the browser's time zone.
function toLocalInput(ms: number): string {
  const d = new Date(ms);
  return `${d.getFullYear()}-${pad2(d.getMonth() + 1)}-${pad2(d.getDate())}T${pad2(d.getHours())}:${pad2(d.getMinutes())}:${pad2(d.getSeconds())}`;
}

// The Unix ms of a datetime-local value read as the browser's local time; null when it is not one.
function fromLocalInput(value: string): number | null {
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
function localDate(ms: number): string {
  const d = new Date(ms);
  return `${d.getFullYear()}-${pad2(d.getMonth() + 1)}-${pad2(d.getDate())}`;
}

// A local time "HH:MM:SS" (with tenths when asked), preceded by the date when withDate.
function localTime(ms: number, withDate: boolean, tenths = false): string {
  const d = new Date(ms);
  let text = `${pad2(d.getHours())}:${pad2(d.getMinutes())}:${pad2(d.getSeconds())}`;
  if (tenths) text += `.${Math.floor(d.getMilliseconds() / 100)}`;
  return withDate ? `${localDate(ms)} ${text}` : text;
}

// A duration in words: "15 min", "1 h 30 min", "42 s".
function duration(ms: number): string {
  const s = Math.round(ms / 1000);
  if (s < 120) return `${s} s`;
  const min = Math.round(s / 60);
  if (min < 120) return `${min} min`;
  const hours = Math.floor(min / 60), rest = min % 60;
  return rest ? `${hours} h ${rest} min` : `${hours} h`;
}

// The query of a window: from, to and the camera filter.
function windowQuery(w: TimeWindow): string {
  let q = `from=${w.from}&to=${w.to}`;
  if (w.camera !== null) q += `&camera=${w.camera}`;
  return q;
}

// The index of the last sample at or before t; -1 when t is before the first.
function lastAtOrBefore(times: ArrayLike<number>, t: number): number {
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
function aliveAt(tr: LoadedTrack, t: number): boolean {
  const n = tr.t.length;
  return n > 0 && tr.t[0] <= t && t <= tr.t[n - 1];
}

// The position at time t, linear between the neighbouring points; the track must be alive at t.
function positionAt(tr: LoadedTrack, t: number): [number, number] {
  const i = lastAtOrBefore(tr.t, t);
  if (i < 0) return [tr.x[0], tr.y[0]];
  if (i >= tr.t.length - 1 || tr.t[i + 1] === tr.t[i]) return [tr.x[i], tr.y[i]];
  const f = (t - tr.t[i]) / (tr.t[i + 1] - tr.t[i]);
  return [tr.x[i] + f * (tr.x[i + 1] - tr.x[i]), tr.y[i] + f * (tr.y[i + 1] - tr.y[i])];
}

// The track's path from t0 to t1 (both clamped to the track): interpolated ends, samples between.
function pathBetween(tr: LoadedTrack, t0: number, t1: number): [number, number][] {
  const n = tr.t.length;
  const a = Math.max(t0, tr.t[0]), b = Math.min(t1, tr.t[n - 1]);
  if (a > b) return [];
  const out: [number, number][] = [positionAt(tr, a)];
  for (let i = lastAtOrBefore(tr.t, a) + 1; i < n && tr.t[i] < b; i++) out.push([tr.x[i], tr.y[i]]);
  out.push(positionAt(tr, b));
  return out;
}

// The target of a Link header's rel="next", or null.
function nextLink(header: string | null): string | null {
  if (!header) return null;
  for (const part of header.split(/,(?=\s*<)/)) {
    const m = /<([^>]*)>\s*;(.*)$/.exec(part.trim());
    if (m && /\brel\s*=\s*"?([^";]*\s)?next(\s[^";]*)?"?/i.test(m[2])) return m[1];
  }
  return null;
}

// Saves a blob as a file through an object URL and a download link.
function saveBlob(blob: Blob, name: string): void {
  const url = URL.createObjectURL(blob);
  const a = h("a", { href: url, download: name, hidden: true });
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 30_000);
}

// The first line of a text, without its line end.
function firstLine(text: string): string {
  const end = text.indexOf("\n");
  return (end < 0 ? text : text.slice(0, end)).replace(/\r$/, "");
}

// The text after its first line.
function afterFirstLine(text: string): string {
  const end = text.indexOf("\n");
  return end < 0 ? "" : text.slice(end + 1);
}

// The hue group of a track's colour (idColour's hue, 360 / HUES degrees a group), and the group's
// colour: the middle of its hues.
function hueGroup(id: number): number {
  return Math.floor(((id * 137.508) % 360) / (360 / HUES));
}
function groupColour(g: number): string {
  return `hsl(${((g + 0.5) * (360 / HUES)).toFixed(0)}, 70%, 45%)`;
}

// Occupancy: time spent by targets in each cell of a grid over the loaded points.
interface Heat {
  x0: number; y0: number;  // the grid's corner (min x, min y), metres
  cell: number;            // cell size, metres
  w: number; h: number;    // cells across and up
  seconds: Float32Array;   // row-major from (x0, y0): index = j * w + i
  max: number;             // the largest cell, seconds
  cells: number;           // cells with any time
}

// The heatmap's rule: between two consecutive loaded points of a track (at most gapMs apart: a
// longer gap means the track was not seen), the time between them is spread evenly along the
// straight segment, sampled every quarter cell, each sample adding its share to the cell it falls
// in. A cell's value is therefore target-seconds: how long targets were in it, added over targets.
function computeHeat(tracks: LoadedTrack[], gapMs: number): Heat | null {
  let minX = Infinity, minY = Infinity, maxX = -Infinity, maxY = -Infinity;
  for (const tr of tracks) {
    minX = Math.min(minX, tr.bbox[0]);
    minY = Math.min(minY, tr.bbox[1]);
    maxX = Math.max(maxX, tr.bbox[2]);
    maxY = Math.max(maxY, tr.bbox[3]);
  }
  if (!Number.isFinite(minX)) return null;
  let cell = HEAT_CELL_M;
  const cellsFor = (c: number) => (Math.floor((maxX - minX) / c) + 1) * (Math.floor((maxY - minY) / c) + 1);
  while (cellsFor(cell) > HEAT_MAX_CELLS) cell *= 2;
  const x0 = Math.floor(minX / cell) * cell, y0 = Math.floor(minY / cell) * cell;
  const w = Math.floor((maxX - x0) / cell) + 1, hgt = Math.floor((maxY - y0) / cell) + 1;
  const seconds = new Float32Array(w * hgt);
  const add = (x: number, y: number, s: number) => {
    const i = Math.min(w - 1, Math.floor((x - x0) / cell)), j = Math.min(hgt - 1, Math.floor((y - y0) / cell));
    seconds[j * w + i] += s;
  };
  for (const tr of tracks) {
    for (let k = 0; k + 1 < tr.t.length; k++) {
      const dt = tr.t[k + 1] - tr.t[k];
      if (dt <= 0 || dt > gapMs) continue;
      const dx = tr.x[k + 1] - tr.x[k], dy = tr.y[k + 1] - tr.y[k];
      const n = Math.max(1, Math.ceil(Math.hypot(dx, dy) / (cell / 4)));
      const share = dt / 1000 / n;
      for (let m = 0; m < n; m++) {
        const f = (m + 0.5) / n;
        add(tr.x[k] + f * dx, tr.y[k] + f * dy, share);
      }
    }
  }
  let max = 0, cells = 0;
  for (const v of seconds) {
    if (v > 0) cells++;
    if (v > max) max = v;
  }
  return { x0, y0, cell, w, h: hgt, seconds, max, cells };
}

// The heatmap as an image, one pixel a cell (north up: row 0 is the largest y); colour from pale
// yellow to dark red by the square root of the cell's share of the largest, empty cells clear.
function heatImage(heat: Heat): string {
  const canvas = document.createElement("canvas");
  canvas.width = heat.w;
  canvas.height = heat.h;
  const ctx = canvas.getContext("2d");
  if (!ctx) return "";
  const img = ctx.createImageData(heat.w, heat.h);
  for (let j = 0; j < heat.h; j++) {
    for (let i = 0; i < heat.w; i++) {
      const v = heat.seconds[j * heat.w + i];
      if (v <= 0) continue;
      const f = Math.sqrt(v / heat.max);
      const o = ((heat.h - 1 - j) * heat.w + i) * 4;
      img.data[o] = 255 - 90 * f;
      img.data[o + 1] = 235 * (1 - f);
      img.data[o + 2] = 90 * (1 - f);
      img.data[o + 3] = 110 + 140 * f;
    }
  }
  ctx.putImageData(img, 0, 0);
  return canvas.toDataURL("image/png");
}

// A duration of target-seconds in words: "42 s", "3.5 min", "2.1 h".
function seconds(s: number): string {
  if (s < 120) return `${s.toFixed(s < 10 ? 1 : 0)} s`;
  if (s < 7200) return `${(s / 60).toFixed(1)} min`;
  return `${(s / 3600).toFixed(1)} h`;
}

// The faint lines of every loaded track on a canvas of their own: a page's new pieces are drawn
// once when they come (one path per hue group), and the whole is redrawn only when the view
// moves or zooms. (Leaflet's canvas renderer redraws every earlier layer whenever one is added:
// a day's load, page after page, became quadratic.) The canvas covers the map's container and
// sits in its own pane, above the heatmap and below the dots.
class FaintLines extends L.Layer {
  private canvas = document.createElement("canvas");
  private groups = new Map<number, number[][]>();  // hue group -> pieces [x0, y0, x1, y1, ...] in metres
  private toPoint: (x: number, y: number) => L.Point = () => L.point(0, 0);
  private readonly redraw = () => this.reset();
  private readonly hide = () => { this.canvas.style.visibility = "hidden"; };

  constructor(private readonly ll: (x: number, y: number) => L.LatLng) {
    super();
    this.canvas.className = "history-lines";
    this.canvas.style.pointerEvents = "none";
  }

  onAdd(map: L.Map): this {
    const pane = map.getPane("historyLines") ?? map.createPane("historyLines");
    pane.style.zIndex = "450";
    pane.style.pointerEvents = "none";
    pane.appendChild(this.canvas);
    this.toPoint = (x, y) => map.latLngToContainerPoint(this.ll(x, y));
    map.on("moveend zoomend resize viewreset", this.redraw);
    map.on("zoomstart", this.hide);
    this.reset();
    return this;
  }

  onRemove(map: L.Map): this {
    map.off("moveend zoomend resize viewreset", this.redraw);
    map.off("zoomstart", this.hide);
    this.canvas.remove();
    return this;
  }

  // Forgets every piece.
  clear(): void {
    this.groups.clear();
    this.reset();
  }

  // Adds pieces of line (by hue group) and draws them over what is drawn.
  add(pieces: Map<number, number[][]>): void {
    for (const [g, list] of pieces) {
      const have = this.groups.get(g);
      if (have) have.push(...list);
      else this.groups.set(g, [...list]);
    }
    this.draw(pieces);
  }

  // Sizes the canvas to the map and redraws everything.
  private reset(): void {
    const map = this._map;
    if (!map) return;
    const size = map.getSize();
    const ratio = window.devicePixelRatio || 1;
    this.canvas.width = Math.round(size.x * ratio);
    this.canvas.height = Math.round(size.y * ratio);
    this.canvas.style.width = `${size.x}px`;
    this.canvas.style.height = `${size.y}px`;
    // The pane moves with the map while it is dragged: place the canvas at the container's origin.
    L.DomUtil.setPosition(this.canvas, map.containerPointToLayerPoint([0, 0]));
    this.canvas.style.visibility = "visible";
    this.draw(this.groups);
  }

  private draw(pieces: Map<number, number[][]>): void {
    const ctx = this.canvas.getContext("2d");
    if (!ctx || !this._map) return;
    const ratio = window.devicePixelRatio || 1;
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    ctx.globalAlpha = FAINT.opacity ?? 0.35;
    ctx.lineWidth = FAINT.weight ?? 1.5;
    ctx.lineJoin = "round";
    ctx.lineCap = "round";
    for (const [g, list] of pieces) {
      ctx.strokeStyle = groupColour(g);
      ctx.beginPath();
      for (const xy of list) {
        const p0 = this.toPoint(xy[0], xy[1]);
        ctx.moveTo(p0.x, p0.y);
        for (let i = 2; i < xy.length; i += 2) {
          const p = this.toPoint(xy[i], xy[i + 1]);
          ctx.lineTo(p.x, p.y);
        }
      }
      ctx.stroke();
    }
  }
}

export const historyView: View = (root, params) => {
  // ---- the page ----
  const now = Date.now();
  const fromInput = h("input", { type: "datetime-local", id: "history-from", step: 1, value: toLocalInput(now - DEFAULT_WINDOW_MS) });
  const toInput = h("input", { type: "datetime-local", id: "history-to", step: 1, value: toLocalInput(now) });
  const cameraSelect = h("select", { id: "history-camera" }, h("option", { value: "" }, "all cameras"));
  const loadButton = h("button", { id: "history-load", class: "primary", type: "button" }, "Load");
  const quick = h("div", { class: "toolbar history-quick" }, ...([
    ["last 5 min", 5 * 60_000], ["15 min", 15 * 60_000], ["1 h", 3_600_000], ["24 h", 86_400_000],
  ] as [string, number][]).map(([label, span]) =>
    h("button", { type: "button", "data-span-ms": span, title: `The last ${duration(span)}, loaded at once`, onclick: () => quickWindow(span) }, label)));
  const progressBar = h("progress", { id: "history-progress-bar", max: 1, value: 0, hidden: true });
  const progress = h("p", { id: "history-progress", class: "muted small", "aria-live": "polite" });
  const errorEl = h("p", { id: "history-error", class: "err", role: "alert", hidden: true });
  const summaryEl = h("p", { id: "history-summary", class: "small" }, "Choose a window and press Load.");
  const trackList = h("ul", { class: "target-list history-tracks", id: "history-tracks" });
  const listNote = h("p", { id: "history-list-note", class: "muted small" });
  const geojsonButton = h("button", { type: "button", id: "history-geojson", title: "Download the window's tracks as GeoJSON" }, "GeoJSON");
  const csvButton = h("button", { type: "button", id: "history-csv", title: "Download every point of the window as CSV" }, "CSV");
  const motButton = h("button", { type: "button", id: "history-mot", title: "Download the window as MOTChallenge rows (world coordinates, 10 frames a second)" }, "MOT");
  const exportStatus = h("span", { id: "history-export-status", class: "muted small", "aria-live": "polite" });
  const heatToggle = h("input", { type: "checkbox", id: "history-heatmap" });
  const heatLegend = h("p", { id: "history-heatmap-legend", class: "muted small", hidden: true });

  const slider = h("input", { type: "range", id: "history-slider", min: 0, max: 0, step: SLIDER_STEP_MS, value: 0, disabled: true, "aria-label": "Replay time" });
  const playButton = h("button", { type: "button", id: "history-play", disabled: true, title: "Play or pause the replay" }, "▶ Play");
  const speedSelect = h("select", { id: "history-speed", "aria-label": "Replay speed" },
    h("option", { value: "1" }, "1x"), h("option", { value: "4" }, "4x"), h("option", { value: "16" }, "16x"));
  const timeEl = h("span", { id: "history-time", class: "history-time" }, "–");
  const countEl = h("span", { id: "history-count" }, "0");

  const mapEl = h("div", { class: "map", id: "history-map", "aria-label": "Map of the stored tracks, metres" });
  const replayBar = h("div", { class: "history-replay" },
    playButton, speedSelect, slider, timeEl,
    h("span", { class: "muted small" }, "targets: ", countEl));
  const side = h("aside", { class: "side history-side" },
    h("h2", {}, "Time window"),
    h("label", {}, "From (local time)", fromInput),
    h("label", {}, "To (local time)", toInput),
    quick,
    h("label", {}, "Camera", cameraSelect),
    h("div", { class: "toolbar" }, loadButton),
    progressBar,
    progress,
    errorEl,
    summaryEl,
    h("label", { class: "history-heat-toggle" }, heatToggle, " Heatmap of occupancy"),
    heatLegend,
    h("h2", {}, "Export"),
    h("div", { class: "toolbar" }, geojsonButton, csvButton, motButton, exportStatus),
    h("p", { class: "muted small" },
      `GeoJSON: the window's tracks as the server exports them (at most ${EXPORT_POINTS} points per track, up to ${EXPORT_MAX_TRACKS} tracks). `,
      "CSV: every stored point of the window. MOT: MOTChallenge rows frame,id,-1,-1,-1,-1,1,x,y,0 in world coordinates, ",
      "frames of 100 ms from the window's start. Coordinates are metres in the site's world frame."),
    h("h2", {}, "Tracks"),
    trackList,
    listNote,
    h("p", { class: "muted small" }, "Faint lines: each track in the window; dots: the targets at the replay time with the last 10 s of their path. Click a track, here or on the map, to highlight it."));
  append(root, h("div", { class: "split" }, h("div", { class: "history-main" }, mapEl, replayBar), side));

  // ---- the map ----
  const world = new WorldMap(mapEl, loadSite());
  const canvas = L.canvas({ tolerance: 4 });
  const heatLayer = L.layerGroup().addTo(world.map);
  const lines = new FaintLines((x, y) => world.ll(x, y)).addTo(world.map) as FaintLines;
  const highlight = L.layerGroup().addTo(world.map);
  const trails = L.layerGroup().addTo(world.map);
  const dots = L.layerGroup().addTo(world.map);
  const itemOf = new Map<number, HTMLLIElement>();
  const shown = new Map<number, { dot: L.CircleMarker; trail: L.Polyline }>();
  const resize = new ResizeObserver(() => world.map.invalidateSize());
  resize.observe(mapEl);

  let result: LoadResult | null = null;
  let byId = new Map<number, LoadedTrack>();
  let alive = new Map<number, LoadedTrack[]>();  // minute -> the tracks with a point span over it
  let selected: number | null = null;
  let cursor = 0;            // the replay time, Unix ms
  let timer: number | undefined;
  let lastTick = 0;
  let generation = 0;        // counts loads; a load whose number is stale stops
  let disposed = false;
  let heatDrawn = 0;         // performance.now() of the last heatmap drawn

  // Shows an error in words, or hides the error line when text is empty.
  const showError = (text: string) => {
    errorEl.textContent = text;
    errorEl.hidden = text === "";
  };

  // The window of the inputs, or null (with the reason shown) when they do not make one.
  const readWindow = (): TimeWindow | null => {
    const from = fromLocalInput(fromInput.value), to = fromLocalInput(toInput.value);
    if (from === null) {
      showError("The start time is not a complete date and time.");
      return null;
    }
    if (to === null) {
      showError("The end time is not a complete date and time.");
      return null;
    }
    if (from >= to) {
      showError("The start time must be before the end time.");
      return null;
    }
    return { from, to, camera: cameraSelect.value ? Number(cameraSelect.value) : null };
  };

  // Fills the camera filter from the camera cache, keeping the choice.
  const fillCameras = () => {
    const chosen = cameraSelect.value;
    clear(cameraSelect);
    append(cameraSelect, h("option", { value: "" }, "all cameras"));
    for (const c of cameraCache.cameras) append(cameraSelect, h("option", { value: c.id }, `${c.name} (#${c.id})`));
    cameraSelect.value = cameraCache.cameras.some((c) => String(c.id) === chosen) ? chosen : "";
  };

  // A 429's wait, shown where the load's progress is.
  const retryNote = (what: string) => (waitMs: number, attempt: number) => {
    if (disposed) return;
    progress.textContent = `${what}: the server is rate-limiting this browser; retrying in ${Math.ceil(waitMs / 1000)} s (attempt ${attempt + 1})…`;
    progress.dataset.retrying = String(attempt);
  };

  // ---- loading ----

  // Adds a page's tracks to the result (a track cut by the page before continues) and draws the
  // new pieces of line.
  const ingest = (r: LoadResult, page: PointsPage) => {
    const pieces = new Map<number, number[][]>();
    for (const tp of page.tracks) {
      let tr = byId.get(tp.id);
      const continues = tr !== undefined;
      if (!tr) {
        tr = { id: tp.id, start: tp.start_ms, last: tp.last_ms, end: tp.end_ms, stored: tp.point_count, cameras: tp.cameras,
          t: [], x: [], y: [], bbox: [Infinity, Infinity, -Infinity, -Infinity] };
        byId.set(tp.id, tr);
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
        const list = alive.get(m);
        if (!list) alive.set(m, [tr]);
        else if (list[list.length - 1] !== tr) list.push(tr);
      }
      if (piece.length > 2) {
        const g = hueGroup(tp.id);
        const group = pieces.get(g);
        if (group) group.push(piece);
        else pieces.set(g, [piece]);
      }
    }
    lines.add(pieces);
  };

  // Reads the window page after page, drawing each as it comes; on failure shows why.
  const load = async () => {
    const w = readWindow();
    if (!w) return;
    const gen = ++generation;
    const check = () => {
      if (disposed || gen !== generation) throw new Superseded();
    };
    const started = performance.now();
    showError("");
    summaryEl.dataset.state = "loading";
    delete summaryEl.dataset.firstPaintMs;
    delete summaryEl.dataset.loadedMs;
    delete progress.dataset.retrying;
    progress.textContent = "Reading the tracks…";
    progressBar.hidden = false;
    progressBar.value = 0;
    pause();
    const r: LoadResult = { from: w.from, to: w.to, camera: w.camera, step: 0, tracks: [], points: 0, first: NaN, last: NaN, complete: false };
    clearResult();
    result = r;
    let next: string | null = null, pages = 0, fitted = false;
    // One page's request; the next one is asked for as soon as this one's headers are in (its
    // Link header has the cursor), so the server reads page k + 1 while this page is parsed and drawn.
    const request = (limit: number, cursor: string | null): Promise<Response> => {
      let path = `/api/v1/tracks/points?${windowQuery(w)}&limit=${limit}`;
      if (cursor) path += `&cursor=${encodeURIComponent(cursor)}`;
      return api.raw("GET", path, undefined, "application/json", { onRetry: retryNote("Reading the tracks") });
    };
    let pending: Promise<Response> | null = request(FIRST_PAGE_POINTS, null);
    try {
      do {
        const res: Response = await (pending as Promise<Response>);
        check();
        const link = nextLink(res.headers.get("Link"));
        const cursorOf = link ? new URLSearchParams(link.slice(link.indexOf("?") + 1)).get("cursor") : null;
        pending = cursorOf ? request(PAGE_POINTS, cursorOf) : null;
        pending?.catch(() => {});  // (its failure is met when awaited)
        const page = (await res.json()) as PointsPage;
        check();
        delete progress.dataset.retrying;
        r.step = page.step_ms;
        ingest(r, page);
        pages++;
        next = page.next_cursor;
        if (next && !pending) pending = request(PAGE_POINTS, next);  // (no Link header: from the body)
        // Tracks come by id, which grows with their start: the last one's start says how far.
        const reached = r.tracks.length ? r.tracks[r.tracks.length - 1].t[0] : w.to;
        const fraction = next ? Math.min(0.99, Math.max(0, (reached - w.from) / (w.to - w.from))) : 1;
        progressBar.value = fraction;
        progress.textContent = `Reading the tracks: ${r.tracks.length} tracks, ${r.points} points (${Math.round(fraction * 100)} % of the window)…`;
        if (!fitted && r.tracks.length > 0) {
          fitAll(r);
          fitted = true;
        }
        renderSummary();
        if (heatToggle.checked && performance.now() - heatDrawn > HEAT_REFRESH_MS) drawHeat();
        if (pages === 1) {
          // The first paint: once the browser has drawn the first page.
          await new Promise((resolve) => requestAnimationFrame(() => resolve(null)));
          summaryEl.dataset.firstPaintMs = String(Math.round(performance.now() - started));
        }
      } while (next);
      r.complete = true;
      fitAll(r);
      finish(r);
      progress.textContent = "";
      progressBar.hidden = true;
      summaryEl.dataset.state = "done";
      await new Promise((resolve) => requestAnimationFrame(() => resolve(null)));
      summaryEl.dataset.loadedMs = String(Math.round(performance.now() - started));
    } catch (e) {
      if (e instanceof Superseded || disposed || gen !== generation) return;  // a newer load owns the page
      progress.textContent = "";
      progressBar.hidden = true;
      summaryEl.dataset.state = "error";
      finish(r);
      showError(`The tracks could not all be loaded: ${errorText(e)}.${r.tracks.length ? ` The ${r.tracks.length} tracks read before stay shown.` : ""}`);
    }
  };

  // Sets the window to the last span ms up to now and loads it.
  const quickWindow = (span: number) => {
    const end = Date.now();
    fromInput.value = toLocalInput(end - span);
    toInput.value = toLocalInput(end);
    void load();
  };

  // ---- showing a result ----

  // Removes what a previous load drew.
  const clearResult = () => {
    result = null;
    selected = null;
    byId = new Map();
    alive = new Map();
    lines.clear();
    highlight.clearLayers();
    trails.clearLayers();
    dots.clearLayers();
    heatLayer.clearLayers();
    shown.clear();
    clear(trackList);
    itemOf.clear();
    listNote.textContent = "";
    slider.disabled = true;
    playButton.disabled = true;
  };

  // Fits the map to every loaded point.
  const fitAll = (r: LoadResult) => {
    let minX = Infinity, minY = Infinity, maxX = -Infinity, maxY = -Infinity;
    for (const tr of r.tracks) {
      minX = Math.min(minX, tr.bbox[0]);
      minY = Math.min(minY, tr.bbox[1]);
      maxX = Math.max(maxX, tr.bbox[2]);
      maxY = Math.max(maxY, tr.bbox[3]);
    }
    if (Number.isFinite(minX)) world.fitWorld(minX, minY, maxX, maxY);
  };

  // Once the pages are in (or the load stopped): list, summary, slider, heatmap.
  const finish = (r: LoadResult) => {
    renderList();
    renderSummary();
    if (heatToggle.checked) drawHeat();
    const span = Math.ceil((r.to - r.from) / SLIDER_STEP_MS) * SLIDER_STEP_MS;
    slider.max = String(span);
    slider.disabled = false;
    playButton.disabled = false;
    seek(Number.isFinite(r.first) ? r.first : r.from);
  };

  // The summary line: tracks, points, the window, the decimation and the span of the points.
  const renderSummary = () => {
    const r = result;
    if (!r) return;
    const multiDay = localDate(r.from) !== localDate(r.to);
    clear(summaryEl);
    append(summaryEl,
      h("b", {}, `${r.tracks.length} tracks, ${r.points} points`),
      ` in ${localTime(r.from, true)} – ${localTime(r.to, multiDay)} (${duration(r.to - r.from)})`,
      r.camera !== null ? ` seen by ${cameraCache.name(r.camera)}` : "",
      ". ",
      Number.isFinite(r.first)
        ? `Points from ${localTime(r.first, multiDay)} to ${localTime(r.last, multiDay)} (${duration(r.last - r.first)}).`
        : "No point in this window.",
      r.step > 0 ? ` At most one point per track every ${r.step >= 2000 ? `${(r.step / 1000).toFixed(r.step % 1000 ? 1 : 0)} s` : `${r.step} ms`} (the server decimates long windows), with each track's first and last.` : "");
    summaryEl.dataset.tracks = String(r.tracks.length);
    summaryEl.dataset.points = String(r.points);
    summaryEl.dataset.from = String(r.from);
    summaryEl.dataset.to = String(r.to);
    summaryEl.dataset.step = String(r.step);
  };

  // The side list: the first LIST_MAX tracks (and the highlighted one): id, start–end, points, cameras.
  const renderList = () => {
    clear(trackList);
    itemOf.clear();
    listNote.textContent = "";
    const r = result;
    if (!r) return;
    if (r.tracks.length === 0) {
      append(trackList, h("li", { class: "muted" }, "No track in this window."));
      return;
    }
    const multiDay = localDate(r.from) !== localDate(r.to);
    const listed = r.tracks.slice(0, LIST_MAX);
    const chosen = selected !== null ? byId.get(selected) : undefined;
    if (chosen && !listed.includes(chosen)) listed.unshift(chosen);
    for (const tr of listed) {
      const end = tr.end ?? tr.last;
      const times = `${localTime(tr.start, multiDay)}–${localTime(end, multiDay && localDate(tr.start) !== localDate(end))}${tr.end === null ? " (open)" : ""}`;
      const pointText = tr.t.length < tr.stored ? `${tr.t.length} of ${tr.stored} points` : `${tr.t.length} points`;
      const li = h("li", { "data-track-id": tr.id, tabindex: 0, role: "button", title: "Highlight this track and show it" },
        h("span", { class: "dot", style: `background:${idColour(tr.id)}` }), " ",
        h("b", {}, `#${tr.id}`), " ", times,
        h("div", { class: "muted small" }, pointText,
          tr.cameras.length > 0 ? ` · ${tr.cameras.map((c) => cameraCache.name(c)).join(", ")}` : ""));
      li.addEventListener("click", () => select(tr.id, false));
      li.addEventListener("keydown", (ev) => {
        if (ev.key === "Enter" || ev.key === " ") {
          ev.preventDefault();
          select(tr.id, false);
        }
      });
      if (tr.id === selected) li.classList.add("selected");
      trackList.appendChild(li);
      itemOf.set(tr.id, li);
    }
    if (r.tracks.length > LIST_MAX) {
      listNote.textContent = `The first ${LIST_MAX} of ${r.tracks.length} tracks are listed (all are drawn); click a line on the map to find another.`;
    }
  };

  // Highlights a track (or, when it is the highlighted one and chosen in the list, unhighlights
  // it) and fits the map to it; fromMap scrolls the list to it instead of fitting.
  const select = (id: number, fromMap: boolean) => {
    const previous = selected;
    highlight.clearLayers();
    if (previous !== null) itemOf.get(previous)?.classList.remove("selected");
    if (previous === id && !fromMap) {
      selected = null;
      return;
    }
    selected = id;
    const tr = byId.get(id);
    if (!tr) return;
    const latlngs = tr.t.map((_, i) => world.ll(tr.x[i], tr.y[i]));
    if (latlngs.length > 1) L.polyline(latlngs, { ...HIGHLIGHT, color: idColour(id), renderer: canvas }).addTo(highlight);
    else if (latlngs.length === 1) L.circleMarker(latlngs[0], { ...HIGHLIGHT, radius: 4, color: idColour(id), renderer: canvas }).addTo(highlight);
    if (!itemOf.has(id)) renderList();
    const item = itemOf.get(id);
    item?.classList.add("selected");
    if (fromMap) {
      item?.scrollIntoView({ block: "nearest" });
      return;
    }
    // At least MIN_FIT_M across, so that a short track is not shown a few pixels per centimetre.
    const box = tr.bbox;
    const cx = (box[0] + box[2]) / 2, cy = (box[1] + box[3]) / 2;
    const hw = Math.max(box[2] - box[0], MIN_FIT_M) / 2, hh = Math.max(box[3] - box[1], MIN_FIT_M) / 2;
    world.fitWorld(cx - hw, cy - hh, cx + hw, cy + hh);
  };

  // A click on the map: the track with a segment nearest the click, within PICK_PX pixels.
  const pick = (ev: L.LeafletMouseEvent) => {
    const r = result;
    if (!r) return;
    const p = ev.containerPoint;
    let best: LoadedTrack | null = null, bestD = PICK_PX * PICK_PX;
    for (const tr of r.tracks) {
      const a0 = world.map.latLngToContainerPoint(world.ll(tr.bbox[0], tr.bbox[1]));
      const a1 = world.map.latLngToContainerPoint(world.ll(tr.bbox[2], tr.bbox[3]));
      if (p.x < Math.min(a0.x, a1.x) - PICK_PX || p.x > Math.max(a0.x, a1.x) + PICK_PX ||
          p.y < Math.min(a0.y, a1.y) - PICK_PX || p.y > Math.max(a0.y, a1.y) + PICK_PX) continue;
      let q0 = world.map.latLngToContainerPoint(world.ll(tr.x[0], tr.y[0]));
      for (let i = 0; i < tr.t.length; i++) {
        const q1 = i === 0 ? q0 : world.map.latLngToContainerPoint(world.ll(tr.x[i], tr.y[i]));
        // Squared distance from p to the segment q0–q1.
        const vx = q1.x - q0.x, vy = q1.y - q0.y, len = vx * vx + vy * vy;
        const f = len > 0 ? Math.max(0, Math.min(1, ((p.x - q0.x) * vx + (p.y - q0.y) * vy) / len)) : 0;
        const dx = q0.x + f * vx - p.x, dy = q0.y + f * vy - p.y;
        const d = dx * dx + dy * dy;
        if (d < bestD) {
          bestD = d;
          best = tr;
        }
        q0 = q1;
      }
    }
    if (best) select(best.id, true);
  };

  // ---- the heatmap ----

  // Draws (or removes) the occupancy layer for the tracks loaded so far.
  const drawHeat = () => {
    heatLayer.clearLayers();
    heatDrawn = performance.now();
    const r = result;
    if (!heatToggle.checked || !r) {
      heatLegend.hidden = true;
      delete heatToggle.dataset.cells;
      return;
    }
    // Consecutive loaded points farther apart than this: the track was not seen in between.
    const gap = 2 * r.step + 2000;
    const heat = computeHeat(r.tracks, gap);
    heatLegend.hidden = false;
    if (!heat) {
      heatLegend.textContent = "No point in this window: the heatmap is empty.";
      heatToggle.dataset.cells = "0";
      return;
    }
    const bounds = L.latLngBounds(world.ll(heat.x0, heat.y0), world.ll(heat.x0 + heat.w * heat.cell, heat.y0 + heat.h * heat.cell));
    L.imageOverlay(heatImage(heat), bounds, { opacity: 0.8, className: "history-heat", interactive: false }).addTo(heatLayer);
    heatToggle.dataset.cells = String(heat.cells);
    heatToggle.dataset.maxSeconds = heat.max.toFixed(1);
    clear(heatLegend);
    append(heatLegend,
      h("span", { class: "history-heat-scale" }), " ",
      `Time spent by targets in each ${heat.cell} m cell over the loaded window (target-seconds, added over targets): `,
      `pale up to dark red at ${seconds(heat.max)}; ${heat.cells} cells visited.`,
      r.complete ? "" : " (The window is still loading.)");
  };

  // ---- replay ----

  // Moves the replay to time t (clamped to the window) and draws it.
  const seek = (t: number) => {
    if (!result) return;
    cursor = Math.min(result.to, Math.max(result.from, t));
    slider.value = String(cursor - result.from);
    drawAt(cursor);
  };

  // Draws the targets alive at t: a dot with its id where it was, and its path since t - 10 s.
  const drawAt = (t: number) => {
    const r = result;
    if (!r) return;
    const now = new Set<number>();
    for (const tr of alive.get(Math.floor(t / ALIVE_BUCKET_MS)) ?? []) {
      if (!aliveAt(tr, t)) continue;
      const id = tr.id;
      now.add(id);
      const [x, y] = positionAt(tr, t);
      const trail = pathBetween(tr, t - TRAIL_MS, t).map(([px, py]) => world.ll(px, py));
      let drawn = shown.get(id);
      if (!drawn) {
        const colour = idColour(id);
        drawn = {
          trail: L.polyline(trail, { color: colour, weight: 3, opacity: 0.9, interactive: false }).addTo(trails),
          dot: L.circleMarker(world.ll(x, y), { radius: 6, color: "#fff", weight: 1.5, fillColor: colour, fillOpacity: 1, className: "target-dot history-dot" })
            .bindTooltip(String(id), { permanent: true, direction: "right", className: "target-label", offset: [6, 0] })
            .on("click", () => select(id, true))
            .addTo(dots),
        };
        shown.set(id, drawn);
      } else {
        drawn.dot.setLatLng(world.ll(x, y));
        drawn.trail.setLatLngs(trail);
      }
    }
    for (const [id, drawn] of shown) {
      if (now.has(id)) continue;
      drawn.dot.remove();
      drawn.trail.remove();
      shown.delete(id);
    }
    countEl.textContent = String(now.size);
    timeEl.textContent = localTime(t, localDate(r.from) !== localDate(r.to), true);
    timeEl.dataset.time = String(Math.round(t));
  };

  // One step of playback: advances by the real time elapsed times the speed; stops at the end.
  const tick = () => {
    if (!result) return;
    const nowMs = performance.now();
    const step = (nowMs - lastTick) * Number(speedSelect.value);
    lastTick = nowMs;
    seek(cursor + step);
    if (cursor >= result.to) pause();
  };

  // Starts playback (from the start when at the end).
  const play = () => {
    if (!result || timer !== undefined) return;
    if (cursor >= result.to) seek(result.from);
    lastTick = performance.now();
    timer = window.setInterval(tick, TICK_MS);
    playButton.textContent = "❚❚ Pause";
    playButton.dataset.playing = "true";
  };

  // Stops playback.
  const pause = () => {
    if (timer !== undefined) window.clearInterval(timer);
    timer = undefined;
    playButton.textContent = "▶ Play";
    playButton.dataset.playing = "false";
  };

  // ---- export ----

  // Fetches `path` and the pages its Link headers point to, at most maxPages; their texts.
  const fetchPages = async (path: string, accept: string, maxPages: number): Promise<{ pages: string[]; capped: boolean }> => {
    const pages: string[] = [];
    let next: string | null = path;
    while (next) {
      if (pages.length >= maxPages) return { pages, capped: true };
      exportStatus.textContent = `Exporting: page ${pages.length + 1}…`;
      // api.raw rather than api.blob: the same request with the token, and the Link header too.
      const res: Response = await api.raw("GET", next, undefined, accept, {
        onRetry: (waitMs) => { exportStatus.textContent = `Exporting: rate-limited, retrying in ${Math.ceil(waitMs / 1000)} s…`; },
      });
      pages.push(await res.text());
      if (disposed) return { pages, capped: false };
      next = nextLink(res.headers.get("Link"));
    }
    return { pages, capped: false };
  };

  // Downloads the window: GeoJSON from the track list, CSV (every point) and MOT from the bulk query.
  const exportTracks = async (format: "geojson" | "csv" | "mot", button: HTMLButtonElement) => {
    const w = readWindow();
    if (!w) return;
    showError("");
    button.disabled = true;
    try {
      let blob: Blob;
      let note = "";
      if (format === "geojson") {
        const { pages, capped } = await fetchPages(`/api/v1/tracks?${windowQuery(w)}&limit=${EXPORT_PAGE_LIMIT}&format=geojson`,
          "application/geo+json", EXPORT_MAX_TRACKS / EXPORT_PAGE_LIMIT);
        const collections = pages.map((p) => JSON.parse(p) as FeatureCollection);
        const merged = collections[0];
        merged.features = collections.flatMap((c) => c.features);
        blob = new Blob([JSON.stringify(merged)], { type: "application/geo+json" });
        note = `, ${merged.features.length} tracks`;
        if (capped) notify(`The GeoJSON export stops after ${EXPORT_MAX_TRACKS} tracks; choose a shorter window for the rest, or export CSV.`);
      } else if (format === "csv") {
        const { pages } = await fetchPages(`/api/v1/tracks/points?${windowQuery(w)}&step_ms=0&limit=100000&format=csv`, "text/csv", Infinity);
        const header = firstLine(pages[0]);
        blob = new Blob([pages[0], ...pages.slice(1).map((p) => (firstLine(p) === header ? afterFirstLine(p) : p))], { type: "text/csv" });
      } else {
        const { pages } = await fetchPages(`/api/v1/tracks/points?${windowQuery(w)}&limit=100000&format=mot`, "text/csv", Infinity);
        blob = new Blob(pages, { type: "text/csv" });
      }
      if (disposed) return;
      saveBlob(blob, `campos-tracks-${w.from}-${w.to}.${format === "mot" ? "mot.txt" : format}`);
      exportStatus.textContent = `Saved${note}.`;
    } catch (e) {
      if (disposed) return;
      exportStatus.textContent = "";
      showError(`The ${format === "geojson" ? "GeoJSON" : format.toUpperCase()} export failed: ${errorText(e)}.`);
    } finally {
      button.disabled = false;
    }
  };

  // ---- wiring ----
  loadButton.addEventListener("click", () => void load());
  fromInput.addEventListener("keydown", (ev) => { if (ev.key === "Enter") void load(); });
  toInput.addEventListener("keydown", (ev) => { if (ev.key === "Enter") void load(); });
  slider.addEventListener("input", () => {
    if (result) seek(result.from + Number(slider.value));
  });
  playButton.addEventListener("click", () => (timer === undefined ? play() : pause()));
  geojsonButton.addEventListener("click", () => void exportTracks("geojson", geojsonButton));
  csvButton.addEventListener("click", () => void exportTracks("csv", csvButton));
  motButton.addEventListener("click", () => void exportTracks("mot", motButton));
  heatToggle.addEventListener("change", drawHeat);
  world.map.on("click", pick);

  fillCameras();
  cameraCache.refresh().then(() => {
    if (disposed) return;
    fillCameras();
    renderList();  // camera names may have arrived
    renderSummary();
  }, (e) => notify(`Cannot read the cameras: ${errorText(e)}`, "error"));

  // #/history/<from ms>/<to ms>: that window, loaded at once.
  const fromParam = Number(params[0]), toParam = Number(params[1]);
  if (params.length >= 2 && Number.isFinite(fromParam) && Number.isFinite(toParam) && fromParam < toParam) {
    fromInput.value = toLocalInput(fromParam);
    toInput.value = toLocalInput(toParam);
    void load();
  }

  return () => {
    disposed = true;
    generation++;
    pause();
    resize.disconnect();
    world.remove();
  };
};
