// The history view: every stored track of a time window, read with the bulk query
// GET /api/v1/tracks/points (pages of points, decimated by the server for long windows), drawn
// as each page arrives. Every track is a faint line in its colour (on a canvas of the view's own,
// each page drawn once as it comes, so a day of tracks stays fast); a heatmap layer shows where targets spent
// their time; a replay slider (with play at 1x, 4x or 16x) shows the targets alive at its time as
// dots with their id and the last 10 s of trail; the side lists the tracks (click one, or a line
// on the map, to highlight it) and exports the window as GeoJSON, CSV or MOTChallenge rows. Lines
// and dots say each track's class by colour (classes.ts); the classes shown are a filter of the
// query (class=, so the exports follow it), kept across visits.
// Route: #/history or #/history/<from ms>/<to ms> (the latter loads at once).
//
// The view composes its parts (history/): the loaded window they share (tracks.ts), the faint
// lines (faint_lines.ts), the heatmap (heatmap.ts), the track list and highlight (track_list.ts),
// the replay (replay.ts) and the export (track_export.ts); the window inputs, the load and its
// progress are here.
import { api } from "../api";
import { cameraCache } from "../cameras_cache";
import { ClassFilter } from "../classes";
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
const CLASSES_KEY = "campos.history.classes";

// Thrown inside a load that a newer load (or leaving the view) made pointless.
class Superseded extends Error {}

export const historyView: View = (root, params) => new HistoryPage(root, params).unmount;

// One history page: it owns the window inputs, the load (one at a time: a newer load or leaving
// the view stops the one running), its progress and summary, and the parts it composes over the
// loaded window they share. Runs on the page's (only) thread; unmount() stops it all.
class HistoryPage {
  // ---- the page: its frame first, so that the map is made at its size; the parts fill it ----
  private readonly now = Date.now();
  private readonly fromInput = h("input", { type: "datetime-local", id: "history-from", step: 1, value: toLocalInput(this.now - DEFAULT_WINDOW_MS) });
  private readonly toInput = h("input", { type: "datetime-local", id: "history-to", step: 1, value: toLocalInput(this.now) });
  private readonly cameraSelect = h("select", { id: "history-camera" }, h("option", { value: "" }, "all cameras"));
  private readonly loadButton = h("button", { id: "history-load", class: "primary", type: "button" }, "Load");
  // A change of the classes shown loads the window again (the server filters), once one is loaded.
  private readonly classFilter = new ClassFilter(CLASSES_KEY, "history", () => {
    if (this.data.result) void this.load();
  });
  private readonly quick = h("div", { class: "toolbar history-quick" }, ...([
    ["last 5 min", 5 * 60_000], ["15 min", 15 * 60_000], ["1 h", 3_600_000], ["24 h", 86_400_000],
  ] as [string, number][]).map(([label, span]) =>
    h("button", { type: "button", "data-span-ms": span, title: `The last ${duration(span)}, loaded at once`, onclick: () => this.quickWindow(span) }, label)));
  private readonly progressBar = h("progress", { id: "history-progress-bar", max: 1, value: 0, hidden: true });
  private readonly progress = h("p", { id: "history-progress", class: "muted small", "aria-live": "polite" });
  private readonly errorEl = h("p", { id: "history-error", class: "err", role: "alert", hidden: true });
  private readonly summaryEl = h("p", { id: "history-summary", class: "small" }, "Choose a window and press Load.");
  private readonly mapEl = h("div", { class: "map", id: "history-map", "aria-label": "Map of the stored tracks, metres" });
  private readonly main = h("div", { class: "history-main" }, this.mapEl);
  private readonly side = h("aside", { class: "side history-side" });

  // ---- the map and the parts, their layers in drawing order ----
  // (made in the constructor, once the frame is in the page)
  private readonly world: WorldMap;
  private readonly data = new LoadedWindow();
  private generation = 0;        // counts loads; a load whose number is stale stops
  private disposed = false;
  private readonly heatmap: Heatmap;
  private readonly lines: FaintLines;
  private readonly list: TrackList;
  private readonly replay: Replay;
  private readonly resize = new ResizeObserver(() => this.world.map.invalidateSize());

  // Shows an error in words, or hides the error line when text is empty.
  private readonly showError = (text: string) => {
    this.errorEl.textContent = text;
    this.errorEl.hidden = text === "";
  };

  // The window of the inputs, or null (with the reason shown) when they do not make one.
  private readonly readWindow = (): TimeWindow | null => {
    const from = fromLocalInput(this.fromInput.value), to = fromLocalInput(this.toInput.value);
    if (from === null) {
      this.showError("The start time is not a complete date and time.");
      return null;
    }
    if (to === null) {
      this.showError("The end time is not a complete date and time.");
      return null;
    }
    if (from >= to) {
      this.showError("The start time must be before the end time.");
      return null;
    }
    if (this.classFilter.shown.length === 0) {
      this.showError("Choose at least one class to show.");
      return null;
    }
    return { from, to, camera: this.cameraSelect.value ? Number(this.cameraSelect.value) : null,
      classes: this.classFilter.all ? null : this.classFilter.shown };
  };

  // Fills the camera filter from the camera cache, keeping the choice.
  private readonly fillCameras = () => {
    const chosen = this.cameraSelect.value;
    clear(this.cameraSelect);
    append(this.cameraSelect, h("option", { value: "" }, "all cameras"));
    for (const c of cameraCache.cameras) append(this.cameraSelect, h("option", { value: c.id }, `${c.name} (#${c.id})`));
    this.cameraSelect.value = cameraCache.cameras.some((c) => String(c.id) === chosen) ? chosen : "";
  };

  // A 429's wait, shown where the load's progress is.
  private readonly retryNote = (what: string) => (waitMs: number, attempt: number) => {
    if (this.disposed) return;
    this.progress.textContent = `${what}: the server is rate-limiting this browser; retrying in ${Math.ceil(waitMs / 1000)} s (attempt ${attempt + 1})…`;
    this.progress.dataset.retrying = String(attempt);
  };

  private readonly exporter = new TrackExport(this.readWindow, this.showError, () => this.disposed);

  // ---- loading ----

  // Reads the window page after page, drawing each as it comes; on failure shows why.
  private readonly load = async () => {
    const w = this.readWindow();
    if (!w) return;
    const gen = ++this.generation;
    const check = () => {
      if (this.disposed || gen !== this.generation) throw new Superseded();
    };
    const started = performance.now();
    this.showError("");
    this.summaryEl.dataset.state = "loading";
    delete this.summaryEl.dataset.firstPaintMs;
    delete this.summaryEl.dataset.loadedMs;
    delete this.progress.dataset.retrying;
    this.progress.textContent = "Reading the tracks…";
    this.progressBar.hidden = false;
    this.progressBar.value = 0;
    this.replay.pause();
    const r: LoadResult = { from: w.from, to: w.to, camera: w.camera, classes: w.classes, step: 0, tracks: [], points: 0, first: NaN, last: NaN, complete: false };
    this.clearResult(r);
    let next: string | null = null, pages = 0, fitted = false;
    // One page's request; the next one is asked for as soon as this one's headers are in (its
    // Link header has the cursor), so the server reads page k + 1 while this page is parsed and drawn.
    const request = (limit: number, cursor: string | null): Promise<Response> => {
      let path = `/api/v1/tracks/points?${windowQuery(w)}&limit=${limit}`;
      if (cursor) path += `&cursor=${encodeURIComponent(cursor)}`;
      return api.raw("GET", path, undefined, "application/json", { onRetry: this.retryNote("Reading the tracks") });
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
        delete this.progress.dataset.retrying;
        r.step = page.step_ms;
        this.lines.add(this.data.ingest(page));
        pages++;
        next = page.next_cursor;
        if (next && !pending) pending = request(PAGE_POINTS, next);  // (no Link header: from the body)
        // Tracks come by id, which grows with their start: the last one's start says how far.
        const reached = r.tracks.length ? r.tracks[r.tracks.length - 1].t[0] : w.to;
        const fraction = next ? Math.min(0.99, Math.max(0, (reached - w.from) / (w.to - w.from))) : 1;
        this.progressBar.value = fraction;
        this.progress.textContent = `Reading the tracks: ${r.tracks.length} tracks, ${r.points} points (${Math.round(fraction * 100)} % of the window)…`;
        if (!fitted && r.tracks.length > 0) {
          this.fitAll(r);
          fitted = true;
        }
        this.renderSummary();
        if (this.heatmap.on && performance.now() - this.heatmap.drawnAt > HEAT_REFRESH_MS) this.heatmap.draw(r);
        if (pages === 1) {
          // The first paint: once the browser has drawn the first page.
          await new Promise((resolve) => requestAnimationFrame(() => resolve(null)));
          this.summaryEl.dataset.firstPaintMs = String(Math.round(performance.now() - started));
        }
      } while (next);
      r.complete = true;
      this.fitAll(r);
      this.finish(r);
      this.progress.textContent = "";
      this.progressBar.hidden = true;
      this.summaryEl.dataset.state = "done";
      await new Promise((resolve) => requestAnimationFrame(() => resolve(null)));
      this.summaryEl.dataset.loadedMs = String(Math.round(performance.now() - started));
    } catch (e) {
      if (e instanceof Superseded || this.disposed || gen !== this.generation) return;  // a newer load owns the page
      this.progress.textContent = "";
      this.progressBar.hidden = true;
      this.summaryEl.dataset.state = "error";
      this.finish(r);
      this.showError(`The tracks could not all be loaded: ${errorText(e)}.${r.tracks.length ? ` The ${r.tracks.length} tracks read before stay shown.` : ""}`);
    }
  };

  // Sets the window to the last span ms up to now and loads it.
  private readonly quickWindow = (span: number) => {
    const end = Date.now();
    this.fromInput.value = toLocalInput(end - span);
    this.toInput.value = toLocalInput(end);
    void this.load();
  };
  // ---- showing a result ----

  // Removes what a previous load drew; r (the load starting) becomes the result.
  private readonly clearResult = (r: LoadResult) => {
    this.data.reset(r);
    this.list.clear();
    this.lines.clear();
    this.replay.clear();
    this.heatmap.clear();
  };

  // Fits the map to every loaded point.
  private readonly fitAll = (r: LoadResult) => {
    const [minX, minY, maxX, maxY] = boundsOf(r.tracks);
    if (Number.isFinite(minX)) this.world.fitWorld(minX, minY, maxX, maxY);
  };

  // Once the pages are in (or the load stopped): list, summary, slider, heatmap.
  private readonly finish = (r: LoadResult) => {
    this.list.render();
    this.renderSummary();
    if (this.heatmap.on) this.heatmap.draw(this.data.result);
    this.replay.open(r);
  };

  // The summary line: tracks, points, the window, the decimation and the span of the points.
  private readonly renderSummary = () => {
    const r = this.data.result;
    if (!r) return;
    const multiDay = localDate(r.from) !== localDate(r.to);
    clear(this.summaryEl);
    append(this.summaryEl,
      h("b", {}, `${r.tracks.length} tracks, ${r.points} points`),
      ` in ${localTime(r.from, true)} – ${localTime(r.to, multiDay)} (${duration(r.to - r.from)})`,
      r.camera !== null ? ` seen by ${cameraCache.name(r.camera)}` : "",
      r.classes !== null ? ` (classes: ${r.classes.join(", ")})` : "",
      ". ",
      Number.isFinite(r.first)
        ? `Points from ${localTime(r.first, multiDay)} to ${localTime(r.last, multiDay)} (${duration(r.last - r.first)}).`
        : "No point in this window.",
      r.step > 0 ? ` At most one point per track every ${r.step >= 2000 ? `${(r.step / 1000).toFixed(r.step % 1000 ? 1 : 0)} s` : `${r.step} ms`} (the server decimates long windows), with each track's first and last.` : "");
    this.summaryEl.dataset.tracks = String(r.tracks.length);
    this.summaryEl.dataset.points = String(r.points);
    this.summaryEl.dataset.from = String(r.from);
    this.summaryEl.dataset.to = String(r.to);
    this.summaryEl.dataset.step = String(r.step);
  };

  // At unmount: the load stops, the replay pauses, the map goes.
  readonly unmount = () => {
    this.disposed = true;
    this.generation++;
    this.replay.pause();
    this.resize.disconnect();
    this.world.remove();
  };

  constructor(root: HTMLElement, params: string[]) {
    append(root, h("div", { class: "split" }, this.main, this.side));
    this.world = new WorldMap(this.mapEl, loadSite());
    this.heatmap = new Heatmap(this.world);
    this.lines = new FaintLines((x, y) => this.world.ll(x, y)).addTo(this.world.map) as FaintLines;
    this.list = new TrackList(this.data, this.world);
    this.replay = new Replay(this.data, this.world, (id) => this.list.select(id, true));
    this.resize.observe(this.mapEl);

    append(this.main, this.replay.bar);
    append(this.side,
      h("h2", {}, "Time window"),
      h("label", {}, "From (local time)", this.fromInput),
      h("label", {}, "To (local time)", this.toInput),
      this.quick,
      h("label", {}, "Camera", this.cameraSelect),
      this.classFilter.el,
      h("div", { class: "toolbar" }, this.loadButton),
      this.progressBar,
      this.progress,
      this.errorEl,
      this.summaryEl,
      h("label", { class: "history-heat-toggle" }, this.heatmap.toggle, " Heatmap of occupancy"),
      this.heatmap.legend);
    this.exporter.appendTo(this.side);
    append(this.side,
      h("h2", {}, "Tracks"),
      this.list.list,
      this.list.note,
      h("p", { class: "muted small" }, "Faint lines: each track in the window, in its class's colour (an unknown class: its own hue); dots: the targets at the replay time with the last 10 s of their path. Click a track, here or on the map, to highlight it."));

    // ---- wiring ----
    this.loadButton.addEventListener("click", () => void this.load());
    this.fromInput.addEventListener("keydown", (ev) => { if (ev.key === "Enter") void this.load(); });
    this.toInput.addEventListener("keydown", (ev) => { if (ev.key === "Enter") void this.load(); });
    this.heatmap.toggle.addEventListener("change", () => this.heatmap.draw(this.data.result));
    this.world.map.on("click", (ev) => this.list.pick(ev));

    this.fillCameras();
    cameraCache.refresh().then(() => {
      if (this.disposed) return;
      this.fillCameras();
      this.list.render();  // camera names may have arrived
      this.renderSummary();
    }, (e) => notify(`Cannot read the cameras: ${errorText(e)}`, "error"));

    // #/history/<from ms>/<to ms>: that window, loaded at once.
    const fromParam = Number(params[0]), toParam = Number(params[1]);
    if (params.length >= 2 && Number.isFinite(fromParam) && Number.isFinite(toParam) && fromParam < toParam) {
      this.fromInput.value = toLocalInput(fromParam);
      this.toInput.value = toLocalInput(toParam);
      void this.load();
    }
  }
}
