// The site's map settings: an optional floor-plan image placed in the world frame, and an optional
// geo-reference that puts the world frame on a street map, kept in this browser's localStorage
// (the street map's tiles are the server's: session.ts);
// and the server's site (GET /api/v1/site): the areas the map outlines and fits, the plan the
// server keeps (shown unless this browser has its own), and fusion's coverage rule, which the
// cameras' footprints follow.
import { api } from "./api";
import type { GeoReference } from "./geometry";

export interface SiteArea { name: string; outline: [number, number][] }
export interface Coverage { person_height_m: number; min_person_px: number }
interface ServerSite {
  areas: SiteArea[];
  plan: { image: string; metres_per_px: number; anchor_px: [number, number]; anchor_world: [number, number]; width_px: number; height_px: number; source: string } | null;
  coverage: Coverage;
}

let server: ServerSite | null = null;
let planUrl: string | null = null;  // the server's plan image, as the page shows it
export const DEFAULT_COVERAGE: Coverage = { person_height_m: 1.7, min_person_px: 30 };

// Reads the server's site, and its plan image through the API client (with the token in its
// header, which an <img> cannot send; no token in a URL), shown from memory as a blob: URL; on
// failure the map goes on without them (and says nothing more here: the Api reports an
// unreachable server).
export async function refreshServerSite(): Promise<void> {
  try {
    server = await api.get<ServerSite>("/api/v1/site");
  } catch {
    server = null;
  }
  if (planUrl?.startsWith("blob:")) URL.revokeObjectURL(planUrl);
  planUrl = null;
  const image = server?.plan?.image;
  if (!image) return;
  if (!image.startsWith("/")) {
    planUrl = image;  // a data: URL
    return;
  }
  try {
    planUrl = URL.createObjectURL(await api.blob(image, "image/*"));
  } catch {
    planUrl = null;
  }
}

export function siteAreas(): SiteArea[] {
  return server?.areas ?? [];
}

export function siteCoverage(): Coverage {
  return server?.coverage ?? DEFAULT_COVERAGE;
}

// The server's plan as a FloorPlan, or null.
function serverFloorPlan(): FloorPlan | null {
  const p = server?.plan;
  if (!p || !planUrl) return null;
  return { image: planUrl, metres_per_px: p.metres_per_px, anchor_px: p.anchor_px, anchor_world: p.anchor_world,
    width_px: p.width_px, height_px: p.height_px, opacity: 0.85, from_server: true };
}

export interface FloorPlan {
  image: string;           // a data: URL (or, for the server's plan, a blob: URL)
  metres_per_px: number;   // the plan's scale
  anchor_px: [number, number];   // a pixel of the plan (x right, y down from the top-left) ...
  anchor_world: [number, number];  // ... and the world point (metres) it shows
  width_px: number;
  height_px: number;
  opacity: number;
  from_server?: boolean;   // the server's plan (GET /api/v1/site), not this browser's
}

export interface SiteSettings {
  floor_plan: FloorPlan | null;
  geo: GeoReference | null;
}

const KEY = "campos.site";

// A "tiles" entry that an older dashboard kept here is ignored: the tile host is the server's
// (campos serve --map-tiles), the only one the page's Content-Security-Policy allows.
export function loadSite(): SiteSettings {
  try {
    const raw = localStorage.getItem(KEY);
    if (raw) {
      const s = JSON.parse(raw) as Partial<SiteSettings>;
      return { floor_plan: s.floor_plan ?? serverFloorPlan(), geo: s.geo ?? null };
    }
  } catch {
    // a damaged entry: start again
  }
  return { floor_plan: serverFloorPlan(), geo: null };
}

// Throws when the browser's storage is full (a large plan image). The server's plan is not kept
// here: it comes from the server each time.
export function saveSite(s: SiteSettings): void {
  const own: SiteSettings = { floor_plan: s.floor_plan?.from_server ? null : s.floor_plan, geo: s.geo };
  localStorage.setItem(KEY, JSON.stringify(own));
}

// The world rectangle the plan covers: [[min_x, min_y], [max_x, max_y]]. Pixel rows grow
// downwards while world Y grows upwards, so the plan's top edge is its largest Y.
export function floorPlanBounds(p: FloorPlan): [[number, number], [number, number]] {
  const left = p.anchor_world[0] - p.anchor_px[0] * p.metres_per_px;
  const top = p.anchor_world[1] + p.anchor_px[1] * p.metres_per_px;
  return [[left, top - p.height_px * p.metres_per_px], [left + p.width_px * p.metres_per_px, top]];
}
