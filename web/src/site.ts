// The site's map settings: an optional floor-plan image placed in the world frame, and an optional
// geo-reference that puts the world frame on a street map. Kept in this browser's localStorage
// (campos's API has no site resource yet), so each operator's browser keeps its own.
import type { GeoReference } from "./geometry";

export interface FloorPlan {
  image: string;           // a data: URL
  metres_per_px: number;   // the plan's scale
  anchor_px: [number, number];   // a pixel of the plan (x right, y down from the top-left) ...
  anchor_world: [number, number];  // ... and the world point (metres) it shows
  width_px: number;
  height_px: number;
  opacity: number;
}

export interface SiteSettings {
  floor_plan: FloorPlan | null;
  geo: GeoReference | null;
  tiles: string;  // the street map's tile URL template
}

const KEY = "campos.site";
export const DEFAULT_TILES = "https://tile.openstreetmap.org/{z}/{x}/{y}.png";

export function loadSite(): SiteSettings {
  try {
    const raw = localStorage.getItem(KEY);
    if (raw) {
      const s = JSON.parse(raw) as Partial<SiteSettings>;
      return { floor_plan: s.floor_plan ?? null, geo: s.geo ?? null, tiles: s.tiles || DEFAULT_TILES };
    }
  } catch {
    // a damaged entry: start again
  }
  return { floor_plan: null, geo: null, tiles: DEFAULT_TILES };
}

// Throws when the browser's storage is full (a large plan image).
export function saveSite(s: SiteSettings): void {
  localStorage.setItem(KEY, JSON.stringify(s));
}

// The world rectangle the plan covers: [[min_x, min_y], [max_x, max_y]]. Pixel rows grow
// downwards while world Y grows upwards, so the plan's top edge is its largest Y.
export function floorPlanBounds(p: FloorPlan): [[number, number], [number, number]] {
  const left = p.anchor_world[0] - p.anchor_px[0] * p.metres_per_px;
  const top = p.anchor_world[1] + p.anchor_px[1] * p.metres_per_px;
  return [[left, top - p.height_px * p.metres_per_px], [left + p.width_px * p.metres_per_px, top]];
}
