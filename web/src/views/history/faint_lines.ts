// The history view's faint lines: every loaded track drawn once, thin, in its class's colour, or
// (a track of no known class) in its id's hue group's colour.
import L from "leaflet";
import { classColour, OBJECT_CLASSES, type ObjectClass } from "../../classes";

const HUES = 36;               // faint lines are grouped by their colour's hue, 10 degrees a group
const FAINT = { weight: 1.5, opacity: 0.35 };

// The hue group of a track's colour (idColour's hue, 360 / HUES degrees a group), and the group's
// colour: the middle of its hues.
export function hueGroup(id: number): number {
  return Math.floor(((id * 137.508) % 360) / (360 / HUES));
}
function groupColour(g: number): string {
  if (g >= HUES) return classColour(OBJECT_CLASSES[g - HUES]);
  return `hsl(${((g + 0.5) * (360 / HUES)).toFixed(0)}, 70%, 45%)`;
}

// The group a track's line is drawn in: its class's (HUES + the class's index), or its hue group
// when its class is unknown.
export function lineGroup(id: number, cls: ObjectClass): number {
  return cls === "unknown" ? hueGroup(id) : HUES + OBJECT_CLASSES.indexOf(cls);
}

// The faint lines of every loaded track on a canvas of their own: a page's new pieces are drawn
// once when they come (one path per hue group), and the whole is redrawn only when the view
// moves or zooms. (Leaflet's canvas renderer redraws every earlier layer whenever one is added:
// a day's load, page after page, became quadratic.) The canvas covers the map's container and
// sits in its own pane, above the heatmap and below the dots.
export class FaintLines extends L.Layer {
  private canvas = document.createElement("canvas");
  private groups = new Map<number, number[][]>();  // hue group -> pieces [x0, y0, x1, y1, ...] in metres
  private toPoint: (x: number, y: number) => L.Point = () => L.point(0, 0);
  private readonly redraw = () => this.reset();
  private readonly hide = () => { this.canvas.style.visibility = "hidden"; };

  constructor(private readonly ll: (x: number, y: number) => L.LatLng) {
    super();
    this.canvas.className = "history-lines";
    this.canvas.style.pointerEvents = "none";
  }

  onAdd(map: L.Map): this {
    const pane = map.getPane("historyLines") ?? map.createPane("historyLines");
    pane.style.zIndex = "450";
    pane.style.pointerEvents = "none";
    pane.appendChild(this.canvas);
    this.toPoint = (x, y) => map.latLngToContainerPoint(this.ll(x, y));
    map.on("moveend zoomend resize viewreset", this.redraw);
    map.on("zoomstart", this.hide);
    this.reset();
    return this;
  }

  onRemove(map: L.Map): this {
    map.off("moveend zoomend resize viewreset", this.redraw);
    map.off("zoomstart", this.hide);
    this.canvas.remove();
    return this;
  }

  // Forgets every piece.
  clear(): void {
    this.groups.clear();
    this.reset();
  }

  // Adds pieces of line (by hue group) and draws them over what is drawn.
  add(pieces: Map<number, number[][]>): void {
    for (const [g, list] of pieces) {
      const have = this.groups.get(g);
      if (have) have.push(...list);
      else this.groups.set(g, [...list]);
    }
    this.draw(pieces);
  }

  // Sizes the canvas to the map and redraws everything.
  private reset(): void {
    const map = this._map;
    if (!map) return;
    const size = map.getSize();
    const ratio = window.devicePixelRatio || 1;
    this.canvas.width = Math.round(size.x * ratio);
    this.canvas.height = Math.round(size.y * ratio);
    this.canvas.style.width = `${size.x}px`;
    this.canvas.style.height = `${size.y}px`;
    // The pane moves with the map while it is dragged: place the canvas at the container's origin.
    L.DomUtil.setPosition(this.canvas, map.containerPointToLayerPoint([0, 0]));
    this.canvas.style.visibility = "visible";
    this.draw(this.groups);
  }

  private draw(pieces: Map<number, number[][]>): void {
    const ctx = this.canvas.getContext("2d");
    if (!ctx || !this._map) return;
    const ratio = window.devicePixelRatio || 1;
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    ctx.globalAlpha = FAINT.opacity ?? 0.35;
    ctx.lineWidth = FAINT.weight ?? 1.5;
    ctx.lineJoin = "round";
    ctx.lineCap = "round";
    for (const [g, list] of pieces) {
      ctx.strokeStyle = groupColour(g);
      ctx.beginPath();
      for (const xy of list) {
        const p0 = this.toPoint(xy[0], xy[1]);
        ctx.moveTo(p0.x, p0.y);
        for (let i = 2; i < xy.length; i += 2) {
          const p = this.toPoint(xy[i], xy[i + 1]);
          ctx.lineTo(p.x, p.y);
        }
      }
      ctx.stroke();
    }
  }
}
