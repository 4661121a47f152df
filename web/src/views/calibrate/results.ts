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
export class Results {
  readonly heatToggle = h("input", { type: "checkbox", id: "calib-heat", checked: true });
  readonly residualToggle = h("input", { type: "checkbox", id: "calib-residuals", checked: true });
  readonly legend = h("div", { class: "calib-legend small", id: "calib-legend" });
  readonly solveButton = h("button", { class: "primary", id: "calib-solve", type: "button" }, "Solve");
  readonly applyButton = h("button", { id: "calib-apply", type: "button", disabled: true, title: "Store this result as the camera's next calibration version and use it" }, "Apply");
  readonly clearButton = h("button", { id: "calib-clear", type: "button", class: "danger", title: "Remove all inputs and the unsaved draft" }, "Clear");
  readonly appliedSlot = h("span", { class: "calib-applied-slot" });
  readonly errorBox = h("div", { class: "err", id: "calib-error", role: "alert" });
  readonly report = h("div", { class: "card calib-report", id: "calib-report" });
  private heat: HTMLCanvasElement | null = null;
  private busy = false;

  // The solve request from the inputs, or what is wrong with them, in words.
  private readonly buildRequest = (): { request: SolveRequest } | { problem: string } => {
    const size = this.wiz.imageSize();
    if (!size) return { problem: "There is no image yet: wait for the camera's first frame." };
    const image_size: ImageSize = { width: size.width, height: size.height };
    if (this.wiz.draft.method === "points") {
      const n = this.wiz.draft.points.length;
      if (n < 4) return { problem: `Add at least 4 control points (there ${n === 1 ? "is" : "are"} ${n}); 6 when they are not all at one height.` };
      const correspondences: Correspondence[] = [];
      for (const [i, p] of this.wiz.draft.points.entries()) {
        const who = p.name ? `Point ${i + 1} (${p.name})` : `Point ${i + 1}`;
        const x = parseNumber(p.x), y = parseNumber(p.y), z = p.z.trim() === "" ? 0 : parseNumber(p.z);
        if (x === null) return { problem: `${who}: type its world X in metres.` };
        if (y === null) return { problem: `${who}: type its world Y in metres.` };
        if (z === null) return { problem: `${who}: Z must be a number of metres (0 on the ground).` };
        const c: Correspondence = { u: p.u, v: p.v, x, y, z };
        if (p.name.trim()) c.name = p.name.trim();
        correspondences.push(c);
      }
      const request: SolveRequest = { ...(this.wiz.draft.carried as Partial<SolveRequest>), method: "points", image_size, correspondences, ransac: this.wiz.draft.ransac };
      if (this.wiz.draft.ransac) {
        const t = parseNumber(this.wiz.draft.threshold);
        if (t === null || t <= 0) return { problem: "The RANSAC threshold must be a positive number of pixels." };
        request.threshold_px = t;
      }
      return { request };
    }
    const van = this.wiz.draft.vanishing;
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
  private readonly submit = async (apply: boolean) => {
    if (this.busy) return;
    let request: SolveRequest;
    if (apply) {
      if (!this.wiz.solvedRequest) return;
      request = this.wiz.solvedRequest;
    } else {
      const built = this.buildRequest();
      if ("problem" in built) {
        this.errorBox.textContent = built.problem;
        return;
      }
      request = built.request;
    }
    this.busy = true;
    this.errorBox.textContent = "";
    this.renderButtons(apply ? "Applying…" : "Solving…");
    const liveBefore = stream.cameras.get(this.wiz.id);  // the camera's last state message before the request
    try {
      const answer = await api.send<SolveResult>("POST", `${this.wiz.base}/calibration/solve`, { ...request, apply });
      if (this.wiz.disposed) return;
      if (!answer) throw new Error("campos answered without a result");
      this.wiz.result = answer;
      this.wiz.solvedRequest = request;
      this.wiz.stale = false;
      this.heat = heatImage(answer.quality.error_grid);
      this.wiz.appliedVersion = answer.applied && answer.version !== undefined ? answer.version : null;
      if (apply) {
        this.act.watchRestart(liveBefore);
        notify(`Calibration applied as version ${answer.version ?? "?"}`);
        await this.act.loadActive();
        cameraCache.refresh().catch(() => undefined);  // the map's footprints follow
        // The server keeps the inputs with the version: the draft is no longer needed.
        if (this.wiz.active?.inputs) {
          try { localStorage.removeItem(this.wiz.draftKey); } catch { /* ignore */ }
          this.wiz.loadedFrom = { version: this.wiz.active.version, image_size: request.image_size };
          this.act.updateDraftNote();
        }
      }
      this.renderReport();
      this.act.draw();
      this.act.drawMapCameras();
    } catch (e) {
      if (this.wiz.disposed) return;
      this.errorBox.textContent = `${apply ? "Apply" : "Solve"} failed: ${errorText(e)}`;
    } finally {
      this.busy = false;
      if (!this.wiz.disposed) this.renderButtons();
    }
  };

  // The action buttons' states; `working` names the running request.
  readonly renderButtons = (working?: string) => {
    this.solveButton.disabled = this.busy;
    this.solveButton.textContent = working === "Solving…" ? working : "Solve";
    this.applyButton.disabled = this.busy || !this.wiz.result || this.wiz.stale || this.wiz.appliedVersion !== null;
    this.applyButton.textContent = working === "Applying…" ? working : "Apply";
    this.applyButton.title = !this.wiz.result ? "Solve first"
      : this.wiz.stale ? "The inputs changed: solve again"
        : this.wiz.appliedVersion !== null ? `Applied as version ${this.wiz.appliedVersion}`
          : "Store this result as the camera's next calibration version and use it";
    this.clearButton.disabled = this.busy;
    clear(this.appliedSlot);
    if (this.wiz.appliedVersion !== null) {
      append(this.appliedSlot, h("span", { id: "calib-applied", class: "calib-applied", "data-version": this.wiz.appliedVersion }, `Applied as version ${this.wiz.appliedVersion}`));
    }
  };

  // The quality report of the last solve (summary, errors, points, segments, vanishing points).
  // The quality report of the last solve, and the heat map's legend with it.
  readonly renderReport = () => {
    this.renderLegend();
    fillReport(this.report, this.wiz);
  };

  // The heat map's legend: the colour scale in metres of ground per pixel and this grid's range.
  readonly renderLegend = () => {
    clear(this.legend);
    if (!this.wiz.result || !this.heatToggle.checked || this.wiz.solvedRequest?.method !== this.wiz.draft.method) return;
    const values = this.wiz.result.quality.error_grid.metres_per_px.filter((v): v is number => v !== null && Number.isFinite(v));
    if (values.length === 0) {
      append(this.legend, h("span", { class: "muted" }, "Ground-error map: no cell of the image sees the ground."));
      return;
    }
    const stops = [0, 0.25, 0.5, 0.75, 1].map((t) => {
      const [r, g, b] = heatColour(HEAT_MIN * Math.pow(HEAT_MAX / HEAT_MIN, t));
      return `rgb(${r},${g},${b}) ${t * 100}%`;
    });
    const mid = Math.sqrt(HEAT_MIN * HEAT_MAX);
    append(this.legend,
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
  private readonly drawResiduals = (ctx: CanvasRenderingContext2D, k: number, quality: QualityReport) => {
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
  private readonly drawAxes = (ctx: CanvasRenderingContext2D, k: number, cal: Calibration) => {
    const box = imageNormalisedBox(cal);
    const sx = this.canvas.width / cal.image_size.width;
    let length = 50;
    for (const len of [0.5, 1, 2, 5, 10, 20, 50]) {
      const spans = ([[len, 0, 0], [0, len, 0]] as Vec3[]).map((tip) => {
        const line = worldSegmentToImage(cal, [0, 0, 0], tip, box);
        if (!line) return 0;
        const [a, b] = [line[0], line[line.length - 1]];
        return Math.hypot(b[0] - a[0], b[1] - a[1]) * sx;
      });
      if (Math.max(...spans) >= 0.12 * this.canvas.width) {
        length = len;
        break;
      }
    }
    const ends: [Axis, Vec3][] = [["x", [length, 0, 0]], ["y", [0, length, 0]], ["z", [0, 0, length]]];
    ctx.save();
    ctx.setLineDash([8 * k, 4 * k]);
    for (const [a, X] of ends) {
      ctx.beginPath();
      const e = traceWorld(ctx, this.canvas, cal, box, [0, 0, 0], X);
      if (!e) continue;
      ctx.lineWidth = 2.5 * k;
      ctx.strokeStyle = AXIS_COLOUR[a];
      ctx.stroke();
      label(ctx, k, `${a.toUpperCase()} ${length} m`, e[0] + 4 * k, e[1], AXIS_COLOUR[a]);
    }
    ctx.restore();
  };

  // Under the inputs: the ground-error map of the shown result.
  readonly drawHeat = (ctx: CanvasRenderingContext2D, W: number, H: number) => {
    if (this.wiz.shownResult() && this.heat && this.heatToggle.checked) {
      ctx.save();
      ctx.globalAlpha = HEAT_ALPHA;
      ctx.imageSmoothingEnabled = true;
      ctx.drawImage(this.heat, 0, 0, W, H);
      ctx.restore();
    }
  };

  // Over the inputs: the shown result's residuals and its axes (unless the grid, drawn with the
  // solved calibration, already shows them).
  readonly drawOverlays = (ctx: CanvasRenderingContext2D, k: number, gridIsSolved: boolean) => {
    const shown = this.wiz.shownResult();
    if (shown && this.residualToggle.checked) {
      this.drawResiduals(ctx, k, shown.quality);
      if (!gridIsSolved) this.drawAxes(ctx, k, shown.calibration);
    }
  };

  // Forgets the last solve (Clear).
  readonly forget = () => {
    this.wiz.result = null;
    this.wiz.solvedRequest = null;
    this.wiz.stale = false;
    this.wiz.appliedVersion = null;
    this.heat = null;
    this.errorBox.textContent = "";
  };

  constructor(private readonly wiz: Wizard, private readonly act: WizardActions, private readonly canvas: HTMLCanvasElement) {
    this.solveButton.addEventListener("click", () => { void this.submit(false); });
    this.applyButton.addEventListener("click", () => { void this.submit(true); });
    this.heatToggle.addEventListener("change", () => { this.renderLegend(); this.act.draw(); });
    this.residualToggle.addEventListener("change", () => this.act.draw());
  }
}
