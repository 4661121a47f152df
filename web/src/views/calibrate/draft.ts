// The calibration wizard's inputs: the draft the operator edits (control points or vanishing
// lines), read back from the browser's storage or from a stored calibration's inputs, and the pure
// helpers over it that the wizard's parts share.

export type Method = "points" | "vanishing";
export type Axis = "x" | "y" | "z";
export type Tool = Axis | "origin" | "reference";  // what the next clicks draw, method "vanishing"
export type Pixel = [number, number];                        // image pixels
export type Segment = [number, number, number, number];      // image pixels: u1, v1, u2, v2

// A control point as the operator typed it: the pixel clicked, the world position as text (so
// that what was typed, even half-typed, is kept in the draft).
export interface PointDraft { name: string; u: number; v: number; x: string; y: string; z: string }

export interface VanishingDraft {
  lines: Record<Axis, Segment[]>;
  origin: Pixel | null;
  scale: "segment" | "height";  // the scale from a reference segment or from the camera height
  refAxis: Axis;
  refSegment: Segment | null;
  refLength: string;            // metres, as typed
  cameraHeight: string;         // metres, as typed
}

// Everything the operator entered: kept in localStorage while unsaved.
export interface Draft {
  method: Method;
  points: PointDraft[];
  ransac: boolean;
  threshold: string;  // px, as typed
  // Fields of a points solve that the wizard does not edit (intrinsics, ground_z_m, check,
  // segments: a solve made through the API may have them), kept from the inputs of the version
  // being re-edited and sent again with the next solve, so that re-editing does not drop them.
  carried: Record<string, unknown>;
  vanishing: VanishingDraft;
}

// The fields of a points solve request that the wizard edits itself.
const EDITED_POINT_FIELDS = new Set(["method", "image_size", "correspondences", "ransac", "threshold_px", "apply"]);

export const AXES: Axis[] = ["x", "y", "z"];

// An empty set of inputs for a method.
export function emptyDraft(method: Method = "points"): Draft {
  return {
    method,
    points: [],
    ransac: false,
    threshold: "4",
    carried: {},
    vanishing: {
      lines: { x: [], y: [], z: [] }, origin: null, scale: "segment", refAxis: "x", refSegment: null,
      refLength: "", cameraHeight: "",
    },
  };
}

export function isRecord(v: unknown): v is Record<string, unknown> {
  return typeof v === "object" && v !== null && !Array.isArray(v);
}

export function isFiniteNumber(v: unknown): v is number {
  return typeof v === "number" && Number.isFinite(v);
}

// [u, v] in image pixels, or null when v is not that.
export function readPixel(v: unknown): Pixel | null {
  return Array.isArray(v) && v.length === 2 && isFiniteNumber(v[0]) && isFiniteNumber(v[1]) ? [v[0], v[1]] : null;
}

// A segment in image pixels, in either form api/vanishing_json.cpp ReadSegment accepts:
// [u1, v1, u2, v2] or [[u1, v1], [u2, v2]].
export function readSegment(v: unknown): Segment | null {
  if (Array.isArray(v) && v.length === 4 && v.every(isFiniteNumber)) return [v[0], v[1], v[2], v[3]];
  if (Array.isArray(v) && v.length === 2) {
    const a = readPixel(v[0]), b = readPixel(v[1]);
    if (a && b) return [a[0], a[1], b[0], b[1]];
  }
  return null;
}

export function readSegments(v: unknown): Segment[] {
  if (!Array.isArray(v)) return [];
  return v.map(readSegment).filter((s): s is Segment => s !== null);
}

export function readAxis(v: unknown): Axis {
  return v === "y" || v === "z" ? v : "x";
}

export function asText(v: unknown, fallback = ""): string {
  if (typeof v === "string") return v;
  if (isFiniteNumber(v)) return String(v);
  return fallback;
}

// A draft read back from localStorage (our own format), or null when it is not one.
export function parseDraft(v: unknown): Draft | null {
  if (!isRecord(v) || (v.method !== "points" && v.method !== "vanishing")) return null;
  const d = emptyDraft(v.method);
  if (Array.isArray(v.points)) {
    for (const p of v.points) {
      if (!isRecord(p) || !isFiniteNumber(p.u) || !isFiniteNumber(p.v)) continue;
      d.points.push({ name: asText(p.name), u: p.u, v: p.v, x: asText(p.x), y: asText(p.y), z: asText(p.z, "0") });
    }
  }
  d.ransac = v.ransac === true;
  d.threshold = asText(v.threshold, "4");
  if (isRecord(v.carried)) d.carried = { ...v.carried };
  const van = v.vanishing;
  if (isRecord(van)) {
    const lines = isRecord(van.lines) ? van.lines : {};
    d.vanishing = {
      lines: { x: readSegments(lines.x), y: readSegments(lines.y), z: readSegments(lines.z) },
      origin: readPixel(van.origin),
      scale: van.scale === "height" ? "height" : "segment",
      refAxis: readAxis(van.refAxis),
      refSegment: readSegment(van.refSegment),
      refLength: asText(van.refLength),
      cameraHeight: asText(van.cameraHeight),
    };
  }
  return d;
}

// The inputs a stored calibration was solved from (a SolveRequest, as the server keeps it) as a
// draft, or null when they are missing or not a solve's.
export function draftFromInputs(v: unknown): Draft | null {
  if (!isRecord(v)) return null;
  if (v.method === "points") {
    const d = emptyDraft("points");
    if (!Array.isArray(v.correspondences)) return null;
    v.correspondences.forEach((c, i) => {
      if (!isRecord(c) || !isFiniteNumber(c.u) || !isFiniteNumber(c.v)) return;
      d.points.push({
        name: typeof c.name === "string" && c.name ? c.name : `P${i + 1}`,
        u: c.u, v: c.v, x: asText(c.x), y: asText(c.y), z: asText(c.z, "0"),
      });
    });
    d.ransac = v.ransac === true;
    d.threshold = asText(v.threshold_px, "4");
    for (const [key, value] of Object.entries(v)) {
      if (!EDITED_POINT_FIELDS.has(key)) d.carried[key] = value;
    }
    return d;
  }
  if (v.method === "vanishing" && isRecord(v.lines)) {
    const d = emptyDraft("vanishing");
    const l = v.lines;
    const van = d.vanishing;
    van.lines = { x: readSegments(l.x), y: readSegments(l.y), z: readSegments(l.z) };
    van.origin = readPixel(l.origin_px);
    if (isRecord(l.reference)) {
      const r = l.reference;
      if ("camera_height_m" in r) {
        van.scale = "height";
        van.cameraHeight = asText(r.camera_height_m);
      } else {
        van.scale = "segment";
        van.refAxis = readAxis(r.axis);
        van.refSegment = readSegment(r.segment_px);
        van.refLength = asText(r.length_m);
      }
    }
    return d;
  }
  return null;
}

// A number typed in an input, or null when it is empty or not a finite number.
export function parseNumber(s: string): number | null {
  const t = s.trim();
  if (t === "") return null;
  const n = Number(t);
  return Number.isFinite(n) ? n : null;
}

// Image pixels rounded to 1/100 px: what a click can mean, and tidy JSON.
export function roundPx(x: number): number {
  return Math.round(x * 100) / 100;
}

// A number for the report, "—" when the server had none.
export function fmt(v: number | null | undefined, digits: number, unit = ""): string {
  return v === null || v === undefined || !Number.isFinite(v) ? "—" : `${v.toFixed(digits)}${unit}`;
}

export function fmtPixel(p: Pixel): string {
  return `(${p[0].toFixed(1)}, ${p[1].toFixed(1)})`;
}

// What the vanishing inputs still lack before a solve, in words (empty when complete).
export function missingVanishing(v: VanishingDraft): string[] {
  const out: string[] = [];
  for (const a of ["x", "y"] as const) {
    const n = 2 - v.lines[a].length;
    if (n > 0) out.push(`${n} more ${a.toUpperCase()} line${n > 1 ? "s" : ""}`);
  }
  if (!v.origin) out.push("the origin");
  if (v.scale === "segment") {
    if (!v.refSegment) out.push("the reference segment");
    const len = parseNumber(v.refLength);
    if (len === null || len <= 0) out.push("the reference length (m)");
  } else {
    const hgt = parseNumber(v.cameraHeight);
    if (hgt === null || hgt <= 0) out.push("the camera height (m)");
  }
  return out;
}

// The summary's "rejected" in words: the API sends the indices of the inputs RANSAC rejected

// Metres from a map click as the table shows them: to the millimetre.
export function metresText(v: number): string {
  return String(Math.round(v * 1000) / 1000);
}

// The point has its world half: X and Y are numbers.
export function hasWorld(p: PointDraft): boolean {
  return parseNumber(p.x) !== null && parseNumber(p.y) !== null;
}

// The next free default name "P<n>" for a control point.
export function nextPointName(points: PointDraft[]): string {
  let n = points.length + 1;
  const used = new Set(points.map((p) => p.name));
  while (used.has(`P${n}`)) n++;
  return `P${n}`;
}

// A small offscreen canvas of the quality grid, one canvas pixel per cell (row-major as the API
