// The history view's track list: the first tracks of the window on the side, and the one
// highlighted (chosen in the list, or by a click on its line or dot on the map).
import L from "leaflet";
import { classChip } from "../../classes";
import { append, clear, h, idColour } from "../../ui";
import { cameraCache } from "../../cameras_cache";
import type { WorldMap } from "../../worldmap";
import { localDate, localTime, type LoadedTrack, type LoadedWindow } from "./tracks";

const LIST_MAX = 300;          // tracks listed on the side (all are drawn)
const MIN_FIT_M = 6;           // the smallest extent the map fits to a track
const PICK_PX = 8;             // a click on the map picks the nearest track this close
const HIGHLIGHT: L.PolylineOptions = { weight: 4, opacity: 0.95, interactive: false };

// The side list of tracks and the highlighted track. It owns the list's items, which track is
// highlighted, and the layer its line is drawn in (added to the map when it is made). Runs on the
// page's (only) thread; reads the loaded window.
export class TrackList {
  readonly list = h("ul", { class: "target-list history-tracks", id: "history-tracks" });
  readonly note = h("p", { id: "history-list-note", class: "muted small" });
  private readonly itemOf = new Map<number, HTMLLIElement>();
  private readonly highlight: L.LayerGroup;
  private readonly renderer = L.canvas({ tolerance: 4 });
  private selected: number | null = null;

  constructor(private readonly data: LoadedWindow, private readonly world: WorldMap) {
    this.highlight = L.layerGroup().addTo(world.map);
  }

  // Forgets the list and the highlight (a new load is starting).
  clear(): void {
    this.selected = null;
    this.highlight.clearLayers();
    clear(this.list);
    this.itemOf.clear();
    this.note.textContent = "";
  }

  // The side list: the first LIST_MAX tracks (and the highlighted one): id, start–end, points, cameras.
  render(): void {
    clear(this.list);
    this.itemOf.clear();
    this.note.textContent = "";
    const r = this.data.result;
    if (!r) return;
    if (r.tracks.length === 0) {
      append(this.list, h("li", { class: "muted" }, "No track in this window."));
      return;
    }
    const multiDay = localDate(r.from) !== localDate(r.to);
    const listed = r.tracks.slice(0, LIST_MAX);
    const chosen = this.selected !== null ? this.data.byId.get(this.selected) : undefined;
    if (chosen && !listed.includes(chosen)) listed.unshift(chosen);
    for (const tr of listed) {
      const end = tr.end ?? tr.last;
      const times = `${localTime(tr.start, multiDay)}–${localTime(end, multiDay && localDate(tr.start) !== localDate(end))}${tr.end === null ? " (open)" : ""}`;
      const pointText = tr.t.length < tr.stored ? `${tr.t.length} of ${tr.stored} points` : `${tr.t.length} points`;
      const li = h("li", { "data-track-id": tr.id, "data-class": tr.cls, tabindex: 0, role: "button", title: "Highlight this track and show it" },
        h("span", { class: "dot", style: `background:${idColour(tr.id)}` }), " ",
        h("b", {}, `#${tr.id}`), " ", classChip(tr.cls), " ", times,
        h("div", { class: "muted small" }, pointText,
          tr.cameras.length > 0 ? ` · ${tr.cameras.map((c) => cameraCache.name(c)).join(", ")}` : ""));
      li.addEventListener("click", () => this.select(tr.id, false));
      li.addEventListener("keydown", (ev) => {
        if (ev.key === "Enter" || ev.key === " ") {
          ev.preventDefault();
          this.select(tr.id, false);
        }
      });
      if (tr.id === this.selected) li.classList.add("selected");
      this.list.appendChild(li);
      this.itemOf.set(tr.id, li);
    }
    if (r.tracks.length > LIST_MAX) {
      this.note.textContent = `The first ${LIST_MAX} of ${r.tracks.length} tracks are listed (all are drawn); click a line on the map to find another.`;
    }
  }

  // Highlights a track (or, when it is the highlighted one and chosen in the list, unhighlights
  // it) and fits the map to it; fromMap scrolls the list to it instead of fitting.
  select(id: number, fromMap: boolean): void {
    const previous = this.selected;
    this.highlight.clearLayers();
    if (previous !== null) this.itemOf.get(previous)?.classList.remove("selected");
    if (previous === id && !fromMap) {
      this.selected = null;
      return;
    }
    this.selected = id;
    const tr = this.data.byId.get(id);
    if (!tr) return;
    const latlngs = tr.t.map((_, i) => this.world.ll(tr.x[i], tr.y[i]));
    if (latlngs.length > 1) L.polyline(latlngs, { ...HIGHLIGHT, color: idColour(id), renderer: this.renderer }).addTo(this.highlight);
    else if (latlngs.length === 1) L.circleMarker(latlngs[0], { ...HIGHLIGHT, radius: 4, color: idColour(id), renderer: this.renderer }).addTo(this.highlight);
    if (!this.itemOf.has(id)) this.render();
    const item = this.itemOf.get(id);
    item?.classList.add("selected");
    if (fromMap) {
      item?.scrollIntoView({ block: "nearest" });
      return;
    }
    // At least MIN_FIT_M across, so that a short track is not shown a few pixels per centimetre.
    const box = tr.bbox;
    const cx = (box[0] + box[2]) / 2, cy = (box[1] + box[3]) / 2;
    const hw = Math.max(box[2] - box[0], MIN_FIT_M) / 2, hh = Math.max(box[3] - box[1], MIN_FIT_M) / 2;
    this.world.fitWorld(cx - hw, cy - hh, cx + hw, cy + hh);
  }

  // A click on the map: the track with a segment nearest the click, within PICK_PX pixels.
  pick(ev: L.LeafletMouseEvent): void {
    const r = this.data.result;
    if (!r) return;
    const p = ev.containerPoint;
    let best: LoadedTrack | null = null, bestD = PICK_PX * PICK_PX;
    for (const tr of r.tracks) {
      const a0 = this.world.map.latLngToContainerPoint(this.world.ll(tr.bbox[0], tr.bbox[1]));
      const a1 = this.world.map.latLngToContainerPoint(this.world.ll(tr.bbox[2], tr.bbox[3]));
      if (p.x < Math.min(a0.x, a1.x) - PICK_PX || p.x > Math.max(a0.x, a1.x) + PICK_PX ||
          p.y < Math.min(a0.y, a1.y) - PICK_PX || p.y > Math.max(a0.y, a1.y) + PICK_PX) continue;
      let q0 = this.world.map.latLngToContainerPoint(this.world.ll(tr.x[0], tr.y[0]));
      for (let i = 0; i < tr.t.length; i++) {
        const q1 = i === 0 ? q0 : this.world.map.latLngToContainerPoint(this.world.ll(tr.x[i], tr.y[i]));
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
    if (best) this.select(best.id, true);
  }
}
