// The live map: the site's areas outlined over its plan; targets as dots with their id (labels
// placed so that they do not overlap), ringed in their class's colour (classes.ts: the filter of
// the classes shown, kept across visits, is the legend), a fading trail of the last seconds and
// their 2-sigma uncertainty ellipse; each calibrated camera's useful ground (fusion's coverage rule, coverage.ts)
// coloured by its state, which can be hidden. When the stream is down the targets are greyed, then
// dropped (stream.ts), and the cameras' states are unknown.
import L from "leaflet";
import { cameraCache, cameraChangeWatcher } from "../cameras_cache";
import { classChip, ClassFilter, classOf, classRing } from "../classes";
import { usefulFootprint } from "../coverage";
import { cameraCentre, ellipsePolygon } from "../geometry";
import { loadSite, siteAreas, siteCoverage } from "../site";
import { stream } from "../stream";
import type { Calibration } from "../types";
import { append, clear, errorText, formatTime, h, idColour, notify, stateColour } from "../ui";
import { WorldMap } from "../worldmap";
import type { View } from "./view";

const TRAIL_SEGMENTS = 6;  // a trail is drawn as this many pieces, older ones fainter
const FOOTPRINTS_KEY = "campos.live.footprints";
const CLASSES_KEY = "campos.live.classes";
const STALE_COLOUR = "#9aa0a6";

// Where a label may go beside its dot, in order of preference: the box it then covers relative
// to the dot (px), for a label w x h.
const LABEL_SPOTS: ((w: number, h: number) => [number, number, number, number])[] = [
  (w, hh) => [8, -hh / 2, 8 + w, hh / 2],     // right
  (w, hh) => [-8 - w, -hh / 2, -8, hh / 2],   // left
  (w, hh) => [-w / 2, -8 - hh, w / 2, -8],    // above
  (w, hh) => [-w / 2, 8, w / 2, 8 + hh],      // below
];

type Box = [number, number, number, number];
const overlaps = (a: Box, b: Box) => a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3];

export const liveView: View = (root) => new LiveMap(root).unmount;

// The live map page: it owns the map, its layers (areas, footprints, cameras, uncertainty, trails,
// dots, labels), the side lists, and its subscriptions to the stream and the camera cache, which
// it redraws from. Runs on the page's (only) thread; unmount() stops it all.
class LiveMap {
  private readonly mapEl = h("div", { class: "map", id: "live-map", "aria-label": "Live map of the targets, metres" });
  private readonly count = h("span", { id: "target-count" }, "0");
  private readonly hiddenCount = h("span", { class: "muted small", id: "target-hidden" }, "");
  private readonly classFilter = new ClassFilter(CLASSES_KEY, "live", () => this.drawTargets());
  private readonly clock = h("span", { class: "muted", id: "live-clock" }, "");
  private readonly staleNote = h("p", { class: "err small", id: "live-stale", hidden: true }, "");
  private readonly targetList = h("ul", { class: "target-list", id: "target-list" });
  private readonly cameraList = h("ul", { class: "camera-states", id: "live-cameras" });
  private readonly showFootprints = h("input", { type: "checkbox", id: "toggle-footprints", checked: localStorage.getItem(FOOTPRINTS_KEY) !== "off" });
  private readonly world: WorldMap;
  private readonly areas: L.LayerGroup;
  private readonly footprints: L.LayerGroup;
  private readonly cameraDots: L.LayerGroup;
  private readonly uncertainty: L.LayerGroup;
  private readonly trails: L.LayerGroup;
  private readonly dots: L.LayerGroup;
  private readonly labels: L.LayerGroup;
  private fitted = false;
  private wasStale = stream.stale;
  private readonly unsubscribe: () => void;
  private readonly unStatus: () => void;
  private readonly staleTimer: number;
  private readonly resize = new ResizeObserver(() => this.world.map.invalidateSize());
  private readonly page = window as unknown as { campos?: Record<string, unknown> };

  // Label widths, measured in the labels' font.
  private readonly measure = document.createElement("canvas").getContext("2d");
  private readonly textWidth = (text: string, font: string) => {
    if (!this.measure) return 7 * text.length;
    this.measure.font = font;
    return this.measure.measureText(text).width;
  };
  private readonly areaLabels: { at: L.LatLng; width: number }[] = [];  // target labels keep off them

  // Footprints depend only on the calibration and the camera's range: computed once for each.
  private readonly footprintCache = new Map<number, { cal: Calibration; range: number; polygon: [number, number][] }>();
  private readonly footprintOf = (id: number, cal: Calibration, range: number) => {
    const held = this.footprintCache.get(id);
    if (held && held.cal === cal && held.range === range) return held.polygon;
    const polygon = usefulFootprint(cal, siteCoverage(), range);
    this.footprintCache.set(id, { cal, range, polygon });
    return polygon;
  };

  // The cameras' useful ground and dots, coloured by state, and their list; the first view fits
  // them when the site has no areas.
  private readonly drawCameras = () => {
    this.footprints.clearLayers();
    this.cameraDots.clearLayers();
    clear(this.cameraList);
    const boxes: number[][] = [];
    const down = stream.status !== "open";
    for (const cam of cameraCache.cameras) {
      const live = stream.cameras.get(cam.id);
      // With the stream down, what the server last said may no longer hold.
      const state = down ? "unknown" : live?.state ?? (cam.enabled ? "connecting" : "disabled");
      const colour = stateColour(state);
      const cal = cameraCache.calibrations.get(cam.id);
      if (cal) {
        const fp = this.footprintOf(cam.id, cal, cam.options.max_range_m ?? 0);
        if (fp.length >= 3) {
          L.polygon(fp.map(([x, y]) => this.world.ll(x, y)), { color: colour, weight: 1, fillOpacity: 0.08, interactive: false, className: "camera-footprint" }).addTo(this.footprints);
          for (const [x, y] of fp) boxes.push([x, y]);
        }
        const c = cameraCentre(cal);
        L.circleMarker(this.world.ll(c[0], c[1]), { radius: 5, color: "#fff", weight: 2, fillColor: colour, fillOpacity: 1, className: "camera-dot" })
          .bindTooltip(`${cam.name}: ${state}`, { direction: "top" }).addTo(this.cameraDots);
        boxes.push([c[0], c[1]]);
      }
      append(this.cameraList, h("li", { "data-camera-id": cam.id, "data-state": state },
        h("span", { class: "dot", style: `background:${colour}` }), " ", cam.name, " ",
        h("span", { class: `state ${state}` }, state),
        cal ? null : h("span", { class: "muted small" }, " not calibrated"),
        !down && live?.error ? h("div", { class: "err small" }, live.error) : null));
    }
    if (!this.fitted && boxes.length > 0) {
      const xs = boxes.map((b) => b[0]), ys = boxes.map((b) => b[1]);
      this.world.fitWorld(Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys));
      this.fitted = true;
    }
  };

  // Each target's id beside its dot, at the first spot that overlaps no label placed before it
  // nor another dot; a target with no free spot shows its id on hover only (and in the list).
  private readonly labelWidth = (text: string) => this.textWidth(text, "600 11px system-ui, sans-serif") + 8;

  // The targets: their trails, uncertainty, dots and labels, and the list.
  private readonly drawTargets = () => {
    this.dots.clearLayers();
    this.labels.clearLayers();
    this.trails.clearLayers();
    this.uncertainty.clearLayers();
    const stale = stream.stale;
    this.mapEl.classList.toggle("stale", stale && stream.targets.length > 0);
    // The targets of the classes shown; a trail goes with its target.
    const targets = stream.targets.filter((t) => this.classFilter.shows(classOf(t)));
    const hiddenIds = new Set(stream.targets.filter((t) => !this.classFilter.shows(classOf(t))).map((t) => t.id));
    for (const [id, trail] of stream.trails) {
      if (trail.length < 2 || hiddenIds.has(id)) continue;
      const colour = stale ? STALE_COLOUR : idColour(id);
      const n = trail.length;
      for (let s = 0; s < TRAIL_SEGMENTS; s++) {
        const a = Math.floor((s * (n - 1)) / TRAIL_SEGMENTS), b = Math.floor(((s + 1) * (n - 1)) / TRAIL_SEGMENTS);
        if (b <= a) continue;
        const pts = trail.slice(a, b + 1).map((p) => this.world.ll(p.x, p.y));
        L.polyline(pts, { color: colour, weight: 2, opacity: 0.15 + (0.7 * (s + 1)) / TRAIL_SEGMENTS, interactive: false }).addTo(this.trails);
      }
    }
    clear(this.targetList);
    const at = targets.map((t) => this.world.map.latLngToContainerPoint(this.world.ll(t.x, t.y)));
    const placed: Box[] = at.map((p) => [p.x - 7, p.y - 7, p.x + 7, p.y + 7] as Box);  // the dots
    for (const a of this.areaLabels) {  // and the areas' names
      const p = this.world.map.latLngToContainerPoint(a.at);
      placed.push([p.x - a.width / 2, p.y - 10, p.x + a.width / 2, p.y + 10]);
    }
    let labelled = 0;
    targets.forEach((t, i) => {
      const colour = stale ? STALE_COLOUR : idColour(t.id);
      const cls = classOf(t);
      L.polygon(ellipsePolygon(t.x, t.y, t.cov).map(([x, y]) => this.world.ll(x, y)),
        { color: colour, weight: 0.5, fillOpacity: 0.15, interactive: false }).addTo(this.uncertainty);
      const dot = L.circleMarker(this.world.ll(t.x, t.y), { radius: 6, ...classRing(cls), fillColor: colour, fillOpacity: 1, className: `${stale ? "target-dot stale" : "target-dot"} class-${cls}` });
      const text = String(t.id);
      const w = this.labelWidth(text), hh = 15;
      const others = placed.filter((_, k) => k !== i);
      const spot = LABEL_SPOTS.map((f) => f(w, hh)).find(([x0, y0, x1, y1]) =>
        !others.some((o) => overlaps(o, [at[i].x + x0, at[i].y + y0, at[i].x + x1, at[i].y + y1])));
      if (spot) {
        // A marker whose icon is the label, anchored so that the dot sits at the spot's offset.
        const [x0, y0, x1, y1] = spot;
        placed.push([at[i].x + x0, at[i].y + y0, at[i].x + x1, at[i].y + y1]);
        L.marker(this.world.ll(t.x, t.y), {
          icon: L.divIcon({ className: stale ? "target-label stale" : "target-label", html: text, iconSize: [x1 - x0, y1 - y0], iconAnchor: [-x0, -y0] }),
          interactive: false, keyboard: false,
        }).addTo(this.labels);
        labelled++;
      } else {
        dot.bindTooltip(text, { direction: "right", offset: [6, 0] });
      }
      dot.addTo(this.dots);
      const speed = Math.hypot(t.vx, t.vy);
      append(this.targetList, h("li", { "data-target-id": t.id, "data-class": cls, class: stale ? "stale" : "" },
        h("span", { class: "dot", style: `background:${colour}` }), " ",
        h("b", {}, `#${t.id}`), " ", classChip(cls), ` (${t.x.toFixed(1)}, ${t.y.toFixed(1)}) m`,
        h("span", { class: "muted small" }, ` ${speed.toFixed(1)} m/s`,
          t.height !== null ? `, ${t.height.toFixed(2)} m tall` : "",
          ` · ${t.cameras.map((c) => cameraCache.name(c)).join(", ")}`)));
    });
    this.mapEl.dataset.labelled = String(labelled);
    this.count.textContent = String(targets.length);
    const hidden = stream.targets.length - targets.length;
    this.hiddenCount.textContent = hidden > 0 ? `(${hidden} of classes not shown)` : "";
    this.clock.textContent = stream.lastTime ? formatTime(stream.lastTime) : "";
    this.staleNote.hidden = !stale || stream.lastTime === 0;
    this.staleNote.textContent = stream.status === "open"
      ? "No positions for a few seconds: the targets shown may have moved."
      : "The stream is down: the targets shown are as last seen, and go if it stays down.";
  };

  // What the map shows, for the browser tests and the curious at the console.
  private readonly probe = {
    visibleWorld: (minX: number, maxX: number, minY: number, maxY: number) => {
      const b = this.world.map.getBounds();
      const [x0, y0] = this.world.world(b.getSouthWest()), [x1, y1] = this.world.world(b.getNorthEast());
      return { width: x1 - x0, height: y1 - y0, containsSite: x0 <= minX && x1 >= maxX && y0 <= minY && y1 >= maxY };
    },
    footprintExtents: () => cameraCache.cameras.flatMap((c) => {
      const held = this.footprintCache.get(c.id);
      if (!held || held.polygon.length === 0) return [];
      const [cx, cy] = cameraCentre(held.cal);
      return [{ name: c.name, maxDistance: Math.max(...held.polygon.map(([x, y]) => Math.hypot(x - cx, y - cy))) }];
    }),
  };

  // At unmount: the stream's listeners, the timer and the map go.
  readonly unmount = () => {
    if (this.page.campos?.liveMap === this.probe) delete this.page.campos.liveMap;
    this.unsubscribe();
    this.unStatus();
    window.clearInterval(this.staleTimer);
    this.resize.disconnect();
    this.world.remove();
  };

  constructor(root: HTMLElement) {
    const side = h("aside", { class: "side" },
      h("h2", {}, "Targets ", this.count, " ", this.clock),
      this.hiddenCount,
      this.staleNote,
      this.targetList,
      this.classFilter.el,
      h("h2", {}, "Cameras"),
      h("label", { class: "inline small" }, this.showFootprints, " show what each camera usefully sees"),
      this.cameraList,
      h("p", { class: "muted small" }, "Dots: targets with their id, ringed in their class's colour; lines: the last 10 s; shaded: 2σ uncertainty. Coloured areas: the ground where each camera sees a person at least ",
        String(siteCoverage().min_person_px), " px tall (fusion's rule). Dashed: the site's areas."));
    append(root, h("div", { class: "split" }, this.mapEl, side));

    this.world = new WorldMap(this.mapEl, loadSite());
    this.areas = L.layerGroup().addTo(this.world.map);
    this.footprints = L.layerGroup();
    this.cameraDots = L.layerGroup().addTo(this.world.map);
    this.uncertainty = L.layerGroup().addTo(this.world.map);
    this.trails = L.layerGroup().addTo(this.world.map);
    this.dots = L.layerGroup().addTo(this.world.map);
    this.labels = L.layerGroup().addTo(this.world.map);
    if (this.showFootprints.checked) this.footprints.addTo(this.world.map);
    this.showFootprints.addEventListener("change", () => {
      localStorage.setItem(FOOTPRINTS_KEY, this.showFootprints.checked ? "on" : "off");
      if (this.showFootprints.checked) this.footprints.addTo(this.world.map);
      else this.footprints.remove();
    });

    // The site's areas, and the first view: the site when it has areas, else the cameras' ground.
    const site = siteAreas();
    const fitBox: number[] = [Infinity, Infinity, -Infinity, -Infinity];
    for (const area of site) {
      L.polygon(area.outline.map(([x, y]) => this.world.ll(x, y)), { color: "#37474f", weight: 2, dashArray: "6 4", fill: false, interactive: false, className: "site-area" }).addTo(this.areas);
      for (const [x, y] of area.outline) {
        fitBox[0] = Math.min(fitBox[0], x); fitBox[1] = Math.min(fitBox[1], y);
        fitBox[2] = Math.max(fitBox[2], x); fitBox[3] = Math.max(fitBox[3], y);
      }
      const [cx, cy] = area.outline.reduce(([sx, sy], [x, y]) => [sx + x / area.outline.length, sy + y / area.outline.length], [0, 0]);
      L.tooltip({ permanent: true, direction: "center", className: "area-label" }).setLatLng(this.world.ll(cx, cy)).setContent(area.name).addTo(this.areas);
      this.areaLabels.push({ at: this.world.ll(cx, cy), width: this.textWidth(area.name, "600 12px system-ui, sans-serif") + 8 });
    }
    if (site.length > 0) {
      this.world.fitWorld(fitBox[0], fitBox[1], fitBox[2], fitBox[3]);
      this.fitted = true;
    }
    this.mapEl.dataset.areas = String(site.length);

    const camerasChanged = cameraChangeWatcher(this.drawCameras, (e) => notify(errorText(e), "error"));
    const onMessage = () => {
      this.drawTargets();
      camerasChanged();
    };
    this.unsubscribe = stream.subscribe(onMessage);
    this.unStatus = stream.onStatus(() => {
      this.drawCameras();
      this.drawTargets();
    });
    // Positions that stop coming go stale without any message: checked every second.
    this.staleTimer = window.setInterval(() => {
      if (stream.stale !== this.wasStale) {
        this.wasStale = stream.stale;
        this.drawTargets();
      }
    }, 1000);
    // Labels are placed in screen space: again after a zoom or a pan.
    this.world.map.on("zoomend moveend", this.drawTargets);
    cameraCache.refresh().then(this.drawCameras, (e) => notify(`Cannot read the cameras: ${errorText(e)}`, "error"));
    this.drawTargets();
    this.resize.observe(this.mapEl);
    if (this.page.campos) this.page.campos.liveMap = this.probe;
  }
}
