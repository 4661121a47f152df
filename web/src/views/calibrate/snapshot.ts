// The calibration wizard's snapshot: the camera's status (polled until it has a processed
// frame), then its last processed frame fetched as a JPEG, again every 2 s while "Live" is on, and
// held back while the camera restarts after Apply.
import { api, ApiError } from "../../api";
import { stream, type CameraLive } from "../../stream";
import type { CameraStatus } from "../../types";
import { errorText, h } from "../../ui";
import type { Wizard, WizardActions } from "./state";

const RETRY_MS = 2000;
const LIVE_MS = 2000;           // the snapshot's refresh period while "Live" is on
const SNAPSHOT_BACKOFF_MS = 30000;  // the longest wait between failed snapshot fetches

// The snapshot source: it owns the status line, the snapshot's message, the Live toggle and the
// Refresh button, the object URL of the image shown (wiz.image), and the fetch schedule (one
// timer at most). Runs on the page's (only) thread. fitCanvas: sizes the canvas to the image.
export class Snapshot {
  readonly statusLine = h("p", { class: "small", id: "calib-status" }, "Loading the camera…");
  readonly snapshotMsg = h("span", { class: "muted small", id: "calib-snapshot-msg" }, "");
  readonly liveToggle = h("input", { type: "checkbox", id: "calib-live", checked: true });
  readonly refreshButton = h("button", { type: "button", id: "calib-refresh" }, "Refresh snapshot");
  private imageUrl: string | null = null;
  private snapshotBusy = false;
  private snapshotDelay = RETRY_MS;  // the wait before the next snapshot fetch (backs off on failure)
  private snapshotScheduled = false;
  private snapshotStarted = false;  // the first fetch waits for the camera's first frame
  // After Apply campos restarts the camera (and has no frame for a moment): snapshots wait for
  // the stream's next "streaming" message for it (a new message, not the one seen at Apply), or
  // a deadline.
  private restartWatch: { before: CameraLive | undefined; deadline: number } | null = null;

  readonly pollStatus = async () => {
    try {
      this.wiz.status = await api.get<CameraStatus>(`${this.wiz.base}/status`);
      if (this.wiz.disposed) return;
      const fs = this.wiz.status.frame_size;
      // The snapshot is the last processed frame: a camera that has none yet (just started, or
      // restarted by a new calibration) answers it with 503, so it waits for one.
      const ready = fs !== null && this.wiz.status.frames_processed > 0;
      this.statusLine.className = "small";
      this.statusLine.textContent = `${this.wiz.camera?.name ?? `Camera ${this.wiz.id}`} · ${this.wiz.status.state}` +
        (fs ? ` · ${fs.width}×${fs.height} px` : " · no frame yet, waiting…") +
        (fs && !ready ? " · no frame processed yet, waiting…" : "") +
        (this.wiz.status.last_error ? ` · last error: ${this.wiz.status.last_error}` : "");
      this.fitCanvas();
      this.act.updateDraftNote();
      this.act.draw();
      if (!ready) this.wiz.later(this.pollStatus, RETRY_MS);
      else if (!this.snapshotStarted) {
        this.snapshotStarted = true;
        void this.refreshSnapshot();
      }
    } catch (e) {
      if (this.wiz.disposed) return;
      this.statusLine.className = "small err";
      const code = e instanceof ApiError ? e.status : -1;
      const why = code === 503 ? "the camera is not running yet" : code === 404 ? "campos does not run this camera" : "its status cannot be read";
      this.statusLine.textContent = `${this.wiz.camera?.name ?? `Camera ${this.wiz.id}`}: ${why} (${errorText(e)}). Retrying every 2 s…`;
      this.wiz.later(this.pollStatus, RETRY_MS);
    }
  };

  // Fetches the snapshot (with the token header) into an object URL; true when it came.
  private readonly loadSnapshot = async (): Promise<boolean> => {
    if (this.snapshotBusy) return false;
    this.snapshotBusy = true;
    if (!this.wiz.image) {
      this.snapshotMsg.className = "muted small";
      this.snapshotMsg.textContent = "Loading the snapshot…";
    }
    let url: string | null = null;
    try {
      const blob = await api.blob(`${this.wiz.base}/snapshot.jpg`, "image/jpeg");
      if (this.wiz.disposed) return false;
      url = URL.createObjectURL(blob);
      const img = new Image();
      img.src = url;
      await img.decode();
      if (this.wiz.disposed) {
        URL.revokeObjectURL(url);
        return false;
      }
      if (this.imageUrl) URL.revokeObjectURL(this.imageUrl);
      this.imageUrl = url;
      url = null;
      this.wiz.image = img;
      this.snapshotMsg.className = "muted small";
      this.snapshotMsg.textContent = `Snapshot of ${new Date().toLocaleTimeString([], { hour12: false })}, ${img.naturalWidth}×${img.naturalHeight} px`;
      const fs = this.wiz.status?.frame_size;
      if (fs && (fs.width !== img.naturalWidth || fs.height !== img.naturalHeight)) {
        this.snapshotMsg.className = "err small";
        this.snapshotMsg.textContent += ` (the frames are ${fs.width}×${fs.height}: the snapshot is stretched to them)`;
      }
      this.fitCanvas();
      this.act.draw();
      return true;
    } catch (e) {
      if (url) URL.revokeObjectURL(url);
      if (this.wiz.disposed) return false;
      this.snapshotMsg.className = "err small";
      this.snapshotMsg.textContent = `No snapshot: ${errorText(e)}`;
      return false;
    } finally {
      this.snapshotBusy = false;
    }
  };

  // The snapshot is fetched until one comes (after 2 s, backing off to 30 s while the camera
  // has none), then every LIVE_MS while "Live" is on and the page is shown. One timer at most.
  private readonly scheduleSnapshot = (ms: number) => {
    if (this.snapshotScheduled) return;
    this.snapshotScheduled = true;
    this.wiz.later(() => {
      this.snapshotScheduled = false;
      void this.refreshSnapshot();
    }, ms);
  };
  private readonly refreshSnapshot = async () => {
    const wanted = () => this.liveToggle.checked || !this.wiz.image;
    if (document.hidden) {
      if (wanted()) this.scheduleSnapshot(LIVE_MS);
      return;
    }
    if (this.restartWatch) {
      const now = stream.cameras.get(this.wiz.id);
      const restarted = now !== undefined && now !== this.restartWatch.before && now.state === "streaming";
      if (!restarted && stream.status === "open" && Date.now() < this.restartWatch.deadline) {
        this.scheduleSnapshot(500);
        return;
      }
      // Running again: the status says when its first frame is processed, then snapshots go on.
      this.restartWatch = null;
      this.snapshotStarted = false;
      void this.pollStatus();
      return;
    }
    const ok = await this.loadSnapshot();
    if (this.wiz.disposed || !wanted()) return;
    if (ok) {
      this.snapshotDelay = RETRY_MS;
      this.scheduleSnapshot(LIVE_MS);
    } else {
      this.snapshotMsg.textContent += `. Trying again in ${Math.round(this.snapshotDelay / 1000)} s…`;
      this.scheduleSnapshot(this.snapshotDelay);
      this.snapshotDelay = Math.min(SNAPSHOT_BACKOFF_MS, this.snapshotDelay * 2);
    }
  };

  // The note on where the inputs came from, with a warning when they were clicked on images of

  // After Apply: `before` is the camera's last state message before the request.
  readonly watchRestart = (before: CameraLive | undefined) => {
    this.restartWatch = { before, deadline: Date.now() + 20000 };
  };

  // At unmount: the image is let go.
  readonly release = () => {
    if (this.imageUrl) URL.revokeObjectURL(this.imageUrl);
    this.imageUrl = null;
    this.wiz.image = null;
  };

  constructor(private readonly wiz: Wizard, private readonly act: WizardActions, private readonly fitCanvas: () => void) {
    this.refreshButton.addEventListener("click", () => { void this.loadSnapshot(); });
    this.liveToggle.addEventListener("change", () => { if (this.liveToggle.checked) this.scheduleSnapshot(0); });
  }
}
