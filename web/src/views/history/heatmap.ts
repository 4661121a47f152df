// The history view's heatmap of occupancy: how long targets spent in each cell of a grid over
// the loaded points, drawn as an image under the lines.
import L from "leaflet";
import { append, clear, h } from "../../ui";
import type { WorldMap } from "../../worldmap";
import { boundsOf, type LoadResult, type LoadedTrack } from "./tracks";

const HEAT_CELL_M = 0.5;       // the heatmap's grid
const HEAT_MAX_CELLS = 4_000_000; // a larger extent coarsens the grid (cell size doubles)

// Occupancy: time spent by targets in each cell of a grid over the loaded points.
interface Heat {
  x0: number; y0: number;  // the grid's corner (min x, min y), metres
  cell: number;            // cell size, metres
  w: number; h: number;    // cells across and up
  seconds: Float32Array;   // row-major from (x0, y0): index = j * w + i
  max: number;             // the largest cell, seconds
  cells: number;           // cells with any time
}

// The heatmap's rule: between two consecutive loaded points of a track (at most gapMs apart: a
// longer gap means the track was not seen), the time between them is spread evenly along the
// straight segment, sampled every quarter cell, each sample adding its share to the cell it falls
// in. A cell's value is therefore target-seconds: how long targets were in it, added over targets.
function computeHeat(tracks: LoadedTrack[], gapMs: number): Heat | null {
  const [minX, minY, maxX, maxY] = boundsOf(tracks);
  if (!Number.isFinite(minX)) return null;
  let cell = HEAT_CELL_M;
  const cellsFor = (c: number) => (Math.floor((maxX - minX) / c) + 1) * (Math.floor((maxY - minY) / c) + 1);
  while (cellsFor(cell) > HEAT_MAX_CELLS) cell *= 2;
  const x0 = Math.floor(minX / cell) * cell, y0 = Math.floor(minY / cell) * cell;
  const w = Math.floor((maxX - x0) / cell) + 1, hgt = Math.floor((maxY - y0) / cell) + 1;
  const seconds = new Float32Array(w * hgt);
  const add = (x: number, y: number, s: number) => {
    const i = Math.min(w - 1, Math.floor((x - x0) / cell)), j = Math.min(hgt - 1, Math.floor((y - y0) / cell));
    seconds[j * w + i] += s;
  };
  for (const tr of tracks) {
    for (let k = 0; k + 1 < tr.t.length; k++) {
      const dt = tr.t[k + 1] - tr.t[k];
      if (dt <= 0 || dt > gapMs) continue;
      const dx = tr.x[k + 1] - tr.x[k], dy = tr.y[k + 1] - tr.y[k];
      const n = Math.max(1, Math.ceil(Math.hypot(dx, dy) / (cell / 4)));
      const share = dt / 1000 / n;
      for (let m = 0; m < n; m++) {
        const f = (m + 0.5) / n;
        add(tr.x[k] + f * dx, tr.y[k] + f * dy, share);
      }
    }
  }
  let max = 0, cells = 0;
  for (const v of seconds) {
    if (v > 0) cells++;
    if (v > max) max = v;
  }
  return { x0, y0, cell, w, h: hgt, seconds, max, cells };
}

// The heatmap as an image, one pixel a cell (north up: row 0 is the largest y); colour from pale
// yellow to dark red by the square root of the cell's share of the largest, empty cells clear.
function heatImage(heat: Heat): string {
  const canvas = document.createElement("canvas");
  canvas.width = heat.w;
  canvas.height = heat.h;
  const ctx = canvas.getContext("2d");
  if (!ctx) return "";
  const img = ctx.createImageData(heat.w, heat.h);
  for (let j = 0; j < heat.h; j++) {
    for (let i = 0; i < heat.w; i++) {
      const v = heat.seconds[j * heat.w + i];
      if (v <= 0) continue;
      const f = Math.sqrt(v / heat.max);
      const o = ((heat.h - 1 - j) * heat.w + i) * 4;
      img.data[o] = 255 - 90 * f;
      img.data[o + 1] = 235 * (1 - f);
      img.data[o + 2] = 90 * (1 - f);
      img.data[o + 3] = 110 + 140 * f;
    }
  }
  ctx.putImageData(img, 0, 0);
  return canvas.toDataURL("image/png");
}

// A duration of target-seconds in words: "42 s", "3.5 min", "2.1 h".
function seconds(s: number): string {
  if (s < 120) return `${s.toFixed(s < 10 ? 1 : 0)} s`;
  if (s < 7200) return `${(s / 60).toFixed(1)} min`;
  return `${(s / 3600).toFixed(1)} h`;
}

// The heatmap layer, its toggle and its legend. It owns the image overlay on the map and when it
// was last drawn (the loader redraws it at most every so often while pages come).
export class Heatmap {
  readonly toggle = h("input", { type: "checkbox", id: "history-heatmap" });
  readonly legend = h("p", { id: "history-heatmap-legend", class: "muted small", hidden: true });
  drawnAt = 0;               // performance.now() of the last heatmap drawn
  private readonly layer: L.LayerGroup;

  constructor(private readonly world: WorldMap) {
    this.layer = L.layerGroup().addTo(world.map);
  }

  get on(): boolean {
    return this.toggle.checked;
  }

  // Removes the drawn heatmap.
  clear(): void {
    this.layer.clearLayers();
  }

  // Draws (or removes) the occupancy layer for the tracks of r loaded so far.
  draw(r: LoadResult | null): void {
    const { toggle, legend, world } = this;
    this.layer.clearLayers();
    this.drawnAt = performance.now();
    if (!toggle.checked || !r) {
      legend.hidden = true;
      delete toggle.dataset.cells;
      return;
    }
    // Consecutive loaded points farther apart than this: the track was not seen in between.
    const gap = 2 * r.step + 2000;
    const heat = computeHeat(r.tracks, gap);
    legend.hidden = false;
    if (!heat) {
      legend.textContent = "No point in this window: the heatmap is empty.";
      toggle.dataset.cells = "0";
      return;
    }
    const bounds = L.latLngBounds(world.ll(heat.x0, heat.y0), world.ll(heat.x0 + heat.w * heat.cell, heat.y0 + heat.h * heat.cell));
    L.imageOverlay(heatImage(heat), bounds, { opacity: 0.8, className: "history-heat", interactive: false }).addTo(this.layer);
    toggle.dataset.cells = String(heat.cells);
    toggle.dataset.maxSeconds = heat.max.toFixed(1);
    clear(legend);
    append(legend,
      h("span", { class: "history-heat-scale" }), " ",
      `Time spent by targets in each ${heat.cell} m cell over the loaded window (target-seconds, added over targets): `,
      `pale up to dark red at ${seconds(heat.max)}; ${heat.cells} cells visited.`,
      r.complete ? "" : " (The window is still loading.)");
  }
}
