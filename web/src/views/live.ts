// The live map: targets as dots with their id, a fading trail of the last seconds and their 2-sigma
// uncertainty ellipse; each calibrated camera's ground footprint, coloured by its state.
import L from "leaflet";
import { cameraCache, cameraChangeWatcher } from "../cameras_cache";
import { cameraCentre, ellipsePolygon, groundFootprint } from "../geometry";
import { loadSite } from "../site";
import { stream } from "../stream";
import { append, clear, errorText, formatTime, h, idColour, notify, stateColour } from "../ui";
import { WorldMap } from "../worldmap";
import type { View } from "./view";

const TRAIL_SEGMENTS = 6;  // a trail is drawn as this many pieces, older ones fainter
const FOOTPRINT_RANGE_M = 30;  // footprints are cut this far from the point under the camera

export const liveView: View = (root) => {
  const mapEl = h("div", { class: "map", id: "live-map", "aria-label": "Live map of the targets, metres" });
  const count = h("span", { id: "target-count" }, "0");
  const clock = h("span", { class: "muted", id: "live-clock" }, "");
  const targetList = h("ul", { class: "target-list", id: "target-list" });
  const cameraList = h("ul", { class: "camera-states", id: "live-cameras" });
  const side = h("aside", { class: "side" },
    h("h2", {}, "Targets ", count, " ", clock),
    targetList,
    h("h2", {}, "Cameras"),
    cameraList,
    h("p", { class: "muted small" }, "Dots: targets with their id; lines: the last 10 s; shaded: 2σ uncertainty. Coloured areas: what each camera sees of the ground."));
  append(root, h("div", { class: "split" }, mapEl, side));

  const world = new WorldMap(mapEl, loadSite());
  const footprints = L.layerGroup().addTo(world.map);
  const uncertainty = L.layerGroup().addTo(world.map);
  const trails = L.layerGroup().addTo(world.map);
  const dots = L.layerGroup().addTo(world.map);
  let fitted = false;

  const drawCameras = () => {
    footprints.clearLayers();
    clear(cameraList);
    const boxes: number[][] = [];
    for (const cam of cameraCache.cameras) {
      const live = stream.cameras.get(cam.id);
      const state = live?.state ?? (cam.enabled ? "connecting" : "disabled");
      const colour = stateColour(state);
      const cal = cameraCache.calibrations.get(cam.id);
      if (cal) {
        const fp = groundFootprint(cal, FOOTPRINT_RANGE_M);
        if (fp.length >= 3) {
          L.polygon(fp.map(([x, y]) => world.ll(x, y)), { color: colour, weight: 1, fillOpacity: 0.08, interactive: false }).addTo(footprints);
          for (const [x, y] of fp) boxes.push([x, y]);
        }
        const c = cameraCentre(cal);
        L.circleMarker(world.ll(c[0], c[1]), { radius: 5, color: "#fff", weight: 2, fillColor: colour, fillOpacity: 1 })
          .bindTooltip(`${cam.name}: ${state}`, { direction: "top" }).addTo(footprints);
        boxes.push([c[0], c[1]]);
      }
      append(cameraList, h("li", { "data-camera-id": cam.id },
        h("span", { class: "dot", style: `background:${colour}` }), " ", cam.name, " ",
        h("span", { class: `state ${state}` }, state),
        cal ? null : h("span", { class: "muted small" }, " not calibrated"),
        live?.error ? h("div", { class: "err small" }, live.error) : null));
    }
    if (!fitted && boxes.length > 0) {
      const xs = boxes.map((b) => b[0]), ys = boxes.map((b) => b[1]);
      world.fitWorld(Math.min(...xs), Math.min(...ys), Math.max(...xs), Math.max(...ys));
      fitted = true;
    }
  };

  const drawTargets = () => {
    dots.clearLayers();
    trails.clearLayers();
    uncertainty.clearLayers();
    for (const [id, trail] of stream.trails) {
      if (trail.length < 2) continue;
      const colour = idColour(id);
      const n = trail.length;
      for (let s = 0; s < TRAIL_SEGMENTS; s++) {
        const a = Math.floor((s * (n - 1)) / TRAIL_SEGMENTS), b = Math.floor(((s + 1) * (n - 1)) / TRAIL_SEGMENTS);
        if (b <= a) continue;
        const pts = trail.slice(a, b + 1).map((p) => world.ll(p.x, p.y));
        L.polyline(pts, { color: colour, weight: 2, opacity: 0.15 + (0.7 * (s + 1)) / TRAIL_SEGMENTS, interactive: false }).addTo(trails);
      }
    }
    clear(targetList);
    for (const t of stream.targets) {
      const colour = idColour(t.id);
      L.polygon(ellipsePolygon(t.x, t.y, t.cov).map(([x, y]) => world.ll(x, y)),
        { color: colour, weight: 0.5, fillOpacity: 0.15, interactive: false }).addTo(uncertainty);
      L.circleMarker(world.ll(t.x, t.y), { radius: 6, color: "#fff", weight: 1.5, fillColor: colour, fillOpacity: 1, className: "target-dot" })
        .bindTooltip(String(t.id), { permanent: true, direction: "right", className: "target-label", offset: [6, 0] })
        .addTo(dots);
      const speed = Math.hypot(t.vx, t.vy);
      append(targetList, h("li", { "data-target-id": t.id },
        h("span", { class: "dot", style: `background:${colour}` }), " ",
        h("b", {}, `#${t.id}`), ` (${t.x.toFixed(1)}, ${t.y.toFixed(1)}) m`,
        h("span", { class: "muted small" }, ` ${speed.toFixed(1)} m/s`,
          t.height !== null ? `, ${t.height.toFixed(2)} m tall` : "",
          ` · ${t.cameras.map((c) => cameraCache.name(c)).join(", ")}`)));
    }
    count.textContent = String(stream.targets.length);
    clock.textContent = stream.lastTime ? formatTime(stream.lastTime) : "";
  };

  const camerasChanged = cameraChangeWatcher(drawCameras, (e) => notify(errorText(e), "error"));
  const onMessage = () => {
    drawTargets();
    camerasChanged();
  };
  const unsubscribe = stream.subscribe(onMessage);
  cameraCache.refresh().then(drawCameras, (e) => notify(`Cannot read the cameras: ${errorText(e)}`, "error"));
  drawTargets();
  const resize = new ResizeObserver(() => world.map.invalidateSize());
  resize.observe(mapEl);

  return () => {
    unsubscribe();
    resize.disconnect();
    world.remove();
  };
};
