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
export function createPairMap(wiz: Wizard, act: WizardActions, canvas: HTMLCanvasElement) {
  const pairHint = h("p", { class: "calib-pair-hint small", id: "calib-pair-hint", "aria-live": "polite" });
  const mapEl = h("div", { class: "calib-map", id: "calib-map", "aria-label": "The site's map: click the point that matches one on the snapshot" });
  const fitButton = h("button", { type: "button", class: "small", id: "calib-map-fit", title: "Show the ground this camera sees, the control points and the site" }, "Fit map");
  const mapCursor = h("span", { class: "muted calib-map-cursor", id: "calib-map-cursor" }, "");
  const mapBox = h("div", { class: "calib-map-box" }, mapEl, h("div", { class: "toolbar small" }, fitButton, mapCursor));
  let worldMap: WorldMap | null = null;
  let mapSite: SiteSettings | null = null;  // what the map was built from
  let mapOpening = false;
  let mapTouched = false;       // the operator moved or zoomed the map: no more automatic fits
  let mapPoints: L.LayerGroup | null = null;
  let mapCameras: L.LayerGroup | null = null;
  const markers = new Map<number, L.Marker>();  // the map's marker of each control point

  const show = (views: HTMLElement) => {
    const pair = wiz.draft.method === "points";
    views.classList.toggle("pair", pair);
    mapBox.hidden = !pair;
    if (pair) void openMap();
    fitMapHeight();
    worldMap?.map.invalidateSize({ pan: false });
  };

  // The map is as tall as the snapshot beside it.
  const fitMapHeight = () => {
    const hgt = canvas.getBoundingClientRect().height;
    if (hgt > 0) mapEl.style.height = `${Math.max(240, Math.round(hgt))}px`;
  };

  // Builds the map once, from the site's settings (site.ts: its floor plan when one is set, the
  // metre grid always), with the cameras, the control points, and map clicks as world halves.
  const openMap = async () => {
    if (worldMap || mapOpening) return;
    mapOpening = true;
    try {
      // loadSite() may come to answer from the server: a promise or a value both do.
      const site = await Promise.resolve(loadSite());
      if (wiz.disposed || worldMap) return;
      fitMapHeight();
      mapSite = site;
      const wm = new WorldMap(mapEl, site);
      worldMap = wm;
      wm.map.doubleClickZoom.disable();  // two quick clicks are two points, not a zoom
      mapCameras = L.layerGroup().addTo(wm.map);
      mapPoints = L.layerGroup().addTo(wm.map);
      wm.map.on("click", (e: L.LeafletMouseEvent) => mapClick(wm.world(e.latlng)));
      wm.map.on("mousemove", (e: L.LeafletMouseEvent) => {
        const [x, y] = wm.world(e.latlng);
        mapCursor.textContent = `X ${x.toFixed(2)}, Y ${y.toFixed(2)} m`;
      });
      wm.map.on("mouseout", () => { mapCursor.textContent = ""; });
      for (const ev of ["wheel", "mousedown", "touchstart", "keydown"]) {
        mapEl.addEventListener(ev, () => { mapTouched = true; }, { passive: true });
      }
      drawMapCameras();
      drawMapPoints();
      fitMap();
      cameraCache.refresh().then(() => { if (!wiz.disposed) { drawMapCameras(); if (!mapTouched) fitMap(); } },
        (e) => notify(`Cannot read the other cameras: ${errorText(e)}`, "error"));
    } finally {
      mapOpening = false;
    }
  };

  // The map shows the control points (at least 10 m around them) when there are some, else the
  // ground this camera sees (its active calibration's footprint), else the floor plan, else the
  // other cameras, else 10 m around the origin.
  const fitMap = () => {
    if (!worldMap) return;
    const pts: [number, number][] = [];
    for (const p of wiz.draft.points) {
      const x = parseNumber(p.x), y = parseNumber(p.y);
      if (x !== null && y !== null) pts.push([x, y]);
    }
    if (pts.length >= 2) {
      const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
      const cx = (Math.min(...xs) + Math.max(...xs)) / 2, cy = (Math.min(...ys) + Math.max(...ys)) / 2;
      pts.push([cx - 5, cy - 5], [cx + 5, cy + 5]);
    } else if (wiz.active) {
      const c = cameraCentre(wiz.active.calibration);
      pts.push([c[0], c[1]], ...groundFootprint(wiz.active.calibration, MAP_FOOTPRINT_M));
    }
    if (pts.length < 2 && mapSite?.floor_plan) pts.push(...floorPlanBounds(mapSite.floor_plan));
    if (pts.length < 2) {
      for (const [cid, cal] of cameraCache.calibrations) {
        if (cid === wiz.id) continue;
        const c = cameraCentre(cal);
        pts.push([c[0], c[1]]);
      }
    }
    if (pts.length < 2) pts.push([-10, -10], [10, 10]);
    const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
    worldMap.fitWorld(Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys));
  };

  // The other cameras where their calibrations put them; this one where its active calibration
  // does (and what it sees, faint), and where the last solve puts it.
  const drawMapCameras = () => {
    const wm = worldMap, layer = mapCameras;
    if (!wm || !layer) return;
    layer.clearLayers();
    for (const cam of cameraCache.cameras) {
      const cal = cameraCache.calibrations.get(cam.id);
      if (!cal || cam.id === wiz.id) continue;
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
    if (wiz.active) own(wiz.active.calibration, `this camera (version ${wiz.active.version})`, "#1f6feb", true);
    const solvedIsActive = wiz.appliedVersion !== null && wiz.appliedVersion === wiz.active?.version;
    if (wiz.result && wiz.solvedRequest?.method === "points" && !solvedIsActive) own(wiz.result.calibration, wiz.stale ? "last solve (inputs changed since)" : "this solve", "#00a3bf", false);
  };

  // The control points with a world half, numbered as in the table and on the snapshot, each
  // draggable; the world half clicked first waits as a dashed ring.
  const drawMapPoints = () => {
    const wm = worldMap, layer = mapPoints;
    if (!wm || !layer) return;
    layer.clearLayers();
    markers.clear();
    wiz.draft.points.forEach((p, i) => {
      const x = parseNumber(p.x), y = parseNumber(p.y);
      if (x === null || y === null) return;
      const m = L.marker(wm.ll(x, y), {
        icon: L.divIcon({ className: `calib-map-point${i === wiz.selected ? " selected" : ""}`, html: `<span class="n">${i + 1}</span>`, iconSize: [16, 16], iconAnchor: [8, 8] }),
        draggable: true, keyboard: false, title: `${p.name}: X ${x}, Y ${y} m (drag to move, right-click to remove)`,
      });
      m.on("mousedown", () => { mapTouched = true; });
      m.on("click", () => act.select(i));
      m.on("dragstart", () => act.select(i));
      m.on("drag", () => {
        const [wx, wy] = wm.world(m.getLatLng());
        p.x = metresText(wx);
        p.y = metresText(wy);
        act.updatePointRow(i);
      });
      m.on("dragend", () => act.changed(false));
      m.on("contextmenu", (e: L.LeafletMouseEvent) => {
        L.DomEvent.preventDefault(e.originalEvent);
        act.removePoint(i);
      });
      m.addTo(layer);
      m.getElement()?.setAttribute("data-point-index", String(i));
      markers.set(i, m);
    });
    if (wiz.pendingWorld && wiz.draft.method === "points") {
      L.marker(wm.ll(wiz.pendingWorld[0], wiz.pendingWorld[1]), {
        icon: L.divIcon({ className: "calib-map-point pending", html: `<span class="n">${wiz.draft.points.length + 1} ?</span>`, iconSize: [16, 16], iconAnchor: [8, 8] }),
        interactive: false, keyboard: false,
      }).addTo(layer);
    }
    mapEl.dataset.points = String(markers.size);
    mapEl.dataset.pending = wiz.pendingWorld ? "world" : "";
  };

  // The control point whose world half the next map click gives: the selected one when it
  // lacks it, else the last one that does; null when every point has its world half.
  const awaitingIndex = (): number | null => {
    if (wiz.selected !== null && wiz.draft.points[wiz.selected] && !hasWorld(wiz.draft.points[wiz.selected])) return wiz.selected;
    for (let i = wiz.draft.points.length - 1; i >= 0; i--) if (!hasWorld(wiz.draft.points[i])) return i;
    return null;
  };

  // A click on the map (world metres, not on a marker): the world half of the point waiting for
  // one, else the first half of a new pair (moved by another map click until its pixel comes).
  const mapClick = ([x, y]: [number, number]) => {
    mapTouched = true;
    if (wiz.draft.method !== "points") return;
    const i = awaitingIndex();
    if (i !== null) {
      const p = wiz.draft.points[i];
      p.x = metresText(x);
      p.y = metresText(y);
      if (p.z.trim() === "") p.z = "0";
      wiz.pendingWorld = null;
      wiz.selected = i;
      act.changed(true);
      return;
    }
    wiz.pendingWorld = [x, y];
    wiz.selected = null;
    act.select(null);
    drawMapPoints();
  };

  // What the next click does, above the pair (and a data-state for the tests: idle, need-map,
  // need-image).
  const renderPairHint = () => {
    if (wiz.draft.method !== "points") {
      pairHint.hidden = true;
      return;
    }
    pairHint.hidden = false;
    const i = awaitingIndex();
    let state: string, text: string;
    if (wiz.pendingWorld) {
      state = "need-image";
      text = `Point ${wiz.draft.points.length + 1}: now click the same place on the snapshot (Esc cancels; another map click moves it).`;
    } else if (i !== null) {
      state = "need-map";
      text = `Point ${i + 1}: now click its place on the map, or type its X and Y in the table.`;
    } else {
      state = "idle";
      text = `Click a ground point on the snapshot, then the same point on the map (or the map first). ${wiz.draft.points.length} point${wiz.draft.points.length === 1 ? "" : "s"} so far.`;
    }
    pairHint.dataset.state = state;
    pairHint.textContent = text;
    canvas.classList.toggle("calib-await", state === "need-image");
    mapEl.classList.toggle("calib-await", state === "need-map");
  };

  fitButton.addEventListener("click", () => fitMap());

  // The selected point's marker; the markers change class in place: one may be being dragged.
  const markSelected = (i: number | null) => {
    for (const [j, m] of markers) m.getElement()?.classList.toggle("selected", j === i);
  };

  // Fits the map unless the operator moved or zoomed it.
  const refit = () => {
    if (!mapTouched) fitMap();
  };

  // Where a world point (metres) is on the page (client pixels); null while the map is not there.
  const worldToPage = (x: number, y: number): [number, number] | null => {
    if (!worldMap) return null;
    const p = worldMap.map.latLngToContainerPoint(worldMap.ll(x, y));
    const r = mapEl.getBoundingClientRect();
    return [r.left + p.x, r.top + p.y];
  };

  // After the canvas resized: the map as tall, its top-left where it is (no animated pan), so
  // that what is under the mouse stays.
  const resized = () => {
    fitMapHeight();
    worldMap?.map.invalidateSize({ pan: false });
  };

  const remove = () => {
    worldMap?.remove();
    worldMap = null;
  };

  return {
    pairHint, mapBox, show, resized, fitMap, refit, drawMapCameras, drawMapPoints, renderPairHint, markSelected,
    worldToPage, ready: () => worldMap !== null, remove,
  };
}

export type PairMap = ReturnType<typeof createPairMap>;
