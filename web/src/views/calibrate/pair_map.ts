// The calibration wizard's map beside the snapshot (method "points"): the site's map (its floor
// plan or the metre grid) where the world half of each control point is clicked, with the
// cameras, the points as draggable markers, and the hint saying what the next click does.
import L from "leaflet";
import { cameraCache } from "../../cameras_cache";
import { cameraCentre, groundFootprint } from "../../geometry";
import { floorPlanBounds, loadSite, type SiteSettings } from "../../site";
import type { Calibration } from "../../types";
import { errorText, h, notify } from "../../ui";
import { WorldMap } from "../../worldmap";
import { hasWorld, metresText, parseNumber } from "./draft";
import type { Wizard, WizardActions } from "./state";

const MAP_FOOTPRINT_M = 30;     // the map fits this camera's footprint cut this far away

// The pair map: it owns the map's element and the Leaflet map (built once, when the points method
// is first shown), its layers and markers, whether the operator has moved it (no more automatic
// fits then), and the pair hint above the views. Runs on the page's (only) thread. canvas: the
// snapshot canvas, whose height the map takes and which the hint marks when it awaits a click.
export class PairMap {
  readonly pairHint = h("p", { class: "calib-pair-hint small", id: "calib-pair-hint", "aria-live": "polite" });
  private readonly mapEl = h("div", { class: "calib-map", id: "calib-map", "aria-label": "The site's map: click the point that matches one on the snapshot" });
  private readonly fitButton = h("button", { type: "button", class: "small", id: "calib-map-fit", title: "Show the ground this camera sees, the control points and the site" }, "Fit map");
  private readonly mapCursor = h("span", { class: "muted calib-map-cursor", id: "calib-map-cursor" }, "");
  readonly mapBox = h("div", { class: "calib-map-box" }, this.mapEl, h("div", { class: "toolbar small" }, this.fitButton, this.mapCursor));
  private worldMap: WorldMap | null = null;
  private mapSite: SiteSettings | null = null;  // what the map was built from
  private mapOpening = false;
  private mapTouched = false;       // the operator moved or zoomed the map: no more automatic fits
  private mapPoints: L.LayerGroup | null = null;
  private mapCameras: L.LayerGroup | null = null;
  private readonly markers = new Map<number, L.Marker>();  // the map's marker of each control point

  // The snapshot alone (vanishing lines) or the snapshot and the map side by side (points), in
  // the view's `views` box; the map is built the first time it shows.
  readonly show = (views: HTMLElement) => {
    const pair = this.wiz.draft.method === "points";
    views.classList.toggle("pair", pair);
    this.mapBox.hidden = !pair;
    if (pair) void this.openMap();
    this.fitMapHeight();
    this.worldMap?.map.invalidateSize({ pan: false });
  };

  // The map is as tall as the snapshot beside it.
  private readonly fitMapHeight = () => {
    const hgt = this.canvas.getBoundingClientRect().height;
    if (hgt > 0) this.mapEl.style.height = `${Math.max(240, Math.round(hgt))}px`;
  };

  // Builds the map once, from the site's settings (site.ts: its floor plan when one is set, the
  // metre grid always), with the cameras, the control points, and map clicks as world halves.
  private readonly openMap = async () => {
    if (this.worldMap || this.mapOpening) return;
    this.mapOpening = true;
    try {
      // loadSite() may come to answer from the server: a promise or a value both do.
      const site = await Promise.resolve(loadSite());
      if (this.wiz.disposed || this.worldMap) return;
      this.fitMapHeight();
      this.mapSite = site;
      const wm = new WorldMap(this.mapEl, site);
      this.worldMap = wm;
      wm.map.doubleClickZoom.disable();  // two quick clicks are two points, not a zoom
      this.mapCameras = L.layerGroup().addTo(wm.map);
      this.mapPoints = L.layerGroup().addTo(wm.map);
      wm.map.on("click", (e: L.LeafletMouseEvent) => this.mapClick(wm.world(e.latlng)));
      wm.map.on("mousemove", (e: L.LeafletMouseEvent) => {
        const [x, y] = wm.world(e.latlng);
        this.mapCursor.textContent = `X ${x.toFixed(2)}, Y ${y.toFixed(2)} m`;
      });
      wm.map.on("mouseout", () => { this.mapCursor.textContent = ""; });
      for (const ev of ["wheel", "mousedown", "touchstart", "keydown"]) {
        this.mapEl.addEventListener(ev, () => { this.mapTouched = true; }, { passive: true });
      }
      this.drawMapCameras();
      this.drawMapPoints();
      this.fitMap();
      cameraCache.refresh().then(() => { if (!this.wiz.disposed) { this.drawMapCameras(); if (!this.mapTouched) this.fitMap(); } },
        (e) => notify(`Cannot read the other cameras: ${errorText(e)}`, "error"));
    } finally {
      this.mapOpening = false;
    }
  };

  // The map shows the control points (at least 10 m around them) when there are some, else the
  // ground this camera sees (its active calibration's footprint), else the floor plan, else the
  // other cameras, else 10 m around the origin.
  readonly fitMap = () => {
    if (!this.worldMap) return;
    const pts: [number, number][] = [];
    for (const p of this.wiz.draft.points) {
      const x = parseNumber(p.x), y = parseNumber(p.y);
      if (x !== null && y !== null) pts.push([x, y]);
    }
    if (pts.length >= 2) {
      const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
      const cx = (Math.min(...xs) + Math.max(...xs)) / 2, cy = (Math.min(...ys) + Math.max(...ys)) / 2;
      pts.push([cx - 5, cy - 5], [cx + 5, cy + 5]);
    } else if (this.wiz.active) {
      const c = cameraCentre(this.wiz.active.calibration);
      pts.push([c[0], c[1]], ...groundFootprint(this.wiz.active.calibration, MAP_FOOTPRINT_M));
    }
    if (pts.length < 2 && this.mapSite?.floor_plan) pts.push(...floorPlanBounds(this.mapSite.floor_plan));
    if (pts.length < 2) {
      for (const [cid, cal] of cameraCache.calibrations) {
        if (cid === this.wiz.id) continue;
        const c = cameraCentre(cal);
        pts.push([c[0], c[1]]);
      }
    }
    if (pts.length < 2) pts.push([-10, -10], [10, 10]);
    const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
    this.worldMap.fitWorld(Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys));
  };

  // The other cameras where their calibrations put them; this one where its active calibration
  // does (and what it sees, faint), and where the last solve puts it.
  readonly drawMapCameras = () => {
    const wm = this.worldMap, layer = this.mapCameras;
    if (!wm || !layer) return;
    layer.clearLayers();
    for (const cam of cameraCache.cameras) {
      const cal = cameraCache.calibrations.get(cam.id);
      if (!cal || cam.id === this.wiz.id) continue;
      const c = cameraCentre(cal);
      L.circleMarker(wm.ll(c[0], c[1]), { radius: 5, color: "#fff", weight: 2, fillColor: "#6b7280", fillOpacity: 1, interactive: false })
        .bindTooltip(cam.name, { permanent: true, direction: "right", offset: [6, 0], className: "calib-map-label" })
        .addTo(layer);
    }
    const own = (cal: Calibration, text: string, colour: string, footprint: boolean) => {
      if (footprint) {
        const fp = groundFootprint(cal, MAP_FOOTPRINT_M);
        if (fp.length >= 3) L.polygon(fp.map(([x, y]) => wm.ll(x, y)), { color: colour, weight: 1, fillOpacity: 0.06, interactive: false }).addTo(layer);
      }
      const c = cameraCentre(cal);
      L.circleMarker(wm.ll(c[0], c[1]), { radius: 6, color: colour, weight: 3, fillColor: "#fff", fillOpacity: 1, interactive: false })
        .bindTooltip(text, { permanent: true, direction: "right", offset: [7, 0], className: "calib-map-label" })
        .addTo(layer);
    };
    if (this.wiz.active) own(this.wiz.active.calibration, `this camera (version ${this.wiz.active.version})`, "#1f6feb", true);
    const solvedIsActive = this.wiz.appliedVersion !== null && this.wiz.appliedVersion === this.wiz.active?.version;
    if (this.wiz.result && this.wiz.solvedRequest?.method === "points" && !solvedIsActive) own(this.wiz.result.calibration, this.wiz.stale ? "last solve (inputs changed since)" : "this solve", "#00a3bf", false);
  };

  // The control points with a world half, numbered as in the table and on the snapshot, each
  // draggable; the world half clicked first waits as a dashed ring.
  readonly drawMapPoints = () => {
    const wm = this.worldMap, layer = this.mapPoints;
    if (!wm || !layer) return;
    layer.clearLayers();
    this.markers.clear();
    this.wiz.draft.points.forEach((p, i) => {
      const x = parseNumber(p.x), y = parseNumber(p.y);
      if (x === null || y === null) return;
      const m = L.marker(wm.ll(x, y), {
        icon: L.divIcon({ className: `calib-map-point${i === this.wiz.selected ? " selected" : ""}`, html: `<span class="n">${i + 1}</span>`, iconSize: [16, 16], iconAnchor: [8, 8] }),
        draggable: true, keyboard: false, title: `${p.name}: X ${x}, Y ${y} m (drag to move, right-click to remove)`,
      });
      m.on("mousedown", () => { this.mapTouched = true; });
      m.on("click", () => this.act.select(i));
      m.on("dragstart", () => this.act.select(i));
      m.on("drag", () => {
        const [wx, wy] = wm.world(m.getLatLng());
        p.x = metresText(wx);
        p.y = metresText(wy);
        this.act.updatePointRow(i);
      });
      m.on("dragend", () => this.act.changed(false));
      m.on("contextmenu", (e: L.LeafletMouseEvent) => {
        L.DomEvent.preventDefault(e.originalEvent);
        this.act.removePoint(i);
      });
      m.addTo(layer);
      m.getElement()?.setAttribute("data-point-index", String(i));
      this.markers.set(i, m);
    });
    if (this.wiz.pendingWorld && this.wiz.draft.method === "points") {
      L.marker(wm.ll(this.wiz.pendingWorld[0], this.wiz.pendingWorld[1]), {
        icon: L.divIcon({ className: "calib-map-point pending", html: `<span class="n">${this.wiz.draft.points.length + 1} ?</span>`, iconSize: [16, 16], iconAnchor: [8, 8] }),
        interactive: false, keyboard: false,
      }).addTo(layer);
    }
    this.mapEl.dataset.points = String(this.markers.size);
    this.mapEl.dataset.pending = this.wiz.pendingWorld ? "world" : "";
  };

  // The control point whose world half the next map click gives: the selected one when it
  // lacks it, else the last one that does; null when every point has its world half.
  private readonly awaitingIndex = (): number | null => {
    if (this.wiz.selected !== null && this.wiz.draft.points[this.wiz.selected] && !hasWorld(this.wiz.draft.points[this.wiz.selected])) return this.wiz.selected;
    for (let i = this.wiz.draft.points.length - 1; i >= 0; i--) if (!hasWorld(this.wiz.draft.points[i])) return i;
    return null;
  };

  // A click on the map (world metres, not on a marker): the world half of the point waiting for
  // one, else the first half of a new pair (moved by another map click until its pixel comes).
  private readonly mapClick = ([x, y]: [number, number]) => {
    this.mapTouched = true;
    if (this.wiz.draft.method !== "points") return;
    const i = this.awaitingIndex();
    if (i !== null) {
      const p = this.wiz.draft.points[i];
      p.x = metresText(x);
      p.y = metresText(y);
      if (p.z.trim() === "") p.z = "0";
      this.wiz.pendingWorld = null;
      this.wiz.selected = i;
      this.act.changed(true);
      return;
    }
    this.wiz.pendingWorld = [x, y];
    this.wiz.selected = null;
    this.act.select(null);
    this.drawMapPoints();
  };

  // What the next click does, above the pair (and a data-state for the tests: idle, need-map,
  // need-image).
  readonly renderPairHint = () => {
    if (this.wiz.draft.method !== "points") {
      this.pairHint.hidden = true;
      return;
    }
    this.pairHint.hidden = false;
    const i = this.awaitingIndex();
    let state: string, text: string;
    if (this.wiz.pendingWorld) {
      state = "need-image";
      text = `Point ${this.wiz.draft.points.length + 1}: now click the same place on the snapshot (Esc cancels; another map click moves it).`;
    } else if (i !== null) {
      state = "need-map";
      text = `Point ${i + 1}: now click its place on the map, or type its X and Y in the table.`;
    } else {
      state = "idle";
      text = `Click a ground point on the snapshot, then the same point on the map (or the map first). ${this.wiz.draft.points.length} point${this.wiz.draft.points.length === 1 ? "" : "s"} so far.`;
    }
    this.pairHint.dataset.state = state;
    this.pairHint.textContent = text;
    this.canvas.classList.toggle("calib-await", state === "need-image");
    this.mapEl.classList.toggle("calib-await", state === "need-map");
  };

  // The selected point's marker; the markers change class in place: one may be being dragged.
  readonly markSelected = (i: number | null) => {
    for (const [j, m] of this.markers) m.getElement()?.classList.toggle("selected", j === i);
  };

  // Fits the map unless the operator moved or zoomed it.
  readonly refit = () => {
    if (!this.mapTouched) this.fitMap();
  };

  // Where a world point (metres) is on the page (client pixels); null while the map is not there.
  readonly worldToPage = (x: number, y: number): [number, number] | null => {
    if (!this.worldMap) return null;
    const p = this.worldMap.map.latLngToContainerPoint(this.worldMap.ll(x, y));
    const r = this.mapEl.getBoundingClientRect();
    return [r.left + p.x, r.top + p.y];
  };

  // After the canvas resized: the map as tall, its top-left where it is (no animated pan), so
  // that what is under the mouse stays.
  readonly resized = () => {
    this.fitMapHeight();
    this.worldMap?.map.invalidateSize({ pan: false });
  };

  // Whether the map is there (it is built when the points method first shows).
  readonly ready = () => this.worldMap !== null;

  // At unmount.
  readonly remove = () => {
    this.worldMap?.remove();
    this.worldMap = null;
  };

  constructor(private readonly wiz: Wizard, private readonly act: WizardActions, private readonly canvas: HTMLCanvasElement) {
    this.fitButton.addEventListener("click", () => this.fitMap());
  }
}
