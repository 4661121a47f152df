// Camera geometry for the map and the 3-D view, from a calibration (X_c = R X_w + t, metres,
// world Z up). Pinhole only: lens distortion is ignored here, which moves a footprint's edge by
// at most a few pixels' worth of ground for the distortions campos meets.
import type { Calibration } from "./types";

export type Vec3 = [number, number, number];

// C = -R^T t: the camera centre in the world frame.
export function cameraCentre(c: Calibration): Vec3 {
  const R = c.camera_from_world.rotation;
  const t = c.camera_from_world.translation_m;
  return [0, 1, 2].map((j) => -(R[0][j] * t[0] + R[1][j] * t[1] + R[2][j] * t[2])) as Vec3;
}

// The world direction of the ray through pixel (u, v): R^T K^-1 [u v 1]^T (not normalised).
export function pixelRay(c: Calibration, u: number, v: number): Vec3 {
  const { fx, fy, cx, cy } = c.intrinsics;
  const skew = c.intrinsics.skew ?? 0;
  const yc = (v - cy) / fy;
  const xc = (u - cx - skew * yc) / fx;
  const R = c.camera_from_world.rotation;
  const cam: Vec3 = [xc, yc, 1];
  return [0, 1, 2].map((j) => R[0][j] * cam[0] + R[1][j] * cam[1] + R[2][j] * cam[2]) as Vec3;
}

// Where the ray through (u, v) meets the ground plane z = ground_z_m, or null when it points at or
// above the horizon.
export function pixelToGround(c: Calibration, u: number, v: number): [number, number] | null {
  const C = cameraCentre(c);
  const d = pixelRay(c, u, v);
  const g = c.ground_z_m ?? 0;
  if (Math.abs(d[2]) < 1e-12) return null;
  const s = (g - C[2]) / d[2];
  if (s <= 0) return null;
  return [C[0] + s * d[0], C[1] + s * d[1]];
}

// The ground seen by the camera: the image border back-projected onto the ground, each point at
// most maxRange metres from the point under the camera (rays above the horizon are cut there).
export function groundFootprint(c: Calibration, maxRange = 50, perEdge = 12): [number, number][] {
  const { width, height } = c.image_size;
  const C = cameraCentre(c);
  const border: [number, number][] = [];
  const corners: [number, number][] = [[-0.5, -0.5], [width - 0.5, -0.5], [width - 0.5, height - 0.5], [-0.5, height - 0.5]];
  for (let e = 0; e < 4; e++) {
    const [u0, v0] = corners[e];
    const [u1, v1] = corners[(e + 1) % 4];
    for (let i = 0; i < perEdge; i++) {
      const f = i / perEdge;
      border.push([u0 + (u1 - u0) * f, v0 + (v1 - v0) * f]);
    }
  }
  const out: [number, number][] = [];
  for (const [u, v] of border) {
    const p = pixelToGround(c, u, v);
    const d = pixelRay(c, u, v);
    let dx: number, dy: number;
    if (p) {
      dx = p[0] - C[0];
      dy = p[1] - C[1];
      const r = Math.hypot(dx, dy);
      if (r <= maxRange) {
        out.push(p);
        continue;
      }
    } else {
      dx = d[0];
      dy = d[1];
    }
    const r = Math.hypot(dx, dy);
    if (r < 1e-9) continue;
    out.push([C[0] + (dx / r) * maxRange, C[1] + (dy / r) * maxRange]);
  }
  return out;
}

// The world points of the frustum's far corners, at `depth` metres along the optical axis, for
// drawing a camera as a pyramid: [top-left, top-right, bottom-right, bottom-left].
export function frustumCorners(c: Calibration, depth: number): Vec3[] {
  const C = cameraCentre(c);
  const { width, height } = c.image_size;
  const px: [number, number][] = [[0, 0], [width, 0], [width, height], [0, height]];
  return px.map(([u, v]) => {
    const d = pixelRay(c, u, v);  // its camera-frame z is 1, so depth scales it directly
    return [C[0] + d[0] * depth, C[1] + d[1] * depth, C[2] + d[2] * depth] as Vec3;
  });
}

// The 1-sigma ellipse of a 2x2 covariance [xx, xy, yy]: semi-axes (metres) and the angle of the
// major axis from +X (radians).
export function covarianceEllipse(cov: [number, number, number]): { a: number; b: number; angle: number } {
  const [xx, xy, yy] = cov;
  const tr = xx + yy;
  const det = xx * yy - xy * xy;
  const disc = Math.sqrt(Math.max(0, (tr * tr) / 4 - det));
  const l1 = Math.max(0, tr / 2 + disc);
  const l2 = Math.max(0, tr / 2 - disc);
  const angle = 0.5 * Math.atan2(2 * xy, xx - yy);
  return { a: Math.sqrt(l1), b: Math.sqrt(l2), angle };
}

// The polygon of an ellipse centred at (x, y) scaled by k sigmas.
export function ellipsePolygon(x: number, y: number, cov: [number, number, number], k = 2, n = 24): [number, number][] {
  const { a, b, angle } = covarianceEllipse(cov);
  const out: [number, number][] = [];
  const ca = Math.cos(angle), sa = Math.sin(angle);
  for (let i = 0; i < n; i++) {
    const th = (2 * Math.PI * i) / n;
    const ex = k * a * Math.cos(th), ey = k * b * Math.sin(th);
    out.push([x + ca * ex - sa * ey, y + sa * ex + ca * ey]);
  }
  return out;
}

// A geo-reference: the world origin's latitude and longitude, and the bearing of world +X
// (degrees clockwise from north). A local tangent plane: good to centimetres over a campus.
export interface GeoReference { lat: number; lon: number; x_bearing_deg: number }

const EARTH_RADIUS_M = 6378137;

export function worldToLatLon(g: GeoReference, x: number, y: number): [number, number] {
  // World +X points along the bearing; +Y is 90 degrees anticlockwise of it (Z up, right-handed).
  const b = (g.x_bearing_deg * Math.PI) / 180;
  const east = x * Math.sin(b) - y * Math.cos(b);
  const north = x * Math.cos(b) + y * Math.sin(b);
  const lat = g.lat + (north / EARTH_RADIUS_M) * (180 / Math.PI);
  const lon = g.lon + (east / (EARTH_RADIUS_M * Math.cos((g.lat * Math.PI) / 180))) * (180 / Math.PI);
  return [lat, lon];
}

export function latLonToWorld(g: GeoReference, lat: number, lon: number): [number, number] {
  const north = ((lat - g.lat) * Math.PI / 180) * EARTH_RADIUS_M;
  const east = ((lon - g.lon) * Math.PI / 180) * EARTH_RADIUS_M * Math.cos((g.lat * Math.PI) / 180);
  const b = (g.x_bearing_deg * Math.PI) / 180;
  return [east * Math.sin(b) + north * Math.cos(b), -east * Math.cos(b) + north * Math.sin(b)];
}
