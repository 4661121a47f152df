// The history view's export: the window's tracks downloaded as GeoJSON (from the track list),
// CSV (every stored point) or MOTChallenge rows (from the bulk query).
import { api } from "../../api";
import { append, h, notify, errorText } from "../../ui";
import { nextLink, windowQuery, type TimeWindow } from "./tracks";

const EXPORT_PAGE_LIMIT = 1000; // tracks per page of the GeoJSON export (the list's maximum)
const EXPORT_MAX_TRACKS = 5000; // the GeoJSON export stops after this many tracks
const EXPORT_POINTS = 10000;   // the server's points per track in a GeoJSON export

// A GeoJSON FeatureCollection as the export gives it; only features is touched.
interface FeatureCollection { type: string; features: unknown[]; [key: string]: unknown }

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

// The export's buttons, its status line and its note. It owns the downloads it runs (each
// button disabled while its own runs). Runs on the page's (only) thread.
export class TrackExport {
  private readonly geojsonButton = h("button", { type: "button", id: "history-geojson", title: "Download the window's tracks as GeoJSON" }, "GeoJSON");
  private readonly csvButton = h("button", { type: "button", id: "history-csv", title: "Download every point of the window as CSV" }, "CSV");
  private readonly motButton = h("button", { type: "button", id: "history-mot", title: "Download the window as MOTChallenge rows (world coordinates, 10 frames a second)" }, "MOT");
  private readonly status = h("span", { id: "history-export-status", class: "muted small", "aria-live": "polite" });

  // readWindow: the window of the inputs, or null (having shown why); showError: the view's error
  // line ("" hides it); disposed: the view is gone.
  constructor(private readonly readWindow: () => TimeWindow | null, private readonly showError: (text: string) => void,
              private readonly disposed: () => boolean) {
    this.geojsonButton.addEventListener("click", () => void this.exportTracks("geojson", this.geojsonButton));
    this.csvButton.addEventListener("click", () => void this.exportTracks("csv", this.csvButton));
    this.motButton.addEventListener("click", () => void this.exportTracks("mot", this.motButton));
  }

  // Appends its heading, buttons and note to the side.
  appendTo(side: HTMLElement): void {
    append(side,
      h("h2", {}, "Export"),
      h("div", { class: "toolbar" }, this.geojsonButton, this.csvButton, this.motButton, this.status),
      h("p", { class: "muted small" },
        `GeoJSON: the window's tracks as the server exports them (at most ${EXPORT_POINTS} points per track, up to ${EXPORT_MAX_TRACKS} tracks). `,
        "CSV: every stored point of the window. MOT: MOTChallenge rows frame,id,-1,-1,-1,-1,1,x,y,0,class in world coordinates, ",
        "frames of 100 ms from the window's start. Coordinates are metres in the site's world frame."));
  }

  // Fetches `path` and the pages its Link headers point to, at most maxPages; their texts.
  private async fetchPages(path: string, accept: string, maxPages: number): Promise<{ pages: string[]; capped: boolean }> {
    const pages: string[] = [];
    let next: string | null = path;
    while (next) {
      if (pages.length >= maxPages) return { pages, capped: true };
      this.status.textContent = `Exporting: page ${pages.length + 1}…`;
      // api.raw rather than api.blob: the same request with the token, and the Link header too.
      const res: Response = await api.raw("GET", next, undefined, accept, {
        onRetry: (waitMs) => { this.status.textContent = `Exporting: rate-limited, retrying in ${Math.ceil(waitMs / 1000)} s…`; },
      });
      pages.push(await res.text());
      if (this.disposed()) return { pages, capped: false };
      next = nextLink(res.headers.get("Link"));
    }
    return { pages, capped: false };
  }

  // Downloads the window: GeoJSON from the track list, CSV (every point) and MOT from the bulk query.
  private async exportTracks(format: "geojson" | "csv" | "mot", button: HTMLButtonElement): Promise<void> {
    const w = this.readWindow();
    if (!w) return;
    this.showError("");
    button.disabled = true;
    try {
      let blob: Blob;
      let note = "";
      if (format === "geojson") {
        const { pages, capped } = await this.fetchPages(`/api/v1/tracks?${windowQuery(w)}&limit=${EXPORT_PAGE_LIMIT}&format=geojson`,
          "application/geo+json", EXPORT_MAX_TRACKS / EXPORT_PAGE_LIMIT);
        const collections = pages.map((p) => JSON.parse(p) as FeatureCollection);
        const merged = collections[0];
        merged.features = collections.flatMap((c) => c.features);
        blob = new Blob([JSON.stringify(merged)], { type: "application/geo+json" });
        note = `, ${merged.features.length} tracks`;
        if (capped) notify(`The GeoJSON export stops after ${EXPORT_MAX_TRACKS} tracks; choose a shorter window for the rest, or export CSV.`);
      } else if (format === "csv") {
        const { pages } = await this.fetchPages(`/api/v1/tracks/points?${windowQuery(w)}&step_ms=0&limit=100000&format=csv`, "text/csv", Infinity);
        const header = firstLine(pages[0]);
        blob = new Blob([pages[0], ...pages.slice(1).map((p) => (firstLine(p) === header ? afterFirstLine(p) : p))], { type: "text/csv" });
      } else {
        const { pages } = await this.fetchPages(`/api/v1/tracks/points?${windowQuery(w)}&limit=100000&format=mot`, "text/csv", Infinity);
        blob = new Blob(pages, { type: "text/csv" });
      }
      if (this.disposed()) return;
      saveBlob(blob, `campos-tracks-${w.from}-${w.to}.${format === "mot" ? "mot.txt" : format}`);
      this.status.textContent = `Saved${note}.`;
    } catch (e) {
      if (this.disposed()) return;
      this.status.textContent = "";
      this.showError(`The ${format === "geojson" ? "GeoJSON" : format.toUpperCase()} export failed: ${errorText(e)}.`);
    } finally {
      button.disabled = false;
    }
  }
}
