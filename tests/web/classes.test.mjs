// Target classes and the detector option in the dashboard (issue 22), in headless Chromium against
// the real campos binary:
//  - history: tracks stored with a class (and one stored as before classes were: unknown) come
//    back with it; each is listed with its class and drawn in its class's colour; unticking a
//    class loads the window again with the server's class filter, and the choice outlives a reload;
//  - live: the stream's targets (a WebSocket routed by the test, since the simulator's motion
//    detector makes only unknown targets) are ringed in their class's colour, listed with it, and
//    the class filter hides them, kept across a reload;
//  - 3-D: the same targets' cylinders ringed at their foot in their class's colour (none for
//    unknown), listed with it, and the view's own class filter, kept across a reload;
//  - cameras: the form's detector select (with its hint), stored as chosen; its detection rate
//    and analysis size, stored, kept by other edits, a bad one marked and refused; the camera's
//    status showing the detector running and, as a warning, why it is not the one asked for.
// Screenshots go to CAMPOS_WEB_ARTIFACTS (classes-history.png, classes-live.png, classes-3d.png,
// classes-camera-form.png, classes-camera-status.png).
import { execFileSync } from "node:child_process";
import path from "node:path";
import { describe, test } from "node:test";
import assert from "node:assert/strict";
import { artifacts, assertClean, openPage as open, rest, until, useCampos } from "./support.mjs";

// classes.ts's ring colours.
const RING = { person: "#1f5fbf", car: "#e65100", unknown: "#ffffff" };

const T0 = Date.now() - 5 * 60_000;

// Three stored tracks of 20 points, 0.5 s apart: 1 a person, 2 a car, 3 with no class given (as
// tracks stored before migrations/0008 are).
function seedTracks(db) {
  const rows = [];
  const track = (id, cls, y) => {
    const columns = cls ? ", class" : "";
    const value = cls ? `, '${cls}'` : "";
    rows.push(`INSERT INTO tracks (id, start_ms, end_ms, last_ms, points, min_x, min_y, max_x, max_y${columns})` +
      ` VALUES (${id}, ${T0}, ${T0 + 10_000}, ${T0 + 9_500}, 20, 0, ${y}, 9.5, ${y}${value});`);
    for (let i = 0; i < 20; i++) {
      rows.push(`INSERT INTO track_points (track_id, t_ms, x, y, cov_xx, cov_xy, cov_yy, height, cameras)` +
        ` VALUES (${id}, ${T0 + 500 * i}, ${0.5 * i}, ${y}, 0.01, 0, 0.01, NULL, '');`);
    }
  };
  track(1, "person", 0);
  track(2, "car", 3);
  track(3, null, 6);
  execFileSync("sqlite3", ["-cmd", ".timeout 10000", db, `BEGIN; ${rows.join(" ")} COMMIT;`]);
}

// Plays the stream on a page: three targets, one of each kind, every 200 ms (in this process, its
// timers must not keep it alive once the page is gone; the caller clears them).
async function playThreeTargets(page, timers) {
  await page.routeWebSocket(/\/api\/v1\/stream/, (ws) => {
    const send = () => ws.send(JSON.stringify({ type: "positions", time: Date.now(), latest_capture: Date.now(), targets: [
      { id: 11, x: 1, y: 1, vx: 0.5, vy: 0, cov: [0.02, 0, 0.02], height: 1.7, cameras: [], class: "person" },
      { id: 12, x: 4, y: 2, vx: 2, vy: 0, cov: [0.05, 0, 0.05], height: null, cameras: [], class: "car" },
      { id: 13, x: 2, y: 4, vx: 0, vy: 0.3, cov: [0.03, 0, 0.03], height: null, cameras: [] },  // an older server: no class
    ] }));
    const timer = setInterval(send, 200);
    timer.unref();
    timers.add(timer);
    ws.onClose(() => clearInterval(timer));
    send();
  });
}

describe("classes", () => {
  const fx = useCampos("campos-web-classes-", [], ({ dir }) => seedTracks(path.join(dir, "campos.db")));
  const openPage = (hash) => open(fx.browser, `${fx.server.url}/${hash}`);
  const historyHash = `#/history/${T0 - 60_000}/${T0 + 60_000}`;
  const listed = (page) => page.locator("#history-tracks li[data-track-id]").evaluateAll((items) =>
    items.map((li) => ({ id: Number(li.dataset.trackId), cls: li.dataset.class, chip: li.querySelector(".class-chip")?.textContent })));
  const loaded = (page) => until("the window loaded", async () => (await page.locator("#history-summary").getAttribute("data-state")) === "done", 60000);

  test("history: each track with its class, and a class filter the server applies", async () => {
    // The stored classes by REST first: the one stored without a class reads as unknown.
    const body = (await rest(fx.server, "GET", `/api/v1/tracks?from=${T0 - 60_000}&to=${T0 + 60_000}`)).json;
    assert.deepEqual(body.tracks.map((t) => [t.id, t.class]), [[1, "person"], [2, "car"], [3, "unknown"]]);

    const seen = await openPage(historyHash);
    const { page } = seen;
    const requests = [];
    page.on("request", (r) => { if (r.url().includes("/api/v1/tracks/points")) requests.push(new URL(r.url()).searchParams.get("class")); });
    await loaded(page);
    assert.deepEqual(await listed(page), [
      { id: 1, cls: "person", chip: "person" }, { id: 2, cls: "car", chip: "car" }, { id: 3, cls: "unknown", chip: "unknown" }]);
    // The faint lines: the person's in the person's colour, the car's in the car's.
    const inked = (hex) => page.evaluate((rgb) => {
      let n = 0;
      for (const c of document.querySelectorAll("#history-map canvas.history-lines")) {
        const data = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
        for (let i = 0; i < data.length; i += 4) {
          if (data[i + 3] > 0 && Math.abs(data[i] - rgb[0]) < 10 && Math.abs(data[i + 1] - rgb[1]) < 10 && Math.abs(data[i + 2] - rgb[2]) < 10) n++;
        }
      }
      return n;
    }, [1, 3, 5].map((k) => parseInt(hex.slice(k, k + 2), 16)));
    await until("the person's line", async () => (await inked(RING.person)) > 20, 10000);
    assert.ok((await inked(RING.car)) > 20, "the car's line in the car's colour");
    await page.screenshot({ path: path.join(artifacts, "classes-history.png") });

    // Untick person: the window loads again, asking the server for the other classes only.
    await page.uncheck("#history-class-person");
    await until("the reload without persons", async () => {
      const l = await listed(page);
      return (await page.locator("#history-summary").getAttribute("data-state")) === "done" && l.length === 2 && l;
    }, 30000);
    assert.deepEqual((await listed(page)).map((t) => t.id), [2, 3]);
    assert.equal(requests.at(-1), "bicycle,car,motorcycle,bus,truck,unknown");
    assert.match(await page.locator("#history-summary").textContent(), /classes: bicycle, car, motorcycle, bus, truck, unknown/);

    // The choice is kept: a new visit loads without persons too.
    await page.reload();
    await loaded(page);
    assert.equal(await page.locator("#history-class-person").isChecked(), false);
    assert.equal(await page.locator("#history-class-car").isChecked(), true);
    assert.deepEqual((await listed(page)).map((t) => t.id), [2, 3]);
    // Nothing left to show is said, and nothing is asked of the server.
    for (const cls of ["bicycle", "car", "motorcycle", "bus", "truck", "unknown"]) await page.uncheck(`#history-class-${cls}`);
    await until("the error", async () => (await page.locator("#history-error").textContent()).includes("at least one class"), 5000);
    for (const cls of ["person", "bicycle", "car", "motorcycle", "bus", "truck", "unknown"]) await page.check(`#history-class-${cls}`);
    await until("every track again", async () => (await listed(page)).length === 3, 30000);
    assertClean(seen);
  });

  test("live: targets ringed by class, listed with it, and filtered", async () => {
    const seen = await openPage("#/live");
    const { page } = seen;
    const timers = new Set();
    try {
      await playThreeTargets(page, timers);
      await page.reload();
      await until("three dots", async () => (await page.locator("#live-map .target-dot").count()) === 3, 20000);
      const rings = await page.locator("#live-map path.target-dot").evaluateAll((paths) =>
        paths.map((p) => ({ cls: [...p.classList].find((c) => c.startsWith("class-")), stroke: p.getAttribute("stroke"), width: p.getAttribute("stroke-width") })));
      rings.sort((a, b) => a.cls.localeCompare(b.cls));
      assert.deepEqual(rings, [
        { cls: "class-car", stroke: RING.car, width: "3.5" },
        { cls: "class-person", stroke: RING.person, width: "3.5" },
        { cls: "class-unknown", stroke: RING.unknown, width: "1.5" }]);
      const items = () => page.locator("#target-list li[data-target-id]").evaluateAll((lis) => lis.map((li) => [Number(li.dataset.targetId), li.dataset.class]));
      assert.deepEqual(await items(), [[11, "person"], [12, "car"], [13, "unknown"]]);
      // Closer, for the picture: the targets are a few metres from the origin.
      for (let i = 0; i < 4; i++) await page.click("#live-map .leaflet-control-zoom-in");
      await page.waitForTimeout(500);
      await page.screenshot({ path: path.join(artifacts, "classes-live.png") });

      // Hide cars: their dot and item go, the count says so; the choice outlives a reload.
      await page.uncheck("#live-class-car");
      await until("no car", async () => (await page.locator("#live-map .target-dot.class-car").count()) === 0, 5000);
      assert.equal(await page.locator("#live-map .target-dot").count(), 2);
      assert.deepEqual(await items(), [[11, "person"], [13, "unknown"]]);
      assert.equal(await page.locator("#target-count").textContent(), "2");
      assert.match(await page.locator("#target-hidden").textContent(), /1 of classes not shown/);
      await page.reload();
      await until("two dots after the reload", async () => (await page.locator("#live-map .target-dot").count()) === 2, 20000);
      assert.equal(await page.locator("#live-class-car").isChecked(), false);
      assert.equal(await page.locator("#live-map .target-dot.class-car").count(), 0);
      await page.check("#live-class-car");
      await until("three dots again", async () => (await page.locator("#live-map .target-dot").count()) === 3, 5000);
      assertClean(seen);
    } finally {
      for (const t of timers) clearInterval(t);
    }
  });

  test("3-D: targets ringed by class at their foot, listed with it, and filtered", async () => {
    const seen = await openPage("#/3d");
    const { page } = seen;
    const timers = new Set();
    try {
      await playThreeTargets(page, timers);
      await page.reload();
      const rings = () => page.locator("#view3d").evaluate((e) => JSON.parse(e.dataset.rings ?? "[]").sort((a, b) => a.id - b.id));
      await until("three targets in 3-D", async () => (await rings()).length === 3, 30000);
      assert.equal(await page.locator("#view3d-error").count(), 0, "WebGL is there (SwiftShader)");
      assert.deepEqual(await rings(), [
        { id: 11, cls: "person", colour: RING.person, ringShown: true },
        { id: 12, cls: "car", colour: RING.car, ringShown: true },
        { id: 13, cls: "unknown", colour: RING.unknown, ringShown: false }]);
      const items = () => page.locator("#view3d-targets li[data-target-id]").evaluateAll((lis) =>
        lis.map((li) => [Number(li.dataset.targetId), li.dataset.class, li.querySelector(".class-chip")?.textContent]));
      assert.deepEqual(await items(), [[11, "person", "person"], [12, "car", "car"], [13, "unknown", "unknown"]]);
      await page.screenshot({ path: path.join(artifacts, "classes-3d.png") });

      // Hide people: their cylinder and item go, the count says so; kept apart from the map's choice.
      await page.uncheck("#view3d-class-person");
      await until("no person", async () => (await rings()).every((r) => r.cls !== "person"), 5000);
      assert.deepEqual((await rings()).map((r) => r.id), [12, 13]);
      assert.deepEqual((await items()).map((i) => i[0]), [12, 13]);
      assert.equal(await page.locator("#view3d-count").textContent(), "2");
      assert.match(await page.locator("#view3d-hidden").textContent(), /1 of classes not shown/);
      await page.reload();
      await until("two targets after the reload", async () => (await rings()).length === 2, 30000);
      assert.equal(await page.locator("#view3d-class-person").isChecked(), false);
      await page.goto(`${fx.server.url}/#/live`);
      await until("three dots on the map", async () => (await page.locator("#live-map .target-dot").count()) === 3, 20000);
      assertClean(seen);
    } finally {
      for (const t of timers) clearInterval(t);
    }
  });

  test("cameras: the detector select with its hint, stored, and the status's note", async () => {
    const seen = await openPage("#/cameras");
    const { page } = seen;
    await page.click("#camera-add");
    const select = page.locator('#camera-form select[name="detector"]');
    assert.equal(await select.inputValue(), "hybrid");  // the default
    assert.deepEqual(await select.locator("option").evaluateAll((os) => os.map((o) => o.value)), ["hybrid", "cnn", "motion"]);
    assert.match(await page.locator("#camera-detector-hint").textContent(), /CNN a few times a second/);
    await select.selectOption("motion");
    assert.match(await page.locator("#camera-detector-hint").textContent(), /any moving thing, no classes/);
    await page.fill('#camera-form [name="name"]', "gate");
    await page.fill('#camera-form [name="url"]', "sim://demo?camera=cam1");
    await page.screenshot({ path: path.join(artifacts, "classes-camera-form.png"), fullPage: true });
    await page.click("#camera-save");
    const stored = await until("the camera stored", async () => {
      const r = await rest(fx.server, "GET", "/api/v1/cameras");
      return r.json?.cameras?.find((c) => c.name === "gate");
    }, 10000);
    assert.equal(stored.options.detector, "motion");

    // Editing shows the stored kind; a change is stored.
    await page.locator(`tr[data-camera-id="${stored.id}"] button[data-action="edit"]`).click();
    assert.equal(await select.inputValue(), "motion");
    await select.selectOption("cnn");
    await page.click("#camera-save");
    await until("cnn stored", async () => (await rest(fx.server, "GET", `/api/v1/cameras/${stored.id}`)).json?.options?.detector === "cnn", 10000);

    // The detection rate and the analysis size (issue 23): shown with their defaults, stored as
    // set, kept by an edit that does not touch them, and a value out of range marked at its field.
    await page.locator(`tr[data-camera-id="${stored.id}"] button[data-action="edit"]`).click();
    assert.equal(await page.inputValue('#camera-form [name="detect_fps"]'), "0");
    assert.equal(await page.inputValue('#camera-form [name="analysis_long_side"]'), "800");
    await page.fill('#camera-form [name="detect_fps"]', "5");
    await page.fill('#camera-form [name="analysis_long_side"]', "640");
    await page.click("#camera-save");
    const rated = (o) => o?.detect_fps === 5 && o?.analysis_long_side === 640;
    await until("the rate and size stored", async () => rated((await rest(fx.server, "GET", `/api/v1/cameras/${stored.id}`)).json?.options), 10000);
    await page.locator(`tr[data-camera-id="${stored.id}"] button[data-action="edit"]`).click();
    await page.fill('#camera-form [name="description"]', "the gate");
    await page.click("#camera-save");
    await until("the description stored", async () => (await rest(fx.server, "GET", `/api/v1/cameras/${stored.id}`)).json?.description === "the gate", 10000);
    assert.ok(rated((await rest(fx.server, "GET", `/api/v1/cameras/${stored.id}`)).json.options), "an unrelated edit keeps them");
    await page.locator(`tr[data-camera-id="${stored.id}"] button[data-action="edit"]`).click();
    await page.fill('#camera-form [name="analysis_long_side"]', "32");
    await page.click("#camera-save");
    await page.waitForSelector('#camera-form [data-error-for="analysis_long_side"]');
    assert.match(await page.locator('#camera-form [data-error-for="analysis_long_side"]').textContent(), /64/);
    assert.equal((await rest(fx.server, "GET", `/api/v1/cameras/${stored.id}`)).json.options.analysis_long_side, 640, "a refused save changes nothing");
    await page.click('#camera-form button:has-text("Cancel")');

    // The status of a camera whose model is missing: the kind running, and why, as a warning.
    const note = "the model /usr/local/share/campos/models/nanodet-g.onnx is missing: running motion";
    await page.route(`**/api/v1/cameras/${stored.id}/status`, async (route) => {
      const res = await route.fetch();
      const status = await res.json();
      await route.fulfill({ response: res, json: { ...status, detector: "motion", detector_note: note } });
    });
    const row = page.locator(`tr[data-camera-id="${stored.id}"]`);
    await until("the note shown", async () => (await row.locator("[data-detector-note]").count()) === 1, 20000);
    assert.equal(await row.locator(".detector-state").getAttribute("data-detector"), "motion");
    assert.equal(await row.locator(".detector-state").getAttribute("data-asked"), "cnn");
    assert.match(await row.locator("[data-detector-note]").textContent(), /nanodet-g\.onnx is missing: running motion/);
    assert.match(await row.locator(".detector-state").textContent(), /detector: motion/);
    await row.screenshot({ path: path.join(artifacts, "classes-camera-status.png") });
    assertClean(seen, [{ method: "PATCH", path: `/api/v1/cameras/${stored.id}`, status: 400 }]);  // the refused size
  });
});
