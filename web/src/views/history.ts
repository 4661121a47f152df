// The history view: the stored tracks of a time window, read from /api/v1/tracks. Every track is
// drawn on the map as a faint line in its colour; a replay slider (with play at 1x, 4x or 16x)
// shows the targets alive at its time as dots with their id and the last 10 s of trail; the side
// lists the tracks (click one to highlight it and fit the map to it) and exports the window as
// GeoJSON or CSV. Route: #/history or #/history/<from ms>/<to ms> (the latter loads at once).
import L from "leaflet";
import { api, ApiError } from "../api";
import { cameraCache } from "../cameras_cache";
import { loadSite } from "../site";
import type { TrackDetail, TrackList, TrackSummary } from "../types";
import { append, clear, errorText, h, idColour, notify } from "../ui";
import { WorldMap } from "../worldmap";
import type { View } from "./view";

const PAGE_LIMIT = 1000;       // tracks per list page (the server's maximum)
const MAX_TRACKS = 5000;       // a load (and an export) stops after this many tracks
const MAX_POINTS = 20000;      // points read per track
const IN_FLIGHT = 6;           // track requests at once
const EXPORT_POINTS = 10000;   // the server's points per track in an export
const TRAIL_MS = 10_000;       // the strong trail behind a replayed target
const TICK_MS = 100;           // the replay's timer period
const SLIDER_STEP_MS = 100;    // the slider's resolution
const DEFAULT_WINDOW_MS = 15 * 60_000;
const MIN_FIT_M = 6;            // the smallest extent the map fits to a track

const FAINT: L.PathOptions = { weight: 1.5, opacity: 0.35 };
const HIGHLIGHT: L.PathOptions = { weight: 4, opacity: 0.95 };

// One track as loaded: its summary and its points in the window, as columns of numbers.
interface LoadedTrack {
  summary: TrackSummary;
  t: Float64Array;  // Unix ms, ascending
  x: Float64Array;  // metres
  y: Float64Array;
  truncated: boolean;
  bbox: [number, number, number, number] | null;  // of the loaded points; null without points
}

// What a successful load gives: the window asked for and the tracks found in it.
interface LoadResult {
  from: number;
  to: number;
  camera: number | null;
  tracks: LoadedTrack[];
  points: number;
  capped: boolean;    // more than MAX_TRACKS matched
  missing: number;    // listed but removed before their points were read
  first: number;      // the earliest and latest point, NaN when there is none
  last: number;
}

// The window of the inputs, checked.
interface TimeWindow { from: number; to: number; camera: number | null }

// A GeoJSON FeatureCollection as the export gives it; only features is touched.
interface FeatureCollection { type: string; features: unknown[]; [key: string]: unknown }

// Thrown inside a load that a newer load (or leaving the view) made pointless.
class Superseded extends Error {}

// One load: its number, and whether one of its requests failed (its other requests then stop).
interface LoadTicket { gen: number; failed: boolean }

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
function lastAtOrBefore(times: Float64Array, t: number): number {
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

// A track's detail as columns, its points in time order.
function toLoaded(summary: TrackSummary, detail: TrackDetail): LoadedTrack {
  const pts = detail.points
    .map((p) => ({ t: Date.parse(p.t), x: p.x, y: p.y }))
    .filter((p) => Number.isFinite(p.t) && Number.isFinite(p.x) && Number.isFinite(p.y))
    .sort((p, q) => p.t - q.t);
  const t = new Float64Array(pts.length), x = new Float64Array(pts.length), y = new Float64Array(pts.length);
  let minX = Infinity, minY = Infinity, maxX = -Infinity, maxY = -Infinity;
  pts.forEach((p, i) => {
    t[i] = p.t;
    x[i] = p.x;
    y[i] = p.y;
    minX = Math.min(minX, p.x);
    minY = Math.min(minY, p.y);
    maxX = Math.max(maxX, p.x);
    maxY = Math.max(maxY, p.y);
  });
  return { summary, t, x, y, truncated: detail.truncated, bbox: pts.length > 0 ? [minX, minY, maxX, maxY] : null };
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
  const progress = h("p", { id: "history-progress", class: "muted small", "aria-live": "polite" });
  const errorEl = h("p", { id: "history-error", class: "err", role: "alert", hidden: true });
  const summaryEl = h("p", { id: "history-summary", class: "small" }, "Choose a window and press Load.");
  const trackList = h("ul", { class: "target-list history-tracks", id: "history-tracks" });
  const geojsonButton = h("button", { type: "button", id: "history-geojson", title: "Download the window's tracks as GeoJSON" }, "GeoJSON");
  const csvButton = h("button", { type: "button", id: "history-csv", title: "Download the window's points as CSV" }, "CSV");
  const exportStatus = h("span", { id: "history-export-status", class: "muted small", "aria-live": "polite" });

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
    progress,
    errorEl,
    summaryEl,
    h("h2", {}, "Export"),
    h("div", { class: "toolbar" }, geojsonButton, csvButton, exportStatus),
    h("p", { class: "muted small" },
      `The window's tracks as the server exports them: at most ${EXPORT_POINTS} points per track (the server's limit), `,
      `${PAGE_LIMIT} tracks per page; following pages (the Link header) are fetched and joined, up to ${MAX_TRACKS} tracks. `,
      "Coordinates are metres in the site's world frame."),
    h("h2", {}, "Tracks"),
    trackList,
    h("p", { class: "muted small" }, "Faint lines: each track in the window; dots: the targets at the replay time with the last 10 s of their path. Click a track to highlight it."));
  append(root, h("div", { class: "split" }, h("div", { class: "history-main" }, mapEl, replayBar), side));

  // ---- the map ----
  const world = new WorldMap(mapEl, loadSite());
  const canvas = L.canvas({ tolerance: 4 });
  const lines = L.layerGroup().addTo(world.map);
  const trails = L.layerGroup().addTo(world.map);
  const dots = L.layerGroup().addTo(world.map);
  const lineOf = new Map<number, L.Path>();
  const itemOf = new Map<number, HTMLLIElement>();
  const shown = new Map<number, { dot: L.CircleMarker; trail: L.Polyline }>();
  const resize = new ResizeObserver(() => world.map.invalidateSize());
  resize.observe(mapEl);

  let result: LoadResult | null = null;
  let selected: number | null = null;
  let cursor = 0;            // the replay time, Unix ms
  let timer: number | undefined;
  let lastTick = 0;
  let generation = 0;        // counts loads; a load whose number is stale stops
  let disposed = false;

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

  // ---- loading ----

  // Throws Superseded when a newer load started, the view went or a sibling request failed.
  const check = (ticket: LoadTicket) => {
    if (disposed || ticket.gen !== generation || ticket.failed) throw new Superseded();
  };

  // Every track of the window, page after page, up to MAX_TRACKS.
  const listTracks = async (w: TimeWindow, ticket: LoadTicket): Promise<{ tracks: TrackSummary[]; capped: boolean }> => {
    const tracks: TrackSummary[] = [];
    let next: string | null | undefined = null;
    do {
      let path = `/api/v1/tracks?${windowQuery(w)}&limit=${PAGE_LIMIT}`;
      if (next) path += `&cursor=${encodeURIComponent(next)}`;
      const page: TrackList = await api.get<TrackList>(path);
      check(ticket);
      tracks.push(...page.tracks);
      next = page.next_cursor;
      progress.textContent = `Listing the tracks: ${tracks.length} so far…`;
      if (tracks.length >= MAX_TRACKS) {
        const capped = tracks.length > MAX_TRACKS || Boolean(next);
        return { tracks: tracks.slice(0, MAX_TRACKS), capped };
      }
    } while (next);
    return { tracks, capped: false };
  };

  // The points of each track in the window, IN_FLIGHT requests at a time; tracks removed meanwhile
  // are left out and counted.
  const readPoints = async (w: TimeWindow, summaries: TrackSummary[], ticket: LoadTicket): Promise<{ tracks: LoadedTrack[]; missing: number }> => {
    const loaded: (LoadedTrack | null)[] = new Array<LoadedTrack | null>(summaries.length).fill(null);
    let nextIndex = 0, done = 0, missing = 0;
    const worker = async () => {
      while (nextIndex < summaries.length) {
        const i = nextIndex++;
        const s = summaries[i];
        try {
          const detail = await api.get<TrackDetail>(`/api/v1/tracks/${s.id}?from=${w.from}&to=${w.to}&max_points=${MAX_POINTS}`);
          check(ticket);
          loaded[i] = toLoaded(s, detail);
        } catch (e) {
          if (e instanceof ApiError && e.status === 404) missing++;
          else throw e;
        }
        done++;
        check(ticket);
        progress.textContent = `Reading the points: ${done} of ${summaries.length} tracks…`;
      }
    };
    const workers = Array.from({ length: Math.min(IN_FLIGHT, summaries.length) }, () => worker());
    try {
      await Promise.all(workers);
    } catch (e) {
      // Stop the other workers before reporting: they see the failure and end.
      ticket.failed = true;
      await Promise.allSettled(workers);
      throw e;
    }
    return { tracks: loaded.filter((t): t is LoadedTrack => t !== null), missing };
  };

  // Loads the window of the inputs; on failure shows why and keeps the previous result.
  const load = async () => {
    const w = readWindow();
    if (!w) return;
    const ticket: LoadTicket = { gen: ++generation, failed: false };
    showError("");
    summaryEl.dataset.state = "loading";
    progress.textContent = "Listing the tracks…";
    try {
      const listed = await listTracks(w, ticket);
      const points = await readPoints(w, listed.tracks, ticket);
      check(ticket);
      let first = Infinity, last = -Infinity, total = 0;
      for (const tr of points.tracks) {
        const n = tr.t.length;
        total += n;
        if (n > 0) {
          first = Math.min(first, tr.t[0]);
          last = Math.max(last, tr.t[n - 1]);
        }
      }
      setResult({
        from: w.from, to: w.to, camera: w.camera, tracks: points.tracks, points: total,
        capped: listed.capped, missing: points.missing,
        first: Number.isFinite(first) ? first : NaN, last: Number.isFinite(last) ? last : NaN,
      });
      progress.textContent = "";
      summaryEl.dataset.state = "done";
      if (listed.capped) notify(`More than ${MAX_TRACKS} tracks are in this window: only the first ${MAX_TRACKS} are shown. Choose a shorter window to see the rest.`);
    } catch (e) {
      if (e instanceof Superseded || disposed || ticket.gen !== generation) return;  // a newer load owns the page
      progress.textContent = "";
      summaryEl.dataset.state = "error";
      showError(`The tracks could not be loaded: ${errorText(e)}.${result ? " The previous result stays shown." : ""}`);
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

  // Replaces what is shown by a new result: lines, list, summary, slider.
  const setResult = (r: LoadResult) => {
    pause();
    result = r;
    selected = null;
    lines.clearLayers();
    trails.clearLayers();
    dots.clearLayers();
    lineOf.clear();
    shown.clear();
    let minX = Infinity, minY = Infinity, maxX = -Infinity, maxY = -Infinity;
    for (const tr of r.tracks) {
      if (!tr.bbox) continue;
      const id = tr.summary.id;
      const colour = idColour(id);
      const latlngs = Array.from(tr.t, (_, i) => world.ll(tr.x[i], tr.y[i]));
      const line: L.Path = latlngs.length > 1
        ? L.polyline(latlngs, { ...FAINT, color: colour, renderer: canvas })
        : L.circleMarker(latlngs[0], { ...FAINT, radius: 2, color: colour, renderer: canvas });
      line.on("click", () => select(id, true));
      line.addTo(lines);
      lineOf.set(id, line);
      minX = Math.min(minX, tr.bbox[0]);
      minY = Math.min(minY, tr.bbox[1]);
      maxX = Math.max(maxX, tr.bbox[2]);
      maxY = Math.max(maxY, tr.bbox[3]);
    }
    if (Number.isFinite(minX)) world.fitWorld(minX, minY, maxX, maxY);
    renderList();
    renderSummary();
    const span = Math.ceil((r.to - r.from) / SLIDER_STEP_MS) * SLIDER_STEP_MS;
    slider.max = String(span);
    slider.disabled = false;
    playButton.disabled = false;
    seek(Number.isFinite(r.first) ? r.first : r.from);
  };

  // The summary line: tracks, points, the window and the span of the points.
  const renderSummary = () => {
    const r = result;
    if (!r) return;
    const multiDay = localDate(r.from) !== localDate(r.to);
    const truncated = r.tracks.filter((t) => t.truncated).length;
    clear(summaryEl);
    append(summaryEl,
      h("b", {}, `${r.tracks.length} tracks, ${r.points} points`),
      ` in ${localTime(r.from, true)} – ${localTime(r.to, multiDay)} (${duration(r.to - r.from)})`,
      r.camera !== null ? ` seen by ${cameraCache.name(r.camera)}` : "",
      ". ",
      Number.isFinite(r.first)
        ? `Points from ${localTime(r.first, multiDay)} to ${localTime(r.last, multiDay)} (${duration(r.last - r.first)}).`
        : "No point in this window.",
      r.capped ? h("span", { class: "err" }, ` Only the first ${MAX_TRACKS} tracks are loaded.`) : null,
      truncated > 0 ? ` ${truncated} tracks have more than ${MAX_POINTS} points: only their first ${MAX_POINTS} are shown.` : null,
      r.missing > 0 ? ` ${r.missing} tracks were removed while loading.` : null);
    summaryEl.dataset.tracks = String(r.tracks.length);
    summaryEl.dataset.points = String(r.points);
    summaryEl.dataset.from = String(r.from);
    summaryEl.dataset.to = String(r.to);
  };

  // The side list of the tracks: id, start–end, points, cameras.
  const renderList = () => {
    clear(trackList);
    itemOf.clear();
    const r = result;
    if (!r) return;
    if (r.tracks.length === 0) {
      append(trackList, h("li", { class: "muted" }, "No track in this window."));
      return;
    }
    const multiDay = localDate(r.from) !== localDate(r.to);
    for (const tr of r.tracks) {
      const s = tr.summary;
      const start = Date.parse(s.start), end = Date.parse(s.end ?? s.last);
      const times = Number.isFinite(start) && Number.isFinite(end)
        ? `${localTime(start, multiDay)}–${localTime(end, multiDay && localDate(start) !== localDate(end))}${s.end === null ? " (open)" : ""}`
        : "";
      const pointText = tr.truncated ? `${tr.t.length} of more points` : `${tr.t.length} points`;
      const li = h("li", { "data-track-id": s.id, tabindex: 0, role: "button", title: "Highlight this track and show it" },
        h("span", { class: "dot", style: `background:${idColour(s.id)}` }), " ",
        h("b", {}, `#${s.id}`), " ", times,
        h("div", { class: "muted small" }, pointText,
          s.cameras.length > 0 ? ` · ${s.cameras.map((c) => cameraCache.name(c)).join(", ")}` : ""));
      li.addEventListener("click", () => select(s.id, false));
      li.addEventListener("keydown", (ev) => {
        if (ev.key === "Enter" || ev.key === " ") {
          ev.preventDefault();
          select(s.id, false);
        }
      });
      if (!tr.bbox) li.classList.add("empty");
      trackList.appendChild(li);
      itemOf.set(s.id, li);
    }
  };

  // Highlights a track (or, when it is the highlighted one and chosen in the list, unhighlights
  // it) and fits the map to it; fromMap scrolls the list to it instead of fitting.
  const select = (id: number, fromMap: boolean) => {
    const previous = selected;
    if (previous !== null) {
      lineOf.get(previous)?.setStyle(FAINT);
      itemOf.get(previous)?.classList.remove("selected");
    }
    if (previous === id && !fromMap) {
      selected = null;
      return;
    }
    selected = id;
    const line = lineOf.get(id);
    line?.setStyle(HIGHLIGHT).bringToFront();
    const item = itemOf.get(id);
    item?.classList.add("selected");
    if (fromMap) {
      item?.scrollIntoView({ block: "nearest" });
      return;
    }
    const tr = result?.tracks.find((t) => t.summary.id === id);
    const box = tr?.bbox ?? tr?.summary.bbox;
    if (!box) return;
    // At least MIN_FIT_M across, so that a short track is not shown a few pixels per centimetre.
    const cx = (box[0] + box[2]) / 2, cy = (box[1] + box[3]) / 2;
    const hw = Math.max(box[2] - box[0], MIN_FIT_M) / 2, hh = Math.max(box[3] - box[1], MIN_FIT_M) / 2;
    world.fitWorld(cx - hw, cy - hh, cx + hw, cy + hh);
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
    const alive = new Set<number>();
    for (const tr of r.tracks) {
      if (!aliveAt(tr, t)) continue;
      const id = tr.summary.id;
      alive.add(id);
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
      if (alive.has(id)) continue;
      drawn.dot.remove();
      drawn.trail.remove();
      shown.delete(id);
    }
    countEl.textContent = String(alive.size);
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

  // Downloads the window's tracks in a format, joining the pages the Link header points to.
  const exportTracks = async (format: "geojson" | "csv", button: HTMLButtonElement) => {
    const w = readWindow();
    if (!w) return;
    showError("");
    const accept = format === "geojson" ? "application/geo+json" : "text/csv";
    button.disabled = true;
    try {
      const pages: string[] = [];
      let path: string | null = `/api/v1/tracks?${windowQuery(w)}&limit=${PAGE_LIMIT}&format=${format}`;
      let capped = false;
      while (path) {
        exportStatus.textContent = `Exporting: page ${pages.length + 1}…`;
        // api.raw rather than api.blob: the same request with the token, and the Link header too.
        const res: Response = await api.raw("GET", path, undefined, accept);
        pages.push(await res.text());
        if (disposed) return;
        path = nextLink(res.headers.get("Link"));
        if (path && pages.length * PAGE_LIMIT >= MAX_TRACKS) {
          capped = true;
          break;
        }
      }
      let blob: Blob;
      let features = 0;
      if (format === "geojson") {
        const collections = pages.map((p) => JSON.parse(p) as FeatureCollection);
        const merged = collections[0];
        merged.features = collections.flatMap((c) => c.features);
        features = merged.features.length;
        blob = new Blob([JSON.stringify(merged)], { type: "application/geo+json" });
      } else {
        const header = firstLine(pages[0]);
        const parts = [pages[0], ...pages.slice(1).map((p) => (firstLine(p) === header ? afterFirstLine(p) : p))];
        blob = new Blob(parts, { type: "text/csv" });
      }
      saveBlob(blob, `campos-tracks-${w.from}-${w.to}.${format}`);
      exportStatus.textContent = `Saved ${pages.length} page${pages.length > 1 ? "s" : ""}` +
        (format === "geojson" ? `, ${features} tracks.` : ".");
      if (capped) notify(`The export stops after ${MAX_TRACKS} tracks; choose a shorter window for the rest.`);
    } catch (e) {
      if (disposed) return;
      exportStatus.textContent = "";
      showError(`The ${format === "geojson" ? "GeoJSON" : "CSV"} export failed: ${errorText(e)}.`);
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

  fillCameras();
  cameraCache.refresh().then(() => {
    if (disposed) return;
    fillCameras();
    renderList();  // camera names may have arrived
    renderSummary();
    if (selected !== null) itemOf.get(selected)?.classList.add("selected");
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
