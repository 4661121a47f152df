// The calibration wizard's control-points step: the table of points (pixel, name, world X, Y, Z
// as typed), the points drawn on the snapshot and dragged there, and what a click on it adds.
// Their world halves come from the map beside the snapshot (pair_map.ts).
import { append, h } from "../../ui";
import { hasWorld, metresText, nextPointName, type Pixel, type PointDraft } from "./draft";
import { label, POINT_COLOUR, SELECTED_COLOUR } from "./paint";
import type { CanvasStep, Handle, Wizard, WizardActions } from "./state";

// The control-points step: it owns the method panel's content while the method is "points" (the
// panel element is the view's) and draws the points on the snapshot. Runs on the page's (only)
// thread. mapOpen: whether the map is there to give a new point its world half.
export class PointsStep {
  // The control points, numbered as in the table and on the map; the selected one larger and
  // cyan; one still without its world half dashed, with a "?" (its match is to be clicked on the
  // map). A world half clicked on the map first shows as a dashed cursor ring at the mouse.
  private readonly drawPoints = (ctx: CanvasRenderingContext2D, k: number) => {
    this.wiz.draft.points.forEach((p, i) => {
      const x = p.u + 0.5, y = p.v + 0.5;
      const sel = i === this.wiz.selected;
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
    if (this.wiz.pendingWorld && this.wiz.hover) {
      const [x, y] = [this.wiz.hover[0] + 0.5, this.wiz.hover[1] + 0.5];
      ctx.save();
      ctx.setLineDash([3 * k, 2.5 * k]);
      ctx.beginPath();
      ctx.arc(x, y, 6 * k, 0, 2 * Math.PI);
      ctx.lineWidth = 1.5 * k;
      ctx.strokeStyle = SELECTED_COLOUR;
      ctx.stroke();
      ctx.restore();
      label(ctx, k, `${this.wiz.draft.points.length + 1} ?`, x + 8 * k, y - 6 * k, SELECTED_COLOUR);
    }
  };

  // One segment (image pixels) in canvas units: its faint extension across the image, so that

  // Removes control point i (the later ones are renumbered, on both sides).
  readonly removePoint = (i: number) => {
    this.wiz.draft.points.splice(i, 1);
    if (this.wiz.selected === i) this.wiz.selected = null;
    else if (this.wiz.selected !== null && this.wiz.selected > i) this.wiz.selected--;
    this.act.changed(true);
  };

  // Selects a control point in the table (the view also marks it on the map and redraws).
  readonly markRow = (i: number | null) => {
    this.wiz.selected = i;
    for (const tr of Array.from(this.panel.querySelectorAll<HTMLTableRowElement>("tr[data-point-index]"))) {
      tr.classList.toggle("selected", Number(tr.dataset.pointIndex) === i);
    }
    if (i !== null) this.panel.querySelector(`tr[data-point-index="${i}"]`)?.scrollIntoView({ block: "nearest" });
  };

  // Shows a dragged point's new pixel or world position in its row.
  readonly updatePointRow = (i: number) => {
    const tr = this.panel.querySelector(`tr[data-point-index="${i}"]`);
    const p = this.wiz.draft.points[i];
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

  // The table of control points, the carried fields and RANSAC, into the method panel.
  readonly renderPanel = () => {
    const body = h("tbody");
    this.wiz.draft.points.forEach((p, i) => {
      // A world coordinate input, kept in the draft as typed.
      const coord = (field: "x" | "y" | "z") => h("input", {
        type: "number", step: "any", value: p[field], "data-field": field, class: "calib-coord",
        "aria-label": `${field.toUpperCase()} of ${p.name} (m)`, placeholder: field === "z" ? "0" : "m",
        oninput: (ev: Event) => { p[field] = (ev.target as HTMLInputElement).value; this.act.changed(false); },
      });
      const tr = h("tr", { "data-point-index": i, class: [i === this.wiz.selected ? "selected" : "", hasWorld(p) ? "" : "calib-incomplete"].join(" ").trim() || null },
        h("td", { class: "num" }, String(i + 1)),
        h("td", {}, h("input", {
          type: "text", value: p.name, "data-field": "name", class: "calib-name", "aria-label": `Name of point ${i + 1}`,
          oninput: (ev: Event) => { p.name = (ev.target as HTMLInputElement).value; this.act.changed(false); },
        })),
        h("td", { class: "num", "data-field": "u" }, p.u.toFixed(1)),
        h("td", { class: "num", "data-field": "v" }, p.v.toFixed(1)),
        h("td", {}, coord("x")), h("td", {}, coord("y")), h("td", {}, coord("z")),
        h("td", {}, h("button", {
          type: "button", class: "danger calib-delete", title: `Delete ${p.name}`, "aria-label": `Delete ${p.name}`,
          onclick: (ev: Event) => {
            ev.stopPropagation();
            this.removePoint(i);
          },
        }, "×")));
      tr.addEventListener("focusin", () => { if (this.wiz.selected !== i) this.act.select(i); });
      tr.addEventListener("click", () => { if (this.wiz.selected !== i) this.act.select(i); });
      body.appendChild(tr);
    });
    const threshold = h("input", {
      type: "number", step: "any", min: "0.1", value: this.wiz.draft.threshold, id: "calib-threshold", class: "calib-coord",
      disabled: !this.wiz.draft.ransac,
      oninput: (ev: Event) => { this.wiz.draft.threshold = (ev.target as HTMLInputElement).value; this.act.changed(false); },
    });
    const ransac = h("input", {
      type: "checkbox", id: "calib-ransac", checked: this.wiz.draft.ransac,
      onchange: (ev: Event) => {
        this.wiz.draft.ransac = (ev.target as HTMLInputElement).checked;
        threshold.disabled = !this.wiz.draft.ransac;
        this.act.changed(false);
      },
    });
    const carried = Object.keys(this.wiz.draft.carried);
    append(this.panel,
      h("p", { class: "muted small" },
        "Click a point on the snapshot, then the same point on the map (or the map first): its X and Y come from the map, Z stays 0 (the ground) unless you type it. ",
        "Or type X, Y and Z in metres. Drag a number on either side to move it; × or the Delete key removes the selected one. ",
        "At least 4 points on the ground, or 6 at several heights."),
      carried.length > 0
        ? h("p", { class: "small calib-carried", id: "calib-carried" },
          `Also sent with the next solve, as the version being re-edited was solved with them: ${carried.join(", ")}. `,
          h("button", {
            type: "button", class: "small", id: "calib-carried-drop",
            onclick: () => { this.wiz.draft.carried = {}; this.act.changed(true); },
          }, "Drop them"))
        : null,
      this.wiz.draft.points.length === 0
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

  // The points, draggable.
  private readonly handles = (): Handle[] => this.wiz.draft.points.map((p, i) => ({
    at: [p.u, p.v], pointIndex: i,
    move: ([u, v]: Pixel) => { p.u = u; p.v = v; this.updatePointRow(i); },
  }));

  // A click (no drag) at an image pixel: selects the point clicked, or adds one.
  private readonly click = (p: Pixel, near: Handle | null) => {
    if (near?.pointIndex !== undefined) {
      this.act.select(near.pointIndex);
      return;
    }
    // A new point: with the world half clicked on the map first, a whole pair; else its match
    // is the next map click (or typed).
    const point: PointDraft = { name: nextPointName(this.wiz.draft.points), u: p[0], v: p[1], x: "", y: "", z: "0" };
    if (this.wiz.pendingWorld) {
      point.x = metresText(this.wiz.pendingWorld[0]);
      point.y = metresText(this.wiz.pendingWorld[1]);
      this.wiz.pendingWorld = null;
    }
    this.wiz.draft.points.push(point);
    this.wiz.selected = this.wiz.draft.points.length - 1;
    this.act.changed(true);
    if (!this.mapOpen() && !hasWorld(point)) {
      const row = this.panel.querySelector<HTMLTableRowElement>(`tr[data-point-index="${this.wiz.selected}"]`);
      row?.querySelector<HTMLInputElement>('input[data-field="x"]')?.focus();
    }
  };

  readonly step: CanvasStep = { draw: (ctx, k) => this.drawPoints(ctx, k), handles: this.handles, click: this.click };

  constructor(private readonly wiz: Wizard, private readonly act: WizardActions, private readonly panel: HTMLElement, private readonly mapOpen: () => boolean) {
  }
}
