// What the calibration wizard's parts share (calibrate.ts composes them): the state of one
// wizard page, the actions one part asks of the others, and what a method's part of the canvas
// gives it.
import type { CameraLive } from "../../stream";
import type { Camera, CameraStatus, ImageSize, SolveRequest, SolveResult, StoredCalibration } from "../../types";
import { emptyDraft, type Draft, type Pixel, type Tool } from "./draft";

// The state of one wizard page, shared by its parts: the camera and its last status, the
// snapshot, the active calibration, the draft being edited and what the mouse is doing with it,
// and the last solve. It owns the page's timers (cleared at unmount). Everything runs on the
// page's (only) thread; a part that awaits checks `disposed` afterwards.
export class Wizard {
  readonly base: string;        // the camera's resource
  readonly draftKey: string;    // where the unsaved draft is kept in localStorage
  disposed = false;
  camera: Camera | null = null;
  status: CameraStatus | null = null;
  image: HTMLImageElement | null = null;
  active: StoredCalibration | null = null;
  draft: Draft = emptyDraft();
  touched = false;          // the operator changed something since the page opened
  restoredDraft = false;    // the inputs came from the unsaved draft in localStorage
  tool: Tool = "x";
  pending: Pixel | null = null;  // the first end of a line being drawn
  hover: Pixel | null = null;    // the mouse, image pixels
  selected: number | null = null;  // the selected control point
  result: SolveResult | null = null;
  solvedRequest: SolveRequest | null = null;  // what `result` was solved from
  stale = false;                               // the inputs changed since that solve
  appliedVersion: number | null = null;        // `result` was applied as this version
  // The world half of a pair clicked on the map first (metres), waiting for its pixel.
  pendingWorld: [number, number] | null = null;
  // Where the draft's inputs came from, for the note above the panel (and its image-size check).
  loadedFrom: { version: number; image_size: ImageSize | null } | null = null;
  private readonly timers = new Set<number>();

  constructor(readonly id: number) {
    this.base = `/api/v1/cameras/${id}`;
    this.draftKey = `campos.calib.draft.${id}`;
  }

  // Runs f after ms unless the view is gone; the timer is cleared at unmount.
  later(f: () => void, ms: number): void {
    const t = window.setTimeout(() => {
      this.timers.delete(t);
      if (!this.disposed) f();
    }, ms);
    this.timers.add(t);
  }

  // At unmount: no timer fires any more, and awaited answers are dropped.
  dispose(): void {
    this.disposed = true;
    for (const t of this.timers) window.clearTimeout(t);
    this.timers.clear();
  }

  // The size of the images the calibration is for: the camera's frames, else the snapshot's.
  imageSize(): ImageSize | null {
    if (this.status?.frame_size) return this.status.frame_size;
    if (this.image) return { width: this.image.naturalWidth, height: this.image.naturalHeight };
    return null;
  }

  // The last result, unless it was solved by the other method (its overlays are then not shown).
  shownResult(): SolveResult | null {
    return this.result && this.solvedRequest?.method === this.draft.method ? this.result : null;
  }
}

// What one part of the wizard asks of the others; the view binds them (calibrate.ts).
export interface WizardActions {
  // After any change of the inputs: keep the draft, mark a shown result as stale, redraw.
  changed(rerenderPanel: boolean): void;
  draw(): void;                        // the snapshot canvas
  select(i: number | null): void;      // a control point, in the table, on the canvas and the map
  removePoint(i: number): void;
  updatePointRow(i: number): void;     // a dragged point's new position in its row
  drawMapPoints(): void;
  drawMapCameras(): void;
  updateDraftNote(): void;
  loadActive(): Promise<void>;
  watchRestart(before: CameraLive | undefined): void;  // after Apply: snapshots wait for the restart
}

// Something on the canvas that can be dragged: where it is (image pixels) and how to move it.
export interface Handle { at: Pixel; move: (p: Pixel) => void; pointIndex?: number }

// A method's part of the snapshot canvas: what it draws over the image, what can be dragged, and
// what a click (no drag) at an image pixel does.
export interface CanvasStep {
  draw(ctx: CanvasRenderingContext2D, k: number, extent: number): void;
  handles(): Handle[];
  click(p: Pixel, near: Handle | null): void;
}
