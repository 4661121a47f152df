// The calibration wizard (#/calibrate/<cameraId>): the operator clicks control points or
// vanishing lines on the camera's snapshot, solves on the server, reviews the quality report drawn
// over the image, and applies the result as the camera's next calibration version. Control points
// pair a pixel of the snapshot with a point of the site's map beside it (the floor plan, or the
// metre grid), so their world X and Y come from a click rather than typed metres. The active
// calibration's ground grid and world axes are drawn over the snapshot.
//
// Four frames appear here. "Image pixels" are the API's: u right, v down, (0, 0) the centre of
// the top-left pixel. "Canvas units" are the canvas's own pixels: the canvas is exactly the
// image's size, so a canvas unit is an image pixel shifted by +0.5. "Screen pixels" are CSS pixels
// of the canvas as displayed (scaled to fit the page). World coordinates are metres, Z up; the
// map shows them through WorldMap (worldmap.ts), whose ll() and world() convert both ways.
import L from "leaflet";
import { api, ApiError } from "../api";
import { cameraCache } from "../cameras_cache";
import { stream, type CameraLive } from "../stream";
import {
  cameraCentre, groundFootprint, groundGrid, imageNormalisedBox, projectToImage, worldSegmentToImage, type Vec3,
} from "../geometry";
import { floorPlanBounds, loadSite, type SiteSettings } from "../site";
import type {
  Calibration, Camera, CameraStatus, Correspondence, ImageSize, QualityReport, SolveRequest,
  SolveResult, StoredCalibration, VanishingLines,
} from "../types";
import { append, clear, errorText, h, notify } from "../ui";
import { WorldMap } from "../worldmap";
import type { View } from "./view";

type Method = "points" | "vanishing";
type Axis = "x" | "y" | "z";
type Tool = Axis | "origin" | "reference";  // what the next clicks draw, method "vanishing"
type Pixel = [number, number];                        // image pixels
type Segment = [number, number, number, number];      // image pixels: u1, v1, u2, v2

// A control point as the operator typed it: the pixel clicked, the world position as text (so
// that what was typed, even half-typed, is kept in the draft).
interface PointDraft { name: string; u: number; v: number; x: string; y: string; z: string }

interface VanishingDraft {
  lines: Record<Axis, Segment[]>;
  origin: Pixel | null;
  scale: "segment" | "height";  // the scale from a reference segment or from the camera height
  refAxis: Axis;
  refSegment: Segment | null;
  refLength: string;            // metres, as typed
  cameraHeight: string;         // metres, as typed
}

// Everything the operator entered: kept in localStorage while unsaved.
interface Draft {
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

// Something on the canvas that can be dragged: where it is (image pixels) and how to move it.
interface Handle { at: Pixel; move: (p: Pixel) => void; pointIndex?: number }

// The "vanishing" part of a solve result (api/vanishing_json.cpp VanishingReportToJson).
interface VanishingPointInfo {
  axis: string;
  segments: number;
  finite: boolean;
  pixel: Pixel | null;
  rms_residual_px: number | null;
  direction_sigma_deg: number | null;
  confidence: number | null;
  near_infinity: boolean;
}
interface VanishingInfo { points: VanishingPointInfo[]; focal_sigma_px: number | null; principal_point_estimated: boolean }

const RETRY_MS = 2000;
const HIT_SCREEN_PX = 9;   // a press this close (screen px) to a point or line end grabs it
const DRAG_SCREEN_PX = 3;  // a press that moves farther than this is a drag, not a click
const AXIS_COLOUR: Record<Axis, string> = { x: "#e53935", y: "#43a047", z: "#1e88e5" };
const AXES: Axis[] = ["x", "y", "z"];
const REFERENCE_COLOUR = "#ff9800";
const POINT_COLOUR = "#ffd600";
const SELECTED_COLOUR = "#00e5ff";
const INLIER_COLOUR = "#00e5ff";
const OUTLIER_COLOUR = "#ff1744";
// The heat map's scale: metres of ground per pixel of image error, logarithmic, green to red.
const HEAT_MIN = 0.005;
const HEAT_MAX = 0.5;
const HEAT_ALPHA = 0.45;
const LIVE_MS = 2000;           // the snapshot's refresh period while "Live" is on
const SNAPSHOT_BACKOFF_MS = 30000;  // the longest wait between failed snapshot fetches
const MAP_FOOTPRINT_M = 30;     // the map fits this camera's footprint cut this far away

// ---------------------------------------------------------------------------------------------
// Pure helpers

// An empty set of inputs for a method.
function emptyDraft(method: Method = "points"): Draft {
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

function isRecord(v: unknown): v is Record<string, unknown> {
  return typeof v === "object" && v !== null && !Array.isArray(v);
}

function isFiniteNumber(v: unknown): v is number {
  return typeof v === "number" && Number.isFinite(v);
}

// [u, v] in image pixels, or null when v is not that.
function readPixel(v: unknown): Pixel | null {
  return Array.isArray(v) && v.length === 2 && isFiniteNumber(v[0]) && isFiniteNumber(v[1]) ? [v[0], v[1]] : null;
}

// A segment in image pixels, in either form api/vanishing_json.cpp ReadSegment accepts:
// [u1, v1, u2, v2] or [[u1, v1], [u2, v2]].
function readSegment(v: unknown): Segment | null {
  if (Array.isArray(v) && v.length === 4 && v.every(isFiniteNumber)) return [v[0], v[1], v[2], v[3]];
  if (Array.isArray(v) && v.length === 2) {
    const a = readPixel(v[0]), b = readPixel(v[1]);
    if (a && b) return [a[0], a[1], b[0], b[1]];
  }
  return null;
}

function readSegments(v: unknown): Segment[] {
  if (!Array.isArray(v)) return [];
  return v.map(readSegment).filter((s): s is Segment => s !== null);
}

function readAxis(v: unknown): Axis {
  return v === "y" || v === "z" ? v : "x";
}

function asText(v: unknown, fallback = ""): string {
  if (typeof v === "string") return v;
  if (isFiniteNumber(v)) return String(v);
  return fallback;
}

// A draft read back from localStorage (our own format), or null when it is not one.
function parseDraft(v: unknown): Draft | null {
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
function draftFromInputs(v: unknown): Draft | null {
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
function parseNumber(s: string): number | null {
  const t = s.trim();
  if (t === "") return null;
  const n = Number(t);
  return Number.isFinite(n) ? n : null;
}

// Image pixels rounded to 1/100 px: what a click can mean, and tidy JSON.
function roundPx(x: number): number {
  return Math.round(x * 100) / 100;
}

// A number for the report, "—" when the server had none.
function fmt(v: number | null | undefined, digits: number, unit = ""): string {
  return v === null || v === undefined || !Number.isFinite(v) ? "—" : `${v.toFixed(digits)}${unit}`;
}

function fmtPixel(p: Pixel): string {
  return `(${p[0].toFixed(1)}, ${p[1].toFixed(1)})`;
}

// The heat colour of a ground error (metres per image pixel): green small, yellow, red large, on
// the logarithmic scale HEAT_MIN..HEAT_MAX.
function heatColour(metresPerPx: number): [number, number, number] {
  const t = Math.min(1, Math.max(0, Math.log(metresPerPx / HEAT_MIN) / Math.log(HEAT_MAX / HEAT_MIN)));
  const green: [number, number, number] = [46, 170, 70], yellow: [number, number, number] = [245, 200, 20], red: [number, number, number] = [215, 40, 40];
  const [a, b, f] = t < 0.5 ? [green, yellow, t * 2] : [yellow, red, (t - 0.5) * 2];
  return [0, 1, 2].map((i) => Math.round(a[i] + (b[i] - a[i]) * f)) as [number, number, number];
}

// The "vanishing" object of a solve result, read defensively (it is typed unknown).
function readVanishingInfo(v: unknown): VanishingInfo | null {
  if (!isRecord(v) || !Array.isArray(v.vanishing_points)) return null;
  const num = (x: unknown): number | null => (isFiniteNumber(x) ? x : null);
  const points: VanishingPointInfo[] = [];
  for (const p of v.vanishing_points) {
    if (!isRecord(p)) continue;
    points.push({
      axis: asText(p.axis), segments: isFiniteNumber(p.segments) ? p.segments : 0, finite: p.finite === true,
      pixel: readPixel(p.pixel), rms_residual_px: num(p.rms_residual_px),
      direction_sigma_deg: num(p.direction_sigma_deg), confidence: num(p.confidence),
      near_infinity: p.near_infinity === true,
    });
  }
  return { points, focal_sigma_px: num(v.focal_sigma_px), principal_point_estimated: v.principal_point_estimated === true };
}

// What the vanishing inputs still lack before a solve, in words (empty when complete).
function missingVanishing(v: VanishingDraft): string[] {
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
// (an older server a count), named here from the quality report's points.
function rejectedText(rejected: unknown, quality: QualityReport): string {
  if (isFiniteNumber(rejected)) return String(rejected);
  if (!Array.isArray(rejected)) return "—";
  if (rejected.length === 0) return "none";
  const names = rejected.map((i) => (isFiniteNumber(i) ? quality.points[i]?.name ?? `#${i + 1}` : "?"));
  return `${rejected.length}: ${names.join(", ")}`;
}

// Metres from a map click as the table shows them: to the millimetre.
function metresText(v: number): string {
  return String(Math.round(v * 1000) / 1000);
}

// The point has its world half: X and Y are numbers.
function hasWorld(p: PointDraft): boolean {
  return parseNumber(p.x) !== null && parseNumber(p.y) !== null;
}

// The next free default name "P<n>" for a control point.
function nextPointName(points: PointDraft[]): string {
  let n = points.length + 1;
  const used = new Set(points.map((p) => p.name));
  while (used.has(`P${n}`)) n++;
  return `P${n}`;
}

// A small offscreen canvas of the quality grid, one canvas pixel per cell (row-major as the API
// sends it), coloured by heatColour; transparent where the cell does not see the ground.
function heatImage(grid: QualityReport["error_grid"]): HTMLCanvasElement | null {
  const { columns, rows, metres_per_px: values } = grid;
  if (!(columns > 0 && rows > 0) || values.length !== columns * rows) return null;
  const off = document.createElement("canvas");
  off.width = columns;
  off.height = rows;
  const ctx = off.getContext("2d");
  if (!ctx) return null;
  const img = ctx.createImageData(columns, rows);
  values.forEach((v, i) => {
    if (v === null || !Number.isFinite(v)) return;  // above the horizon: stays transparent
    const [r, g, b] = heatColour(v);
    img.data.set([r, g, b, 255], i * 4);
  });
  ctx.putImageData(img, 0, 0);
  return off;
}

// ---------------------------------------------------------------------------------------------
// The view

export const calibrateView: View = (root, params) => {
  const idText = params[0] ?? "";
  const page = h("div", { class: "page calib" });
  append(root, page);
  if (!/^[1-9][0-9]*$/.test(idText)) {
    append(page, h("h2", {}, "Calibrate"),
      h("p", { class: "err" }, idText ? `"${idText}" is not a camera id.` : "No camera chosen."),
      h("p", {}, h("a", { href: "#/cameras" }, "Choose a camera in Cameras")));
    return () => undefined;
  }
  const id = Number(idText);
  const base = `/api/v1/cameras/${id}`;
  const draftKey = `campos.calib.draft.${id}`;

  // --- state
  let disposed = false;
  const timers = new Set<number>();
  let camera: Camera | null = null;
  let status: CameraStatus | null = null;
  let image: HTMLImageElement | null = null;
  let imageUrl: string | null = null;
  let snapshotBusy = false;
  let active: StoredCalibration | null = null;
  let draft: Draft = emptyDraft();
  let touched = false;          // the operator changed something since the page opened
  let restoredDraft = false;    // the inputs came from the unsaved draft in localStorage
  let tool: Tool = "x";
  let pending: Pixel | null = null;  // the first end of a line being drawn
  let hover: Pixel | null = null;    // the mouse, image pixels
  let selected: number | null = null;  // the selected control point
  let press: { handle: Handle | null; x: number; y: number; dragging: boolean } | null = null;
  let result: SolveResult | null = null;
  let solvedRequest: SolveRequest | null = null;  // what `result` was solved from
  let stale = false;                               // the inputs changed since that solve
  let appliedVersion: number | null = null;        // `result` was applied as this version
  let heat: HTMLCanvasElement | null = null;
  let busy = false;
  let missing = false;  // campos has no such camera
  // The world half of a pair clicked on the map first (metres), waiting for its pixel.
  let pendingWorld: [number, number] | null = null;
  let worldMap: WorldMap | null = null;
  let mapSite: SiteSettings | null = null;  // what the map was built from
  let mapOpening = false;
  let mapTouched = false;       // the operator moved or zoomed the map: no more automatic fits
  let mapPoints: L.LayerGroup | null = null;
  let mapCameras: L.LayerGroup | null = null;
  const markers = new Map<number, L.Marker>();  // the map's marker of each control point
  let snapshotDelay = RETRY_MS;  // the wait before the next snapshot fetch (backs off on failure)
  let snapshotScheduled = false;
  let snapshotStarted = false;  // the first fetch waits for the camera's first frame
  // After Apply campos restarts the camera (and has no frame for a moment): snapshots wait for
  // the stream's next "streaming" message for it (a new message, not the one seen at Apply), or
  // a deadline.
  let restartWatch: { before: CameraLive | undefined; deadline: number } | null = null;
  // Where the draft's inputs came from, for the note above the panel (and its image-size check).
  let loadedFrom: { version: number; image_size: ImageSize | null } | null = null;

  // Runs f after ms unless the view is gone; the timer is cleared at unmount.
  const later = (f: () => void, ms: number) => {
    const t = window.setTimeout(() => {
      timers.delete(t);
      if (!disposed) f();
    }, ms);
    timers.add(t);
  };

  // --- restore the unsaved draft
  try {
    const saved = localStorage.getItem(draftKey);
    const parsed = saved ? parseDraft(JSON.parse(saved)) : null;
    if (parsed) {
      draft = parsed;
      restoredDraft = true;
    }
  } catch {
    // unreadable draft: start empty
  }

  // --- the page
  const title = h("h2", { class: "calib-title", id: "calib-title" }, `Calibrate camera ${id}`);
  const statusLine = h("p", { class: "small", id: "calib-status" }, "Loading the camera…");
  const canvas = h("canvas", { id: "calib-canvas", class: "calib-canvas", width: 640, height: 480, "aria-label": "The camera's snapshot: click to add inputs" });
  const snapshotMsg = h("span", { class: "muted small", id: "calib-snapshot-msg" }, "");
  const cursorLine = h("span", { class: "muted small calib-cursor" }, "");
  const heatToggle = h("input", { type: "checkbox", id: "calib-heat", checked: true });
  const residualToggle = h("input", { type: "checkbox", id: "calib-residuals", checked: true });
  const gridToggle = h("input", { type: "checkbox", id: "calib-grid", checked: true });
  const liveToggle = h("input", { type: "checkbox", id: "calib-live", checked: true });
  const gridNote = h("span", { class: "muted small", id: "calib-grid-note" });
  const legend = h("div", { class: "calib-legend small", id: "calib-legend" });
  const pairHint = h("p", { class: "calib-pair-hint small", id: "calib-pair-hint", "aria-live": "polite" });
  const mapEl = h("div", { class: "calib-map", id: "calib-map", "aria-label": "The site's map: click the point that matches one on the snapshot" });
  const fitButton = h("button", { type: "button", class: "small", id: "calib-map-fit", title: "Show the ground this camera sees, the control points and the site" }, "Fit map");
  const mapBox = h("div", { class: "calib-map-box" }, mapEl,
    h("div", { class: "toolbar small" }, fitButton, h("span", { class: "muted calib-map-cursor", id: "calib-map-cursor" }, "")));
  const views = h("div", { class: "calib-views" }, h("div", { class: "calib-canvas-box" }, canvas), mapBox);
  const activeCard = h("div", { class: "card small", id: "calib-active" }, "Reading the active calibration…");
  const draftNote = h("p", { class: "muted small", id: "calib-draft-note" });
  const methodRadios: Record<Method, HTMLInputElement> = {
    points: h("input", { type: "radio", name: "calib-method", value: "points", "data-method": "points" }),
    vanishing: h("input", { type: "radio", name: "calib-method", value: "vanishing", "data-method": "vanishing" }),
  };
  const panel = h("div", { class: "calib-panel" });
  const solveButton = h("button", { class: "primary", id: "calib-solve", type: "button" }, "Solve");
  const applyButton = h("button", { id: "calib-apply", type: "button", disabled: true, title: "Store this result as the camera's next calibration version and use it" }, "Apply");
  const clearButton = h("button", { id: "calib-clear", type: "button", class: "danger", title: "Remove all inputs and the unsaved draft" }, "Clear");
  const appliedSlot = h("span", { class: "calib-applied-slot" });
  const errorBox = h("div", { class: "err", id: "calib-error", role: "alert" });
  const report = h("div", { class: "card calib-report", id: "calib-report" });

  const refreshButton = h("button", { type: "button", id: "calib-refresh" }, "Refresh snapshot");
  append(page,
    h("div", { class: "toolbar" }, h("a", { href: "#/cameras" }, "← Cameras"), title),
    statusLine,
    h("div", { class: "calib-layout" },
      h("div", { class: "calib-image" },
        h("div", { class: "toolbar" }, refreshButton,
          h("label", { class: "inline", title: "Fetch a new snapshot every 2 s" }, liveToggle, "Live"),
          h("label", { class: "inline", title: "The ground grid and world axes of the calibration, drawn over the snapshot" }, gridToggle, "Grid and axes"),
          h("label", { class: "inline" }, heatToggle, "Ground-error map"),
          h("label", { class: "inline" }, residualToggle, "Residuals and solved axes"),
          snapshotMsg),
        pairHint,
        views,
        h("div", { class: "toolbar" }, cursorLine, gridNote),
        legend),
      h("div", { class: "calib-side" },
        activeCard,
        h("div", { class: "card" },
          h("div", { class: "calib-tabs", role: "radiogroup", "aria-label": "Method" },
            h("label", { class: "inline" }, methodRadios.points, "Control points"),
            h("label", { class: "inline" }, methodRadios.vanishing, "Vanishing lines")),
          draftNote,
          panel),
        h("div", { class: "toolbar" }, solveButton, applyButton, clearButton, appliedSlot),
        errorBox)),
    report);

  // --- draft persistence and change propagation

  const saveDraft = () => {
    try {
      localStorage.setItem(draftKey, JSON.stringify(draft));
    } catch {
      // storage full or disabled: the inputs stay on the page
    }
  };

  // After any change of the inputs: keep the draft, mark a shown result as stale, redraw.
  const changed = (rerenderPanel: boolean) => {
    touched = true;
    saveDraft();
    if (result && !stale) {
      stale = true;
      renderReport();
    }
    if (rerenderPanel) renderPanel();
    else updateVanishingHints();
    renderLegend();
    renderButtons();
    draw();
    drawMapPoints();
  };

  // --- canvas geometry

  // The size of the images the calibration is for: the camera's frames, else the snapshot's.
  const imageSize = (): ImageSize | null => {
    if (status?.frame_size) return status.frame_size;
    if (image) return { width: image.naturalWidth, height: image.naturalHeight };
    return null;
  };

  // Sizes the canvas to the image (canvas units = image pixels).
  const fitCanvas = () => {
    const s = imageSize();
    if (!s) return;
    if (canvas.width !== s.width) canvas.width = s.width;
    if (canvas.height !== s.height) canvas.height = s.height;
  };

  // Canvas units per screen pixel: to draw lines and labels of a constant on-screen size.
  const unitsPerScreenPx = (): number => {
    const w = canvas.getBoundingClientRect().width;
    return w > 0 ? canvas.width / w : 1;
  };

  // A mouse event's position in image pixels: (0, 0) the centre of the top-left pixel.
  const eventToImage = (ev: MouseEvent): Pixel => {
    const r = canvas.getBoundingClientRect();
    const u = ((ev.clientX - r.left) * canvas.width) / (r.width || 1) - 0.5;
    const v = ((ev.clientY - r.top) * canvas.height) / (r.height || 1) - 0.5;
    return [u, v];
  };

  // An image pixel clamped to the image and rounded to 1/100 px.
  const clampToImage = (p: Pixel): Pixel => [
    roundPx(Math.min(canvas.width - 0.5, Math.max(-0.5, p[0]))),
    roundPx(Math.min(canvas.height - 0.5, Math.max(-0.5, p[1]))),
  ];

  // The draggable things of the current method, in image pixels.
  const handles = (): Handle[] => {
    const out: Handle[] = [];
    if (draft.method === "points") {
      draft.points.forEach((p, i) => out.push({
        at: [p.u, p.v], pointIndex: i,
        move: ([u, v]) => { p.u = u; p.v = v; updatePointRow(i); },
      }));
      return out;
    }
    const van = draft.vanishing;
    const ends = (s: Segment) => {
      out.push({ at: [s[0], s[1]], move: ([u, v]) => { s[0] = u; s[1] = v; } });
      out.push({ at: [s[2], s[3]], move: ([u, v]) => { s[2] = u; s[3] = v; } });
    };
    for (const a of AXES) van.lines[a].forEach(ends);
    if (van.refSegment && van.scale === "segment") ends(van.refSegment);
    const origin = van.origin;
    if (origin) out.push({ at: origin, move: ([u, v]) => { origin[0] = u; origin[1] = v; } });
    return out;
  };

  // The handle nearest to an image pixel within HIT_SCREEN_PX, or null.
  const hit = (p: Pixel): Handle | null => {
    const reach = HIT_SCREEN_PX * unitsPerScreenPx();
    let best: Handle | null = null, bestD = reach;
    for (const hd of handles()) {
      const d = Math.hypot(hd.at[0] - p[0], hd.at[1] - p[1]);
      if (d <= bestD) {
        best = hd;
        bestD = d;
      }
    }
    return best;
  };

  // --- drawing (canvas units: image pixel + 0.5)

  const draw = () => {
    const ctx = canvas.getContext("2d");
    if (!ctx) return;
    const W = canvas.width, H = canvas.height;
    const k = unitsPerScreenPx();
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, W, H);
    if (image) {
      ctx.drawImage(image, 0, 0, W, H);
    } else {
      ctx.fillStyle = "#1b1f26";
      ctx.fillRect(0, 0, W, H);
      ctx.fillStyle = "#c8ced8";
      ctx.font = `${16 * k}px system-ui, sans-serif`;
      ctx.textAlign = "center";
      ctx.fillText("Waiting for the camera's snapshot…", W / 2, H / 2);
      ctx.textAlign = "start";
    }
    // The last result's overlays, unless it was solved by the other method.
    const shown = result && solvedRequest?.method === draft.method ? result : null;
    if (shown && heat && heatToggle.checked) {
      ctx.save();
      ctx.globalAlpha = HEAT_ALPHA;
      ctx.imageSmoothingEnabled = true;
      ctx.drawImage(heat, 0, 0, W, H);
      ctx.restore();
    }
    const grid = gridCalibration();
    if (grid && gridToggle.checked) drawGrid(ctx, k, grid.cal, grid.what);
    else {
      canvas.dataset.gridLines = "0";
      gridNote.textContent = gridToggle.checked && !grid ? "Grid: no calibration yet." : "";
    }
    canvas.dataset.grid = grid && gridToggle.checked ? grid.source : "off";
    if (draft.method === "points") drawPoints(ctx, k);
    else drawVanishing(ctx, k, W + H);
    if (shown && residualToggle.checked) {
      drawResiduals(ctx, k, shown.quality);
      // The grid already draws these axes when it is the solved calibration's.
      if (!(grid?.source === "solved" && gridToggle.checked)) drawAxes(ctx, k, shown.calibration);
    }
    renderPairHint();
  };

  // The calibration whose grid is drawn: the last solve's while it is shown and up to date (what
  // Apply would store), else the active one.
  const gridCalibration = (): { cal: Calibration; source: "solved" | "active"; what: string } | null => {
    if (result && !stale && solvedRequest?.method === draft.method) {
      return { cal: result.calibration, source: "solved", what: appliedVersion !== null ? `this solve (version ${appliedVersion})` : "this solve (not applied)" };
    }
    if (active) return { cal: active.calibration, source: "active", what: `the active calibration (version ${active.version})` };
    return null;
  };

  // A world segment drawn on the canvas through `cal`: its image polyline, clipped to the view
  // (geometry.ts worldSegmentToImage), scaled from the calibration's image size to the canvas.
  // Returns the canvas position of its last point drawn, or null when no part of it is in view.
  const traceWorld = (ctx: CanvasRenderingContext2D, cal: Calibration, box: ReturnType<typeof imageNormalisedBox>, A: Vec3, B: Vec3): [number, number] | null => {
    const line = worldSegmentToImage(cal, A, B, box);
    if (!line) return null;
    const sx = canvas.width / cal.image_size.width, sy = canvas.height / cal.image_size.height;
    line.forEach(([u, v], i) => {
      const x = (u + 0.5) * sx, y = (v + 0.5) * sy;
      if (i === 0) ctx.moveTo(x, y);
      else ctx.lineTo(x, y);
    });
    const [u, v] = line[line.length - 1];
    return [(u + 0.5) * sx, (v + 0.5) * sy];
  };

  // The calibration's ground grid (the plane Z = ground_z_m; spacing from geometry.ts groundGrid,
  // 1 m unless the view needs coarser or finer) and its world axes from the origin: X red, Y
  // green along the ground, Z blue up. The canvas says how many grid lines it drew
  // (data-grid-lines) and their spacing (data-grid-step).
  const drawGrid = (ctx: CanvasRenderingContext2D, k: number, cal: Calibration, what: string) => {
    const grid = groundGrid(cal);
    if (!grid) {
      canvas.dataset.gridLines = "0";
      gridNote.textContent = `Grid: ${what} sees no ground.`;
      return;
    }
    const box = imageNormalisedBox(cal);
    const z = cal.ground_z_m ?? 0;
    const { step } = grid;
    const x0 = Math.floor(grid.minX / step) * step, x1 = Math.ceil(grid.maxX / step) * step;
    const y0 = Math.floor(grid.minY / step) * step, y1 = Math.ceil(grid.maxY / step) * step;
    let drawn = 0;
    ctx.save();
    ctx.beginPath();
    for (let i = 0; x0 + i * step <= x1 + 1e-9; i++) {
      const x = x0 + i * step;
      if (traceWorld(ctx, cal, box, [x, y0, z], [x, y1, z])) drawn++;
    }
    for (let i = 0; y0 + i * step <= y1 + 1e-9; i++) {
      const y = y0 + i * step;
      if (traceWorld(ctx, cal, box, [x0, y, z], [x1, y, z])) drawn++;
    }
    ctx.lineJoin = "round";
    ctx.lineWidth = 2.5 * k;
    ctx.strokeStyle = "rgba(0,0,0,0.35)";
    ctx.stroke();
    ctx.lineWidth = 1 * k;
    ctx.strokeStyle = "rgba(255,255,255,0.75)";
    ctx.stroke();
    // The axes from the world origin: X and Y to the grid's far edge (at least two cells), Z two
    // cells up.
    const reach = (hi: number) => Math.max(2 * step, hi);
    const axes: [Axis, Vec3][] = [["x", [reach(x1), 0, 0]], ["y", [0, reach(y1), 0]], ["z", [0, 0, 2 * step]]];
    for (const [a, tip] of axes) {
      ctx.beginPath();
      const end = traceWorld(ctx, cal, box, [0, 0, 0], tip);
      if (!end) continue;
      ctx.lineCap = "round";
      ctx.lineWidth = 5 * k;
      ctx.strokeStyle = "rgba(0,0,0,0.5)";
      ctx.stroke();
      ctx.lineWidth = 3 * k;
      ctx.strokeStyle = AXIS_COLOUR[a];
      ctx.stroke();
      label(ctx, k, a.toUpperCase(), end[0] + 5 * k, end[1] - 5 * k, AXIS_COLOUR[a]);
    }
    ctx.restore();
    canvas.dataset.gridLines = String(drawn);
    canvas.dataset.gridStep = String(step);
    gridNote.textContent = `Grid: ${step} m squares on the ground of ${what}; X red, Y green, Z blue from the origin.`;
  };

  // A label with a dark outline at canvas position (x, y).
  const label = (ctx: CanvasRenderingContext2D, k: number, s: string, x: number, y: number, colour: string) => {
    ctx.font = `600 ${13 * k}px system-ui, sans-serif`;
    ctx.lineWidth = 3 * k;
    ctx.strokeStyle = "rgba(0,0,0,0.85)";
    ctx.strokeText(s, x, y);
    ctx.fillStyle = colour;
    ctx.fillText(s, x, y);
  };

  // The control points, numbered as in the table and on the map; the selected one larger and
  // cyan; one still without its world half dashed, with a "?" (its match is to be clicked on the
  // map). A world half clicked on the map first shows as a dashed cursor ring at the mouse.
  const drawPoints = (ctx: CanvasRenderingContext2D, k: number) => {
    draft.points.forEach((p, i) => {
      const x = p.u + 0.5, y = p.v + 0.5;
      const sel = i === selected;
      const complete = hasWorld(p);
      const colour = sel ? SELECTED_COLOUR : POINT_COLOUR;
      const r = (sel || !complete ? 6 : 4.5) * k;
      ctx.save();
      if (!complete) ctx.setLineDash([3 * k, 2.5 * k]);
      ctx.beginPath();
      ctx.arc(x, y, r, 0, 2 * Math.PI);
      ctx.lineWidth = 3 * k;
      ctx.strokeStyle = "rgba(0,0,0,0.8)";
      ctx.stroke();
      ctx.lineWidth = 1.5 * k;
      ctx.strokeStyle = colour;
      ctx.stroke();
      ctx.restore();
      ctx.fillStyle = colour;
      ctx.fillRect(x - 0.75 * k, y - 0.75 * k, 1.5 * k, 1.5 * k);
      label(ctx, k, complete ? String(i + 1) : `${i + 1} ?`, x + r + 2 * k, y - r, colour);
    });
    if (pendingWorld && hover) {
      const [x, y] = [hover[0] + 0.5, hover[1] + 0.5];
      ctx.save();
      ctx.setLineDash([3 * k, 2.5 * k]);
      ctx.beginPath();
      ctx.arc(x, y, 6 * k, 0, 2 * Math.PI);
      ctx.lineWidth = 1.5 * k;
      ctx.strokeStyle = SELECTED_COLOUR;
      ctx.stroke();
      ctx.restore();
      label(ctx, k, `${draft.points.length + 1} ?`, x + 8 * k, y - 6 * k, SELECTED_COLOUR);
    }
  };

  // One segment (image pixels) in canvas units: its faint extension across the image, so that
  // the operator sees where the lines of an axis meet, then the segment and its ends.
  const drawSegment = (ctx: CanvasRenderingContext2D, k: number, s: Segment, colour: string, width: number, extent: number) => {
    const [x1, y1, x2, y2] = [s[0] + 0.5, s[1] + 0.5, s[2] + 0.5, s[3] + 0.5];
    const len = Math.hypot(x2 - x1, y2 - y1);
    if (len > 0 && extent > 0) {
      const f = extent / len;
      ctx.save();
      ctx.setLineDash([6 * k, 6 * k]);
      ctx.globalAlpha = 0.45;
      ctx.lineWidth = 1 * k;
      ctx.strokeStyle = colour;
      ctx.beginPath();
      ctx.moveTo(x1 - (x2 - x1) * f, y1 - (y2 - y1) * f);
      ctx.lineTo(x2 + (x2 - x1) * f, y2 + (y2 - y1) * f);
      ctx.stroke();
      ctx.restore();
    }
    ctx.lineCap = "round";
    ctx.beginPath();
    ctx.moveTo(x1, y1);
    ctx.lineTo(x2, y2);
    ctx.lineWidth = (width + 2) * k;
    ctx.strokeStyle = "rgba(0,0,0,0.6)";
    ctx.stroke();
    ctx.lineWidth = width * k;
    ctx.strokeStyle = colour;
    ctx.stroke();
    ctx.lineCap = "butt";
    ctx.fillStyle = colour;
    for (const [x, y] of [[x1, y1], [x2, y2]]) ctx.fillRect(x - 2.5 * k, y - 2.5 * k, 5 * k, 5 * k);
  };

  // The vanishing lines per axis, the origin as a cross, the reference segment thick, and the
  // line being drawn from its first end to the mouse.
  const drawVanishing = (ctx: CanvasRenderingContext2D, k: number, extent: number) => {
    const van = draft.vanishing;
    for (const a of AXES) {
      van.lines[a].forEach((s, i) => {
        drawSegment(ctx, k, s, AXIS_COLOUR[a], 2, extent);
        label(ctx, k, `${a.toUpperCase()}${i + 1}`, (s[0] + s[2]) / 2 + 0.5 + 4 * k, (s[1] + s[3]) / 2 + 0.5 - 4 * k, AXIS_COLOUR[a]);
      });
    }
    if (van.scale === "segment" && van.refSegment) {
      const s = van.refSegment;
      drawSegment(ctx, k, s, REFERENCE_COLOUR, 5, 0);
      const len = parseNumber(van.refLength);
      label(ctx, k, `${van.refAxis.toUpperCase()} ${len !== null ? `${len} m` : "? m"}`,
        (s[0] + s[2]) / 2 + 0.5 + 6 * k, (s[1] + s[3]) / 2 + 0.5 + 14 * k, REFERENCE_COLOUR);
    }
    if (van.origin) {
      const [x, y] = [van.origin[0] + 0.5, van.origin[1] + 0.5];
      const r = 9 * k;
      for (const [w, c] of [[4, "rgba(0,0,0,0.8)"], [2, "#ffffff"]] as const) {
        ctx.lineWidth = w * k;
        ctx.strokeStyle = c;
        ctx.beginPath();
        ctx.moveTo(x - r, y);
        ctx.lineTo(x + r, y);
        ctx.moveTo(x, y - r);
        ctx.lineTo(x, y + r);
        ctx.stroke();
      }
      label(ctx, k, "O", x + r, y - r / 2, "#ffffff");
    }
    if (pending && hover) {
      const colour = tool === "reference" ? REFERENCE_COLOUR : tool === "origin" ? "#ffffff" : AXIS_COLOUR[tool];
      ctx.save();
      ctx.setLineDash([4 * k, 4 * k]);
      ctx.lineWidth = 2 * k;
      ctx.strokeStyle = colour;
      ctx.beginPath();
      ctx.moveTo(pending[0] + 0.5, pending[1] + 0.5);
      ctx.lineTo(hover[0] + 0.5, hover[1] + 0.5);
      ctx.stroke();
      ctx.restore();
      ctx.fillStyle = colour;
      ctx.fillRect(pending[0] + 0.5 - 3 * k, pending[1] + 0.5 - 3 * k, 6 * k, 6 * k);
    }
  };

  // Each reported point's reprojection: a line from the clicked pixel to where the solved
  // calibration projects its world point, and a cross there (cyan inliers, red outliers).
  const drawResiduals = (ctx: CanvasRenderingContext2D, k: number, quality: QualityReport) => {
    for (const p of quality.points) {
      const a = readPixel(p.pixel), b = readPixel(p.projected_px);
      if (!a || !b) continue;
      const colour = p.inlier ? INLIER_COLOUR : OUTLIER_COLOUR;
      const [ax, ay, bx, by] = [a[0] + 0.5, a[1] + 0.5, b[0] + 0.5, b[1] + 0.5];
      ctx.lineWidth = 1.5 * k;
      ctx.strokeStyle = colour;
      ctx.beginPath();
      ctx.moveTo(ax, ay);
      ctx.lineTo(bx, by);
      const r = 3.5 * k;
      ctx.moveTo(bx - r, by - r);
      ctx.lineTo(bx + r, by + r);
      ctx.moveTo(bx - r, by + r);
      ctx.lineTo(bx + r, by - r);
      ctx.stroke();
    }
  };

  // The solved world axes from the origin, each a few metres long (a round length that shows
  // well), projected with the solved calibration (clipped to the view): X red, Y green, Z blue,
  // dashed.
  const drawAxes = (ctx: CanvasRenderingContext2D, k: number, cal: Calibration) => {
    const box = imageNormalisedBox(cal);
    const sx = canvas.width / cal.image_size.width;
    let length = 50;
    for (const len of [0.5, 1, 2, 5, 10, 20, 50]) {
      const spans = ([[len, 0, 0], [0, len, 0]] as Vec3[]).map((tip) => {
        const line = worldSegmentToImage(cal, [0, 0, 0], tip, box);
        if (!line) return 0;
        const [a, b] = [line[0], line[line.length - 1]];
        return Math.hypot(b[0] - a[0], b[1] - a[1]) * sx;
      });
      if (Math.max(...spans) >= 0.12 * canvas.width) {
        length = len;
        break;
      }
    }
    const ends: [Axis, Vec3][] = [["x", [length, 0, 0]], ["y", [0, length, 0]], ["z", [0, 0, length]]];
    ctx.save();
    ctx.setLineDash([8 * k, 4 * k]);
    for (const [a, X] of ends) {
      ctx.beginPath();
      const e = traceWorld(ctx, cal, box, [0, 0, 0], X);
      if (!e) continue;
      ctx.lineWidth = 2.5 * k;
      ctx.strokeStyle = AXIS_COLOUR[a];
      ctx.stroke();
      label(ctx, k, `${a.toUpperCase()} ${length} m`, e[0] + 4 * k, e[1], AXIS_COLOUR[a]);
    }
    ctx.restore();
  };

  // The heat map's legend: the colour scale in metres of ground per pixel and this grid's range.
  const renderLegend = () => {
    clear(legend);
    if (!result || !heatToggle.checked || solvedRequest?.method !== draft.method) return;
    const values = result.quality.error_grid.metres_per_px.filter((v): v is number => v !== null && Number.isFinite(v));
    if (values.length === 0) {
      append(legend, h("span", { class: "muted" }, "Ground-error map: no cell of the image sees the ground."));
      return;
    }
    const stops = [0, 0.25, 0.5, 0.75, 1].map((t) => {
      const [r, g, b] = heatColour(HEAT_MIN * Math.pow(HEAT_MAX / HEAT_MIN, t));
      return `rgb(${r},${g},${b}) ${t * 100}%`;
    });
    const mid = Math.sqrt(HEAT_MIN * HEAT_MAX);
    append(legend,
      h("div", {}, "Ground error per pixel of image error (metres of ground per px):"),
      h("div", { class: "calib-legend-bar", style: `background: linear-gradient(to right, ${stops.join(", ")})` }),
      h("div", { class: "calib-legend-ticks" },
        h("span", {}, `≤ ${HEAT_MIN} m/px`), h("span", {}, `${mid.toFixed(3)} m/px`), h("span", {}, `≥ ${HEAT_MAX} m/px`)),
      h("div", { class: "muted" },
        `This view: ${Math.min(...values).toFixed(3)} to ${Math.max(...values).toFixed(3)} m/px. `,
        "Uncoloured cells do not see the ground (at or above the horizon)."));
  };

  // --- mouse

  const onMouseDown = (ev: MouseEvent) => {
    if (ev.button !== 0) return;
    ev.preventDefault();
    const p = eventToImage(ev);
    press = { handle: hit(p), x: ev.clientX, y: ev.clientY, dragging: false };
  };

  const onMouseMove = (ev: MouseEvent) => {
    if (press?.handle) {
      if (!press.dragging && Math.hypot(ev.clientX - press.x, ev.clientY - press.y) > DRAG_SCREEN_PX) {
        press.dragging = true;
        if (press.handle.pointIndex !== undefined) select(press.handle.pointIndex);
      }
      if (press.dragging) {
        const p = clampToImage(eventToImage(ev));
        press.handle.move(p);
        press.handle.at = p;
        hover = p;
        draw();
        return;
      }
    }
    if (ev.target !== canvas) return;
    hover = eventToImage(ev);
    cursorLine.textContent = `u ${hover[0].toFixed(1)}, v ${hover[1].toFixed(1)} px`;
    if (pending || pendingWorld) draw();
  };

  const onMouseUp = (ev: MouseEvent) => {
    if (!press || ev.button !== 0) return;
    const p = press;
    press = null;
    if (p.dragging) {
      changed(draft.method === "vanishing");
      return;
    }
    if (ev.target !== canvas) return;
    clickAt(clampToImage(eventToImage(ev)), p.handle);
  };

  const onMouseLeave = () => {
    hover = null;
    cursorLine.textContent = "";
    if (pending || pendingWorld) draw();
  };

  // A click (no drag) at an image pixel: adds a point or selects the one clicked, or feeds the
  // current vanishing tool.
  const clickAt = (p: Pixel, near: Handle | null) => {
    if (draft.method === "points") {
      if (near?.pointIndex !== undefined) {
        select(near.pointIndex);
        return;
      }
      // A new point: with the world half clicked on the map first, a whole pair; else its match
      // is the next map click (or typed).
      const point: PointDraft = { name: nextPointName(draft.points), u: p[0], v: p[1], x: "", y: "", z: "0" };
      if (pendingWorld) {
        point.x = metresText(pendingWorld[0]);
        point.y = metresText(pendingWorld[1]);
        pendingWorld = null;
      }
      draft.points.push(point);
      selected = draft.points.length - 1;
      changed(true);
      if (!worldMap && !hasWorld(point)) {
        const row = panel.querySelector<HTMLTableRowElement>(`tr[data-point-index="${selected}"]`);
        row?.querySelector<HTMLInputElement>('input[data-field="x"]')?.focus();
      }
      return;
    }
    const van = draft.vanishing;
    if (tool === "origin") {
      van.origin = p;
      changed(true);
      return;
    }
    if (!pending) {
      pending = p;
      draw();
      return;
    }
    if (Math.hypot(p[0] - pending[0], p[1] - pending[1]) < 2) return;  // the same place twice
    const s: Segment = [pending[0], pending[1], p[0], p[1]];
    pending = null;
    if (tool === "reference") van.refSegment = s;
    else van.lines[tool].push(s);
    changed(true);
  };

  // Esc drops the half-drawn line or the map half waiting for its pixel; Delete removes the
  // selected control point (unless a field has the keyboard).
  const onKey = (ev: KeyboardEvent) => {
    if (ev.key === "Escape" && (pending || pendingWorld)) {
      pending = null;
      pendingWorld = null;
      draw();
      drawMapPoints();
      return;
    }
    const typing = ev.target instanceof HTMLElement && ev.target.closest("input, textarea, select, [contenteditable]");
    if ((ev.key === "Delete" || ev.key === "Backspace") && !typing && draft.method === "points" && selected !== null) {
      ev.preventDefault();
      removePoint(selected);
    }
  };

  // Removes control point i (the later ones are renumbered, on both sides).
  const removePoint = (i: number) => {
    draft.points.splice(i, 1);
    if (selected === i) selected = null;
    else if (selected !== null && selected > i) selected--;
    changed(true);
  };

  canvas.addEventListener("mousedown", onMouseDown);
  canvas.addEventListener("mouseleave", onMouseLeave);
  window.addEventListener("mousemove", onMouseMove);
  window.addEventListener("mouseup", onMouseUp);
  window.addEventListener("keydown", onKey);
  const resize = new ResizeObserver(() => {
    draw();
    fitMapHeight();
    // The map's top-left stays where it is (no animated pan): what is under the mouse stays.
    worldMap?.map.invalidateSize({ pan: false });
  });
  resize.observe(canvas);

  // --- the method panels

  // Selects a control point: highlighted in the table and on the canvas.
  const select = (i: number | null) => {
    selected = i;
    for (const tr of Array.from(panel.querySelectorAll<HTMLTableRowElement>("tr[data-point-index]"))) {
      tr.classList.toggle("selected", Number(tr.dataset.pointIndex) === i);
    }
    if (i !== null) panel.querySelector(`tr[data-point-index="${i}"]`)?.scrollIntoView({ block: "nearest" });
    // The markers change class in place: one may be being dragged.
    for (const [j, m] of markers) m.getElement()?.classList.toggle("selected", j === i);
    draw();
  };

  // Shows a dragged point's new pixel or world position in its row.
  const updatePointRow = (i: number) => {
    const tr = panel.querySelector(`tr[data-point-index="${i}"]`);
    const p = draft.points[i];
    if (!tr || !p) return;
    const u = tr.querySelector('[data-field="u"]'), v = tr.querySelector('[data-field="v"]');
    if (u) u.textContent = p.u.toFixed(1);
    if (v) v.textContent = p.v.toFixed(1);
    for (const f of ["x", "y"] as const) {
      const input = tr.querySelector<HTMLInputElement>(`input[data-field="${f}"]`);
      if (input && input.value !== p[f]) input.value = p[f];
    }
    tr.classList.toggle("calib-incomplete", !hasWorld(p));
  };

  const renderPanel = () => {
    methodRadios.points.checked = draft.method === "points";
    methodRadios.vanishing.checked = draft.method === "vanishing";
    clear(panel);
    if (draft.method === "points") renderPointsPanel();
    else renderVanishingPanel();
  };

  const renderPointsPanel = () => {
    const body = h("tbody");
    draft.points.forEach((p, i) => {
      // A world coordinate input, kept in the draft as typed.
      const coord = (field: "x" | "y" | "z") => h("input", {
        type: "number", step: "any", value: p[field], "data-field": field, class: "calib-coord",
        "aria-label": `${field.toUpperCase()} of ${p.name} (m)`, placeholder: field === "z" ? "0" : "m",
        oninput: (ev: Event) => { p[field] = (ev.target as HTMLInputElement).value; changed(false); },
      });
      const tr = h("tr", { "data-point-index": i, class: [i === selected ? "selected" : "", hasWorld(p) ? "" : "calib-incomplete"].join(" ").trim() || null },
        h("td", { class: "num" }, String(i + 1)),
        h("td", {}, h("input", {
          type: "text", value: p.name, "data-field": "name", class: "calib-name", "aria-label": `Name of point ${i + 1}`,
          oninput: (ev: Event) => { p.name = (ev.target as HTMLInputElement).value; changed(false); },
        })),
        h("td", { class: "num", "data-field": "u" }, p.u.toFixed(1)),
        h("td", { class: "num", "data-field": "v" }, p.v.toFixed(1)),
        h("td", {}, coord("x")), h("td", {}, coord("y")), h("td", {}, coord("z")),
        h("td", {}, h("button", {
          type: "button", class: "danger calib-delete", title: `Delete ${p.name}`, "aria-label": `Delete ${p.name}`,
          onclick: (ev: Event) => {
            ev.stopPropagation();
            removePoint(i);
          },
        }, "×")));
      tr.addEventListener("focusin", () => { if (selected !== i) select(i); });
      tr.addEventListener("click", () => { if (selected !== i) select(i); });
      body.appendChild(tr);
    });
    const threshold = h("input", {
      type: "number", step: "any", min: "0.1", value: draft.threshold, id: "calib-threshold", class: "calib-coord",
      disabled: !draft.ransac,
      oninput: (ev: Event) => { draft.threshold = (ev.target as HTMLInputElement).value; changed(false); },
    });
    const ransac = h("input", {
      type: "checkbox", id: "calib-ransac", checked: draft.ransac,
      onchange: (ev: Event) => {
        draft.ransac = (ev.target as HTMLInputElement).checked;
        threshold.disabled = !draft.ransac;
        changed(false);
      },
    });
    const carried = Object.keys(draft.carried);
    append(panel,
      h("p", { class: "muted small" },
        "Click a point on the snapshot, then the same point on the map (or the map first): its X and Y come from the map, Z stays 0 (the ground) unless you type it. ",
        "Or type X, Y and Z in metres. Drag a number on either side to move it; × or the Delete key removes the selected one. ",
        "At least 4 points on the ground, or 6 at several heights."),
      carried.length > 0
        ? h("p", { class: "small calib-carried", id: "calib-carried" },
          `Also sent with the next solve, as the version being re-edited was solved with them: ${carried.join(", ")}. `,
          h("button", {
            type: "button", class: "small", id: "calib-carried-drop",
            onclick: () => { draft.carried = {}; changed(true); },
          }, "Drop them"))
        : null,
      draft.points.length === 0
        ? h("p", { class: "muted", id: "calib-no-points" }, "No point yet: click the image.")
        : h("table", { class: "calib-points small" },
          h("thead", {}, h("tr", {},
            h("th", { class: "num" }, "#"), h("th", {}, "Name"), h("th", { class: "num" }, "u px"), h("th", { class: "num" }, "v px"),
            h("th", {}, "X m"), h("th", {}, "Y m"), h("th", {}, "Z m"), h("th", {}, ""))),
          body),
      h("div", { class: "toolbar small" },
        h("label", { class: "inline" }, ransac, "RANSAC (reject outliers)"),
        h("label", { class: "inline" }, "threshold", threshold, "px")));
  };

  const vanishingHint = h("p", { class: "small", id: "calib-missing" });

  // A small × button that deletes one vanishing input (data-delete names it) and re-renders.
  const deleteButton = (key: string, title: string, remove: () => void) => h("button", {
    type: "button", class: "danger calib-delete", "data-delete": key, title, "aria-label": title,
    onclick: () => { remove(); changed(true); },
  }, "×");

  // The vanishing panel's "still needed" line.
  const updateVanishingHints = () => {
    if (draft.method !== "vanishing") return;
    const missing = missingVanishing(draft.vanishing);
    vanishingHint.className = missing.length ? "small muted" : "small";
    vanishingHint.textContent = missing.length ? `Still needed: ${missing.join(", ")}.` : "All inputs are there: Solve.";
  };

  const renderVanishingPanel = () => {
    const van = draft.vanishing;
    if (van.scale === "height" && tool === "reference") tool = "x";
    const toolRadio = (t: Tool, text: string, colour: string, disabled = false) => h("label", { class: "inline" },
      h("input", {
        type: "radio", name: "calib-tool", value: t, "data-tool": t, checked: tool === t, disabled,
        onchange: () => { tool = t; pending = null; draw(); },
      }),
      h("span", { class: "calib-swatch", style: `background:${colour}` }), text);
    const tools = h("div", { class: "calib-tools" },
      h("div", { class: "small muted" }, "The next clicks draw:"),
      toolRadio("x", "X lines", AXIS_COLOUR.x),
      toolRadio("y", "Y lines", AXIS_COLOUR.y),
      toolRadio("z", "Z lines (optional)", AXIS_COLOUR.z),
      toolRadio("origin", "Origin", "#ffffff"),
      toolRadio("reference", "Reference segment", REFERENCE_COLOUR, van.scale === "height"));

    const scaleRadio = (s: "segment" | "height", text: string) => h("label", { class: "inline" },
      h("input", {
        type: "radio", name: "calib-scale", value: s, "data-scale": s, checked: van.scale === s,
        onchange: () => { van.scale = s; changed(true); },
      }), text);
    const scale = h("div", { class: "calib-scale" }, h("div", { class: "small muted" }, "The scale from:"),
      scaleRadio("segment", "a segment of known length"), scaleRadio("height", "the camera's height"));
    if (van.scale === "segment") {
      const axis = h("select", {
        "data-field": "ref-axis", "aria-label": "Axis of the reference segment",
        onchange: (ev: Event) => { van.refAxis = readAxis((ev.target as HTMLSelectElement).value); changed(false); },
      }, ...AXES.map((a) => h("option", { value: a, selected: van.refAxis === a }, `along ${a.toUpperCase()}`)));
      append(scale, h("div", { class: "toolbar small" },
        "Reference segment", axis,
        h("input", {
          type: "number", step: "any", min: "0", value: van.refLength, "data-field": "ref-length", class: "calib-coord",
          "aria-label": "Length of the reference segment (m)", placeholder: "length",
          oninput: (ev: Event) => { van.refLength = (ev.target as HTMLInputElement).value; changed(false); },
        }), "m",
        van.refSegment
          ? h("span", {}, `${fmtPixel([van.refSegment[0], van.refSegment[1]])} → ${fmtPixel([van.refSegment[2], van.refSegment[3]])} `,
            deleteButton("reference", "Delete the reference segment", () => { van.refSegment = null; }))
          : h("span", { class: "muted" }, "not drawn yet (tool Reference segment, two clicks from the origin along the axis)")));
    } else {
      append(scale, h("div", { class: "toolbar small" },
        "Camera height above the ground",
        h("input", {
          type: "number", step: "any", min: "0", value: van.cameraHeight, "data-field": "camera-height", class: "calib-coord",
          "aria-label": "Camera height (m)",
          oninput: (ev: Event) => { van.cameraHeight = (ev.target as HTMLInputElement).value; changed(false); },
        }), "m"));
    }

    const lists = h("div", { class: "calib-lines small" });
    for (const a of AXES) {
      const ul = h("ul", { class: "calib-line-list", "data-axis": a });
      van.lines[a].forEach((s, i) => append(ul, h("li", {},
        h("span", { class: "calib-swatch", style: `background:${AXIS_COLOUR[a]}` }),
        `${a.toUpperCase()}${i + 1} ${fmtPixel([s[0], s[1]])} → ${fmtPixel([s[2], s[3]])} `,
        deleteButton(`${a}-${i}`, `Delete line ${a.toUpperCase()}${i + 1}`, () => { van.lines[a].splice(i, 1); }))));
      const count = `${van.lines[a].length}${a === "z" ? " (optional)" : ", at least 2"}`;
      append(lists, h("div", {}, h("b", {}, `${a.toUpperCase()} lines `), h("span", { class: "muted" }, count), ul));
    }
    append(lists, h("div", {}, h("b", {}, "Origin "),
      van.origin
        ? h("span", {}, `${fmtPixel(van.origin)} `, deleteButton("origin", "Delete the origin", () => { van.origin = null; }))
        : h("span", { class: "muted" }, "not set (tool Origin, one click on the ground point that is (0, 0, 0))")));

    append(panel,
      h("p", { class: "muted small" },
        "Draw, for each world axis, at least two image segments along edges that are parallel to it in the world (a line is two clicks; Esc cancels). ",
        "Drag an end to adjust it. Then click the origin and give the scale."),
      tools, lists, scale, vanishingHint);
    updateVanishingHints();
  };

  for (const m of ["points", "vanishing"] as const) {
    methodRadios[m].addEventListener("change", () => {
      if (!methodRadios[m].checked) return;
      draft.method = m;
      pending = null;
      pendingWorld = null;
      selected = null;
      changed(true);
      renderViews();
    });
  }

  // --- the map beside the snapshot (method "points")

  // The snapshot alone (vanishing lines) or the snapshot and the map side by side (points).
  const renderViews = () => {
    const pair = draft.method === "points";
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
      if (disposed || worldMap) return;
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
      cameraCache.refresh().then(() => { if (!disposed) { drawMapCameras(); if (!mapTouched) fitMap(); } },
        (e) => notify(`Cannot read the other cameras: ${errorText(e)}`, "error"));
    } finally {
      mapOpening = false;
    }
  };
  const mapCursor = mapBox.querySelector<HTMLElement>("#calib-map-cursor")!;

  // The map shows the control points (at least 10 m around them) when there are some, else the
  // ground this camera sees (its active calibration's footprint), else the floor plan, else the
  // other cameras, else 10 m around the origin.
  const fitMap = () => {
    if (!worldMap) return;
    const pts: [number, number][] = [];
    for (const p of draft.points) {
      const x = parseNumber(p.x), y = parseNumber(p.y);
      if (x !== null && y !== null) pts.push([x, y]);
    }
    if (pts.length >= 2) {
      const xs = pts.map((p) => p[0]), ys = pts.map((p) => p[1]);
      const cx = (Math.min(...xs) + Math.max(...xs)) / 2, cy = (Math.min(...ys) + Math.max(...ys)) / 2;
      pts.push([cx - 5, cy - 5], [cx + 5, cy + 5]);
    } else if (active) {
      const c = cameraCentre(active.calibration);
      pts.push([c[0], c[1]], ...groundFootprint(active.calibration, MAP_FOOTPRINT_M));
    }
    if (pts.length < 2 && mapSite?.floor_plan) pts.push(...floorPlanBounds(mapSite.floor_plan));
    if (pts.length < 2) {
      for (const [cid, cal] of cameraCache.calibrations) {
        if (cid === id) continue;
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
      if (!cal || cam.id === id) continue;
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
    if (active) own(active.calibration, `this camera (version ${active.version})`, "#1f6feb", true);
    const solvedIsActive = appliedVersion !== null && appliedVersion === active?.version;
    if (result && solvedRequest?.method === "points" && !solvedIsActive) own(result.calibration, stale ? "last solve (inputs changed since)" : "this solve", "#00a3bf", false);
  };

  // The control points with a world half, numbered as in the table and on the snapshot, each
  // draggable; the world half clicked first waits as a dashed ring.
  const drawMapPoints = () => {
    const wm = worldMap, layer = mapPoints;
    if (!wm || !layer) return;
    layer.clearLayers();
    markers.clear();
    draft.points.forEach((p, i) => {
      const x = parseNumber(p.x), y = parseNumber(p.y);
      if (x === null || y === null) return;
      const m = L.marker(wm.ll(x, y), {
        icon: L.divIcon({ className: `calib-map-point${i === selected ? " selected" : ""}`, html: `<span class="n">${i + 1}</span>`, iconSize: [16, 16], iconAnchor: [8, 8] }),
        draggable: true, keyboard: false, title: `${p.name}: X ${x}, Y ${y} m (drag to move, right-click to remove)`,
      });
      m.on("mousedown", () => { mapTouched = true; });
      m.on("click", () => select(i));
      m.on("dragstart", () => select(i));
      m.on("drag", () => {
        const [wx, wy] = wm.world(m.getLatLng());
        p.x = metresText(wx);
        p.y = metresText(wy);
        updatePointRow(i);
      });
      m.on("dragend", () => changed(false));
      m.on("contextmenu", (e: L.LeafletMouseEvent) => {
        L.DomEvent.preventDefault(e.originalEvent);
        removePoint(i);
      });
      m.addTo(layer);
      m.getElement()?.setAttribute("data-point-index", String(i));
      markers.set(i, m);
    });
    if (pendingWorld && draft.method === "points") {
      L.marker(wm.ll(pendingWorld[0], pendingWorld[1]), {
        icon: L.divIcon({ className: "calib-map-point pending", html: `<span class="n">${draft.points.length + 1} ?</span>`, iconSize: [16, 16], iconAnchor: [8, 8] }),
        interactive: false, keyboard: false,
      }).addTo(layer);
    }
    mapEl.dataset.points = String(markers.size);
    mapEl.dataset.pending = pendingWorld ? "world" : "";
  };

  // The control point whose world half the next map click gives: the selected one when it
  // lacks it, else the last one that does; null when every point has its world half.
  const awaitingIndex = (): number | null => {
    if (selected !== null && draft.points[selected] && !hasWorld(draft.points[selected])) return selected;
    for (let i = draft.points.length - 1; i >= 0; i--) if (!hasWorld(draft.points[i])) return i;
    return null;
  };

  // A click on the map (world metres, not on a marker): the world half of the point waiting for
  // one, else the first half of a new pair (moved by another map click until its pixel comes).
  const mapClick = ([x, y]: [number, number]) => {
    mapTouched = true;
    if (draft.method !== "points") return;
    const i = awaitingIndex();
    if (i !== null) {
      const p = draft.points[i];
      p.x = metresText(x);
      p.y = metresText(y);
      if (p.z.trim() === "") p.z = "0";
      pendingWorld = null;
      selected = i;
      changed(true);
      return;
    }
    pendingWorld = [x, y];
    selected = null;
    select(null);
    drawMapPoints();
  };

  // What the next click does, above the pair (and a data-state for the tests: idle, need-map,
  // need-image).
  const renderPairHint = () => {
    if (draft.method !== "points") {
      pairHint.hidden = true;
      return;
    }
    pairHint.hidden = false;
    const i = awaitingIndex();
    let state: string, text: string;
    if (pendingWorld) {
      state = "need-image";
      text = `Point ${draft.points.length + 1}: now click the same place on the snapshot (Esc cancels; another map click moves it).`;
    } else if (i !== null) {
      state = "need-map";
      text = `Point ${i + 1}: now click its place on the map, or type its X and Y in the table.`;
    } else {
      state = "idle";
      text = `Click a ground point on the snapshot, then the same point on the map (or the map first). ${draft.points.length} point${draft.points.length === 1 ? "" : "s"} so far.`;
    }
    pairHint.dataset.state = state;
    pairHint.textContent = text;
    canvas.classList.toggle("calib-await", state === "need-image");
    mapEl.classList.toggle("calib-await", state === "need-map");
  };

  fitButton.addEventListener("click", () => fitMap());

  // --- solve and apply

  // The solve request from the inputs, or what is wrong with them, in words.
  const buildRequest = (): { request: SolveRequest } | { problem: string } => {
    const size = imageSize();
    if (!size) return { problem: "There is no image yet: wait for the camera's first frame." };
    const image_size: ImageSize = { width: size.width, height: size.height };
    if (draft.method === "points") {
      const n = draft.points.length;
      if (n < 4) return { problem: `Add at least 4 control points (there ${n === 1 ? "is" : "are"} ${n}); 6 when they are not all at one height.` };
      const correspondences: Correspondence[] = [];
      for (const [i, p] of draft.points.entries()) {
        const who = p.name ? `Point ${i + 1} (${p.name})` : `Point ${i + 1}`;
        const x = parseNumber(p.x), y = parseNumber(p.y), z = p.z.trim() === "" ? 0 : parseNumber(p.z);
        if (x === null) return { problem: `${who}: type its world X in metres.` };
        if (y === null) return { problem: `${who}: type its world Y in metres.` };
        if (z === null) return { problem: `${who}: Z must be a number of metres (0 on the ground).` };
        const c: Correspondence = { u: p.u, v: p.v, x, y, z };
        if (p.name.trim()) c.name = p.name.trim();
        correspondences.push(c);
      }
      const request: SolveRequest = { ...(draft.carried as Partial<SolveRequest>), method: "points", image_size, correspondences, ransac: draft.ransac };
      if (draft.ransac) {
        const t = parseNumber(draft.threshold);
        if (t === null || t <= 0) return { problem: "The RANSAC threshold must be a positive number of pixels." };
        request.threshold_px = t;
      }
      return { request };
    }
    const van = draft.vanishing;
    const missing = missingVanishing(van);
    if (missing.length > 0) return { problem: `The vanishing-line inputs are not complete: still needed ${missing.join(", ")}.` };
    let reference: VanishingLines["reference"];
    if (van.scale === "segment" && van.refSegment) {
      reference = { axis: van.refAxis, segment_px: [...van.refSegment], length_m: parseNumber(van.refLength) ?? 0 };
    } else {
      reference = { camera_height_m: parseNumber(van.cameraHeight) ?? 0 };
    }
    const lines: VanishingLines = {
      x: van.lines.x.map((s) => [...s]),
      y: van.lines.y.map((s) => [...s]),
      origin_px: [...(van.origin ?? [0, 0])],
      reference,
    };
    if (van.lines.z.length > 0) lines.z = van.lines.z.map((s) => [...s]);
    return { request: { method: "vanishing", image_size, lines } };
  };

  // Sends a solve (apply false) or stores the last solved request (apply true).
  const submit = async (apply: boolean) => {
    if (busy) return;
    let request: SolveRequest;
    if (apply) {
      if (!solvedRequest) return;
      request = solvedRequest;
    } else {
      const built = buildRequest();
      if ("problem" in built) {
        errorBox.textContent = built.problem;
        return;
      }
      request = built.request;
    }
    busy = true;
    errorBox.textContent = "";
    renderButtons(apply ? "Applying…" : "Solving…");
    const liveBefore = stream.cameras.get(id);  // the camera's last state message before the request
    try {
      const answer = await api.send<SolveResult>("POST", `${base}/calibration/solve`, { ...request, apply });
      if (disposed) return;
      if (!answer) throw new Error("campos answered without a result");
      result = answer;
      solvedRequest = request;
      stale = false;
      heat = heatImage(answer.quality.error_grid);
      appliedVersion = answer.applied && answer.version !== undefined ? answer.version : null;
      if (apply) {
        restartWatch = { before: liveBefore, deadline: Date.now() + 20000 };
        notify(`Calibration applied as version ${answer.version ?? "?"}`);
        await loadActive();
        cameraCache.refresh().catch(() => undefined);  // the map's footprints follow
        // The server keeps the inputs with the version: the draft is no longer needed.
        if (active?.inputs) {
          try { localStorage.removeItem(draftKey); } catch { /* ignore */ }
          loadedFrom = { version: active.version, image_size: request.image_size };
          updateDraftNote();
        }
      }
      renderReport();
      draw();
      drawMapCameras();
    } catch (e) {
      if (disposed) return;
      errorBox.textContent = `${apply ? "Apply" : "Solve"} failed: ${errorText(e)}`;
    } finally {
      busy = false;
      if (!disposed) renderButtons();
    }
  };

  // The action buttons' states; `working` names the running request.
  const renderButtons = (working?: string) => {
    solveButton.disabled = busy;
    solveButton.textContent = working === "Solving…" ? working : "Solve";
    applyButton.disabled = busy || !result || stale || appliedVersion !== null;
    applyButton.textContent = working === "Applying…" ? working : "Apply";
    applyButton.title = !result ? "Solve first"
      : stale ? "The inputs changed: solve again"
        : appliedVersion !== null ? `Applied as version ${appliedVersion}`
          : "Store this result as the camera's next calibration version and use it";
    clearButton.disabled = busy;
    clear(appliedSlot);
    if (appliedVersion !== null) {
      append(appliedSlot, h("span", { id: "calib-applied", class: "calib-applied", "data-version": appliedVersion }, `Applied as version ${appliedVersion}`));
    }
  };

  // A table from a header and rows of cells (strings; a number-like column is right-aligned).
  const table = (head: string[], rows: (string | Node)[][], numeric: boolean[], rowAttrs?: (i: number) => Record<string, string | number>) =>
    h("table", { class: "small" },
      h("thead", {}, h("tr", {}, ...head.map((t, j) => h("th", { class: numeric[j] ? "num" : null }, t)))),
      h("tbody", {}, ...rows.map((cells, i) => h("tr", rowAttrs ? rowAttrs(i) : {}, ...cells.map((c, j) => h("td", { class: numeric[j] ? "num" : null }, c))))));

  // The quality report of the last solve (summary, errors, points, segments, vanishing points).
  const renderReport = () => {
    clear(report);
    renderLegend();
    if (!result) {
      report.removeAttribute("data-rms-px");
      append(report, h("p", { class: "muted" }, "Solve to see the quality report here and over the image."));
      return;
    }
    const { summary: s, quality: q, calibration: cal } = result;
    report.setAttribute("data-rms-px", q.rms_px === null ? "" : String(q.rms_px));
    const kv = (k: string, v: string | Node) => [h("dt", {}, k), h("dd", {}, v)];
    const centre = cameraCentre(cal);
    append(report,
      h("h2", {}, "Result ", h("span", { class: "muted" }, appliedVersion !== null ? `(applied as version ${appliedVersion})` : "(not applied)")),
      stale ? h("p", { class: "calib-stale small" }, "The inputs changed since this solve: Solve again to update the report and to apply.") : null,
      h("div", { class: "calib-report-grid" },
        h("dl", {},
          ...kv("Termination", s.termination),
          ...kv("Message", s.message || "—"),
          ...kv("Iterations", String(s.iterations)),
          ...kv("RMS (solver)", `${fmt(s.initial_rms_px, 2)} → ${fmt(s.final_rms_px, 3, " px")}`),
          ...kv("Rejected by RANSAC", rejectedText(s.rejected, q))),
        h("dl", {},
          ...kv("Reprojection RMS", fmt(q.rms_px, 3, " px")),
          ...kv("Reprojection max", fmt(q.max_px, 3, " px")),
          ...kv("Ground error RMS", fmt(q.rms_ground_m, 3, " m")),
          ...kv("Focal length", `${fmt(cal.intrinsics.fx, 1)} × ${fmt(cal.intrinsics.fy, 1)} px`),
          ...kv("Camera at", `(${centre.map((c) => c.toFixed(2)).join(", ")}) m`))),
      s.warnings.length > 0
        ? h("div", { class: "calib-warnings small" }, h("b", {}, "Warnings"), h("ul", {}, ...s.warnings.map((w) => h("li", {}, w))))
        : null);
    if (q.points.length > 0) {
      append(report, h("h2", {}, "Points"),
        table(["Name", "Reprojection px", "Ground error m", "Inlier"],
          q.points.map((p) => [p.name, fmt(p.reprojection_px, 3), fmt(p.ground_error_m, 3), p.inlier ? "yes" : "outlier"]),
          [false, true, true, false],
          (i) => ({ "data-report-index": i, class: q.points[i].inlier ? "" : "calib-outlier" })));
    }
    if (q.segments.length > 0) {
      append(report, h("h2", {}, "Segments"),
        table(["Name", "Known m", "Measured m", "Error m"],
          q.segments.map((g) => [g.name, fmt(g.length_m, 3), fmt(g.measured_m, 3), fmt(g.error_m, 3)]),
          [false, true, true, true]));
    }
    const vp = readVanishingInfo(result.vanishing);
    if (vp && vp.points.length > 0) {
      append(report, h("h2", {}, "Vanishing points"),
        table(["Axis", "Lines", "Pixel", "Residual px", "Direction σ °", "Confidence"],
          vp.points.map((p) => [p.axis.toUpperCase(), String(p.segments),
            p.finite && p.pixel ? fmtPixel(p.pixel) : "at infinity", fmt(p.rms_residual_px, 2), fmt(p.direction_sigma_deg, 2), fmt(p.confidence, 2)]),
          [false, true, true, true, true, true]),
        h("p", { class: "muted small" }, `Focal length σ ${fmt(vp.focal_sigma_px, 1, " px")}; principal point `,
          vp.principal_point_estimated ? "estimated." : "at the image centre."));
    }
  };

  // The active calibration's card: version, method, time, and a way back to its inputs.
  const renderActive = (problem = "") => {
    clear(activeCard);
    activeCard.hidden = missing;
    append(activeCard, h("b", {}, "Active calibration"), " ");
    if (problem) {
      append(activeCard, h("span", { class: "err" }, problem));
      return;
    }
    if (!active) {
      append(activeCard, h("span", { class: "muted", id: "calib-active-none" }, "none yet: this camera is not calibrated."));
      return;
    }
    const created = new Date(active.created_at);
    append(activeCard,
      h("span", { id: "calib-active-version", "data-version": active.version }, `version ${active.version}`),
      ` · ${active.method} · ${Number.isNaN(created.getTime()) ? active.created_at : created.toLocaleString()}`);
    const fromInputs = draftFromInputs(active.inputs);
    if (fromInputs) {
      append(activeCard, " ", h("button", {
        type: "button", class: "small", id: "calib-load-inputs", title: "Replace the inputs on this page with the ones this version was solved from",
        onclick: () => {
          // Read anew each time: the draft taken last time may have been edited since.
          const again = active ? draftFromInputs(active.inputs) : null;
          if (!active || !again) return;
          takeInputs(again, active);
          changed(true);
          if (!mapTouched) fitMap();
        },
      }, "Load its inputs"));
    }
  };

  // --- loading: the camera, its status (retried until it streams), the snapshot, the calibration

  const loadCamera = async () => {
    try {
      camera = await api.get<Camera>(base);
      if (disposed) return;
      title.textContent = `Calibrate ${camera.name}`;
      // A server that says the camera has no calibration is not asked for it (that answers 404).
      if (camera.calibration_version === null) renderActive();
      else void loadActive();
      void pollStatus();  // it fetches the first snapshot once the camera has frames
    } catch (e) {
      if (disposed) return;
      if (e instanceof ApiError && e.status === 404) {
        missing = true;
        renderActive();
        statusLine.className = "small err";
        statusLine.textContent = `campos has no camera ${id}: ${errorText(e)}`;
        return;
      }
      statusLine.className = "small err";
      statusLine.textContent = `Cannot read camera ${id}: ${errorText(e)}. Retrying every 2 s…`;
      later(loadCamera, RETRY_MS);
    }
  };

  const pollStatus = async () => {
    try {
      status = await api.get<CameraStatus>(`${base}/status`);
      if (disposed) return;
      const fs = status.frame_size;
      // The snapshot is the last processed frame: a camera that has none yet (just started, or
      // restarted by a new calibration) answers it with 503, so it waits for one.
      const ready = fs !== null && status.frames_processed > 0;
      statusLine.className = "small";
      statusLine.textContent = `${camera?.name ?? `Camera ${id}`} · ${status.state}` +
        (fs ? ` · ${fs.width}×${fs.height} px` : " · no frame yet, waiting…") +
        (fs && !ready ? " · no frame processed yet, waiting…" : "") +
        (status.last_error ? ` · last error: ${status.last_error}` : "");
      fitCanvas();
      updateDraftNote();
      draw();
      if (!ready) later(pollStatus, RETRY_MS);
      else if (!snapshotStarted) {
        snapshotStarted = true;
        void refreshSnapshot();
      }
    } catch (e) {
      if (disposed) return;
      statusLine.className = "small err";
      const code = e instanceof ApiError ? e.status : -1;
      const why = code === 503 ? "the camera is not running yet" : code === 404 ? "campos does not run this camera" : "its status cannot be read";
      statusLine.textContent = `${camera?.name ?? `Camera ${id}`}: ${why} (${errorText(e)}). Retrying every 2 s…`;
      later(pollStatus, RETRY_MS);
    }
  };

  // Fetches the snapshot (with the token header) into an object URL; true when it came.
  const loadSnapshot = async (): Promise<boolean> => {
    if (snapshotBusy) return false;
    snapshotBusy = true;
    if (!image) {
      snapshotMsg.className = "muted small";
      snapshotMsg.textContent = "Loading the snapshot…";
    }
    let url: string | null = null;
    try {
      const blob = await api.blob(`${base}/snapshot.jpg`, "image/jpeg");
      if (disposed) return false;
      url = URL.createObjectURL(blob);
      const img = new Image();
      img.src = url;
      await img.decode();
      if (disposed) {
        URL.revokeObjectURL(url);
        return false;
      }
      if (imageUrl) URL.revokeObjectURL(imageUrl);
      imageUrl = url;
      url = null;
      image = img;
      snapshotMsg.className = "muted small";
      snapshotMsg.textContent = `Snapshot of ${new Date().toLocaleTimeString([], { hour12: false })}, ${img.naturalWidth}×${img.naturalHeight} px`;
      const fs = status?.frame_size;
      if (fs && (fs.width !== img.naturalWidth || fs.height !== img.naturalHeight)) {
        snapshotMsg.className = "err small";
        snapshotMsg.textContent += ` (the frames are ${fs.width}×${fs.height}: the snapshot is stretched to them)`;
      }
      fitCanvas();
      draw();
      return true;
    } catch (e) {
      if (url) URL.revokeObjectURL(url);
      if (disposed) return false;
      snapshotMsg.className = "err small";
      snapshotMsg.textContent = `No snapshot: ${errorText(e)}`;
      return false;
    } finally {
      snapshotBusy = false;
    }
  };

  // The snapshot is fetched until one comes (after 2 s, backing off to 30 s while the camera
  // has none), then every LIVE_MS while "Live" is on and the page is shown. One timer at most.
  const scheduleSnapshot = (ms: number) => {
    if (snapshotScheduled) return;
    snapshotScheduled = true;
    later(() => {
      snapshotScheduled = false;
      void refreshSnapshot();
    }, ms);
  };
  const refreshSnapshot = async () => {
    const wanted = () => liveToggle.checked || !image;
    if (document.hidden) {
      if (wanted()) scheduleSnapshot(LIVE_MS);
      return;
    }
    if (restartWatch) {
      const now = stream.cameras.get(id);
      const restarted = now !== undefined && now !== restartWatch.before && now.state === "streaming";
      if (!restarted && stream.status === "open" && Date.now() < restartWatch.deadline) {
        scheduleSnapshot(500);
        return;
      }
      // Running again: the status says when its first frame is processed, then snapshots go on.
      restartWatch = null;
      snapshotStarted = false;
      void pollStatus();
      return;
    }
    const ok = await loadSnapshot();
    if (disposed || !wanted()) return;
    if (ok) {
      snapshotDelay = RETRY_MS;
      scheduleSnapshot(LIVE_MS);
    } else {
      snapshotMsg.textContent += `. Trying again in ${Math.round(snapshotDelay / 1000)} s…`;
      scheduleSnapshot(snapshotDelay);
      snapshotDelay = Math.min(SNAPSHOT_BACKOFF_MS, snapshotDelay * 2);
    }
  };

  // The note on where the inputs came from, with a warning when they were clicked on images of
  // another size than this camera's frames now.
  const updateDraftNote = () => {
    if (!loadedFrom) return;
    const was = loadedFrom.image_size, now = imageSize();
    draftNote.className = "muted small";
    draftNote.textContent = `Inputs of the active calibration (version ${loadedFrom.version}).`;
    if (was && now && (was.width !== now.width || was.height !== now.height)) {
      draftNote.className = "err small";
      draftNote.textContent += ` They were clicked on ${was.width}×${was.height} images; this camera's frames are ${now.width}×${now.height} now: check every input.`;
    }
  };

  // The inputs of the active calibration become the draft.
  const takeInputs = (from: Draft, stored: StoredCalibration) => {
    draft = from;
    pending = null;
    pendingWorld = null;
    selected = null;
    const size = isRecord(stored.inputs) && isRecord(stored.inputs.image_size) ? stored.inputs.image_size : null;
    loadedFrom = {
      version: stored.version,
      image_size: size && isFiniteNumber(size.width) && isFiniteNumber(size.height) ? { width: size.width, height: size.height } : null,
    };
    updateDraftNote();
    renderPanel();
    renderViews();
  };

  const loadActive = async () => {
    try {
      active = await api.get<StoredCalibration>(`${base}/calibration`);
      if (disposed) return;
      renderActive();
    } catch (e) {
      if (disposed) return;
      active = null;
      renderActive(e instanceof ApiError && e.status === 404 ? "" : `cannot be read: ${errorText(e)}`);
      return;
    }
    // Re-editing: with no draft and nothing changed yet, start from the inputs it was solved
    // from, whatever its method; a calibration set otherwise (imported, simulated, PUT) has none.
    if (!touched && !restoredDraft) {
      const fromInputs = draftFromInputs(active.inputs);
      if (fromInputs) {
        takeInputs(fromInputs, active);
      } else {
        draftNote.className = "muted small";
        draftNote.textContent = `The active calibration (version ${active.version}, method ${active.method}) was not solved from inputs made here: there are none to re-edit. Its ground grid is drawn over the snapshot.`;
      }
    }
    draw();
    drawMapCameras();
    drawMapPoints();
    if (!mapTouched) fitMap();
  };

  // --- wiring and first render

  solveButton.addEventListener("click", () => { void submit(false); });
  applyButton.addEventListener("click", () => { void submit(true); });
  clearButton.addEventListener("click", () => {
    try { localStorage.removeItem(draftKey); } catch { /* ignore */ }
    draft = emptyDraft(draft.method);
    pending = null;
    pendingWorld = null;
    loadedFrom = null;
    selected = null;
    result = null;
    solvedRequest = null;
    stale = false;
    appliedVersion = null;
    heat = null;
    touched = true;
    errorBox.textContent = "";
    draftNote.textContent = "";
    renderPanel();
    renderReport();
    renderButtons();
    draw();
    drawMapPoints();
    drawMapCameras();
  });
  refreshButton.addEventListener("click", () => { void loadSnapshot(); });
  liveToggle.addEventListener("change", () => { if (liveToggle.checked) scheduleSnapshot(0); });
  heatToggle.addEventListener("change", () => { renderLegend(); draw(); });
  residualToggle.addEventListener("change", () => draw());
  gridToggle.addEventListener("change", () => draw());

  if (restoredDraft) draftNote.textContent = "Restored the unsaved inputs kept in this browser (Clear removes them).";
  renderPanel();
  renderReport();
  renderButtons();
  renderViews();
  draw();
  void loadCamera();  // then the active calibration

  // For the browser tests and the curious: where a world point (metres) or an image pixel is on
  // the page (client pixels), so that clicks can be aimed; null while the map is not there.
  const hook = {
    worldToPage: (x: number, y: number): [number, number] | null => {
      if (!worldMap) return null;
      const p = worldMap.map.latLngToContainerPoint(worldMap.ll(x, y));
      const r = mapEl.getBoundingClientRect();
      return [r.left + p.x, r.top + p.y];
    },
    imageToPage: (u: number, v: number): [number, number] => {
      const r = canvas.getBoundingClientRect();
      return [r.left + ((u + 0.5) * r.width) / canvas.width, r.top + ((v + 0.5) * r.height) / canvas.height];
    },
    mapReady: () => worldMap !== null,
    // A world point (metres) in image pixels through the calibration the grid is drawn with.
    project: (x: number, y: number, z: number): [number, number] | null => {
      const g = gridCalibration();
      return g ? projectToImage(g.cal, [x, y, z]) : null;
    },
  };
  const globals = window as unknown as { campos?: Record<string, unknown> };
  if (globals.campos) globals.campos.calibrate = hook;

  return () => {
    disposed = true;
    for (const t of timers) window.clearTimeout(t);
    timers.clear();
    canvas.removeEventListener("mousedown", onMouseDown);
    canvas.removeEventListener("mouseleave", onMouseLeave);
    window.removeEventListener("mousemove", onMouseMove);
    window.removeEventListener("mouseup", onMouseUp);
    window.removeEventListener("keydown", onKey);
    resize.disconnect();
    worldMap?.remove();
    worldMap = null;
    if (globals.campos?.calibrate === hook) delete globals.campos.calibrate;
    if (imageUrl) URL.revokeObjectURL(imageUrl);
    imageUrl = null;
    image = null;
  };
};
