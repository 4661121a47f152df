// The history view's replay: a slider over the window (with play at 1x, 4x or 16x) and, at its
// time, each target alive then as a dot with its id and the last 10 s of its path.
import L from "leaflet";
import { classRing } from "../../classes";
import { h, idColour } from "../../ui";
import type { WorldMap } from "../../worldmap";
import { aliveAt, localDate, localTime, pathBetween, positionAt, type LoadedWindow, type LoadResult } from "./tracks";

const TRAIL_MS = 10_000;       // the strong trail behind a replayed target
const TICK_MS = 100;           // the replay's timer period
const SLIDER_STEP_MS = 100;    // the slider's resolution

// The replay bar and what it draws on the map. It owns the bar's controls, the replay time, the
// playback timer and the dots and trails it shows (in two layers of its own, added to the map in
// that order when it is made). Runs on the page's (only) thread; reads the loaded window.
export class Replay {
  readonly slider = h("input", { type: "range", id: "history-slider", min: 0, max: 0, step: SLIDER_STEP_MS, value: 0, disabled: true, "aria-label": "Replay time" });
  readonly playButton = h("button", { type: "button", id: "history-play", disabled: true, title: "Play or pause the replay" }, "▶ Play");
  private readonly speedSelect = h("select", { id: "history-speed", "aria-label": "Replay speed" },
    h("option", { value: "1" }, "1x"), h("option", { value: "4" }, "4x"), h("option", { value: "16" }, "16x"));
  private readonly timeEl = h("span", { id: "history-time", class: "history-time" }, "–");
  private readonly countEl = h("span", { id: "history-count" }, "0");
  readonly bar = h("div", { class: "history-replay" },
    this.playButton, this.speedSelect, this.slider, this.timeEl,
    h("span", { class: "muted small" }, "targets: ", this.countEl));

  private readonly trails: L.LayerGroup;
  private readonly dots: L.LayerGroup;
  private readonly shown = new Map<number, { dot: L.CircleMarker; trail: L.Polyline }>();
  private cursor = 0;            // the replay time, Unix ms
  private timer: number | undefined;
  private lastTick = 0;

  // onPick: a click on a target's dot (its track id).
  constructor(private readonly data: LoadedWindow, private readonly world: WorldMap, private readonly onPick: (id: number) => void) {
    this.trails = L.layerGroup().addTo(world.map);
    this.dots = L.layerGroup().addTo(world.map);
    this.slider.addEventListener("input", () => {
      if (data.result) this.seek(data.result.from + Number(this.slider.value));
    });
    this.playButton.addEventListener("click", () => (this.timer === undefined ? this.play() : this.pause()));
  }

  // Removes what it drew and disables the controls until the next load is in.
  clear(): void {
    this.trails.clearLayers();
    this.dots.clearLayers();
    this.shown.clear();
    this.slider.disabled = true;
    this.playButton.disabled = true;
  }

  // Once a load is in (or stopped): the slider spans its window, at its first point.
  open(r: LoadResult): void {
    const span = Math.ceil((r.to - r.from) / SLIDER_STEP_MS) * SLIDER_STEP_MS;
    this.slider.max = String(span);
    this.slider.disabled = false;
    this.playButton.disabled = false;
    this.seek(Number.isFinite(r.first) ? r.first : r.from);
  }

  // Moves the replay to time t (clamped to the window) and draws it.
  seek(t: number): void {
    const result = this.data.result;
    if (!result) return;
    this.cursor = Math.min(result.to, Math.max(result.from, t));
    this.slider.value = String(this.cursor - result.from);
    this.drawAt(this.cursor);
  }

  // Draws the targets alive at t: a dot with its id where it was, and its path since t - 10 s.
  private drawAt(t: number): void {
    const r = this.data.result;
    if (!r) return;
    const { world, shown } = this;
    const now = new Set<number>();
    for (const tr of this.data.aliveNear(t)) {
      if (!aliveAt(tr, t)) continue;
      const id = tr.id;
      now.add(id);
      const [x, y] = positionAt(tr, t);
      const trail = pathBetween(tr, t - TRAIL_MS, t).map(([px, py]) => world.ll(px, py));
      let drawn = shown.get(id);
      if (!drawn) {
        const colour = idColour(id);
        drawn = {
          trail: L.polyline(trail, { color: colour, weight: 3, opacity: 0.9, interactive: false }).addTo(this.trails),
          dot: L.circleMarker(world.ll(x, y), { radius: 6, ...classRing(tr.cls), fillColor: colour, fillOpacity: 1, className: `target-dot history-dot class-${tr.cls}` })
            .bindTooltip(String(id), { permanent: true, direction: "right", className: "target-label", offset: [6, 0] })
            .on("click", () => this.onPick(id))
            .addTo(this.dots),
        };
        shown.set(id, drawn);
      } else {
        drawn.dot.setLatLng(world.ll(x, y));
        drawn.trail.setLatLngs(trail);
      }
    }
    for (const [id, drawn] of shown) {
      if (now.has(id)) continue;
      drawn.dot.remove();
      drawn.trail.remove();
      shown.delete(id);
    }
    this.countEl.textContent = String(now.size);
    this.timeEl.textContent = localTime(t, localDate(r.from) !== localDate(r.to), true);
    this.timeEl.dataset.time = String(Math.round(t));
  }

  // One step of playback: advances by the real time elapsed times the speed; stops at the end.
  private tick(): void {
    const result = this.data.result;
    if (!result) return;
    const nowMs = performance.now();
    const step = (nowMs - this.lastTick) * Number(this.speedSelect.value);
    this.lastTick = nowMs;
    this.seek(this.cursor + step);
    if (this.cursor >= result.to) this.pause();
  }

  // Starts playback (from the start when at the end).
  play(): void {
    const result = this.data.result;
    if (!result || this.timer !== undefined) return;
    if (this.cursor >= result.to) this.seek(result.from);
    this.lastTick = performance.now();
    this.timer = window.setInterval(() => this.tick(), TICK_MS);
    this.playButton.textContent = "❚❚ Pause";
    this.playButton.dataset.playing = "true";
  }

  // Stops playback.
  pause(): void {
    if (this.timer !== undefined) window.clearInterval(this.timer);
    this.timer = undefined;
    this.playButton.textContent = "▶ Play";
    this.playButton.dataset.playing = "false";
  }
}
