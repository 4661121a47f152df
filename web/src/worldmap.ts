// A Leaflet map of the site in metres. Without a geo-reference it uses a plain metric plane
// (L.CRS.Simple: lat = world y, lng = world x); with one, a web-mercator street map on which
// world points are placed through the geo-reference. Either way it draws a metric grid of the
// world frame, and the floor plan when one is set.
import L from "leaflet";
import "leaflet/dist/leaflet.css";
import { latLonToWorld, worldToLatLon } from "./geometry";
import { mapTiles } from "./session";
import { floorPlanBounds, type SiteSettings } from "./site";

// The credit a tile layer shows: OpenStreetMap's, as its tile usage policy asks, for its tiles;
// the tile host's name for others.
export function tileAttribution(template: string): string {
  let host = "";
  try {
    host = new URL(template.replace(/^(\w+:\/\/)\{s\}\./, "$1").replace(/\{[^}]*\}/g, "0")).hostname;
  } catch {
    return "";
  }
  return host === "openstreetmap.org" || host.endsWith(".openstreetmap.org") ? "© OpenStreetMap contributors" : `Tiles: ${host}`;
}

export class WorldMap {
  readonly map: L.Map;
  readonly geo: boolean;
  private site: SiteSettings;
  private grid: GridLayer;

  constructor(el: HTMLElement, site: SiteSettings) {
    this.site = site;
    this.geo = site.geo !== null;
    this.map = L.map(el, {
      crs: this.geo ? L.CRS.EPSG3857 : L.CRS.Simple,
      minZoom: this.geo ? 3 : -3,
      maxZoom: this.geo ? 22 : 8,
      zoomSnap: 0.25,
      attributionControl: this.geo,
    });
    if (this.geo) {
      // The server's template: the page's Content-Security-Policy allows images from its host only.
      const tiles = mapTiles();
      L.tileLayer(tiles, { maxZoom: 22, maxNativeZoom: 19, attribution: tileAttribution(tiles) }).addTo(this.map);
    }
    if (site.floor_plan) {
      const [[x0, y0], [x1, y1]] = floorPlanBounds(site.floor_plan);
      if (this.geo) {
        // A geo-referenced site draws its plan axis-aligned in the world frame only when X points
        // east; otherwise the plan is left out of the street map (Leaflet's image overlays cannot
        // rotate) and shows on the metric map.
        if (Math.abs(site.geo!.x_bearing_deg - 90) < 1e-6) {
          L.imageOverlay(site.floor_plan.image, L.latLngBounds(this.ll(x0, y0), this.ll(x1, y1)), { opacity: site.floor_plan.opacity }).addTo(this.map);
        }
      } else {
        L.imageOverlay(site.floor_plan.image, L.latLngBounds(this.ll(x0, y0), this.ll(x1, y1)), { opacity: site.floor_plan.opacity }).addTo(this.map);
      }
    }
    this.grid = new GridLayer(this);
    this.grid.addTo(this.map);
    this.map.setView(this.ll(0, 0), this.geo ? 18 : 3);
  }

  // The map position of world point (x, y), metres.
  ll(x: number, y: number): L.LatLng {
    if (this.site.geo) {
      const [lat, lon] = worldToLatLon(this.site.geo, x, y);
      return L.latLng(lat, lon);
    }
    return L.latLng(y, x);
  }

  // The world point (metres) of a map position.
  world(p: L.LatLng): [number, number] {
    if (this.site.geo) return latLonToWorld(this.site.geo, p.lat, p.lng);
    return [p.lng, p.lat];
  }

  // Shows the world rectangle, with a margin.
  fitWorld(minX: number, minY: number, maxX: number, maxY: number): void {
    const b = L.latLngBounds(this.ll(minX, minY), this.ll(maxX, maxY));
    b.extend(this.ll(minX, maxY)).extend(this.ll(maxX, minY));
    this.map.fitBounds(b.pad(0.1), { animate: false });
  }

  remove(): void {
    this.map.remove();
  }
}

// The world frame's metric grid, drawn on a canvas over the map: lines every 1, 2, 5, 10, ...
// metres, chosen so that lines are 60-150 px apart, the axes darker, labels in metres.
class GridLayer extends L.Layer {
  private canvas: HTMLCanvasElement | null = null;
  private owner: WorldMap;
  constructor(owner: WorldMap) {
    super();
    this.owner = owner;
  }
  onAdd(map: L.Map): this {
    this.canvas = L.DomUtil.create("canvas", "grid-layer") as HTMLCanvasElement;
    this.canvas.style.position = "absolute";
    this.canvas.style.pointerEvents = "none";
    map.getPanes().overlayPane.appendChild(this.canvas);
    map.on("moveend zoomend resize viewreset", this.redraw, this);
    map.on("zoomanim", this.hide, this);
    this.redraw();
    return this;
  }
  onRemove(map: L.Map): this {
    map.off("moveend zoomend resize viewreset", this.redraw, this);
    map.off("zoomanim", this.hide, this);
    this.canvas?.remove();
    this.canvas = null;
    return this;
  }
  private hide(): void {
    if (this.canvas) this.canvas.style.visibility = "hidden";
  }
  private redraw(): void {
    const map = this._map;
    const canvas = this.canvas;
    if (!map || !canvas) return;
    canvas.style.visibility = "visible";
    const size = map.getSize();
    const dpr = window.devicePixelRatio || 1;
    canvas.width = size.x * dpr;
    canvas.height = size.y * dpr;
    canvas.style.width = `${size.x}px`;
    canvas.style.height = `${size.y}px`;
    const topLeft = map.containerPointToLayerPoint([0, 0]);
    L.DomUtil.setPosition(canvas, topLeft);
    const ctx = canvas.getContext("2d")!;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, size.x, size.y);
    // The world box under the view: the four corners back to metres.
    const corners = [[0, 0], [size.x, 0], [size.x, size.y], [0, size.y]].map(([cx, cy]) =>
      this.owner.world(map.containerPointToLatLng([cx, cy])));
    const xs = corners.map((c) => c[0]), ys = corners.map((c) => c[1]);
    const minX = Math.min(...xs), maxX = Math.max(...xs), minY = Math.min(...ys), maxY = Math.max(...ys);
    const pxPerMetre = size.x / Math.max(1e-9, Math.hypot(corners[1][0] - corners[0][0], corners[1][1] - corners[0][1]));
    let step = 1;
    const steps = [0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000];
    for (const s of steps) {
      step = s;
      if (s * pxPerMetre >= 60) break;
    }
    const pt = (x: number, y: number) => map.latLngToContainerPoint(this.owner.ll(x, y));
    ctx.font = "11px system-ui, sans-serif";
    ctx.lineWidth = 1;
    const line = (x0: number, y0: number, x1: number, y1: number, axis: boolean) => {
      const a = pt(x0, y0), b = pt(x1, y1);
      ctx.strokeStyle = axis ? "rgba(20,40,70,0.65)" : "rgba(60,80,110,0.18)";
      ctx.beginPath();
      ctx.moveTo(a.x, a.y);
      ctx.lineTo(b.x, b.y);
      ctx.stroke();
    };
    const fmt = (v: number) => (step < 1 ? v.toFixed(1) : v.toFixed(0)) + " m";
    ctx.fillStyle = "rgba(20,40,70,0.75)";
    for (let x = Math.ceil(minX / step) * step; x <= maxX; x += step) {
      line(x, minY, x, maxY, Math.abs(x) < step / 2);
      const p = pt(x, minY + (maxY - minY) * 0.02);
      if (p.x > 2 && p.x < size.x - 30) ctx.fillText(fmt(x), p.x + 3, size.y - 6);
    }
    for (let y = Math.ceil(minY / step) * step; y <= maxY; y += step) {
      line(minX, y, maxX, y, Math.abs(y) < step / 2);
      const p = pt(minX, y);
      if (p.y > 12 && p.y < size.y - 16) ctx.fillText(fmt(y), 4, p.y - 3);
    }
  }
}
