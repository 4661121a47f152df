// The calibration wizard's quality report of the last solve: the solver's summary, the errors,
// and a table each of the points, the segments and the vanishing points.
import { cameraCentre } from "../../geometry";
import type { QualityReport } from "../../types";
import { append, clear, h } from "../../ui";
import { asText, fmt, fmtPixel, isFiniteNumber, isRecord, readPixel, type Pixel } from "./draft";
import type { Wizard } from "./state";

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

// The summary's "rejected" in words: the API sends the indices of the inputs RANSAC rejected
// (an older server a count), named here from the quality report's points.
function rejectedText(rejected: unknown, quality: QualityReport): string {
  if (isFiniteNumber(rejected)) return String(rejected);
  if (!Array.isArray(rejected)) return "—";
  if (rejected.length === 0) return "none";
  const names = rejected.map((i) => (isFiniteNumber(i) ? quality.points[i]?.name ?? `#${i + 1}` : "?"));
  return `${rejected.length}: ${names.join(", ")}`;
}

// A table from a header and rows of cells (strings; a number-like column is right-aligned).
function table(head: string[], rows: (string | Node)[][], numeric: boolean[], rowAttrs?: (i: number) => Record<string, string | number>): HTMLTableElement {
  return h("table", { class: "small" },
    h("thead", {}, h("tr", {}, ...head.map((t, j) => h("th", { class: numeric[j] ? "num" : null }, t)))),
    h("tbody", {}, ...rows.map((cells, i) => h("tr", rowAttrs ? rowAttrs(i) : {}, ...cells.map((c, j) => h("td", { class: numeric[j] ? "num" : null }, c))))));
}

// The quality report of the last solve (summary, errors, points, segments, vanishing points).
export function fillReport(report: HTMLElement, wiz: Wizard): void {
  clear(report);
  if (!wiz.result) {
    report.removeAttribute("data-rms-px");
    append(report, h("p", { class: "muted" }, "Solve to see the quality report here and over the image."));
    return;
  }
  const { summary: s, quality: q, calibration: cal } = wiz.result;
  report.setAttribute("data-rms-px", q.rms_px === null ? "" : String(q.rms_px));
  const kv = (k: string, v: string | Node) => [h("dt", {}, k), h("dd", {}, v)];
  const centre = cameraCentre(cal);
  append(report,
    h("h2", {}, "Result ", h("span", { class: "muted" }, wiz.appliedVersion !== null ? `(applied as version ${wiz.appliedVersion})` : "(not applied)")),
    wiz.stale ? h("p", { class: "calib-stale small" }, "The inputs changed since this solve: Solve again to update the report and to apply.") : null,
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
  const vp = readVanishingInfo(wiz.result.vanishing);
  if (vp && vp.points.length > 0) {
    append(report, h("h2", {}, "Vanishing points"),
      table(["Axis", "Lines", "Pixel", "Residual px", "Direction σ °", "Confidence"],
        vp.points.map((p) => [p.axis.toUpperCase(), String(p.segments),
          p.finite && p.pixel ? fmtPixel(p.pixel) : "at infinity", fmt(p.rms_residual_px, 2), fmt(p.direction_sigma_deg, 2), fmt(p.confidence, 2)]),
        [false, true, true, true, true, true]),
      h("p", { class: "muted small" }, `Focal length σ ${fmt(vp.focal_sigma_px, 1, " px")}; principal point `,
        vp.principal_point_estimated ? "estimated." : "at the image centre."));
  }
}
