// The calibration wizard's snapshot canvas: the camera's snapshot with what is drawn over it
// (the ground-error map, the calibration's ground grid and axes, the current method's inputs,
// the residuals), and the mouse on it: a click feeds the method, a drag moves what it grabbed.
//
// Four frames appear here. "Image pixels" are the API's: u right, v down, (0, 0) the centre of
// the top-left pixel. "Canvas units" are the canvas's own pixels: the canvas is exactly the
// image's size, so a canvas unit is an image pixel shifted by +0.5. "Screen pixels" are CSS pixels
// of the canvas as displayed (scaled to fit the page). World coordinates are metres, Z up.
import { groundGrid, imageNormalisedBox, type Vec3 } from "../../geometry";
import type { Calibration } from "../../types";
import { h } from "../../ui";
import { roundPx, type Axis, type Pixel } from "./draft";
import type { PairMap } from "./pair_map";
import { AXIS_COLOUR, label, traceWorld } from "./paint";
import type { Results } from "./results";
import type { CanvasStep, Handle, Wizard, WizardActions } from "./state";

const HIT_SCREEN_PX = 9;   // a press this close (screen px) to a point or line end grabs it
const DRAG_SCREEN_PX = 3;  // a press that moves farther than this is a drag, not a click

// What the canvas draws besides the snapshot and the grid: the current method's step, the last
// solve's overlays, and the pair hint (which says what the next click on it does).
export interface CanvasLayers {
  step: () => CanvasStep;
  results: Pick<Results, "drawHeat" | "drawOverlays">;
  map: Pick<PairMap, "renderPairHint">;
}

// The snapshot canvas: it owns the canvas's drawing, the grid toggle and note, the cursor line,
// and the press being dragged; its mouse and key listeners are on the canvas and the window
// until stop(). Runs on the page's (only) thread. canvas: the element (the view's, shared with
// the parts that draw on it).
export class SnapshotCanvas {
  readonly cursorLine = h("span", { class: "muted small calib-cursor" }, "");
  readonly gridToggle = h("input", { type: "checkbox", id: "calib-grid", checked: true });
  readonly gridNote = h("span", { class: "muted small", id: "calib-grid-note" });
  private press: { handle: Handle | null; x: number; y: number; dragging: boolean } | null = null;

  // Sizes the canvas to the image (canvas units = image pixels).
  readonly fitCanvas = () => {
    const s = this.wiz.imageSize();
    if (!s) return;
    if (this.canvas.width !== s.width) this.canvas.width = s.width;
    if (this.canvas.height !== s.height) this.canvas.height = s.height;
  };

  // Canvas units per screen pixel: to draw lines and labels of a constant on-screen size.
  private readonly unitsPerScreenPx = (): number => {
    const w = this.canvas.getBoundingClientRect().width;
    return w > 0 ? this.canvas.width / w : 1;
  };

  // A mouse event's position in image pixels: (0, 0) the centre of the top-left pixel.
  private readonly eventToImage = (ev: MouseEvent): Pixel => {
    const r = this.canvas.getBoundingClientRect();
    const u = ((ev.clientX - r.left) * this.canvas.width) / (r.width || 1) - 0.5;
    const v = ((ev.clientY - r.top) * this.canvas.height) / (r.height || 1) - 0.5;
    return [u, v];
  };

  // An image pixel clamped to the image and rounded to 1/100 px.
  private readonly clampToImage = (p: Pixel): Pixel => [
    roundPx(Math.min(this.canvas.width - 0.5, Math.max(-0.5, p[0]))),
    roundPx(Math.min(this.canvas.height - 0.5, Math.max(-0.5, p[1]))),
  ];

  // The handle nearest to an image pixel within HIT_SCREEN_PX, or null.
  private readonly hit = (p: Pixel): Handle | null => {
    const reach = HIT_SCREEN_PX * this.unitsPerScreenPx();
    let best: Handle | null = null, bestD = reach;
    for (const hd of this.layers.step().handles()) {
      const d = Math.hypot(hd.at[0] - p[0], hd.at[1] - p[1]);
      if (d <= bestD) {
        best = hd;
        bestD = d;
      }
    }
    return best;
  };

  // --- drawing (canvas units: image pixel + 0.5)

  readonly draw = () => {
    const ctx = this.canvas.getContext("2d");
    if (!ctx) return;
    const W = this.canvas.width, H = this.canvas.height;
    const k = this.unitsPerScreenPx();
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, W, H);
    if (this.wiz.image) {
      ctx.drawImage(this.wiz.image, 0, 0, W, H);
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
    this.layers.results.drawHeat(ctx, W, H);
    const grid = this.gridCalibration();
    if (grid && this.gridToggle.checked) this.drawGrid(ctx, k, grid.cal, grid.what);
    else {
      this.canvas.dataset.gridLines = "0";
      this.gridNote.textContent = this.gridToggle.checked && !grid ? "Grid: no calibration yet." : "";
    }
    this.canvas.dataset.grid = grid && this.gridToggle.checked ? grid.source : "off";
    this.layers.step().draw(ctx, k, W + H);
    this.layers.results.drawOverlays(ctx, k, grid?.source === "solved" && this.gridToggle.checked);
    this.layers.map.renderPairHint();
  };

  // The calibration whose grid is drawn: the last solve's while it is shown and up to date (what
  // Apply would store), else the active one.
  readonly gridCalibration = (): { cal: Calibration; source: "solved" | "active"; what: string } | null => {
    if (this.wiz.result && !this.wiz.stale && this.wiz.solvedRequest?.method === this.wiz.draft.method) {
      return { cal: this.wiz.result.calibration, source: "solved", what: this.wiz.appliedVersion !== null ? `this solve (version ${this.wiz.appliedVersion})` : "this solve (not applied)" };
    }
    if (this.wiz.active) return { cal: this.wiz.active.calibration, source: "active", what: `the active calibration (version ${this.wiz.active.version})` };
    return null;
  };

  // The calibration's ground grid (the plane Z = ground_z_m; spacing from geometry.ts groundGrid,
  // 1 m unless the view needs coarser or finer) and its world axes from the origin: X red, Y
  // green along the ground, Z blue up. The canvas says how many grid lines it drew
  // (data-grid-lines) and their spacing (data-grid-step).
  private readonly drawGrid = (ctx: CanvasRenderingContext2D, k: number, cal: Calibration, what: string) => {
    const grid = groundGrid(cal);
    if (!grid) {
      this.canvas.dataset.gridLines = "0";
      this.gridNote.textContent = `Grid: ${what} sees no ground.`;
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
      if (traceWorld(ctx, this.canvas, cal, box, [x, y0, z], [x, y1, z])) drawn++;
    }
    for (let i = 0; y0 + i * step <= y1 + 1e-9; i++) {
      const y = y0 + i * step;
      if (traceWorld(ctx, this.canvas, cal, box, [x0, y, z], [x1, y, z])) drawn++;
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
      const end = traceWorld(ctx, this.canvas, cal, box, [0, 0, 0], tip);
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
    this.canvas.dataset.gridLines = String(drawn);
    this.canvas.dataset.gridStep = String(step);
    this.gridNote.textContent = `Grid: ${step} m squares on the ground of ${what}; X red, Y green, Z blue from the origin.`;
  };

  // --- mouse and keys

  private readonly onMouseDown = (ev: MouseEvent) => {
    if (ev.button !== 0) return;
    ev.preventDefault();
    const p = this.eventToImage(ev);
    this.press = { handle: this.hit(p), x: ev.clientX, y: ev.clientY, dragging: false };
  };

  private readonly onMouseMove = (ev: MouseEvent) => {
    if (this.press?.handle) {
      if (!this.press.dragging && Math.hypot(ev.clientX - this.press.x, ev.clientY - this.press.y) > DRAG_SCREEN_PX) {
        this.press.dragging = true;
        if (this.press.handle.pointIndex !== undefined) this.act.select(this.press.handle.pointIndex);
      }
      if (this.press.dragging) {
        const p = this.clampToImage(this.eventToImage(ev));
        this.press.handle.move(p);
        this.press.handle.at = p;
        this.wiz.hover = p;
        this.draw();
        return;
      }
    }
    if (ev.target !== this.canvas) return;
    this.wiz.hover = this.eventToImage(ev);
    this.cursorLine.textContent = `u ${this.wiz.hover[0].toFixed(1)}, v ${this.wiz.hover[1].toFixed(1)} px`;
    if (this.wiz.pending || this.wiz.pendingWorld) this.draw();
  };

  private readonly onMouseUp = (ev: MouseEvent) => {
    if (!this.press || ev.button !== 0) return;
    const p = this.press;
    this.press = null;
    if (p.dragging) {
      this.act.changed(this.wiz.draft.method === "vanishing");
      return;
    }
    if (ev.target !== this.canvas) return;
    this.layers.step().click(this.clampToImage(this.eventToImage(ev)), p.handle);
  };

  private readonly onMouseLeave = () => {
    this.wiz.hover = null;
    this.cursorLine.textContent = "";
    if (this.wiz.pending || this.wiz.pendingWorld) this.draw();
  };

  // A click (no drag) at an image pixel: adds a point or selects the one clicked, or feeds the

  // Esc drops the half-drawn line or the map half waiting for its pixel; Delete removes the
  // selected control point (unless a field has the keyboard).
  private readonly onKey = (ev: KeyboardEvent) => {
    if (ev.key === "Escape" && (this.wiz.pending || this.wiz.pendingWorld)) {
      this.wiz.pending = null;
      this.wiz.pendingWorld = null;
      this.draw();
      this.act.drawMapPoints();
      return;
    }
    const typing = ev.target instanceof HTMLElement && ev.target.closest("input, textarea, select, [contenteditable]");
    if ((ev.key === "Delete" || ev.key === "Backspace") && !typing && this.wiz.draft.method === "points" && this.wiz.selected !== null) {
      ev.preventDefault();
      this.act.removePoint(this.wiz.selected);
    }
  };

  // Where an image pixel is on the page (client pixels).
  readonly imageToPage = (u: number, v: number): [number, number] => {
    const r = this.canvas.getBoundingClientRect();
    return [r.left + ((u + 0.5) * r.width) / this.canvas.width, r.top + ((v + 0.5) * r.height) / this.canvas.height];
  };

  // At unmount.
  readonly stop = () => {
    this.canvas.removeEventListener("mousedown", this.onMouseDown);
    this.canvas.removeEventListener("mouseleave", this.onMouseLeave);
    window.removeEventListener("mousemove", this.onMouseMove);
    window.removeEventListener("mouseup", this.onMouseUp);
    window.removeEventListener("keydown", this.onKey);
  };

  constructor(private readonly wiz: Wizard, private readonly act: WizardActions, private readonly canvas: HTMLCanvasElement, private readonly layers: CanvasLayers) {
    this.canvas.addEventListener("mousedown", this.onMouseDown);
    this.canvas.addEventListener("mouseleave", this.onMouseLeave);
    window.addEventListener("mousemove", this.onMouseMove);
    window.addEventListener("mouseup", this.onMouseUp);
    window.addEventListener("keydown", this.onKey);
    this.gridToggle.addEventListener("change", () => this.draw());
  }
}
