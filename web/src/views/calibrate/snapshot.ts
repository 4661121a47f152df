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
export function createSnapshot(wiz: Wizard, act: WizardActions, fitCanvas: () => void) {
  const statusLine = h("p", { class: "small", id: "calib-status" }, "Loading the camera…");
  const snapshotMsg = h("span", { class: "muted small", id: "calib-snapshot-msg" }, "");
  const liveToggle = h("input", { type: "checkbox", id: "calib-live", checked: true });
  const refreshButton = h("button", { type: "button", id: "calib-refresh" }, "Refresh snapshot");
  let imageUrl: string | null = null;
  let snapshotBusy = false;
  let snapshotDelay = RETRY_MS;  // the wait before the next snapshot fetch (backs off on failure)
  let snapshotScheduled = false;
  let snapshotStarted = false;  // the first fetch waits for the camera's first frame
  // After Apply campos restarts the camera (and has no frame for a moment): snapshots wait for
  // the stream's next "streaming" message for it (a new message, not the one seen at Apply), or
  // a deadline.
  let restartWatch: { before: CameraLive | undefined; deadline: number } | null = null;

  const pollStatus = async () => {
    try {
      wiz.status = await api.get<CameraStatus>(`${wiz.base}/status`);
      if (wiz.disposed) return;
      const fs = wiz.status.frame_size;
      // The snapshot is the last processed frame: a camera that has none yet (just started, or
      // restarted by a new calibration) answers it with 503, so it waits for one.
      const ready = fs !== null && wiz.status.frames_processed > 0;
      statusLine.className = "small";
      statusLine.textContent = `${wiz.camera?.name ?? `Camera ${wiz.id}`} · ${wiz.status.state}` +
        (fs ? ` · ${fs.width}×${fs.height} px` : " · no frame yet, waiting…") +
        (fs && !ready ? " · no frame processed yet, waiting…" : "") +
        (wiz.status.last_error ? ` · last error: ${wiz.status.last_error}` : "");
      fitCanvas();
      act.updateDraftNote();
      act.draw();
      if (!ready) wiz.later(pollStatus, RETRY_MS);
      else if (!snapshotStarted) {
        snapshotStarted = true;
        void refreshSnapshot();
      }
    } catch (e) {
      if (wiz.disposed) return;
      statusLine.className = "small err";
      const code = e instanceof ApiError ? e.status : -1;
      const why = code === 503 ? "the camera is not running yet" : code === 404 ? "campos does not run this camera" : "its status cannot be read";
      statusLine.textContent = `${wiz.camera?.name ?? `Camera ${wiz.id}`}: ${why} (${errorText(e)}). Retrying every 2 s…`;
      wiz.later(pollStatus, RETRY_MS);
    }
  };

  // Fetches the snapshot (with the token header) into an object URL; true when it came.
  const loadSnapshot = async (): Promise<boolean> => {
    if (snapshotBusy) return false;
    snapshotBusy = true;
    if (!wiz.image) {
      snapshotMsg.className = "muted small";
      snapshotMsg.textContent = "Loading the snapshot…";
    }
    let url: string | null = null;
    try {
      const blob = await api.blob(`${wiz.base}/snapshot.jpg`, "image/jpeg");
      if (wiz.disposed) return false;
      url = URL.createObjectURL(blob);
      const img = new Image();
      img.src = url;
      await img.decode();
      if (wiz.disposed) {
        URL.revokeObjectURL(url);
        return false;
      }
      if (imageUrl) URL.revokeObjectURL(imageUrl);
      imageUrl = url;
      url = null;
      wiz.image = img;
      snapshotMsg.className = "muted small";
      snapshotMsg.textContent = `Snapshot of ${new Date().toLocaleTimeString([], { hour12: false })}, ${img.naturalWidth}×${img.naturalHeight} px`;
      const fs = wiz.status?.frame_size;
      if (fs && (fs.width !== img.naturalWidth || fs.height !== img.naturalHeight)) {
        snapshotMsg.className = "err small";
        snapshotMsg.textContent += ` (the frames are ${fs.width}×${fs.height}: the snapshot is stretched to them)`;
      }
      fitCanvas();
      act.draw();
      return true;
    } catch (e) {
      if (url) URL.revokeObjectURL(url);
      if (wiz.disposed) return false;
      snapshotMsg.className = "err small";
      snapshotMsg.textContent = `No snapshot: ${errorText(e)}`;
      return false;
    } finally {
      snapshotBusy = false;
    }
  };

  // The snapshot is fetched until one comes (after 2 s, backing off to 30 s while the camera
  // has none), then every LIVE_MS while "Live" is on and the page is shown. One timer at most.
  const scheduleSnapshot = (ms: number) => {
    if (snapshotScheduled) return;
    snapshotScheduled = true;
    wiz.later(() => {
      snapshotScheduled = false;
      void refreshSnapshot();
    }, ms);
  };
  const refreshSnapshot = async () => {
    const wanted = () => liveToggle.checked || !wiz.image;
    if (document.hidden) {
      if (wanted()) scheduleSnapshot(LIVE_MS);
      return;
    }
    if (restartWatch) {
      const now = stream.cameras.get(wiz.id);
      const restarted = now !== undefined && now !== restartWatch.before && now.state === "streaming";
      if (!restarted && stream.status === "open" && Date.now() < restartWatch.deadline) {
        scheduleSnapshot(500);
        return;
      }
      // Running again: the status says when its first frame is processed, then snapshots go on.
      restartWatch = null;
      snapshotStarted = false;
      void pollStatus();
      return;
    }
    const ok = await loadSnapshot();
    if (wiz.disposed || !wanted()) return;
    if (ok) {
      snapshotDelay = RETRY_MS;
      scheduleSnapshot(LIVE_MS);
    } else {
      snapshotMsg.textContent += `. Trying again in ${Math.round(snapshotDelay / 1000)} s…`;
      scheduleSnapshot(snapshotDelay);
      snapshotDelay = Math.min(SNAPSHOT_BACKOFF_MS, snapshotDelay * 2);
    }
  };

  // The note on where the inputs came from, with a warning when they were clicked on images of

  // After Apply: `before` is the camera's last state message before the request.
  const watchRestart = (before: CameraLive | undefined) => {
    restartWatch = { before, deadline: Date.now() + 20000 };
  };

  // At unmount: the image is let go.
  const release = () => {
    if (imageUrl) URL.revokeObjectURL(imageUrl);
    imageUrl = null;
    wiz.image = null;
  };

  refreshButton.addEventListener("click", () => { void loadSnapshot(); });
  liveToggle.addEventListener("change", () => { if (liveToggle.checked) scheduleSnapshot(0); });

  return { statusLine, snapshotMsg, liveToggle, refreshButton, pollStatus, watchRestart, release };
}

export type Snapshot = ReturnType<typeof createSnapshot>;
