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
export function createPointsStep(wiz: Wizard, act: WizardActions, panel: HTMLElement, mapOpen: () => boolean) {
  // The control points, numbered as in the table and on the map; the selected one larger and
  // cyan; one still without its world half dashed, with a "?" (its match is to be clicked on the
  // map). A world half clicked on the map first shows as a dashed cursor ring at the mouse.
  const drawPoints = (ctx: CanvasRenderingContext2D, k: number) => {
    wiz.draft.points.forEach((p, i) => {
      const x = p.u + 0.5, y = p.v + 0.5;
      const sel = i === wiz.selected;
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
    if (wiz.pendingWorld && wiz.hover) {
      const [x, y] = [wiz.hover[0] + 0.5, wiz.hover[1] + 0.5];
      ctx.save();
      ctx.setLineDash([3 * k, 2.5 * k]);
      ctx.beginPath();
      ctx.arc(x, y, 6 * k, 0, 2 * Math.PI);
      ctx.lineWidth = 1.5 * k;
      ctx.strokeStyle = SELECTED_COLOUR;
      ctx.stroke();
      ctx.restore();
      label(ctx, k, `${wiz.draft.points.length + 1} ?`, x + 8 * k, y - 6 * k, SELECTED_COLOUR);
    }
  };

  // One segment (image pixels) in canvas units: its faint extension across the image, so that

  // Removes control point i (the later ones are renumbered, on both sides).
  const removePoint = (i: number) => {
    wiz.draft.points.splice(i, 1);
    if (wiz.selected === i) wiz.selected = null;
    else if (wiz.selected !== null && wiz.selected > i) wiz.selected--;
    act.changed(true);
  };

  // Selects a control point in the table (the view also marks it on the map and redraws).
  const markRow = (i: number | null) => {
    wiz.selected = i;
    for (const tr of Array.from(panel.querySelectorAll<HTMLTableRowElement>("tr[data-point-index]"))) {
      tr.classList.toggle("selected", Number(tr.dataset.pointIndex) === i);
    }
    if (i !== null) panel.querySelector(`tr[data-point-index="${i}"]`)?.scrollIntoView({ block: "nearest" });
  };


  // Shows a dragged point's new pixel or world position in its row.
  const updatePointRow = (i: number) => {
    const tr = panel.querySelector(`tr[data-point-index="${i}"]`);
    const p = wiz.draft.points[i];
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
  const renderPanel = () => {
    const body = h("tbody");
    wiz.draft.points.forEach((p, i) => {
      // A world coordinate input, kept in the draft as typed.
      const coord = (field: "x" | "y" | "z") => h("input", {
        type: "number", step: "any", value: p[field], "data-field": field, class: "calib-coord",
        "aria-label": `${field.toUpperCase()} of ${p.name} (m)`, placeholder: field === "z" ? "0" : "m",
        oninput: (ev: Event) => { p[field] = (ev.target as HTMLInputElement).value; act.changed(false); },
      });
      const tr = h("tr", { "data-point-index": i, class: [i === wiz.selected ? "selected" : "", hasWorld(p) ? "" : "calib-incomplete"].join(" ").trim() || null },
        h("td", { class: "num" }, String(i + 1)),
        h("td", {}, h("input", {
          type: "text", value: p.name, "data-field": "name", class: "calib-name", "aria-label": `Name of point ${i + 1}`,
          oninput: (ev: Event) => { p.name = (ev.target as HTMLInputElement).value; act.changed(false); },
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
      tr.addEventListener("focusin", () => { if (wiz.selected !== i) act.select(i); });
      tr.addEventListener("click", () => { if (wiz.selected !== i) act.select(i); });
      body.appendChild(tr);
    });
    const threshold = h("input", {
      type: "number", step: "any", min: "0.1", value: wiz.draft.threshold, id: "calib-threshold", class: "calib-coord",
      disabled: !wiz.draft.ransac,
      oninput: (ev: Event) => { wiz.draft.threshold = (ev.target as HTMLInputElement).value; act.changed(false); },
    });
    const ransac = h("input", {
      type: "checkbox", id: "calib-ransac", checked: wiz.draft.ransac,
      onchange: (ev: Event) => {
        wiz.draft.ransac = (ev.target as HTMLInputElement).checked;
        threshold.disabled = !wiz.draft.ransac;
        act.changed(false);
      },
    });
    const carried = Object.keys(wiz.draft.carried);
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
            onclick: () => { wiz.draft.carried = {}; act.changed(true); },
          }, "Drop them"))
        : null,
      wiz.draft.points.length === 0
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
  const handles = (): Handle[] => wiz.draft.points.map((p, i) => ({
    at: [p.u, p.v], pointIndex: i,
    move: ([u, v]: Pixel) => { p.u = u; p.v = v; updatePointRow(i); },
  }));

  // A click (no drag) at an image pixel: selects the point clicked, or adds one.
  const click = (p: Pixel, near: Handle | null) => {
    if (near?.pointIndex !== undefined) {
      act.select(near.pointIndex);
      return;
    }
    // A new point: with the world half clicked on the map first, a whole pair; else its match
    // is the next map click (or typed).
    const point: PointDraft = { name: nextPointName(wiz.draft.points), u: p[0], v: p[1], x: "", y: "", z: "0" };
    if (wiz.pendingWorld) {
      point.x = metresText(wiz.pendingWorld[0]);
      point.y = metresText(wiz.pendingWorld[1]);
      wiz.pendingWorld = null;
    }
    wiz.draft.points.push(point);
    wiz.selected = wiz.draft.points.length - 1;
    act.changed(true);
    if (!mapOpen() && !hasWorld(point)) {
      const row = panel.querySelector<HTMLTableRowElement>(`tr[data-point-index="${wiz.selected}"]`);
      row?.querySelector<HTMLInputElement>('input[data-field="x"]')?.focus();
    }
  };

  const step: CanvasStep = { draw: (ctx, k) => drawPoints(ctx, k), handles, click };
  return { step, renderPanel, markRow, updatePointRow, removePoint };
}

export type PointsStep = ReturnType<typeof createPointsStep>;
