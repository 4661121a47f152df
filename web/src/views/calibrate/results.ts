// The calibration wizard's results step: Solve and Apply, the buttons' states, and the last
// solve's overlays on the snapshot (the ground-error map, the residuals and the solved axes) with
// the heat map's legend; the report itself is report.ts's.
import { api } from "../../api";
import { cameraCache } from "../../cameras_cache";
import { imageNormalisedBox, worldSegmentToImage, type Vec3 } from "../../geometry";
import { stream } from "../../stream";
import type { Calibration, Correspondence, ImageSize, QualityReport, SolveRequest, SolveResult, VanishingLines } from "../../types";
import { append, clear, errorText, h, notify } from "../../ui";
import { missingVanishing, parseNumber, readPixel, type Axis } from "./draft";
import { AXIS_COLOUR, label, traceWorld } from "./paint";
import { fillReport } from "./report";
import type { Wizard, WizardActions } from "./state";

const INLIER_COLOUR = "#00e5ff";
const OUTLIER_COLOUR = "#ff1744";
// The heat map's scale: metres of ground per pixel of image error, logarithmic, green to red.
const HEAT_MIN = 0.005;
const HEAT_MAX = 0.5;
const HEAT_ALPHA = 0.45;

// The heat colour of a ground error (metres per image pixel): green small, yellow, red large, on
// the logarithmic scale HEAT_MIN..HEAT_MAX.
function heatColour(metresPerPx: number): [number, number, number] {
  const t = Math.min(1, Math.max(0, Math.log(metresPerPx / HEAT_MIN) / Math.log(HEAT_MAX / HEAT_MIN)));
  const green: [number, number, number] = [46, 170, 70], yellow: [number, number, number] = [245, 200, 20], red: [number, number, number] = [215, 40, 40];
  const [a, b, f] = t < 0.5 ? [green, yellow, t * 2] : [yellow, red, (t - 0.5) * 2];
  return [0, 1, 2].map((i) => Math.round(a[i] + (b[i] - a[i]) * f)) as [number, number, number];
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


// The results step: it owns the overlay toggles, the legend, the action buttons, the error line
// and the report's element, whether a request is running, and the ground-error image of the last
// solve. Runs on the page's (only) thread. canvas: the snapshot canvas it draws its overlays on.
export function createResults(wiz: Wizard, act: WizardActions, canvas: HTMLCanvasElement) {
  const heatToggle = h("input", { type: "checkbox", id: "calib-heat", checked: true });
  const residualToggle = h("input", { type: "checkbox", id: "calib-residuals", checked: true });
  const legend = h("div", { class: "calib-legend small", id: "calib-legend" });
  const solveButton = h("button", { class: "primary", id: "calib-solve", type: "button" }, "Solve");
  const applyButton = h("button", { id: "calib-apply", type: "button", disabled: true, title: "Store this result as the camera's next calibration version and use it" }, "Apply");
  const clearButton = h("button", { id: "calib-clear", type: "button", class: "danger", title: "Remove all inputs and the unsaved draft" }, "Clear");
  const appliedSlot = h("span", { class: "calib-applied-slot" });
  const errorBox = h("div", { class: "err", id: "calib-error", role: "alert" });
  const report = h("div", { class: "card calib-report", id: "calib-report" });
  let heat: HTMLCanvasElement | null = null;
  let busy = false;

  // The solve request from the inputs, or what is wrong with them, in words.
  const buildRequest = (): { request: SolveRequest } | { problem: string } => {
    const size = wiz.imageSize();
    if (!size) return { problem: "There is no image yet: wait for the camera's first frame." };
    const image_size: ImageSize = { width: size.width, height: size.height };
    if (wiz.draft.method === "points") {
      const n = wiz.draft.points.length;
      if (n < 4) return { problem: `Add at least 4 control points (there ${n === 1 ? "is" : "are"} ${n}); 6 when they are not all at one height.` };
      const correspondences: Correspondence[] = [];
      for (const [i, p] of wiz.draft.points.entries()) {
        const who = p.name ? `Point ${i + 1} (${p.name})` : `Point ${i + 1}`;
        const x = parseNumber(p.x), y = parseNumber(p.y), z = p.z.trim() === "" ? 0 : parseNumber(p.z);
        if (x === null) return { problem: `${who}: type its world X in metres.` };
        if (y === null) return { problem: `${who}: type its world Y in metres.` };
        if (z === null) return { problem: `${who}: Z must be a number of metres (0 on the ground).` };
        const c: Correspondence = { u: p.u, v: p.v, x, y, z };
        if (p.name.trim()) c.name = p.name.trim();
        correspondences.push(c);
      }
      const request: SolveRequest = { ...(wiz.draft.carried as Partial<SolveRequest>), method: "points", image_size, correspondences, ransac: wiz.draft.ransac };
      if (wiz.draft.ransac) {
        const t = parseNumber(wiz.draft.threshold);
        if (t === null || t <= 0) return { problem: "The RANSAC threshold must be a positive number of pixels." };
        request.threshold_px = t;
      }
      return { request };
    }
    const van = wiz.draft.vanishing;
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
      if (!wiz.solvedRequest) return;
      request = wiz.solvedRequest;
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
    const liveBefore = stream.cameras.get(wiz.id);  // the camera's last state message before the request
    try {
      const answer = await api.send<SolveResult>("POST", `${wiz.base}/calibration/solve`, { ...request, apply });
      if (wiz.disposed) return;
      if (!answer) throw new Error("campos answered without a result");
      wiz.result = answer;
      wiz.solvedRequest = request;
      wiz.stale = false;
      heat = heatImage(answer.quality.error_grid);
      wiz.appliedVersion = answer.applied && answer.version !== undefined ? answer.version : null;
      if (apply) {
        act.watchRestart(liveBefore);
        notify(`Calibration applied as version ${answer.version ?? "?"}`);
        await act.loadActive();
        cameraCache.refresh().catch(() => undefined);  // the map's footprints follow
        // The server keeps the inputs with the version: the draft is no longer needed.
        if (wiz.active?.inputs) {
          try { localStorage.removeItem(wiz.draftKey); } catch { /* ignore */ }
          wiz.loadedFrom = { version: wiz.active.version, image_size: request.image_size };
          act.updateDraftNote();
        }
      }
      renderReport();
      act.draw();
      act.drawMapCameras();
    } catch (e) {
      if (wiz.disposed) return;
      errorBox.textContent = `${apply ? "Apply" : "Solve"} failed: ${errorText(e)}`;
    } finally {
      busy = false;
      if (!wiz.disposed) renderButtons();
    }
  };

  // The action buttons' states; `working` names the running request.
  const renderButtons = (working?: string) => {
    solveButton.disabled = busy;
    solveButton.textContent = working === "Solving…" ? working : "Solve";
    applyButton.disabled = busy || !wiz.result || wiz.stale || wiz.appliedVersion !== null;
    applyButton.textContent = working === "Applying…" ? working : "Apply";
    applyButton.title = !wiz.result ? "Solve first"
      : wiz.stale ? "The inputs changed: solve again"
        : wiz.appliedVersion !== null ? `Applied as version ${wiz.appliedVersion}`
          : "Store this result as the camera's next calibration version and use it";
    clearButton.disabled = busy;
    clear(appliedSlot);
    if (wiz.appliedVersion !== null) {
      append(appliedSlot, h("span", { id: "calib-applied", class: "calib-applied", "data-version": wiz.appliedVersion }, `Applied as version ${wiz.appliedVersion}`));
    }
  };

  // The quality report of the last solve (summary, errors, points, segments, vanishing points).
  // The quality report of the last solve, and the heat map's legend with it.
  const renderReport = () => {
    renderLegend();
    fillReport(report, wiz);
  };

  // The heat map's legend: the colour scale in metres of ground per pixel and this grid's range.
  const renderLegend = () => {
    clear(legend);
    if (!wiz.result || !heatToggle.checked || wiz.solvedRequest?.method !== wiz.draft.method) return;
    const values = wiz.result.quality.error_grid.metres_per_px.filter((v): v is number => v !== null && Number.isFinite(v));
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
      const e = traceWorld(ctx, canvas, cal, box, [0, 0, 0], X);
      if (!e) continue;
      ctx.lineWidth = 2.5 * k;
      ctx.strokeStyle = AXIS_COLOUR[a];
      ctx.stroke();
      label(ctx, k, `${a.toUpperCase()} ${length} m`, e[0] + 4 * k, e[1], AXIS_COLOUR[a]);
    }
    ctx.restore();
  };

  // Under the inputs: the ground-error map of the shown result.
  const drawHeat = (ctx: CanvasRenderingContext2D, W: number, H: number) => {
    if (wiz.shownResult() && heat && heatToggle.checked) {
      ctx.save();
      ctx.globalAlpha = HEAT_ALPHA;
      ctx.imageSmoothingEnabled = true;
      ctx.drawImage(heat, 0, 0, W, H);
      ctx.restore();
    }
  };

  // Over the inputs: the shown result's residuals and its axes (unless the grid, drawn with the
  // solved calibration, already shows them).
  const drawOverlays = (ctx: CanvasRenderingContext2D, k: number, gridIsSolved: boolean) => {
    const shown = wiz.shownResult();
    if (shown && residualToggle.checked) {
      drawResiduals(ctx, k, shown.quality);
      if (!gridIsSolved) drawAxes(ctx, k, shown.calibration);
    }
  };

  // Forgets the last solve (Clear).
  const forget = () => {
    wiz.result = null;
    wiz.solvedRequest = null;
    wiz.stale = false;
    wiz.appliedVersion = null;
    heat = null;
    errorBox.textContent = "";
  };

  solveButton.addEventListener("click", () => { void submit(false); });
  applyButton.addEventListener("click", () => { void submit(true); });
  heatToggle.addEventListener("change", () => { renderLegend(); act.draw(); });
  residualToggle.addEventListener("change", () => act.draw());

  return {
    heatToggle, residualToggle, legend, solveButton, applyButton, clearButton, appliedSlot, errorBox, report,
    renderButtons, renderReport, renderLegend, drawHeat, drawOverlays, forget,
  };
}

export type Results = ReturnType<typeof createResults>;
