// Where a camera is useful on the ground, by fusion's own rule (engine/fuse/coverage.hpp, whose
// parameters GET /api/v1/site gives): a person `person_height_m` tall standing there has their
// middle inside the image and is at least `min_person_px` tall in it, and the point is within the
// camera's options.max_range_m of the point under it. The map draws each camera's footprint as
// this region (the convex hull of a grid of the ground points that pass), not as everything its
// image reaches up to the horizon. Pinhole only, as geometry.ts.
import { cameraCentre } from "./geometry";
import type { Coverage } from "./site";
import type { Calibration } from "./types";

type P2 = [number, number];

// The pixel of world point (x, y, z), or null behind the camera.
function project(c: Calibration, x: number, y: number, z: number): P2 | null {
  const R = c.camera_from_world.rotation, t = c.camera_from_world.translation_m;
  const xc = R[0][0] * x + R[0][1] * y + R[0][2] * z + t[0];
  const yc = R[1][0] * x + R[1][1] * y + R[1][2] * z + t[1];
  const zc = R[2][0] * x + R[2][1] * y + R[2][2] * z + t[2];
  if (zc <= 1e-6) return null;
  const { fx, fy, cx, cy } = c.intrinsics;
  const skew = c.intrinsics.skew ?? 0;
  return [fx * (xc / zc) + skew * (yc / zc) + cx, fy * (yc / zc) + cy];
}

export function sees(c: Calibration, x: number, y: number, coverage: Coverage, maxRangeM: number): boolean {
  const g = c.ground_z_m ?? 0;
  if (maxRangeM > 0) {
    const C = cameraCentre(c);
    if (Math.hypot(x - C[0], y - C[1]) > maxRangeM) return false;
  }
  const mid = project(c, x, y, g + coverage.person_height_m / 2);
  if (!mid || mid[0] < 0 || mid[1] < 0 || mid[0] >= c.image_size.width || mid[1] >= c.image_size.height) return false;
  const feet = project(c, x, y, g), head = project(c, x, y, g + coverage.person_height_m);
  if (!feet || !head) return false;
  return Math.hypot(head[0] - feet[0], head[1] - feet[1]) >= coverage.min_person_px;
}

// The convex hull (anticlockwise) of points, by Andrew's monotone chain.
function hull(points: P2[]): P2[] {
  const p = [...points].sort((a, b) => a[0] - b[0] || a[1] - b[1]);
  if (p.length < 3) return p;
  const cross = (o: P2, a: P2, b: P2) => (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  const lower: P2[] = [], upper: P2[] = [];
  for (const q of p) {
    while (lower.length >= 2 && cross(lower[lower.length - 2], lower[lower.length - 1], q) <= 0) lower.pop();
    lower.push(q);
  }
  for (let i = p.length - 1; i >= 0; i--) {
    const q = p[i];
    while (upper.length >= 2 && cross(upper[upper.length - 2], upper[upper.length - 1], q) <= 0) upper.pop();
    upper.push(q);
  }
  return lower.slice(0, -1).concat(upper.slice(0, -1));
}

// The camera's useful ground, as a polygon; empty when it sees no one anywhere. The search
// reaches as far as a person can still be `min_person_px` tall (f h / min_px metres of depth),
// or the camera's own range when that is shorter, on a grid of some 240 x 240 points.
export function usefulFootprint(c: Calibration, coverage: Coverage, maxRangeM = 0): P2[] {
  const C = cameraCentre(c);
  const f = Math.max(c.intrinsics.fx, c.intrinsics.fy);
  let reach = (f * coverage.person_height_m) / coverage.min_person_px;
  if (maxRangeM > 0) reach = Math.min(reach, maxRangeM);
  reach = Math.min(Math.max(reach, 1), 2000);
  const step = reach / 120;
  const seen: P2[] = [];
  for (let i = -120; i <= 120; i++) {
    for (let j = -120; j <= 120; j++) {
      const x = C[0] + i * step, y = C[1] + j * step;
      if (sees(c, x, y, coverage, maxRangeM)) seen.push([x, y]);
    }
  }
  return hull(seen);
}
