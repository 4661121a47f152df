// The cameras: each with its state, rates, drops and last error; add, edit, enable or disable and
// delete (an operator's: a viewer sees none of them, session.ts); below them a grid of every
// camera's live picture (its MJPEG, with its detections and tracks drawn over it), one of which
// can be enlarged.
import { api, ApiError } from "../api";
import { canWrite } from "../session";
import { stream } from "../stream";
import type { Camera, CameraCreate, CameraOptions, CameraStatus, DetectorKind } from "../types";
import { append, clear, errorText, h, notify, stateColour } from "../ui";
import type { View } from "./view";

const STATUS_PERIOD_MS = 2000;
// A url as the server shows one with a password: "scheme://user:***@host...".
const HAS_MASKED_PASSWORD = /^[a-z][a-z0-9+.-]*:\/\/[^/?#]*:\*\*\*@/i;

// The detector kinds of a camera's options.detector, each with what it does in a line (the form's
// hint under its select).
const DETECTORS: { kind: DetectorKind; label: string; hint: string }[] = [
  { kind: "hybrid", label: "hybrid (CNN + motion)", hint: "The CNN a few times a second and the motion model between: people and vehicles by class, at a fraction of the CNN's cost." },
  { kind: "cnn", label: "CNN", hint: "The packaged person and vehicle CNN on every analysed frame: the best boxes and classes, the most CPU." },
  { kind: "motion", label: "motion", hint: "The background model: any moving thing, no classes (every target is unknown); the cheapest." },
];
const THUMBNAIL_FPS = 2;  // the grid: enough to see people move, light on a site of many cameras
const ENLARGED_FPS = 10;  // the most the server streams
// A live picture that failed (the server refused it or went away) is asked for again after this,
// doubling each time up to the last, and only while the camera's status says it has frames.
const RETRY_MS = [2000, 4000, 8000, 16000, 30000];

// A browser opens at most 6 HTTP/1.1 connections to a server, and a live MJPEG holds one for as
// long as it is shown: at most this many stream at once on the page, so that the dashboard's own
// requests always find a connection. Pictures beyond them (and a thumbnail whose camera is
// enlarged) show the camera's snapshot instead, refreshed every SNAPSHOT_MS.
const MAX_STREAMS = 4;
const SNAPSHOT_MS = 2000;

class StreamSlots {
  used = 0;
  constructor(readonly max: number) {}
}

// GET /api/v1/cameras/{id}/live.mjpeg, with the token in the query: an <img> sends no header.
function liveUrl(id: number, fps: number, overlay: boolean): string {
  const token = api.token ? `&token=${encodeURIComponent(api.token)}` : "";
  return `/api/v1/cameras/${id}/live.mjpeg?fps=${fps}&overlay=${overlay}${token}`;
}

// One camera's live picture in an <img>: its MJPEG when a stream slot is free, else its snapshot
// refreshed; a placeholder saying why while the camera has no frames, and nothing asked of the
// server then. After a failure it waits (RETRY_MS) before asking again, never in a loop.
class LivePicture {
  readonly img: HTMLImageElement;
  readonly placeholder: HTMLElement;
  private mode: "none" | "stream" | "snapshot" = "none";
  private blobUrl: string | null = null;
  private timer: number | undefined;
  private cameraId = 0;
  private hasFrames = false;
  private failures = 0;
  private retryAt = 0;

  constructor(box: HTMLElement, alt: string, private readonly fps: number, private overlay: boolean, cls: string,
    private readonly slots: StreamSlots) {
    this.img = h("img", { class: cls, alt, hidden: true });
    this.placeholder = h("div", { class: "live-placeholder muted small" }, "no picture yet");
    this.img.addEventListener("load", () => {
      this.failures = 0;
      this.img.hidden = false;
      this.placeholder.hidden = true;
      this.img.dataset.loaded = "true";
    });
    this.img.addEventListener("error", () => {
      if (this.mode === "stream") this.fail("the live picture stopped; trying again shortly");
    });
    append(box, this.placeholder, this.img);
  }

  get streaming(): boolean {
    return this.mode === "stream";
  }

  // Called with each status of the camera.
  update(cameraId: number, hasFrames: boolean, why: string): void {
    this.cameraId = cameraId;
    this.hasFrames = hasFrames;
    if (!hasFrames) {
      if (this.mode === "none") this.placeholder.textContent = why;
      return;
    }
    if (this.mode === "stream" || Date.now() < this.retryAt) return;
    if (this.slots.used < this.slots.max) {
      this.stop();
      this.startStream();
    } else if (this.mode === "none") {
      this.startSnapshots();
    }
  }

  setOverlay(overlay: boolean): void {
    this.overlay = overlay;
    if (this.mode === "stream") this.img.src = liveUrl(this.cameraId, this.fps, overlay);
  }

  // Gives up its stream slot (for an enlarged picture), showing snapshots meanwhile.
  yieldSlot(): void {
    if (this.mode !== "stream") return;
    this.stop();
    if (this.hasFrames) this.startSnapshots();
  }

  // Ends the stream (the browser closes its connection) or the snapshots; the placeholder shows.
  stop(): void {
    if (this.mode === "stream") this.slots.used--;
    this.mode = "none";
    window.clearTimeout(this.timer);
    this.img.removeAttribute("src");
    if (this.blobUrl) URL.revokeObjectURL(this.blobUrl);
    this.blobUrl = null;
    this.img.hidden = true;
    delete this.img.dataset.loaded;
    delete this.img.dataset.mode;
    this.placeholder.hidden = false;
  }

  private startStream(): void {
    this.slots.used++;
    this.mode = "stream";
    this.img.dataset.mode = "stream";
    this.img.src = liveUrl(this.cameraId, this.fps, this.overlay);
  }

  private startSnapshots(): void {
    this.mode = "snapshot";
    this.img.dataset.mode = "snapshot";
    const tick = async () => {
      if (this.mode !== "snapshot") return;
      if (this.hasFrames) {
        try {
          const blob = await api.blob(`/api/v1/cameras/${this.cameraId}/snapshot.jpg?overlay=${this.overlay}`, "image/jpeg");
          if (this.mode !== "snapshot") return;
          const url = URL.createObjectURL(blob);
          this.img.src = url;
          if (this.blobUrl) URL.revokeObjectURL(this.blobUrl);
          this.blobUrl = url;
        } catch (e) {
          if (this.mode === "snapshot") this.fail(errorText(e));
          return;
        }
      }
      this.timer = window.setTimeout(tick, SNAPSHOT_MS);
    };
    void tick();
  }

  private fail(why: string): void {
    this.stop();
    this.retryAt = Date.now() + RETRY_MS[Math.min(this.failures, RETRY_MS.length - 1)];
    this.failures++;
    this.placeholder.textContent = why;
  }
}

export const camerasView: View = (root) => new CamerasPage(root).unmount;

// The cameras page: it owns the table of cameras and their last statuses, the form, the enlarged
// live picture, the grid of tiles and the stream slots they share, and the status timer. Runs on
// the page's (only) thread; unmount() stops it all.
class CamerasPage {
  private readonly table = h("tbody", { id: "camera-rows" });
  private readonly formBox = h("div", { id: "camera-form-box" });
  private readonly snapshotBox = h("div", { id: "snapshot-box" });
  private readonly grid = h("div", { id: "camera-grid", class: "camera-grid" });
  private readonly addButton = h("button", { class: "primary", id: "camera-add", onclick: () => this.showForm(null) }, "Add camera");

  private cameras: Camera[] = [];
  private readonly statuses = new Map<number, CameraStatus | string>();
  private snapshotCamera: number | null = null;
  private enlarged: LivePicture | null = null;
  private readonly slots = new StreamSlots(MAX_STREAMS);
  private readonly tiles = new Map<number, { tile: HTMLElement; state: HTMLElement; picture: LivePicture }>();
  private stopped = false;

  private readonly load = async () => {
    try {
      this.cameras = (await api.get<{ cameras: Camera[] }>("/api/v1/cameras")).cameras;
      this.render();
      await this.refreshStatuses();
    } catch (e) {
      notify(`Cannot read the cameras: ${errorText(e)}`, "error");
    }
  };

  private readonly refreshStatuses = async () => {
    await Promise.all(this.cameras.map(async (c) => {
      try {
        this.statuses.set(c.id, await api.get<CameraStatus>(`/api/v1/cameras/${c.id}/status`));
      } catch (e) {
        this.statuses.set(c.id, e instanceof ApiError && e.status === 503 ? "the live service is not running" : errorText(e));
      }
    }));
    if (!this.stopped) this.render();
  };

  private readonly render = () => {
    const write = canWrite();
    clear(this.table);
    if (this.cameras.length === 0) {
      append(this.table, h("tr", {}, h("td", { colspan: 7, class: "muted" }, "No camera yet: add one with its stream URL (rtsp://, /dev/video0, a file, or sim://demo).")));
    }
    for (const c of this.cameras) {
      const s = this.statuses.get(c.id);
      const st = typeof s === "object" ? s : null;
      const state = st?.state ?? stream.cameras.get(c.id)?.state ?? (c.enabled ? "connecting" : "disabled");
      const error = st?.last_error || stream.cameras.get(c.id)?.error || (typeof s === "string" ? s : "");
      const row = h("tr", { "data-camera-id": c.id, "data-state": state },
        h("td", {}, h("b", {}, c.name), h("div", { class: "muted small", title: c.url }, c.url), c.description ? h("div", { class: "small" }, c.description) : null),
        h("td", {}, h("span", { class: `state ${state}`, style: `border-left:4px solid ${stateColour(state)}` }, state),
          error ? h("div", { class: "err small" }, error) : null,
          this.detectorState(c, st)),
        h("td", { class: "num" }, st ? `${st.fps_in.toFixed(1)} / ${st.fps_out.toFixed(1)}` : "–"),
        h("td", { class: "num" }, st ? String(st.frames_dropped) : "–"),
        h("td", { class: "num" }, st && st.latency_ms > 0 ? `${st.latency_ms.toFixed(0)} ms` : "–"),
        h("td", { class: "small" }, st ? (st.positioning ? "yes" : h("span", { class: "muted" }, st.positioning_error || "no calibration")) : "–"),
        h("td", {},
          h("div", { class: "toolbar", style: "margin:0" },
            h("button", { "data-action": "live", onclick: () => this.showSnapshot(c.id) }, "Live"),
            write && h("a", { href: `#/calibrate/${c.id}` }, h("button", { "data-action": "calibrate" }, "Calibrate")),
            write && h("button", { "data-action": "edit", onclick: () => this.showForm(c) }, "Edit"),
            write && h("button", { "data-action": "toggle", onclick: () => this.toggle(c) }, c.enabled ? "Disable" : "Enable"),
            write && h("button", { class: "danger", "data-action": "delete", onclick: () => this.remove(c) }, "Delete"))));
      append(this.table, row);
    }
    this.renderGrid();
  };

  // The detector the camera runs (or, before its status says, the one its options ask for), and
  // as a warning why it is not the one asked for.
  private readonly detectorState = (c: Camera, st: CameraStatus | null) => {
    const asked = c.options.detector ?? "hybrid";
    const running = st?.detector || "";
    const note = st?.detector_note ?? "";
    return h("div", { class: "small detector-state", "data-detector": running || asked, "data-asked": asked },
      h("span", { class: "muted" }, running ? `detector: ${running}` : `detector: ${asked} (asked)`),
      note ? h("div", { class: "detector-note", role: "status", "data-detector-note": "" }, `⚠ ${note}`) : null);
  };

  // What a camera's status says about its pictures: whether it has frames, else why not.
  private readonly pictureState = (c: Camera): { state: string; hasFrames: boolean; why: string } => {
    const s = this.statuses.get(c.id);
    const st = typeof s === "object" ? s : null;
    const state = st?.state ?? stream.cameras.get(c.id)?.state ?? (c.enabled ? "connecting" : "disabled");
    // A processed frame, not only one read: the snapshot and the MJPEG show processed frames.
    const hasFrames = c.enabled && st !== null && st.frames_processed > 0 && state !== "disabled";
    const why = !c.enabled ? "disabled" : st?.last_error ? `no picture: ${st.last_error}` : `no picture yet (${state})`;
    return { state, hasFrames, why };
  };

  // The grid keeps its tiles (and their open streams) across renders; only their states change.
  private readonly renderGrid = () => {
    // The enlarged picture first: it has the first free stream slot.
    const big = this.cameras.find((c) => c.id === this.snapshotCamera);
    if (this.enlarged && big) {
      const p = this.pictureState(big);
      if (!big.enabled) this.enlarged.stop();
      if (p.hasFrames && !this.enlarged.streaming) this.freeSlotFor(big.id);
      this.enlarged.update(big.id, p.hasFrames, p.why);
    }
    const ids = new Set(this.cameras.map((c) => c.id));
    for (const [id, t] of this.tiles) {
      if (ids.has(id)) continue;
      t.picture.stop();
      t.tile.remove();
      this.tiles.delete(id);
    }
    for (const c of this.cameras) {
      let t = this.tiles.get(c.id);
      if (!t) {
        const state = h("span", { class: "state" });
        const box = h("div", { class: "tile-picture" });
        const tile = h("figure", { class: "camera-tile", "data-camera-id": c.id, title: "Click to enlarge", onclick: () => this.showSnapshot(c.id) },
          box, h("figcaption", {}, h("b", { class: "tile-name" }, c.name), state));
        t = { tile, state, picture: new LivePicture(box, `Live picture of ${c.name}`, THUMBNAIL_FPS, true, "live-thumb", this.slots) };
        this.tiles.set(c.id, t);
        append(this.grid, tile);
      }
      const p = this.pictureState(c);
      t.tile.dataset.state = p.state;
      t.state.className = `state ${p.state}`;
      t.state.textContent = p.state;
      (t.tile.querySelector(".tile-name") as HTMLElement).textContent = c.name;
      if (!c.enabled) t.picture.stop();
      t.picture.update(c.id, p.hasFrames, p.why);
    }
  };

  private readonly toggle = async (c: Camera) => {
    try {
      await api.send("PATCH", `/api/v1/cameras/${c.id}`, { enabled: !c.enabled });
      notify(`${c.name} ${c.enabled ? "disabled" : "enabled"}`);
      await this.load();
    } catch (e) {
      notify(errorText(e), "error");
    }
  };

  private readonly remove = async (c: Camera) => {
    if (!window.confirm(`Delete camera “${c.name}”? Its stored tracks stay; its calibrations go.`)) return;
    try {
      await api.send("DELETE", `/api/v1/cameras/${c.id}`);
      notify(`${c.name} deleted`);
      if (this.snapshotCamera === c.id) this.closeSnapshot();
      await this.load();
    } catch (e) {
      notify(errorText(e), "error");
    }
  };

  // The add or edit form; `camera` null adds one.
  private readonly showForm = (camera: Camera | null) => {
    clear(this.formBox);
    if (!canWrite()) return;
    const o: CameraOptions = camera?.options ?? {};
    const field = (name: string, label: string, value: string, attrs: Record<string, string> = {}) =>
      h("label", {}, label, h("input", { name, value, "data-field": name, ...attrs }));
    const detectorHint = h("div", { class: "muted small", id: "camera-detector-hint" });
    const detector = h("select", { name: "detector", "data-field": "detector", "aria-describedby": "camera-detector-hint" },
      ...DETECTORS.map((d) => h("option", { value: d.kind, title: d.hint, selected: (o.detector ?? "hybrid") === d.kind }, d.label)));
    const showHint = () => { detectorHint.textContent = DETECTORS.find((d) => d.kind === detector.value)?.hint ?? ""; };
    detector.addEventListener("change", showHint);
    showHint();
    const model = h("select", { name: "model", "data-field": "model" },
      h("option", { value: "ours", selected: (o.model ?? "ours") === "ours" }, "ours (sample-based)"),
      h("option", { value: "mog2", selected: o.model === "mog2" }, "MOG2 (OpenCV)"));
    const error = h("div", { class: "err", id: "camera-form-error", role: "alert" });
    const form = h("form", { class: "card", id: "camera-form" },
      h("h2", { style: "margin-top:0" }, camera ? `Edit ${camera.name}` : "Add a camera"),
      field("name", "Name", camera?.name ?? "", { required: "", maxlength: "128" }),
      field("url", "Stream URL", camera?.url ?? "", { required: "", placeholder: "rtsp://192.0.2.10:554/stream1, /dev/video0, file:///path/video.mp4, sim://demo?camera=cam1" }),
      // The server never sends a password: the url comes masked ("rtsp://admin:***@host/..."),
      // and "***" sent back stands for the stored one, so an unchanged form keeps it.
      camera && HAS_MASKED_PASSWORD.test(camera.url) ? h("div", { class: "muted small", id: "camera-url-hint" }, "*** keeps the stored password") : null,
      field("description", "Description", camera?.description ?? ""),
      h("label", {}, "Detector", detector, detectorHint),
      h("div", { class: "toolbar" },
        h("label", { class: "inline" }, h("input", { type: "checkbox", name: "enabled", "data-field": "enabled", checked: camera ? camera.enabled : true }), "Enabled"),
        h("label", { class: "inline" }, "Background model ", model),
        h("label", { class: "inline" }, "Shadows ", h("input", { name: "shadow", "data-field": "shadow", value: o.shadow ?? "both", size: "12" })),
        h("label", { class: "inline" }, h("input", { type: "checkbox", name: "grey", "data-field": "grey", checked: o.grey ?? false }), "Grey model (faster)"),
        h("label", { class: "inline", title: "The farthest this camera sees anyone, in metres from the point under it (a wall, a fence); 0: what its calibration gives" },
          "Max range (m) ", h("input", { type: "number", name: "max_range_m", "data-field": "max_range_m", min: "0", max: "100000", step: "any", value: String(o.max_range_m ?? 0), style: "width:6em" })),
        h("label", { class: "inline", title: "Frames analysed a second: the hybrid's CNN runs (its motion model sees every frame); for motion and cnn the frames between are passed over. 0: the detector's default (every frame; the hybrid's CNN 2.5 times a second)" },
          "Detect fps ", h("input", { type: "number", name: "detect_fps", "data-field": "detect_fps", min: "0", max: "1000", step: "any", value: String(o.detect_fps ?? 0), style: "width:5em" })),
        h("label", { class: "inline", title: "The frames are analysed scaled down by a whole factor until their longer side is at most this many pixels (1080p at 800: 640x360); 0: at the stream's size. Positions stay in the stream's pixels" },
          "Analysis size (px) ", h("input", { type: "number", name: "analysis_long_side", "data-field": "analysis_long_side", min: "0", max: "8192", step: "1", value: String(o.analysis_long_side ?? 800), style: "width:5em" }))),
      error,
      h("div", { class: "buttons" },
        h("button", { type: "submit", class: "primary", id: "camera-save" }, camera ? "Save" : "Add"),
        h("button", { type: "button", onclick: () => clear(this.formBox) }, "Cancel")));
    // The fields the server found at fault (the problem's errors[].field, JSON pointers such as
    // "/url" or "/options/max_range_m"): each outlined, aria-invalid, its message beside it, until
    // it is edited.
    const unmark = (input: Element) => {
      input.removeAttribute("aria-invalid");
      input.removeAttribute("aria-describedby");
      form.querySelector(`[data-error-for="${input.getAttribute("data-field")}"]`)?.remove();
    };
    const markFields = (e: unknown): number => {
      form.querySelectorAll("[aria-invalid]").forEach(unmark);
      const faults = e instanceof ApiError ? e.problem.errors ?? [] : [];
      let first: HTMLElement | null = null;
      let marked = 0;
      for (const fault of faults) {
        const name = (fault.field ?? fault.pointer ?? "").split("/").filter(Boolean).pop();
        const input = name ? form.querySelector<HTMLElement>(`[data-field="${name}"]`) : null;
        if (!name || !input) continue;
        marked += 1;
        if (input.getAttribute("aria-invalid") === "true") {
          const note = form.querySelector(`[data-error-for="${name}"]`);
          if (note) note.textContent += `; ${fault.detail}`;
          continue;
        }
        const id = `camera-form-error-${name}`;
        input.setAttribute("aria-invalid", "true");
        input.setAttribute("aria-describedby", id);
        input.insertAdjacentElement("afterend", h("div", { class: "field-error", id, "data-error-for": name }, fault.detail));
        first ??= input;
      }
      first?.focus();
      return marked;
    };
    form.addEventListener("input", (ev) => {
      const input = (ev.target as Element).closest("[data-field]");
      if (input?.getAttribute("aria-invalid") === "true") unmark(input);
    });
    form.addEventListener("change", (ev) => {
      const input = (ev.target as Element).closest("[data-field]");
      if (input?.getAttribute("aria-invalid") === "true") unmark(input);
    });
    form.addEventListener("submit", async (ev) => {
      ev.preventDefault();
      const get = (n: string) => form.querySelector<HTMLInputElement>(`[name="${n}"]`)!;
      const body: CameraCreate = {
        name: get("name").value.trim(),
        url: get("url").value.trim(),
        description: get("description").value,
        enabled: get("enabled").checked,
        options: {
          detector: detector.value as DetectorKind,
          model: model.value as "ours" | "mog2", shadow: get("shadow").value.trim() || "both", grey: get("grey").checked,
          max_range_m: get("max_range_m").value === "" ? 0 : Number(get("max_range_m").value),
          detect_fps: get("detect_fps").value === "" ? 0 : Number(get("detect_fps").value),
          analysis_long_side: get("analysis_long_side").value === "" ? 800 : Number(get("analysis_long_side").value),
        },
      };
      try {
        const saved = camera
          ? await api.send<Camera>("PATCH", `/api/v1/cameras/${camera.id}`, body)
          : await api.send<Camera>("POST", "/api/v1/cameras", body);
        clear(this.formBox);
        notify(camera ? `${body.name} saved` : `${body.name} added`);
        await this.load();
        if (!camera && saved) this.showSnapshot(saved.id);
      } catch (e) {
        // The form stays as it was, to be corrected: the fields at fault marked, and the rest of
        // the problem (or all of it, when no field is named) above the buttons.
        const marked = markFields(e);
        error.textContent = marked > 0
          ? `Not saved: correct the field${marked > 1 ? "s" : ""} marked in red.`
          : errorText(e);
      }
    });
    append(this.formBox, form);
    form.querySelector<HTMLInputElement>("input")?.focus();
  };

  // The enlarged picture streams first: its thumbnail, or else the last streaming one, gives up
  // its slot.
  private readonly freeSlotFor = (id: number) => {
    this.tiles.get(id)?.picture.yieldSlot();
    if (this.slots.used >= this.slots.max) [...this.tiles.values()].reverse().find((t) => t.picture.streaming)?.picture.yieldSlot();
  };

  private readonly closeSnapshot = () => {
    this.enlarged?.stop();
    this.enlarged = null;
    this.snapshotCamera = null;
    clear(this.snapshotBox);
  };

  // One camera's live picture, large, at the most the server streams; the overlay can be
  // switched off. (The name stays from the 1 Hz snapshot it replaces: the form opens it.)
  private readonly showSnapshot = (id: number) => {
    this.closeSnapshot();
    this.snapshotCamera = id;
    const cam = this.cameras.find((c) => c.id === id);
    const overlay = h("input", { type: "checkbox", checked: true, id: "live-view-overlay" });
    const box = h("div", { class: "live-view-picture" });
    this.freeSlotFor(id);
    append(this.snapshotBox, h("div", { class: "card", id: "live-view-card", "data-camera-id": id },
      h("div", { class: "toolbar" }, h("h2", { style: "margin:0" }, `Live: ${cam?.name ?? id}`),
        h("label", { class: "inline" }, overlay, "Detections (orange) and tracks (green)"),
        h("span", { class: "muted small" }, `${ENLARGED_FPS} frames a second at most`),
        h("button", { id: "live-view-close", onclick: this.closeSnapshot }, "Close")),
      box));
    this.enlarged = new LivePicture(box, `Live picture of ${cam?.name ?? id}`, ENLARGED_FPS, true, "snapshot", this.slots);
    this.enlarged.img.id = "live-view-image";
    overlay.addEventListener("change", () => this.enlarged?.setOverlay(overlay.checked));
    if (cam) {
      const p = this.pictureState(cam);
      this.enlarged.update(id, p.hasFrames, p.why);
    }
    this.snapshotBox.scrollIntoView({ block: "nearest" });
  };

  private readonly statusTimer = window.setInterval(() => void this.refreshStatuses(), STATUS_PERIOD_MS);

  // At unmount: the timer stops and every picture closes.
  readonly unmount = () => {
    this.stopped = true;
    window.clearInterval(this.statusTimer);
    this.closeSnapshot();
    for (const t of this.tiles.values()) t.picture.stop();
    this.tiles.clear();
  };

  constructor(root: HTMLElement) {
    append(root, h("div", { class: "page" },
      h("div", { class: "toolbar" }, h("h2", { style: "margin:0" }, "Cameras"), canWrite() && this.addButton),
      this.formBox,
      h("table", { id: "camera-table" },
        h("thead", {}, h("tr", {},
          h("th", {}, "Name"), h("th", {}, "State"), h("th", { class: "num" }, "fps in / out"),
          h("th", { class: "num" }, "Dropped"), h("th", { class: "num" }, "Latency"),
          h("th", {}, "Positioning"), h("th", {}, ""))),
        this.table),
      this.snapshotBox,
      this.grid));
    void this.load();
  }
}
