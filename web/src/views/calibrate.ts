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
import type { Camera, StoredCalibration } from "../types";
import { append, clear, errorText, h } from "../ui";
import { draftFromInputs, emptyDraft, isFiniteNumber, isRecord, parseDraft, type Draft, type Method } from "./calibrate/draft";
import { createLinesStep } from "./calibrate/lines";
import { createPairMap } from "./calibrate/pair_map";
import { createPointsStep } from "./calibrate/points";
import { createResults } from "./calibrate/results";
import { createSnapshot } from "./calibrate/snapshot";
import { createSnapshotCanvas } from "./calibrate/snapshot_canvas";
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
  const wiz = new Wizard(Number(idText));
  let missing = false;  // campos has no such camera

  // --- restore the unsaved draft
  try {
    const saved = localStorage.getItem(wiz.draftKey);
    const parsed = saved ? parseDraft(JSON.parse(saved)) : null;
    if (parsed) {
      wiz.draft = parsed;
      wiz.restoredDraft = true;
    }
  } catch {
    // unreadable draft: start empty
  }

  // --- the parts, and what they ask of each other
  const act: WizardActions = {
    changed: (rerenderPanel) => changed(rerenderPanel),
    draw: () => snapshotCanvas.draw(),
    select: (i) => {
      points.markRow(i);
      map.markSelected(i);
      snapshotCanvas.draw();
    },
    removePoint: (i) => points.removePoint(i),
    updatePointRow: (i) => points.updatePointRow(i),
    drawMapPoints: () => map.drawMapPoints(),
    drawMapCameras: () => map.drawMapCameras(),
    updateDraftNote: () => updateDraftNote(),
    loadActive: () => loadActive(),
    watchRestart: (before) => snapshot.watchRestart(before),
  };
  const canvas = h("canvas", { id: "calib-canvas", class: "calib-canvas", width: 640, height: 480, "aria-label": "The camera's snapshot: click to add inputs" });
  const panel = h("div", { class: "calib-panel" });
  const results = createResults(wiz, act, canvas);
  const map = createPairMap(wiz, act, canvas);
  const points = createPointsStep(wiz, act, panel, () => map.ready());
  const lines = createLinesStep(wiz, act, panel);
  const snapshotCanvas = createSnapshotCanvas(wiz, act, canvas, {
    step: () => (wiz.draft.method === "points" ? points.step : lines.step), results, map,
  });
  const snapshot = createSnapshot(wiz, act, () => snapshotCanvas.fitCanvas());

  // --- the page
  const title = h("h2", { class: "calib-title", id: "calib-title" }, `Calibrate camera ${wiz.id}`);
  const views = h("div", { class: "calib-views" }, h("div", { class: "calib-canvas-box" }, canvas), map.mapBox);
  const activeCard = h("div", { class: "card small", id: "calib-active" }, "Reading the active calibration…");
  const draftNote = h("p", { class: "muted small", id: "calib-draft-note" });
  const methodRadios: Record<Method, HTMLInputElement> = {
    points: h("input", { type: "radio", name: "calib-method", value: "points", "data-method": "points" }),
    vanishing: h("input", { type: "radio", name: "calib-method", value: "vanishing", "data-method": "vanishing" }),
  };
  append(page,
    h("div", { class: "toolbar" }, h("a", { href: "#/cameras" }, "← Cameras"), title),
    snapshot.statusLine,
    h("div", { class: "calib-layout" },
      h("div", { class: "calib-image" },
        h("div", { class: "toolbar" }, snapshot.refreshButton,
          h("label", { class: "inline", title: "Fetch a new snapshot every 2 s" }, snapshot.liveToggle, "Live"),
          h("label", { class: "inline", title: "The ground grid and world axes of the calibration, drawn over the snapshot" }, snapshotCanvas.gridToggle, "Grid and axes"),
          h("label", { class: "inline" }, results.heatToggle, "Ground-error map"),
          h("label", { class: "inline" }, results.residualToggle, "Residuals and solved axes"),
          snapshot.snapshotMsg),
        map.pairHint,
        views,
        h("div", { class: "toolbar" }, snapshotCanvas.cursorLine, snapshotCanvas.gridNote),
        results.legend),
      h("div", { class: "calib-side" },
        activeCard,
        h("div", { class: "card" },
          h("div", { class: "calib-tabs", role: "radiogroup", "aria-label": "Method" },
            h("label", { class: "inline" }, methodRadios.points, "Control points"),
            h("label", { class: "inline" }, methodRadios.vanishing, "Vanishing lines")),
          draftNote,
          panel),
        h("div", { class: "toolbar" }, results.solveButton, results.applyButton, results.clearButton, results.appliedSlot),
        results.errorBox)),
    results.report);

  const resize = new ResizeObserver(() => {
    snapshotCanvas.draw();
    map.resized();
  });
  resize.observe(canvas);

  // --- draft persistence and change propagation

  // --- draft persistence and change propagation

  const saveDraft = () => {
    try {
      localStorage.setItem(wiz.draftKey, JSON.stringify(wiz.draft));
    } catch {
      // storage full or disabled: the inputs stay on the page
    }
  };

  // After any change of the inputs: keep the draft, mark a shown result as stale, redraw.
  const changed = (rerenderPanel: boolean) => {
    wiz.touched = true;
    saveDraft();
    if (wiz.result && !wiz.stale) {
      wiz.stale = true;
      results.renderReport();
    }
    if (rerenderPanel) renderPanel();
    else lines.updateVanishingHints();
    results.renderLegend();
    results.renderButtons();
    snapshotCanvas.draw();
    map.drawMapPoints();
  };

  // The method panel: the current method's step.
  const renderPanel = () => {
    methodRadios.points.checked = wiz.draft.method === "points";
    methodRadios.vanishing.checked = wiz.draft.method === "vanishing";
    clear(panel);
    if (wiz.draft.method === "points") points.renderPanel();
    else lines.renderPanel();
  };

  // The snapshot alone (vanishing lines) or the snapshot and the map side by side (points).
  const renderViews = () => map.show(views);

  for (const m of ["points", "vanishing"] as const) {
    methodRadios[m].addEventListener("change", () => {
      if (!methodRadios[m].checked) return;
      wiz.draft.method = m;
      wiz.pending = null;
      wiz.pendingWorld = null;
      wiz.selected = null;
      changed(true);
      renderViews();
    });
  }

  // --- the active calibration

  // The active calibration's card: version, method, time, and a way back to its inputs.
  const renderActive = (problem = "") => {
    clear(activeCard);
    activeCard.hidden = missing;
    append(activeCard, h("b", {}, "Active calibration"), " ");
    if (problem) {
      append(activeCard, h("span", { class: "err" }, problem));
      return;
    }
    if (!wiz.active) {
      append(activeCard, h("span", { class: "muted", id: "calib-active-none" }, "none yet: this camera is not calibrated."));
      return;
    }
    const created = new Date(wiz.active.created_at);
    append(activeCard,
      h("span", { id: "calib-active-version", "data-version": wiz.active.version }, `version ${wiz.active.version}`),
      ` · ${wiz.active.method} · ${Number.isNaN(created.getTime()) ? wiz.active.created_at : created.toLocaleString()}`);
    const fromInputs = draftFromInputs(wiz.active.inputs);
    if (fromInputs) {
      append(activeCard, " ", h("button", {
        type: "button", class: "small", id: "calib-load-inputs", title: "Replace the inputs on this page with the ones this version was solved from",
        onclick: () => {
          // Read anew each time: the draft taken last time may have been edited since.
          const again = wiz.active ? draftFromInputs(wiz.active.inputs) : null;
          if (!wiz.active || !again) return;
          takeInputs(again, wiz.active);
          changed(true);
          map.refit();
        },
      }, "Load its inputs"));
    }
  };

  // --- loading: the camera, its status (retried until it streams), the snapshot, the calibration

  const loadCamera = async () => {
    try {
      wiz.camera = await api.get<Camera>(wiz.base);
      if (wiz.disposed) return;
      title.textContent = `Calibrate ${wiz.camera.name}`;
      // A server that says the camera has no calibration is not asked for it (that answers 404).
      if (wiz.camera.calibration_version === null) renderActive();
      else void loadActive();
      void snapshot.pollStatus();  // it fetches the first snapshot once the camera has frames
    } catch (e) {
      if (wiz.disposed) return;
      if (e instanceof ApiError && e.status === 404) {
        missing = true;
        renderActive();
        snapshot.statusLine.className = "small err";
        snapshot.statusLine.textContent = `campos has no camera ${wiz.id}: ${errorText(e)}`;
        return;
      }
      snapshot.statusLine.className = "small err";
      snapshot.statusLine.textContent = `Cannot read camera ${wiz.id}: ${errorText(e)}. Retrying every 2 s…`;
      wiz.later(loadCamera, RETRY_MS);
    }
  };

  // The note on where the inputs came from, with a warning when they were clicked on images of
  // another size than this camera's frames now.
  const updateDraftNote = () => {
    if (!wiz.loadedFrom) return;
    const was = wiz.loadedFrom.image_size, now = wiz.imageSize();
    draftNote.className = "muted small";
    draftNote.textContent = `Inputs of the active calibration (version ${wiz.loadedFrom.version}).`;
    if (was && now && (was.width !== now.width || was.height !== now.height)) {
      draftNote.className = "err small";
      draftNote.textContent += ` They were clicked on ${was.width}×${was.height} images; this camera's frames are ${now.width}×${now.height} now: check every input.`;
    }
  };

  // The inputs of the active calibration become the draft.
  const takeInputs = (from: Draft, stored: StoredCalibration) => {
    wiz.draft = from;
    wiz.pending = null;
    wiz.pendingWorld = null;
    wiz.selected = null;
    const size = isRecord(stored.inputs) && isRecord(stored.inputs.image_size) ? stored.inputs.image_size : null;
    wiz.loadedFrom = {
      version: stored.version,
      image_size: size && isFiniteNumber(size.width) && isFiniteNumber(size.height) ? { width: size.width, height: size.height } : null,
    };
    updateDraftNote();
    renderPanel();
    renderViews();
  };

  const loadActive = async () => {
    try {
      wiz.active = await api.get<StoredCalibration>(`${wiz.base}/calibration`);
      if (wiz.disposed) return;
      renderActive();
    } catch (e) {
      if (wiz.disposed) return;
      wiz.active = null;
      renderActive(e instanceof ApiError && e.status === 404 ? "" : `cannot be read: ${errorText(e)}`);
      return;
    }
    // Re-editing: with no draft and nothing changed yet, start from the inputs it was solved
    // from, whatever its method; a calibration set otherwise (imported, simulated, PUT) has none.
    if (!wiz.touched && !wiz.restoredDraft) {
      const fromInputs = draftFromInputs(wiz.active.inputs);
      if (fromInputs) {
        takeInputs(fromInputs, wiz.active);
      } else {
        draftNote.className = "muted small";
        draftNote.textContent = `The active calibration (version ${wiz.active.version}, method ${wiz.active.method}) was not solved from inputs made here: there are none to re-edit. Its ground grid is drawn over the snapshot.`;
      }
    }
    snapshotCanvas.draw();
    map.drawMapCameras();
    map.drawMapPoints();
    map.refit();
  };

  // --- wiring and first render

  results.clearButton.addEventListener("click", () => {
    try { localStorage.removeItem(wiz.draftKey); } catch { /* ignore */ }
    wiz.draft = emptyDraft(wiz.draft.method);
    wiz.pending = null;
    wiz.pendingWorld = null;
    wiz.loadedFrom = null;
    wiz.selected = null;
    results.forget();
    wiz.touched = true;
    draftNote.textContent = "";
    renderPanel();
    results.renderReport();
    results.renderButtons();
    snapshotCanvas.draw();
    map.drawMapPoints();
    map.drawMapCameras();
  });

  if (wiz.restoredDraft) draftNote.textContent = "Restored the unsaved inputs kept in this browser (Clear removes them).";
  renderPanel();
  results.renderReport();
  results.renderButtons();
  renderViews();
  snapshotCanvas.draw();
  void loadCamera();  // then the active calibration

  // For the browser tests and the curious: where a world point (metres) or an image pixel is on
  // the page (client pixels), so that clicks can be aimed; null while the map is not there.
  const hook = {
    worldToPage: (x: number, y: number): [number, number] | null => map.worldToPage(x, y),
    imageToPage: (u: number, v: number): [number, number] => snapshotCanvas.imageToPage(u, v),
    mapReady: () => map.ready(),
    // A world point (metres) in image pixels through the calibration the grid is drawn with.
    project: (x: number, y: number, z: number): [number, number] | null => {
      const g = snapshotCanvas.gridCalibration();
      return g ? projectToImage(g.cal, [x, y, z]) : null;
    },
  };
  const globals = window as unknown as { campos?: Record<string, unknown> };
  if (globals.campos) globals.campos.calibrate = hook;

  return () => {
    wiz.dispose();
    snapshotCanvas.stop();
    resize.disconnect();
    map.remove();
    if (globals.campos?.calibrate === hook) delete globals.campos.calibrate;
    snapshot.release();
  };
};
