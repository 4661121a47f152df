// The live map: the site's areas outlined over its plan; targets as dots with their id (labels
// placed so that they do not overlap), a fading trail of the last seconds and their 2-sigma
// uncertainty ellipse; each calibrated camera's useful ground (fusion's coverage rule, coverage.ts)
// coloured by its state, which can be hidden. When the stream is down the targets are greyed, then
// dropped (stream.ts), and the cameras' states are unknown.
import L from "leaflet";
import { cameraCache, cameraChangeWatcher } from "../cameras_cache";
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

export const liveView: View = (root) => {
  const mapEl = h("div", { class: "map", id: "live-map", "aria-label": "Live map of the targets, metres" });
  const count = h("span", { id: "target-count" }, "0");
  const clock = h("span", { class: "muted", id: "live-clock" }, "");
  const staleNote = h("p", { class: "err small", id: "live-stale", hidden: true }, "");
  const targetList = h("ul", { class: "target-list", id: "target-list" });
  const cameraList = h("ul", { class: "camera-states", id: "live-cameras" });
  const showFootprints = h("input", { type: "checkbox", id: "toggle-footprints", checked: localStorage.getItem(FOOTPRINTS_KEY) !== "off" });
  const side = h("aside", { class: "side" },
    h("h2", {}, "Targets ", count, " ", clock),
    staleNote,
    targetList,
    h("h2", {}, "Cameras"),
    h("label", { class: "inline small" }, showFootprints, " show what each camera usefully sees"),
    cameraList,
    h("p", { class: "muted small" }, "Dots: targets with their id; lines: the last 10 s; shaded: 2σ uncertainty. Coloured areas: the ground where each camera sees a person at least ",
      String(siteCoverage().min_person_px), " px tall (fusion's rule). Dashed: the site's areas."));
  append(root, h("div", { class: "split" }, mapEl, side));

  const world = new WorldMap(mapEl, loadSite());
  const areas = L.layerGroup().addTo(world.map);
  const footprints = L.layerGroup();
  const cameraDots = L.layerGroup().addTo(world.map);
  const uncertainty = L.layerGroup().addTo(world.map);
  const trails = L.layerGroup().addTo(world.map);
  const dots = L.layerGroup().addTo(world.map);
  const labels = L.layerGroup().addTo(world.map);
  if (showFootprints.checked) footprints.addTo(world.map);
  showFootprints.addEventListener("change", () => {
    localStorage.setItem(FOOTPRINTS_KEY, showFootprints.checked ? "on" : "off");
    if (showFootprints.checked) footprints.addTo(world.map);
    else footprints.remove();
  });

  // The site's areas, and the first view: the site when it has areas, else the cameras' ground.
  // Label widths, measured in the labels' font.
  const measure = document.createElement("canvas").getContext("2d");
  const textWidth = (text: string, font: string) => {
    if (!measure) return 7 * text.length;
    measure.font = font;
    return measure.measureText(text).width;
  };
  const areaLabels: { at: L.LatLng; width: number }[] = [];  // target labels keep off them

  const site = siteAreas();
  const fitBox: number[] = [Infinity, Infinity, -Infinity, -Infinity];
  for (const area of site) {
    L.polygon(area.outline.map(([x, y]) => world.ll(x, y)), { color: "#37474f", weight: 2, dashArray: "6 4", fill: false, interactive: false, className: "site-area" }).addTo(areas);
    for (const [x, y] of area.outline) {
      fitBox[0] = Math.min(fitBox[0], x); fitBox[1] = Math.min(fitBox[1], y);
      fitBox[2] = Math.max(fitBox[2], x); fitBox[3] = Math.max(fitBox[3], y);
    }
    const [cx, cy] = area.outline.reduce(([sx, sy], [x, y]) => [sx + x / area.outline.length, sy + y / area.outline.length], [0, 0]);
    L.tooltip({ permanent: true, direction: "center", className: "area-label" }).setLatLng(world.ll(cx, cy)).setContent(area.name).addTo(areas);
    areaLabels.push({ at: world.ll(cx, cy), width: textWidth(area.name, "600 12px system-ui, sans-serif") + 8 });
  }
  let fitted = false;
  if (site.length > 0) {
    world.fitWorld(fitBox[0], fitBox[1], fitBox[2], fitBox[3]);
    fitted = true;
  }
  mapEl.dataset.areas = String(site.length);

  // Footprints depend only on the calibration and the camera's range: computed once for each.
  const footprintCache = new Map<number, { cal: Calibration; range: number; polygon: [number, number][] }>();
  const footprintOf = (id: number, cal: Calibration, range: number) => {
    const held = footprintCache.get(id);
    if (held && held.cal === cal && held.range === range) return held.polygon;
    const polygon = usefulFootprint(cal, siteCoverage(), range);
    footprintCache.set(id, { cal, range, polygon });
    return polygon;
  };

  const drawCameras = () => {
    footprints.clearLayers();
    cameraDots.clearLayers();
    clear(cameraList);
    const boxes: number[][] = [];
    const down = stream.status !== "open";
    for (const cam of cameraCache.cameras) {
      const live = stream.cameras.get(cam.id);
      // With the stream down, what the server last said may no longer hold.
      const state = down ? "unknown" : live?.state ?? (cam.enabled ? "connecting" : "disabled");
      const colour = stateColour(state);
      const cal = cameraCache.calibrations.get(cam.id);
      if (cal) {
        const fp = footprintOf(cam.id, cal, cam.options.max_range_m ?? 0);
        if (fp.length >= 3) {
          L.polygon(fp.map(([x, y]) => world.ll(x, y)), { color: colour, weight: 1, fillOpacity: 0.08, interactive: false, className: "camera-footprint" }).addTo(footprints);
          for (const [x, y] of fp) boxes.push([x, y]);
        }
        const c = cameraCentre(cal);
        L.circleMarker(world.ll(c[0], c[1]), { radius: 5, color: "#fff", weight: 2, fillColor: colour, fillOpacity: 1, className: "camera-dot" })
          .bindTooltip(`${cam.name}: ${state}`, { direction: "top" }).addTo(cameraDots);
        boxes.push([c[0], c[1]]);
      }
      append(cameraList, h("li", { "data-camera-id": cam.id, "data-state": state },
        h("span", { class: "dot", style: `background:${colour}` }), " ", cam.name, " ",
        h("span", { class: `state ${state}` }, state),
        cal ? null : h("span", { class: "muted small" }, " not calibrated"),
        !down && live?.error ? h("div", { class: "err small" }, live.error) : null));
    }
    if (!fitted && boxes.length > 0) {
      const xs = boxes.map((b) => b[0]), ys = boxes.map((b) => b[1]);
      world.fitWorld(Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys));
      fitted = true;
    }
  };

  // Each target's id beside its dot, at the first spot that overlaps no label placed before it
  // nor another dot; a target with no free spot shows its id on hover only (and in the list).
  const labelWidth = (text: string) => textWidth(text, "600 11px system-ui, sans-serif") + 8;

  const drawTargets = () => {
    dots.clearLayers();
    labels.clearLayers();
    trails.clearLayers();
    uncertainty.clearLayers();
    const stale = stream.stale;
    mapEl.classList.toggle("stale", stale && stream.targets.length > 0);
    for (const [id, trail] of stream.trails) {
      if (trail.length < 2) continue;
      const colour = stale ? STALE_COLOUR : idColour(id);
      const n = trail.length;
      for (let s = 0; s < TRAIL_SEGMENTS; s++) {
        const a = Math.floor((s * (n - 1)) / TRAIL_SEGMENTS), b = Math.floor(((s + 1) * (n - 1)) / TRAIL_SEGMENTS);
        if (b <= a) continue;
        const pts = trail.slice(a, b + 1).map((p) => world.ll(p.x, p.y));
        L.polyline(pts, { color: colour, weight: 2, opacity: 0.15 + (0.7 * (s + 1)) / TRAIL_SEGMENTS, interactive: false }).addTo(trails);
      }
    }
    clear(targetList);
    const at = stream.targets.map((t) => world.map.latLngToContainerPoint(world.ll(t.x, t.y)));
    const placed: Box[] = at.map((p) => [p.x - 7, p.y - 7, p.x + 7, p.y + 7] as Box);  // the dots
    for (const a of areaLabels) {  // and the areas' names
      const p = world.map.latLngToContainerPoint(a.at);
      placed.push([p.x - a.width / 2, p.y - 10, p.x + a.width / 2, p.y + 10]);
    }
    let labelled = 0;
    stream.targets.forEach((t, i) => {
      const colour = stale ? STALE_COLOUR : idColour(t.id);
      L.polygon(ellipsePolygon(t.x, t.y, t.cov).map(([x, y]) => world.ll(x, y)),
        { color: colour, weight: 0.5, fillOpacity: 0.15, interactive: false }).addTo(uncertainty);
      const dot = L.circleMarker(world.ll(t.x, t.y), { radius: 6, color: "#fff", weight: 1.5, fillColor: colour, fillOpacity: 1, className: stale ? "target-dot stale" : "target-dot" });
      const text = String(t.id);
      const w = labelWidth(text), hh = 15;
      const others = placed.filter((_, k) => k !== i);
      const spot = LABEL_SPOTS.map((f) => f(w, hh)).find(([x0, y0, x1, y1]) =>
        !others.some((o) => overlaps(o, [at[i].x + x0, at[i].y + y0, at[i].x + x1, at[i].y + y1])));
      if (spot) {
        // A marker whose icon is the label, anchored so that the dot sits at the spot's offset.
        const [x0, y0, x1, y1] = spot;
        placed.push([at[i].x + x0, at[i].y + y0, at[i].x + x1, at[i].y + y1]);
        L.marker(world.ll(t.x, t.y), {
          icon: L.divIcon({ className: stale ? "target-label stale" : "target-label", html: text, iconSize: [x1 - x0, y1 - y0], iconAnchor: [-x0, -y0] }),
          interactive: false, keyboard: false,
        }).addTo(labels);
        labelled++;
      } else {
        dot.bindTooltip(text, { direction: "right", offset: [6, 0] });
      }
      dot.addTo(dots);
      const speed = Math.hypot(t.vx, t.vy);
      append(targetList, h("li", { "data-target-id": t.id, class: stale ? "stale" : "" },
        h("span", { class: "dot", style: `background:${colour}` }), " ",
        h("b", {}, `#${t.id}`), ` (${t.x.toFixed(1)}, ${t.y.toFixed(1)}) m`,
        h("span", { class: "muted small" }, ` ${speed.toFixed(1)} m/s`,
          t.height !== null ? `, ${t.height.toFixed(2)} m tall` : "",
          ` · ${t.cameras.map((c) => cameraCache.name(c)).join(", ")}`)));
    });
    mapEl.dataset.labelled = String(labelled);
    count.textContent = String(stream.targets.length);
    clock.textContent = stream.lastTime ? formatTime(stream.lastTime) : "";
    staleNote.hidden = !stale || stream.lastTime === 0;
    staleNote.textContent = stream.status === "open"
      ? "No positions for a few seconds: the targets shown may have moved."
      : "The stream is down: the targets shown are as last seen, and go if it stays down.";
  };

  const camerasChanged = cameraChangeWatcher(drawCameras, (e) => notify(errorText(e), "error"));
  const onMessage = () => {
    drawTargets();
    camerasChanged();
  };
  const unsubscribe = stream.subscribe(onMessage);
  const unStatus = stream.onStatus(() => {
    drawCameras();
    drawTargets();
  });
  // Positions that stop coming go stale without any message: checked every second.
  let wasStale = stream.stale;
  const staleTimer = window.setInterval(() => {
    if (stream.stale !== wasStale) {
      wasStale = stream.stale;
      drawTargets();
    }
  }, 1000);
  // Labels are placed in screen space: again after a zoom or a pan.
  world.map.on("zoomend moveend", drawTargets);
  cameraCache.refresh().then(drawCameras, (e) => notify(`Cannot read the cameras: ${errorText(e)}`, "error"));
  drawTargets();
  const resize = new ResizeObserver(() => world.map.invalidateSize());
  resize.observe(mapEl);

  // What the map shows, for the browser tests and the curious at the console.
  const probe = {
    visibleWorld: (minX: number, maxX: number, minY: number, maxY: number) => {
      const b = world.map.getBounds();
      const [x0, y0] = world.world(b.getSouthWest()), [x1, y1] = world.world(b.getNorthEast());
      return { width: x1 - x0, height: y1 - y0, containsSite: x0 <= minX && x1 >= maxX && y0 <= minY && y1 >= maxY };
    },
    footprintExtents: () => cameraCache.cameras.flatMap((c) => {
      const held = footprintCache.get(c.id);
      if (!held || held.polygon.length === 0) return [];
      const [cx, cy] = cameraCentre(held.cal);
      return [{ name: c.name, maxDistance: Math.max(...held.polygon.map(([x, y]) => Math.hypot(x - cx, y - cy))) }];
    }),
  };
  const page = window as unknown as { campos?: Record<string, unknown> };
  if (page.campos) page.campos.liveMap = probe;

  return () => {
    if (page.campos?.liveMap === probe) delete page.campos.liveMap;
    unsubscribe();
    unStatus();
    window.clearInterval(staleTimer);
    resize.disconnect();
    world.remove();
  };
};
