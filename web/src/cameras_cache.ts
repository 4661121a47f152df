// The cameras and their active calibrations, fetched once and refreshed on demand or when the
// stream says a camera changed. Shared by the map, the 3-D view and the camera list.
import { api, ApiError } from "./api";
import { stream } from "./stream";
import type { Calibration, Camera, StoredCalibration } from "./types";

export class CameraCache {
  cameras: Camera[] = [];
  calibrations = new Map<number, Calibration>();
  private versions = new Map<number, number>();  // the version of each held calibration
  private loading: Promise<void> | null = null;

  async refresh(): Promise<void> {
    if (this.loading) return this.loading;
    this.loading = (async () => {
      try {
        const list = await api.get<{ cameras: Camera[] }>("/api/v1/cameras");
        this.cameras = list.cameras;
        // The list says which calibration version is active: only those are fetched, and a
        // version already held is not fetched again.
        const calibrations = new Map<number, Calibration>();
        const versions = new Map<number, number>();
        await Promise.all(list.cameras.map(async (c) => {
          if (c.calibration_version == null) return;
          versions.set(c.id, c.calibration_version);
          const held = this.calibrations.get(c.id);
          if (held && this.versions.get(c.id) === c.calibration_version) {
            calibrations.set(c.id, held);
            return;
          }
          try {
            const stored = await api.get<StoredCalibration>(`/api/v1/cameras/${c.id}/calibration`);
            calibrations.set(c.id, stored.calibration);
            versions.set(c.id, stored.version);
          } catch (e) {
            // Deleted or rolled back between the two requests: the next refresh settles it.
            if (!(e instanceof ApiError && e.status === 404)) throw e;
          }
        }));
        this.calibrations = calibrations;
        this.versions = versions;
      } finally {
        this.loading = null;
      }
    })();
    return this.loading;
  }

  name(id: number): string {
    return this.cameras.find((c) => c.id === id)?.name ?? `camera ${id}`;
  }
}

export const cameraCache = new CameraCache();

// A check to run on every stream message: it calls `redraw` when a camera's state changed, after
// refreshing the cache when a camera appeared or went (its calibration may have changed too).
export function cameraChangeWatcher(redraw: () => void, fail: (e: unknown) => void): () => void {
  let last = "";
  return () => {
    const states = [...stream.cameras.values()].map((c) => `${c.id}:${c.state}:${c.error}`).join("|");
    if (states === last) return;
    last = states;
    const known = new Set(cameraCache.cameras.map((c) => c.id));
    const changed = [...stream.cameras.keys()].some((id) => !known.has(id)) || known.size !== stream.cameras.size;
    if (changed) cameraCache.refresh().then(redraw, fail);
    else redraw();
  };
}
