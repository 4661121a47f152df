// The cameras: each with its state, rates, drops and last error; add, edit, enable or disable and
// delete; the live snapshot with its detections and tracks drawn over it.
import { api, ApiError } from "../api";
import { stream } from "../stream";
import type { Camera, CameraCreate, CameraOptions, CameraStatus } from "../types";
import { append, clear, errorText, h, notify, stateColour } from "../ui";
import type { View } from "./view";

const STATUS_PERIOD_MS = 2000;
const SNAPSHOT_PERIOD_MS = 1000;

export const camerasView: View = (root) => {
  const table = h("tbody", { id: "camera-rows" });
  const formBox = h("div", { id: "camera-form-box" });
  const snapshotBox = h("div", { id: "snapshot-box" });
  const addButton = h("button", { class: "primary", id: "camera-add", onclick: () => showForm(null) }, "Add camera");
  append(root, h("div", { class: "page" },
    h("div", { class: "toolbar" }, h("h2", { style: "margin:0" }, "Cameras"), addButton),
    formBox,
    h("table", { id: "camera-table" },
      h("thead", {}, h("tr", {},
        h("th", {}, "Name"), h("th", {}, "State"), h("th", { class: "num" }, "fps in / out"),
        h("th", { class: "num" }, "Dropped"), h("th", { class: "num" }, "Latency"),
        h("th", {}, "Positioning"), h("th", {}, ""))),
      table),
    snapshotBox));

  let cameras: Camera[] = [];
  const statuses = new Map<number, CameraStatus | string>();
  let snapshotCamera: number | null = null;
  let snapshotUrl: string | null = null;
  let stopped = false;

  const load = async () => {
    try {
      cameras = (await api.get<{ cameras: Camera[] }>("/api/v1/cameras")).cameras;
      render();
      await refreshStatuses();
    } catch (e) {
      notify(`Cannot read the cameras: ${errorText(e)}`, "error");
    }
  };

  const refreshStatuses = async () => {
    await Promise.all(cameras.map(async (c) => {
      try {
        statuses.set(c.id, await api.get<CameraStatus>(`/api/v1/cameras/${c.id}/status`));
      } catch (e) {
        statuses.set(c.id, e instanceof ApiError && e.status === 503 ? "the live service is not running" : errorText(e));
      }
    }));
    if (!stopped) render();
  };

  const render = () => {
    clear(table);
    if (cameras.length === 0) {
      append(table, h("tr", {}, h("td", { colspan: 7, class: "muted" }, "No camera yet: add one with its stream URL (rtsp://, /dev/video0, a file, or sim://demo).")));
    }
    for (const c of cameras) {
      const s = statuses.get(c.id);
      const st = typeof s === "object" ? s : null;
      const state = st?.state ?? stream.cameras.get(c.id)?.state ?? (c.enabled ? "connecting" : "disabled");
      const error = st?.last_error || stream.cameras.get(c.id)?.error || (typeof s === "string" ? s : "");
      const row = h("tr", { "data-camera-id": c.id, "data-state": state },
        h("td", {}, h("b", {}, c.name), h("div", { class: "muted small", title: c.url }, c.url), c.description ? h("div", { class: "small" }, c.description) : null),
        h("td", {}, h("span", { class: `state ${state}`, style: `border-left:4px solid ${stateColour(state)}` }, state),
          error ? h("div", { class: "err small" }, error) : null),
        h("td", { class: "num" }, st ? `${st.fps_in.toFixed(1)} / ${st.fps_out.toFixed(1)}` : "–"),
        h("td", { class: "num" }, st ? String(st.frames_dropped) : "–"),
        h("td", { class: "num" }, st && st.latency_ms > 0 ? `${st.latency_ms.toFixed(0)} ms` : "–"),
        h("td", { class: "small" }, st ? (st.positioning ? "yes" : h("span", { class: "muted" }, st.positioning_error || "no calibration")) : "–"),
        h("td", {},
          h("div", { class: "toolbar", style: "margin:0" },
            h("button", { "data-action": "snapshot", onclick: () => showSnapshot(c.id) }, "Snapshot"),
            h("a", { href: `#/calibrate/${c.id}` }, h("button", { "data-action": "calibrate" }, "Calibrate")),
            h("button", { "data-action": "edit", onclick: () => showForm(c) }, "Edit"),
            h("button", { "data-action": "toggle", onclick: () => toggle(c) }, c.enabled ? "Disable" : "Enable"),
            h("button", { class: "danger", "data-action": "delete", onclick: () => remove(c) }, "Delete"))));
      append(table, row);
    }
  };

  const toggle = async (c: Camera) => {
    try {
      await api.send("PATCH", `/api/v1/cameras/${c.id}`, { enabled: !c.enabled });
      notify(`${c.name} ${c.enabled ? "disabled" : "enabled"}`);
      await load();
    } catch (e) {
      notify(errorText(e), "error");
    }
  };

  const remove = async (c: Camera) => {
    if (!window.confirm(`Delete camera “${c.name}”? Its stored tracks stay; its calibrations go.`)) return;
    try {
      await api.send("DELETE", `/api/v1/cameras/${c.id}`);
      notify(`${c.name} deleted`);
      if (snapshotCamera === c.id) closeSnapshot();
      await load();
    } catch (e) {
      notify(errorText(e), "error");
    }
  };

  // The add or edit form; `camera` null adds one.
  const showForm = (camera: Camera | null) => {
    clear(formBox);
    const o: CameraOptions = camera?.options ?? {};
    const field = (name: string, label: string, value: string, attrs: Record<string, string> = {}) =>
      h("label", {}, label, h("input", { name, value, "data-field": name, ...attrs }));
    const model = h("select", { name: "model", "data-field": "model" },
      h("option", { value: "ours", selected: (o.model ?? "ours") === "ours" }, "ours (sample-based)"),
      h("option", { value: "mog2", selected: o.model === "mog2" }, "MOG2 (OpenCV)"));
    const error = h("div", { class: "err", id: "camera-form-error", role: "alert" });
    const form = h("form", { class: "card", id: "camera-form" },
      h("h2", { style: "margin-top:0" }, camera ? `Edit ${camera.name}` : "Add a camera"),
      field("name", "Name", camera?.name ?? "", { required: "", maxlength: "128" }),
      field("url", "Stream URL", camera?.url ?? "", { required: "", placeholder: "rtsp://192.0.2.10:554/stream1, /dev/video0, file:///path/video.mp4, sim://demo?camera=cam1" }),
      field("description", "Description", camera?.description ?? ""),
      h("div", { class: "toolbar" },
        h("label", { class: "inline" }, h("input", { type: "checkbox", name: "enabled", "data-field": "enabled", checked: camera ? camera.enabled : true }), "Enabled"),
        h("label", { class: "inline" }, "Background model ", model),
        h("label", { class: "inline" }, "Shadows ", h("input", { name: "shadow", "data-field": "shadow", value: o.shadow ?? "both", size: "12" })),
        h("label", { class: "inline" }, h("input", { type: "checkbox", name: "grey", "data-field": "grey", checked: o.grey ?? false }), "Grey model (faster)"),
        h("label", { class: "inline", title: "The farthest this camera sees anyone, in metres from the point under it (a wall, a fence); 0: what its calibration gives" },
          "Max range (m) ", h("input", { type: "number", name: "max_range_m", "data-field": "max_range_m", min: "0", max: "100000", step: "any", value: String(o.max_range_m ?? 0), style: "width:6em" }))),
      error,
      h("div", { class: "buttons" },
        h("button", { type: "submit", class: "primary", id: "camera-save" }, camera ? "Save" : "Add"),
        h("button", { type: "button", onclick: () => clear(formBox) }, "Cancel")));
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
          model: model.value as "ours" | "mog2", shadow: get("shadow").value.trim() || "both", grey: get("grey").checked,
          max_range_m: get("max_range_m").value === "" ? 0 : Number(get("max_range_m").value),
        },
      };
      try {
        const saved = camera
          ? await api.send<Camera>("PATCH", `/api/v1/cameras/${camera.id}`, body)
          : await api.send<Camera>("POST", "/api/v1/cameras", body);
        clear(formBox);
        notify(camera ? `${body.name} saved` : `${body.name} added`);
        await load();
        if (!camera && saved) showSnapshot(saved.id);
      } catch (e) {
        // The form stays as it was, to be corrected: the fields at fault marked, and the rest of
        // the problem (or all of it, when no field is named) above the buttons.
        const marked = markFields(e);
        error.textContent = marked > 0
          ? `Not saved: correct the field${marked > 1 ? "s" : ""} marked in red.`
          : errorText(e);
      }
    });
    append(formBox, form);
    form.querySelector<HTMLInputElement>("input")?.focus();
  };

  let snapshotTimer: number | undefined;
  const closeSnapshot = () => {
    window.clearTimeout(snapshotTimer);
    snapshotCamera = null;
    if (snapshotUrl) URL.revokeObjectURL(snapshotUrl);
    snapshotUrl = null;
    clear(snapshotBox);
  };

  // The camera's latest frame, with its detections and tracks, refreshed every second.
  const showSnapshot = (id: number) => {
    closeSnapshot();
    snapshotCamera = id;
    const cam = cameras.find((c) => c.id === id);
    const img = h("img", { class: "snapshot", id: "snapshot-image", alt: `Latest frame of ${cam?.name ?? id}` });
    const overlay = h("input", { type: "checkbox", checked: true, id: "snapshot-overlay" });
    const note = h("div", { class: "muted small", id: "snapshot-note" }, "waiting for a frame…");
    append(snapshotBox, h("div", { class: "card", id: "snapshot-card", "data-camera-id": id },
      h("div", { class: "toolbar" }, h("h2", { style: "margin:0" }, `Snapshot: ${cam?.name ?? id}`),
        h("label", { class: "inline" }, overlay, "Detections (orange) and tracks (green)"),
        h("button", { onclick: closeSnapshot }, "Close")),
      note, img));
    const tick = async () => {
      if (snapshotCamera !== id || stopped) return;
      try {
        const blob = await api.blob(`/api/v1/cameras/${id}/snapshot.jpg?overlay=${overlay.checked}`, "image/jpeg");
        if (snapshotCamera !== id) return;
        const url = URL.createObjectURL(blob);
        img.src = url;
        if (snapshotUrl) URL.revokeObjectURL(snapshotUrl);
        snapshotUrl = url;
        note.textContent = `live, refreshed every ${SNAPSHOT_PERIOD_MS / 1000} s`;
        img.dataset.loaded = "true";
      } catch (e) {
        note.textContent = e instanceof ApiError && e.status === 503 ? "no frame yet: the camera is not streaming" : errorText(e);
      }
      snapshotTimer = window.setTimeout(tick, SNAPSHOT_PERIOD_MS);
    };
    void tick();
  };

  const statusTimer = window.setInterval(() => void refreshStatuses(), STATUS_PERIOD_MS);
  void load();
  return () => {
    stopped = true;
    window.clearInterval(statusTimer);
    closeSnapshot();
  };
};
