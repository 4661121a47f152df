// The calibration wizard's vanishing-lines step: segments along the world's X, Y (and Z) axes
// drawn on the snapshot, the origin clicked on it, and the scale (a reference segment of known
// length, or the camera's height).
import { append, h } from "../../ui";
import { AXES, fmtPixel, missingVanishing, parseNumber, readAxis, type Pixel, type Segment, type Tool } from "./draft";
import { AXIS_COLOUR, label, REFERENCE_COLOUR } from "./paint";
import type { CanvasStep, Handle, Wizard, WizardActions } from "./state";

// The vanishing-lines step: it owns the method panel's content while the method is "vanishing"
// (the panel element is the view's), the "still needed" line, and what the current tool draws on
// the snapshot. Runs on the page's (only) thread.
export class LinesStep {
  // One segment (image pixels) in canvas units: its faint extension across the image, so that
  // the operator sees where the lines of an axis meet, then the segment and its ends.
  private readonly drawSegment = (ctx: CanvasRenderingContext2D, k: number, s: Segment, colour: string, width: number, extent: number) => {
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
  private readonly drawVanishing = (ctx: CanvasRenderingContext2D, k: number, extent: number) => {
    const van = this.wiz.draft.vanishing;
    for (const a of AXES) {
      van.lines[a].forEach((s, i) => {
        this.drawSegment(ctx, k, s, AXIS_COLOUR[a], 2, extent);
        label(ctx, k, `${a.toUpperCase()}${i + 1}`, (s[0] + s[2]) / 2 + 0.5 + 4 * k, (s[1] + s[3]) / 2 + 0.5 - 4 * k, AXIS_COLOUR[a]);
      });
    }
    if (van.scale === "segment" && van.refSegment) {
      const s = van.refSegment;
      this.drawSegment(ctx, k, s, REFERENCE_COLOUR, 5, 0);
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
    if (this.wiz.pending && this.wiz.hover) {
      const colour = this.wiz.tool === "reference" ? REFERENCE_COLOUR : this.wiz.tool === "origin" ? "#ffffff" : AXIS_COLOUR[this.wiz.tool];
      ctx.save();
      ctx.setLineDash([4 * k, 4 * k]);
      ctx.lineWidth = 2 * k;
      ctx.strokeStyle = colour;
      ctx.beginPath();
      ctx.moveTo(this.wiz.pending[0] + 0.5, this.wiz.pending[1] + 0.5);
      ctx.lineTo(this.wiz.hover[0] + 0.5, this.wiz.hover[1] + 0.5);
      ctx.stroke();
      ctx.restore();
      ctx.fillStyle = colour;
      ctx.fillRect(this.wiz.pending[0] + 0.5 - 3 * k, this.wiz.pending[1] + 0.5 - 3 * k, 6 * k, 6 * k);
    }
  };

  // Each reported point's reprojection: a line from the clicked pixel to where the solved

  private readonly vanishingHint = h("p", { class: "small", id: "calib-missing" });

  // A small × button that deletes one vanishing input (data-delete names it) and re-renders.
  private readonly deleteButton = (key: string, title: string, remove: () => void) => h("button", {
    type: "button", class: "danger calib-delete", "data-delete": key, title, "aria-label": title,
    onclick: () => { remove(); this.act.changed(true); },
  }, "×");

  // The vanishing panel's "still needed" line.
  readonly updateVanishingHints = () => {
    if (this.wiz.draft.method !== "vanishing") return;
    const missing = missingVanishing(this.wiz.draft.vanishing);
    this.vanishingHint.className = missing.length ? "small muted" : "small";
    this.vanishingHint.textContent = missing.length ? `Still needed: ${missing.join(", ")}.` : "All inputs are there: Solve.";
  };

  // The tools, the lines drawn, the origin and the scale, into the method panel.
  readonly renderPanel = () => {
    const van = this.wiz.draft.vanishing;
    if (van.scale === "height" && this.wiz.tool === "reference") this.wiz.tool = "x";
    const toolRadio = (t: Tool, text: string, colour: string, disabled = false) => h("label", { class: "inline" },
      h("input", {
        type: "radio", name: "calib-tool", value: t, "data-tool": t, checked: this.wiz.tool === t, disabled,
        onchange: () => { this.wiz.tool = t; this.wiz.pending = null; this.act.draw(); },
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
        onchange: () => { van.scale = s; this.act.changed(true); },
      }), text);
    const scale = h("div", { class: "calib-scale" }, h("div", { class: "small muted" }, "The scale from:"),
      scaleRadio("segment", "a segment of known length"), scaleRadio("height", "the camera's height"));
    if (van.scale === "segment") {
      const axis = h("select", {
        "data-field": "ref-axis", "aria-label": "Axis of the reference segment",
        onchange: (ev: Event) => { van.refAxis = readAxis((ev.target as HTMLSelectElement).value); this.act.changed(false); },
      }, ...AXES.map((a) => h("option", { value: a, selected: van.refAxis === a }, `along ${a.toUpperCase()}`)));
      append(scale, h("div", { class: "toolbar small" },
        "Reference segment", axis,
        h("input", {
          type: "number", step: "any", min: "0", value: van.refLength, "data-field": "ref-length", class: "calib-coord",
          "aria-label": "Length of the reference segment (m)", placeholder: "length",
          oninput: (ev: Event) => { van.refLength = (ev.target as HTMLInputElement).value; this.act.changed(false); },
        }), "m",
        van.refSegment
          ? h("span", {}, `${fmtPixel([van.refSegment[0], van.refSegment[1]])} → ${fmtPixel([van.refSegment[2], van.refSegment[3]])} `,
            this.deleteButton("reference", "Delete the reference segment", () => { van.refSegment = null; }))
          : h("span", { class: "muted" }, "not drawn yet (tool Reference segment, two clicks from the origin along the axis)")));
    } else {
      append(scale, h("div", { class: "toolbar small" },
        "Camera height above the ground",
        h("input", {
          type: "number", step: "any", min: "0", value: van.cameraHeight, "data-field": "camera-height", class: "calib-coord",
          "aria-label": "Camera height (m)",
          oninput: (ev: Event) => { van.cameraHeight = (ev.target as HTMLInputElement).value; this.act.changed(false); },
        }), "m"));
    }

    const lists = h("div", { class: "calib-lines small" });
    for (const a of AXES) {
      const ul = h("ul", { class: "calib-line-list", "data-axis": a });
      van.lines[a].forEach((s, i) => append(ul, h("li", {},
        h("span", { class: "calib-swatch", style: `background:${AXIS_COLOUR[a]}` }),
        `${a.toUpperCase()}${i + 1} ${fmtPixel([s[0], s[1]])} → ${fmtPixel([s[2], s[3]])} `,
        this.deleteButton(`${a}-${i}`, `Delete line ${a.toUpperCase()}${i + 1}`, () => { van.lines[a].splice(i, 1); }))));
      const count = `${van.lines[a].length}${a === "z" ? " (optional)" : ", at least 2"}`;
      append(lists, h("div", {}, h("b", {}, `${a.toUpperCase()} lines `), h("span", { class: "muted" }, count), ul));
    }
    append(lists, h("div", {}, h("b", {}, "Origin "),
      van.origin
        ? h("span", {}, `${fmtPixel(van.origin)} `, this.deleteButton("origin", "Delete the origin", () => { van.origin = null; }))
        : h("span", { class: "muted" }, "not set (tool Origin, one click on the ground point that is (0, 0, 0))")));

    append(this.panel,
      h("p", { class: "muted small" },
        "Draw, for each world axis, at least two image segments along edges that are parallel to it in the world (a line is two clicks; Esc cancels). ",
        "Drag an end to adjust it. Then click the origin and give the scale."),
      tools, lists, scale, this.vanishingHint);
    this.updateVanishingHints();
  };

  // The lines' ends, the reference segment's and the origin, draggable.
  private readonly handles = (): Handle[] => {
    const out: Handle[] = [];
    const van = this.wiz.draft.vanishing;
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

  // A click (no drag) at an image pixel: feeds the current tool (a line is two clicks).
  private readonly click = (p: Pixel) => {
    const van = this.wiz.draft.vanishing;
    if (this.wiz.tool === "origin") {
      van.origin = p;
      this.act.changed(true);
      return;
    }
    if (!this.wiz.pending) {
      this.wiz.pending = p;
      this.act.draw();
      return;
    }
    if (Math.hypot(p[0] - this.wiz.pending[0], p[1] - this.wiz.pending[1]) < 2) return;  // the same place twice
    const s: Segment = [this.wiz.pending[0], this.wiz.pending[1], p[0], p[1]];
    this.wiz.pending = null;
    if (this.wiz.tool === "reference") van.refSegment = s;
    else van.lines[this.wiz.tool].push(s);
    this.act.changed(true);
  };

  readonly step: CanvasStep = { draw: this.drawVanishing, handles: this.handles, click: this.click };

  constructor(private readonly wiz: Wizard, private readonly act: WizardActions, private readonly panel: HTMLElement) {
  }
}
