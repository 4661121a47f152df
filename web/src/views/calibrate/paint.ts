// What the calibration wizard's parts draw with on the snapshot canvas: the colours, a label with
// an outline, and a world segment traced through a calibration. Canvas units are image pixels
// shifted by +0.5 (the canvas is exactly the image's size); k is canvas units per screen pixel,
// so that lines and labels keep their on-screen size.
import { imageNormalisedBox, worldSegmentToImage, type Vec3 } from "../../geometry";
import type { Calibration } from "../../types";
import type { Axis } from "./draft";

export const AXIS_COLOUR: Record<Axis, string> = { x: "#e53935", y: "#43a047", z: "#1e88e5" };
export const REFERENCE_COLOUR = "#ff9800";
export const POINT_COLOUR = "#ffd600";
export const SELECTED_COLOUR = "#00e5ff";

export type NormalisedBox = ReturnType<typeof imageNormalisedBox>;

// A label with a dark outline at canvas position (x, y).
export function label(ctx: CanvasRenderingContext2D, k: number, s: string, x: number, y: number, colour: string): void {
  ctx.font = `600 ${13 * k}px system-ui, sans-serif`;
  ctx.lineWidth = 3 * k;
  ctx.strokeStyle = "rgba(0,0,0,0.85)";
  ctx.strokeText(s, x, y);
  ctx.fillStyle = colour;
  ctx.fillText(s, x, y);
}

// A world segment drawn on the canvas through `cal`: its image polyline, clipped to the view
// (geometry.ts worldSegmentToImage), scaled from the calibration's image size to the canvas.
// Returns the canvas position of its last point drawn, or null when no part of it is in view.
export function traceWorld(ctx: CanvasRenderingContext2D, canvas: HTMLCanvasElement, cal: Calibration, box: NormalisedBox, A: Vec3, B: Vec3): [number, number] | null {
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
}
