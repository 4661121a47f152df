// The history view: every stored track of a time window, read with the bulk query
// GET /api/v1/tracks/points (pages of points, decimated by the server for long windows), drawn
// as each page arrives. Every track is a faint line in its colour (on a canvas of the view's own,
// each page drawn once as it comes, so a day of tracks stays fast); a heatmap layer shows where targets spent
// their time; a replay slider (with play at 1x, 4x or 16x) shows the targets alive at its time as
// dots with their id and the last 10 s of trail; the side lists the tracks (click one, or a line
// on the map, to highlight it) and exports the window as GeoJSON, CSV or MOTChallenge rows.
// Route: #/history or #/history/<from ms>/<to ms> (the latter loads at once).
//
// The view composes its parts (history/): the loaded window they share (tracks.ts), the faint
// lines (faint_lines.ts), the heatmap (heatmap.ts), the track list and highlight (track_list.ts),
// the replay (replay.ts) and the export (track_export.ts); the window inputs, the load and its
// progress are here.
import { api } from "../api";
import { cameraCache } from "../cameras_cache";
import { loadSite } from "../site";
import { append, clear, errorText, h, notify } from "../ui";
import { WorldMap } from "../worldmap";
import { FaintLines } from "./history/faint_lines";
import { Heatmap } from "./history/heatmap";
import { Replay } from "./history/replay";
import { TrackExport } from "./history/track_export";
import { TrackList } from "./history/track_list";
import {
  boundsOf, duration, fromLocalInput, localDate, localTime, LoadedWindow, nextLink, toLocalInput, windowQuery,
  type LoadResult, type PointsPage, type TimeWindow,
} from "./history/tracks";
import type { View } from "./view";

const PAGE_POINTS = 20000;     // points per page of the bulk query (its default)
const FIRST_PAGE_POINTS = 5000; // a smaller first page: the first paint comes sooner
const DEFAULT_WINDOW_MS = 15 * 60_000;
const HEAT_REFRESH_MS = 1000;  // while loading, the heatmap is redrawn at most this often

// Thrown inside a load that a newer load (or leaving the view) made pointless.
class Superseded extends Error {}

export const historyView: View = (root, params) => {
  // ---- the page: its frame first, so that the map is made at its size; the parts fill it ----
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
  const mapEl = h("div", { class: "map", id: "history-map", "aria-label": "Map of the stored tracks, metres" });
  const main = h("div", { class: "history-main" }, mapEl);
  const side = h("aside", { class: "side history-side" });
  append(root, h("div", { class: "split" }, main, side));

  // ---- the map and the parts, their layers in drawing order ----
  const world = new WorldMap(mapEl, loadSite());
  const data = new LoadedWindow();
  let generation = 0;        // counts loads; a load whose number is stale stops
  let disposed = false;
  const heatmap = new Heatmap(world);
  const lines = new FaintLines((x, y) => world.ll(x, y)).addTo(world.map) as FaintLines;
  const list = new TrackList(data, world);
  const replay = new Replay(data, world, (id) => list.select(id, true));
  const resize = new ResizeObserver(() => world.map.invalidateSize());
  resize.observe(mapEl);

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

  const exporter = new TrackExport(readWindow, showError, () => disposed);

  append(main, replay.bar);
  append(side,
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
    h("label", { class: "history-heat-toggle" }, heatmap.toggle, " Heatmap of occupancy"),
    heatmap.legend);
  exporter.appendTo(side);
  append(side,
    h("h2", {}, "Tracks"),
    list.list,
    list.note,
    h("p", { class: "muted small" }, "Faint lines: each track in the window; dots: the targets at the replay time with the last 10 s of their path. Click a track, here or on the map, to highlight it."));

  // ---- loading ----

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
    replay.pause();
    const r: LoadResult = { from: w.from, to: w.to, camera: w.camera, step: 0, tracks: [], points: 0, first: NaN, last: NaN, complete: false };
    clearResult(r);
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
        lines.add(data.ingest(page));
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
        if (heatmap.on && performance.now() - heatmap.drawnAt > HEAT_REFRESH_MS) heatmap.draw(r);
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

  // Removes what a previous load drew; r (the load starting) becomes the result.
  const clearResult = (r: LoadResult) => {
    data.reset(r);
    list.clear();
    lines.clear();
    replay.clear();
    heatmap.clear();
  };

  // Fits the map to every loaded point.
  const fitAll = (r: LoadResult) => {
    const [minX, minY, maxX, maxY] = boundsOf(r.tracks);
    if (Number.isFinite(minX)) world.fitWorld(minX, minY, maxX, maxY);
  };

  // Once the pages are in (or the load stopped): list, summary, slider, heatmap.
  const finish = (r: LoadResult) => {
    list.render();
    renderSummary();
    if (heatmap.on) heatmap.draw(data.result);
    replay.open(r);
  };

  // The summary line: tracks, points, the window, the decimation and the span of the points.
  const renderSummary = () => {
    const r = data.result;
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

  // ---- wiring ----
  loadButton.addEventListener("click", () => void load());
  fromInput.addEventListener("keydown", (ev) => { if (ev.key === "Enter") void load(); });
  toInput.addEventListener("keydown", (ev) => { if (ev.key === "Enter") void load(); });
  heatmap.toggle.addEventListener("change", () => heatmap.draw(data.result));
  world.map.on("click", (ev) => list.pick(ev));

  fillCameras();
  cameraCache.refresh().then(() => {
    if (disposed) return;
    fillCameras();
    list.render();  // camera names may have arrived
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
    replay.pause();
    resize.disconnect();
    world.remove();
  };
};
