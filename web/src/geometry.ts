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

// ---------------------------------------------------------------------------------------------
// World to image through the full camera model, and world segments clipped to what the camera
// sees. Image pixels are the API's: u right, v down, (0, 0) the centre of the top-left pixel.

export type Pixel2 = [number, number];

// Normalised undistorted (x, y) = (X_c / Z_c, Y_c / Z_c) to normalised distorted (x_d, y_d),
// through the calibration's lens model (engine/calib/camera_model.hpp):
// - "opencv": x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2), y_d likewise;
// - "tsai": stated from the distorted side, x = x_d (1 + k1 r_d^2): r_d solves
//   r_d (1 + k1 r_d^2) = r by Newton's method; with k1 < 0 radii beyond the model's reach give null.
function distortNormalised(d: Calibration["distortion"], x: number, y: number): Pixel2 | null {
  if (d.model === "opencv") {
    const k1 = d.k1 ?? 0, k2 = d.k2 ?? 0, k3 = d.k3 ?? 0, p1 = d.p1 ?? 0, p2 = d.p2 ?? 0;
    const r2 = x * x + y * y;
    const radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
    return [x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x), y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y];
  }
  const k1 = d.k1 ?? 0;
  const r = Math.hypot(x, y);
  if (d.model !== "tsai" || k1 === 0 || r === 0) return [x, y];
  let rd = r;
  if (k1 < 0) {
    // r(r_d) = r_d (1 + k1 r_d^2) peaks at r_d = 1 / sqrt(-3 k1): no r_d reaches beyond.
    const peak = 1 / Math.sqrt(-3 * k1);
    if (r > peak * (1 + k1 * peak * peak)) return null;
    rd = 0;
  }
  for (let i = 0; i < 100; i++) {
    const step = (rd * (1 + k1 * rd * rd) - r) / (1 + 3 * k1 * rd * rd);
    rd -= step;
    if (Math.abs(step) <= 1e-15 * Math.max(1, rd)) break;
  }
  return [(x * rd) / r, (y * rd) / r];
}

// Normalised undistorted (x, y) to pixels: the lens model, then u = fx x_d + skew y_d + cx,
// v = fy y_d + cy. Null where Tsai's model cannot reach.
export function normalisedToPixel(c: Calibration, x: number, y: number): Pixel2 | null {
  const p = distortNormalised(c.distortion, x, y);
  if (!p) return null;
  const k = c.intrinsics;
  return [k.fx * p[0] + (k.skew ?? 0) * p[1] + k.cx, k.fy * p[1] + k.cy];
}

// Pixel to normalised undistorted (x, y): K^-1, then the lens model undone (Tsai exactly; OpenCV's
// by Gauss-Newton from the distorted point, the Jacobian by central differences). Null where
// OpenCV's model does not converge.
export function pixelToNormalised(c: Calibration, u: number, v: number): Pixel2 | null {
  const { fx, fy, cx, cy } = c.intrinsics;
  const yd = (v - cy) / fy;
  const xd = (u - cx - (c.intrinsics.skew ?? 0) * yd) / fx;
  const d = c.distortion;
  if (d.model === "tsai") {
    const s = 1 + (d.k1 ?? 0) * (xd * xd + yd * yd);
    return [xd * s, yd * s];
  }
  if (d.model !== "opencv") return [xd, yd];
  const f = (x: number, y: number) => distortNormalised(d, x, y)!;  // never null for "opencv"
  let x = xd, y = yd;
  const h = 1e-7;
  for (let i = 0; i < 50; i++) {
    const [px, py] = f(x, y);
    const rx = px - xd, ry = py - yd;
    if (Math.hypot(rx, ry) < 1e-12) return [x, y];
    const [ax, ay] = f(x + h, y), [bx, by] = f(x - h, y), [cx2, cy2] = f(x, y + h), [dx2, dy2] = f(x, y - h);
    const j00 = (ax - bx) / (2 * h), j10 = (ay - by) / (2 * h), j01 = (cx2 - dx2) / (2 * h), j11 = (cy2 - dy2) / (2 * h);
    const det = j00 * j11 - j01 * j10;
    if (Math.abs(det) < 1e-12) return null;
    x -= (j11 * rx - j01 * ry) / det;
    y -= (-j10 * rx + j00 * ry) / det;
    if (!Number.isFinite(x) || !Number.isFinite(y)) return null;
  }
  const [px, py] = f(x, y);
  return Math.hypot(px - xd, py - yd) < 1e-9 ? [x, y] : null;
}

// X_c = R X_w + t (metres).
export function cameraFromWorld(c: Calibration, X: Vec3): Vec3 {
  const R = c.camera_from_world.rotation, t = c.camera_from_world.translation_m;
  return [0, 1, 2].map((i) => R[i][0] * X[0] + R[i][1] * X[1] + R[i][2] * X[2] + t[i]) as Vec3;
}

// A world point (metres) in image pixels, through the full lens model; null behind the camera.
export function projectToImage(c: Calibration, X: Vec3): Pixel2 | null {
  const p = cameraFromWorld(c, X);
  if (!(p[2] > 1e-9)) return null;
  return normalisedToPixel(c, p[0] / p[2], p[1] / p[2]);
}

// The region of the normalised image plane (x = X_c / Z_c, y = Y_c / Z_c) that the image shows:
// the bounding box of its border undone through the lens model, widened by `margin` of its size.
// Inside it the lens model is used where it was fitted, so a projected line cannot fold back
// into the image from far outside it (a polynomial distortion does, past its valid radius).
export interface NormalisedBox { x0: number; y0: number; x1: number; y1: number }
export function imageNormalisedBox(c: Calibration, margin = 0.05): NormalisedBox {
  const { width, height } = c.image_size;
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  const n = 8;
  for (let i = 0; i <= n; i++) {
    const f = i / n;
    for (const [u, v] of [[f * width - 0.5, -0.5], [f * width - 0.5, height - 0.5], [-0.5, f * height - 0.5], [width - 0.5, f * height - 0.5]]) {
      const p = pixelToNormalised(c, u, v);
      if (!p) continue;
      x0 = Math.min(x0, p[0]); x1 = Math.max(x1, p[0]);
      y0 = Math.min(y0, p[1]); y1 = Math.max(y1, p[1]);
    }
  }
  if (!(x1 > x0 && y1 > y0)) {
    // The lens model could not be undone at the border: the pinhole's box.
    const { fx, fy, cx, cy } = c.intrinsics;
    [x0, x1, y0, y1] = [(-0.5 - cx) / fx, (width - 0.5 - cx) / fx, (-0.5 - cy) / fy, (height - 0.5 - cy) / fy];
  }
  const mx = (x1 - x0) * margin, my = (y1 - y0) * margin;
  return { x0: x0 - mx, y0: y0 - my, x1: x1 + mx, y1: y1 + my };
}

// The world segment A-B (metres) as an image polyline (pixels), or null when no part of it is
// in view. Exact clipping first, then sampling for the lens:
// 1. in the camera frame, the part in front of the camera (Z_c >= 1 mm): a segment that runs
//    behind the camera is cut where it crosses, never joined through infinity;
// 2. its perspective image, still a straight segment in the normalised plane, is cut to the
//    image's box (Liang-Barsky), so every point drawn is one the lens model is valid for;
// 3. that segment is sampled (`samples` pieces; 1 for a camera without distortion, whose image
//    of a straight line is straight) and each sample goes through the lens model and K.
export function worldSegmentToImage(c: Calibration, A: Vec3, B: Vec3, box: NormalisedBox, samples = 16): Pixel2[] | null {
  const NEAR = 1e-3;
  let a = cameraFromWorld(c, A), b = cameraFromWorld(c, B);
  if (a[2] < NEAR && b[2] < NEAR) return null;
  const cut = (p: Vec3, q: Vec3): Vec3 => {  // the point of p-q at Z_c = NEAR
    const s = (NEAR - p[2]) / (q[2] - p[2]);
    return [p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1]), NEAR];
  };
  if (a[2] < NEAR) a = cut(a, b);
  else if (b[2] < NEAR) b = cut(b, a);
  const x0 = a[0] / a[2], y0 = a[1] / a[2];
  const dx = b[0] / b[2] - x0, dy = b[1] / b[2] - y0;
  // Liang-Barsky: p(s) = p0 + s d, s in [0, 1], inside the box.
  let s0 = 0, s1 = 1;
  for (const [p, q] of [[-dx, x0 - box.x0], [dx, box.x1 - x0], [-dy, y0 - box.y0], [dy, box.y1 - y0]]) {
    if (p === 0) {
      if (q < 0) return null;
      continue;
    }
    const r = q / p;
    if (p < 0) s0 = Math.max(s0, r);
    else s1 = Math.min(s1, r);
    if (s0 > s1) return null;
  }
  const n = c.distortion.model === "none" ? 1 : Math.max(1, samples);
  const out: Pixel2[] = [];
  for (let i = 0; i <= n; i++) {
    const s = s0 + ((s1 - s0) * i) / n;
    const px = normalisedToPixel(c, x0 + s * dx, y0 + s * dy);
    if (px) out.push(px);
  }
  return out.length >= 2 ? out : null;
}

// A ground grid for the camera: its spacing (metres) and the world rectangle it covers. The area
// is the ground the image shows (its border back-projected, cut at `range` metres from the point
// under the camera), where `range` is as far as a cell still spans about 3 px of image depth
// (for a camera h metres up with focal length f px, a cell of s metres at distance d spans
// about f h s / d^2 px: d = sqrt(f h s / 3)). The spacing is 1 m unless that gives more than
// `maxLines` lines (then 2, 5, 10, ... m) or fewer than 4 (then 0.5, 0.2 or 0.1 m).
export interface GroundGrid { step: number; minX: number; minY: number; maxX: number; maxY: number }
export function groundGrid(c: Calibration, maxLines = 60): GroundGrid | null {
  const C = cameraCentre(c);
  const height = C[2] - (c.ground_z_m ?? 0);
  if (!(height > 0)) return null;
  const f = Math.max(c.intrinsics.fx, c.intrinsics.fy);
  const area = (step: number): GroundGrid | null => {
    const range = Math.min(500, Math.max(5, Math.sqrt((f * height * step) / 3)));
    const fp = groundFootprint(c, range, 16);
    if (fp.length < 3) return null;
    const xs = fp.map((p) => p[0]), ys = fp.map((p) => p[1]);
    return { step, minX: Math.min(...xs), minY: Math.min(...ys), maxX: Math.max(...xs), maxY: Math.max(...ys) };
  };
  const lines = (g: GroundGrid) => (g.maxX - g.minX) / g.step + (g.maxY - g.minY) / g.step;
  let grid = area(1);
  if (!grid) return null;
  if (lines(grid) > maxLines) {
    for (const step of [2, 5, 10, 20, 50, 100]) {
      const g = area(step);
      if (!g) break;
      grid = g;
      if (lines(g) <= maxLines) break;
    }
  } else if (lines(grid) < 4) {
    for (const step of [0.5, 0.2, 0.1]) {
      const g = area(step);
      if (!g) break;
      grid = g;
      if (lines(g) >= 4) break;
    }
  }
  return grid;
}
