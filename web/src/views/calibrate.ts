// The calibration wizard (#/calibrate/<cameraId>): the operator clicks control points or
// vanishing lines on the camera's snapshot, solves on the server, reviews the quality report drawn
// over the image, and applies the result as the camera's next calibration version. Control points
// pair a pixel of the snapshot with a point of the site's map beside it (the floor plan, or the
// metre grid), so their world X and Y come from a click rather than typed metres. The active
// calibration's ground grid and world axes are drawn over the snapshot.
//
// The view composes the wizard's parts (calibrate/): the state they share (state.ts), the
// snapshot and its status (snapshot.ts), the canvas over it (snapshot_canvas.ts), one part per
// step — the control points (points.ts) with the map beside them (pair_map.ts), the vanishing
// lines (lines.ts), the results (results.ts, report.ts) — and binds what they ask of each other
// (WizardActions). The method panel, the active calibration's card and the draft are here.
import { api, ApiError } from "../api";
import { projectToImage } from "../geometry";
import { canWrite } from "../session";
import type { Camera, StoredCalibration } from "../types";
import { append, clear, errorText, h } from "../ui";
import { draftFromInputs, emptyDraft, isFiniteNumber, isRecord, parseDraft, type Draft, type Method } from "./calibrate/draft";
import { LinesStep } from "./calibrate/lines";
import { PairMap } from "./calibrate/pair_map";
import { PointsStep } from "./calibrate/points";
import { Results } from "./calibrate/results";
import { Snapshot } from "./calibrate/snapshot";
import { SnapshotCanvas } from "./calibrate/snapshot_canvas";
import { Wizard, type WizardActions } from "./calibrate/state";
import type { View } from "./view";

const RETRY_MS = 2000;

export const calibrateView: View = (root, params) => {
  const idText = params[0] ?? "";
  const page = h("div", { class: "page calib" });
  append(root, page);
  if (!/^[1-9][0-9]*$/.test(idText)) {
    append(page, h("h2", {}, "Calibrate"),
      h("p", { class: "err" }, idText ? `"${idText}" is not a camera id.` : "No camera chosen."),
      h("p", {}, h("a", { href: "#/cameras" }, "Choose a camera in Cameras")));
    return () => undefined;
  }
  if (!canWrite()) {
    // Solving and applying are an operator's: a viewer is told so, and nothing is asked of the
    // server (not even the camera's snapshot).
    append(page, h("h2", {}, "Calibrate"),
      h("p", { class: "card read-only-note", id: "calib-read-only" },
        "Calibrating a camera needs an operator's token: this dashboard's is a viewer's, which shows the site and changes nothing."),
      h("p", {}, h("a", { href: "#/cameras" }, "Back to the cameras")));
    return () => undefined;
  }
  return new CalibrationPage(page, Number(idText)).unmount;
};

// One wizard page: it owns the parts and binds what they ask of each other (act), the method
// panel, the active calibration's card and the draft's note, and the ResizeObserver on the
// canvas; the state they share is `wiz`. Runs on the page's (only) thread; unmount() stops it all.
class CalibrationPage {
  private readonly wiz: Wizard;
  private missing = false;  // campos has no such camera

  // --- the parts, and what they ask of each other
  private readonly act: WizardActions = {
    changed: (rerenderPanel) => this.changed(rerenderPanel),
    draw: () => this.snapshotCanvas.draw(),
    select: (i) => {
      this.points.markRow(i);
      this.map.markSelected(i);
      this.snapshotCanvas.draw();
    },
    removePoint: (i) => this.points.removePoint(i),
    updatePointRow: (i) => this.points.updatePointRow(i),
    drawMapPoints: () => this.map.drawMapPoints(),
    drawMapCameras: () => this.map.drawMapCameras(),
    updateDraftNote: () => this.updateDraftNote(),
    loadActive: () => this.loadActive(),
    watchRestart: (before) => this.snapshot.watchRestart(before),
  };
  private readonly canvas = h("canvas", { id: "calib-canvas", class: "calib-canvas", width: 640, height: 480, "aria-label": "The camera's snapshot: click to add inputs" });
  private readonly panel = h("div", { class: "calib-panel" });
  private readonly results: Results;
  private readonly map: PairMap;
  private readonly points: PointsStep;
  private readonly lines: LinesStep;
  private readonly snapshotCanvas: SnapshotCanvas;
  private readonly snapshot: Snapshot;

  // --- the page
  private readonly title: HTMLHeadingElement;
  private readonly views: HTMLDivElement;
  private readonly activeCard = h("div", { class: "card small", id: "calib-active" }, "Reading the active calibration…");
  private readonly draftNote = h("p", { class: "muted small", id: "calib-draft-note" });
  private readonly methodRadios: Record<Method, HTMLInputElement> = {
    points: h("input", { type: "radio", name: "calib-method", value: "points", "data-method": "points" }),
    vanishing: h("input", { type: "radio", name: "calib-method", value: "vanishing", "data-method": "vanishing" }),
  };

  private readonly resize = new ResizeObserver(() => {
    this.snapshotCanvas.draw();
    this.map.resized();
  });

  // --- draft persistence and change propagation

  private readonly saveDraft = () => {
    try {
      localStorage.setItem(this.wiz.draftKey, JSON.stringify(this.wiz.draft));
    } catch {
      // storage full or disabled: the inputs stay on the page
    }
  };

  // After any change of the inputs: keep the draft, mark a shown result as stale, redraw.
  private readonly changed = (rerenderPanel: boolean) => {
    this.wiz.touched = true;
    this.saveDraft();
    if (this.wiz.result && !this.wiz.stale) {
      this.wiz.stale = true;
      this.results.renderReport();
    }
    if (rerenderPanel) this.renderPanel();
    else this.lines.updateVanishingHints();
    this.results.renderLegend();
    this.results.renderButtons();
    this.snapshotCanvas.draw();
    this.map.drawMapPoints();
  };

  // The method panel: the current method's step.
  private readonly renderPanel = () => {
    this.methodRadios.points.checked = this.wiz.draft.method === "points";
    this.methodRadios.vanishing.checked = this.wiz.draft.method === "vanishing";
    clear(this.panel);
    if (this.wiz.draft.method === "points") this.points.renderPanel();
    else this.lines.renderPanel();
  };

  // The snapshot alone (vanishing lines) or the snapshot and the map side by side (points).
  private readonly renderViews = () => this.map.show(this.views);

  // --- the active calibration

  // The active calibration's card: version, method, time, and a way back to its inputs.
  private readonly renderActive = (problem = "") => {
    clear(this.activeCard);
    this.activeCard.hidden = this.missing;
    append(this.activeCard, h("b", {}, "Active calibration"), " ");
    if (problem) {
      append(this.activeCard, h("span", { class: "err" }, problem));
      return;
    }
    if (!this.wiz.active) {
      append(this.activeCard, h("span", { class: "muted", id: "calib-active-none" }, "none yet: this camera is not calibrated."));
      return;
    }
    const created = new Date(this.wiz.active.created_at);
    append(this.activeCard,
      h("span", { id: "calib-active-version", "data-version": this.wiz.active.version }, `version ${this.wiz.active.version}`),
      ` · ${this.wiz.active.method} · ${Number.isNaN(created.getTime()) ? this.wiz.active.created_at : created.toLocaleString()}`);
    const fromInputs = draftFromInputs(this.wiz.active.inputs);
    if (fromInputs) {
      append(this.activeCard, " ", h("button", {
        type: "button", class: "small", id: "calib-load-inputs", title: "Replace the inputs on this page with the ones this version was solved from",
        onclick: () => {
          // Read anew each time: the draft taken last time may have been edited since.
          const again = this.wiz.active ? draftFromInputs(this.wiz.active.inputs) : null;
          if (!this.wiz.active || !again) return;
          this.takeInputs(again, this.wiz.active);
          this.changed(true);
          this.map.refit();
        },
      }, "Load its inputs"));
    }
  };

  // --- loading: the camera, its status (retried until it streams), the snapshot, the calibration

  private readonly loadCamera = async () => {
    try {
      this.wiz.camera = await api.get<Camera>(this.wiz.base);
      if (this.wiz.disposed) return;
      this.title.textContent = `Calibrate ${this.wiz.camera.name}`;
      // A server that says the camera has no calibration is not asked for it (that answers 404).
      if (this.wiz.camera.calibration_version === null) this.renderActive();
      else void this.loadActive();
      void this.snapshot.pollStatus();  // it fetches the first snapshot once the camera has frames
    } catch (e) {
      if (this.wiz.disposed) return;
      if (e instanceof ApiError && e.status === 404) {
        this.missing = true;
        this.renderActive();
        this.snapshot.statusLine.className = "small err";
        this.snapshot.statusLine.textContent = `campos has no camera ${this.wiz.id}: ${errorText(e)}`;
        return;
      }
      this.snapshot.statusLine.className = "small err";
      this.snapshot.statusLine.textContent = `Cannot read camera ${this.wiz.id}: ${errorText(e)}. Retrying every 2 s…`;
      this.wiz.later(this.loadCamera, RETRY_MS);
    }
  };

  // The note on where the inputs came from, with a warning when they were clicked on images of
  // another size than this camera's frames now.
  private readonly updateDraftNote = () => {
    if (!this.wiz.loadedFrom) return;
    const was = this.wiz.loadedFrom.image_size, now = this.wiz.imageSize();
    this.draftNote.className = "muted small";
    this.draftNote.textContent = `Inputs of the active calibration (version ${this.wiz.loadedFrom.version}).`;
    if (was && now && (was.width !== now.width || was.height !== now.height)) {
      this.draftNote.className = "err small";
      this.draftNote.textContent += ` They were clicked on ${was.width}×${was.height} images; this camera's frames are ${now.width}×${now.height} now: check every input.`;
    }
  };

  // The inputs of the active calibration become the draft.
  private readonly takeInputs = (from: Draft, stored: StoredCalibration) => {
    this.wiz.draft = from;
    this.wiz.pending = null;
    this.wiz.pendingWorld = null;
    this.wiz.selected = null;
    const size = isRecord(stored.inputs) && isRecord(stored.inputs.image_size) ? stored.inputs.image_size : null;
    this.wiz.loadedFrom = {
      version: stored.version,
      image_size: size && isFiniteNumber(size.width) && isFiniteNumber(size.height) ? { width: size.width, height: size.height } : null,
    };
    this.updateDraftNote();
    this.renderPanel();
    this.renderViews();
  };

  private readonly loadActive = async () => {
    try {
      this.wiz.active = await api.get<StoredCalibration>(`${this.wiz.base}/calibration`);
      if (this.wiz.disposed) return;
      this.renderActive();
    } catch (e) {
      if (this.wiz.disposed) return;
      this.wiz.active = null;
      this.renderActive(e instanceof ApiError && e.status === 404 ? "" : `cannot be read: ${errorText(e)}`);
      return;
    }
    // Re-editing: with no draft and nothing changed yet, start from the inputs it was solved
    // from, whatever its method; a calibration set otherwise (imported, simulated, PUT) has none.
    if (!this.wiz.touched && !this.wiz.restoredDraft) {
      const fromInputs = draftFromInputs(this.wiz.active.inputs);
      if (fromInputs) {
        this.takeInputs(fromInputs, this.wiz.active);
      } else {
        this.draftNote.className = "muted small";
        this.draftNote.textContent = `The active calibration (version ${this.wiz.active.version}, method ${this.wiz.active.method}) was not solved from inputs made here: there are none to re-edit. Its ground grid is drawn over the snapshot.`;
      }
    }
    this.snapshotCanvas.draw();
    this.map.drawMapCameras();
    this.map.drawMapPoints();
    this.map.refit();
  };

  // For the browser tests and the curious: where a world point (metres) or an image pixel is on
  // the page (client pixels), so that clicks can be aimed; null while the map is not there.
  private readonly hook = {
    worldToPage: (x: number, y: number): [number, number] | null => this.map.worldToPage(x, y),
    imageToPage: (u: number, v: number): [number, number] => this.snapshotCanvas.imageToPage(u, v),
    mapReady: () => this.map.ready(),
    // A world point (metres) in image pixels through the calibration the grid is drawn with.
    project: (x: number, y: number, z: number): [number, number] | null => {
      const g = this.snapshotCanvas.gridCalibration();
      return g ? projectToImage(g.cal, [x, y, z]) : null;
    },
  };
  private readonly globals = window as unknown as { campos?: Record<string, unknown> };

  // At unmount: timers, listeners, the map and the image go.
  readonly unmount = () => {
    this.wiz.dispose();
    this.snapshotCanvas.stop();
    this.resize.disconnect();
    this.map.remove();
    if (this.globals.campos?.calibrate === this.hook) delete this.globals.campos.calibrate;
    this.snapshot.release();
  };

  constructor(private readonly page: HTMLElement, id: number) {
    this.wiz = new Wizard(id);
    this.results = new Results(this.wiz, this.act, this.canvas);
    this.map = new PairMap(this.wiz, this.act, this.canvas);
    this.points = new PointsStep(this.wiz, this.act, this.panel, () => this.map.ready());
    this.lines = new LinesStep(this.wiz, this.act, this.panel);
    this.snapshotCanvas = new SnapshotCanvas(this.wiz, this.act, this.canvas, {
      step: () => (this.wiz.draft.method === "points" ? this.points.step : this.lines.step), results: this.results, map: this.map,
    });
    this.snapshot = new Snapshot(this.wiz, this.act, () => this.snapshotCanvas.fitCanvas());
    this.title = h("h2", { class: "calib-title", id: "calib-title" }, `Calibrate camera ${id}`);
    this.views = h("div", { class: "calib-views" }, h("div", { class: "calib-canvas-box" }, this.canvas), this.map.mapBox);

    // --- restore the unsaved draft
    try {
      const saved = localStorage.getItem(this.wiz.draftKey);
      const parsed = saved ? parseDraft(JSON.parse(saved)) : null;
      if (parsed) {
        this.wiz.draft = parsed;
        this.wiz.restoredDraft = true;
      }
    } catch {
      // unreadable draft: start empty
    }
    append(this.page,
      h("div", { class: "toolbar" }, h("a", { href: "#/cameras" }, "← Cameras"), this.title),
      this.snapshot.statusLine,
      h("div", { class: "calib-layout" },
        h("div", { class: "calib-image" },
          h("div", { class: "toolbar" }, this.snapshot.refreshButton,
            h("label", { class: "inline", title: "Fetch a new snapshot every 2 s" }, this.snapshot.liveToggle, "Live"),
            h("label", { class: "inline", title: "The ground grid and world axes of the calibration, drawn over the snapshot" }, this.snapshotCanvas.gridToggle, "Grid and axes"),
            h("label", { class: "inline" }, this.results.heatToggle, "Ground-error map"),
            h("label", { class: "inline" }, this.results.residualToggle, "Residuals and solved axes"),
            this.snapshot.snapshotMsg),
          this.map.pairHint,
          this.views,
          h("div", { class: "toolbar" }, this.snapshotCanvas.cursorLine, this.snapshotCanvas.gridNote),
          this.results.legend),
        h("div", { class: "calib-side" },
          this.activeCard,
          h("div", { class: "card" },
            h("div", { class: "calib-tabs", role: "radiogroup", "aria-label": "Method" },
              h("label", { class: "inline" }, this.methodRadios.points, "Control points"),
              h("label", { class: "inline" }, this.methodRadios.vanishing, "Vanishing lines")),
            this.draftNote,
            this.panel),
          h("div", { class: "toolbar" }, this.results.solveButton, this.results.applyButton, this.results.clearButton, this.results.appliedSlot),
          this.results.errorBox)),
      this.results.report);
    this.resize.observe(this.canvas);

    for (const m of ["points", "vanishing"] as const) {
      this.methodRadios[m].addEventListener("change", () => {
        if (!this.methodRadios[m].checked) return;
        this.wiz.draft.method = m;
        this.wiz.pending = null;
        this.wiz.pendingWorld = null;
        this.wiz.selected = null;
        this.changed(true);
        this.renderViews();
      });
    }

    // --- wiring and first render

    this.results.clearButton.addEventListener("click", () => {
      try { localStorage.removeItem(this.wiz.draftKey); } catch { /* ignore */ }
      this.wiz.draft = emptyDraft(this.wiz.draft.method);
      this.wiz.pending = null;
      this.wiz.pendingWorld = null;
      this.wiz.loadedFrom = null;
      this.wiz.selected = null;
      this.results.forget();
      this.wiz.touched = true;
      this.draftNote.textContent = "";
      this.renderPanel();
      this.results.renderReport();
      this.results.renderButtons();
      this.snapshotCanvas.draw();
      this.map.drawMapPoints();
      this.map.drawMapCameras();
    });

    if (this.wiz.restoredDraft) this.draftNote.textContent = "Restored the unsaved inputs kept in this browser (Clear removes them).";
    this.renderPanel();
    this.results.renderReport();
    this.results.renderButtons();
    this.renderViews();
    this.snapshotCanvas.draw();
    void this.loadCamera();  // then the active calibration
    if (this.globals.campos) this.globals.campos.calibrate = this.hook;
  }
}
