// The calibration wizard against the map (issue 19 item 4), in headless Chromium against the real
// campos binary serving its demo of simulated cameras (whose true calibrations are exact):
// - a camera calibrated by clicking pixel/map pairs only (no metres typed), at the wide and the
//   narrow layout, the solved camera within 0.5 m of the truth;
// - pairs numbered alike on both sides, their pending half shown, draggable and removable;
// - the active calibration's ground grid and axes drawn over the snapshot, and toggled;
// - the wizard opening with the inputs of the active calibration, for points and vanishing lines,
//   and saying so when the calibration was not solved here.
// Screenshots go to CAMPOS_WEB_ARTIFACTS (calibrate-*.png).
import { execFileSync } from "node:child_process";
import { readFileSync } from "node:fs";
import path from "node:path";
import { describe, test } from "node:test";
import assert from "node:assert/strict";
import { artifacts, assertClean, bin, groundAt, openPage as open, project, repo, rest, until, useCampos } from "./support.mjs";

// Ground points (z = 0) seen at these fractions of the image, at centimetre world coordinates,
// and their exact pixels through the true calibration.
function groundPoints(truth, fractions) {
  const { width, height } = truth.image_size;
  return fractions.map(([fu, fv]) => {
    const world = groundAt(truth, fu * width, fv * height).map((c) => Math.round(c * 100) / 100);
    return { world, pixel: project(truth, world) };
  });
}

const SPREAD = [[0.15, 0.55], [0.85, 0.55], [0.1, 0.92], [0.9, 0.92], [0.5, 0.68], [0.35, 0.8], [0.65, 0.5]];

function centreDistance(a, b) {
  return Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}

describe("calibration wizard against the map", () => {
  const fx = useCampos("campos-web-calib-", ["--demo", "true", "--demo-video", "none", "--workers", "2"]);

  const openPage = (hash, size) => open(fx.browser, `${fx.server.url}/${hash}`, size);

  // The wizard of a camera, its snapshot on the canvas and its map built.
  async function openWizard(cameraId, size) {
    const opened = await openPage(`#/calibrate/${cameraId}`, size);
    const { page } = opened;
    await until("the snapshot on the canvas", async () =>
      (await page.locator("#calib-canvas").evaluate((c) => c.width)) === 768, 90000);
    await until("the snapshot", async () => /^Snapshot of/.test(await page.locator("#calib-snapshot-msg").textContent()), 90000);
    await until("the map", () => page.evaluate(() => window.campos.calibrate?.mapReady() === true), 30000);
    return opened;
  }

  // The page position of a world point on the map; it must be inside the map as it opened
  // (the map shows the ground the camera sees).
  async function mapSpot(page, [x, y]) {
    const at = await page.evaluate(([wx, wy]) => window.campos.calibrate.worldToPage(wx, wy), [x, y]);
    const box = await page.locator("#calib-map").boundingBox();
    assert.ok(at && at[0] > box.x + 4 && at[0] < box.x + box.width - 4 && at[1] > box.y + 4 && at[1] < box.y + box.height - 4,
      `world (${x}, ${y}) is on the map as shown (${JSON.stringify(at)} in ${JSON.stringify(box)})`);
    return at;
  }

  const worldSpot = (page, [x, y]) => page.evaluate(([wx, wy]) => window.campos.calibrate.worldToPage(wx, wy), [x, y]);

  // Waits until the map stands still (a pan or zoom animation has ended).
  async function mapSettled(page, world) {
    let last = null;
    await until("the map to settle", async () => {
      const now = await worldSpot(page, world);
      const same = last && Math.abs(now[0] - last[0]) < 0.01 && Math.abs(now[1] - last[1]) < 0.01;
      last = now;
      return same;
    }, 10000, 150);
  }

  // As an operator would before clicking: drags the map so that the points are in its middle,
  // then zooms in with the mouse wheel until they span about half of it, so that a click is
  // good to a centimetre or two (the view as it opens shows the camera's whole footprint, 30 m).
  async function zoomMapTo(page, worlds) {
    const box = await page.locator("#calib-map").boundingBox();
    const middle = [box.x + box.width / 2, box.y + box.height / 2];
    const centre = async () => {
      const spots = await Promise.all(worlds.map((w) => worldSpot(page, w)));
      const xs = spots.map((p) => p[0]), ys = spots.map((p) => p[1]);
      return { at: [(Math.min(...xs) + Math.max(...xs)) / 2, (Math.min(...ys) + Math.max(...ys)) / 2], span: Math.max(Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys)) };
    };
    let c = await centre();
    await page.mouse.move(c.at[0], c.at[1]);
    await page.mouse.down();
    await page.mouse.move((c.at[0] + middle[0]) / 2, (c.at[1] + middle[1]) / 2, { steps: 5 });
    await page.mouse.move(middle[0], middle[1], { steps: 5 });
    await page.waitForTimeout(150);  // no speed left at release: no inertial glide
    await page.mouse.up();
    await mapSettled(page, worlds[0]);
    for (let k = 0; k < 12; k++) {
      c = await centre();
      if (c.span > 0.5 * Math.min(box.width, box.height)) break;
      await page.mouse.move(middle[0], middle[1]);
      await page.mouse.wheel(0, -100);
      await page.waitForTimeout(100);
      await mapSettled(page, worlds[0]);
    }
  }

  const imageSpot = (page, [u, v]) => page.evaluate(([pu, pv]) => window.campos.calibrate.imageToPage(pu, pv), [u, v]);
  const hintState = (page) => page.locator("#calib-pair-hint").getAttribute("data-state");
  const rows = (page) => page.locator("tr[data-point-index]");
  const rowWorld = async (page, i) => {
    const row = page.locator(`tr[data-point-index="${i}"]`);
    return [Number(await row.locator('[data-field="x"]').inputValue()), Number(await row.locator('[data-field="y"]').inputValue())];
  };

  // Clicks each point as a pair, alternating the order (snapshot then map, map then snapshot),
  // and checks the pending half between the two clicks and the numbers on both sides after;
  // photographs both kinds of pending half when `shot` names the pictures.
  async function clickPairs(page, points, first = 0, shot = "") {
    for (const [j, p] of points.entries()) {
      const i = first + j;
      if (j % 2 === 0) {
        const [x, y] = await imageSpot(page, p.pixel);
        await page.mouse.click(x, y);
        await until("the map half to be asked for", async () => (await hintState(page)) === "need-map", 10000);
        assert.equal(await rows(page).count(), i + 1);
        assert.equal(await page.locator(`tr[data-point-index="${i}"] [data-field="x"]`).inputValue(), "", "no X before the map click");
        if (shot && i === 2) await page.screenshot({ path: path.join(artifacts, `${shot}-pending-map.png`) });
        const [mx, my] = await mapSpot(page, p.world);
        await page.mouse.click(mx, my);
      } else {
        const [mx, my] = await mapSpot(page, p.world);
        await page.mouse.click(mx, my);
        await until("the snapshot half to be asked for", async () => (await hintState(page)) === "need-image", 10000);
        assert.equal(await page.locator("#calib-map").getAttribute("data-pending"), "world");
        assert.equal(await page.locator(".calib-map-point.pending").count(), 1, "the waiting map half is drawn");
        assert.equal(await rows(page).count(), i, "no row before the snapshot click");
        if (shot && i === 3) await page.screenshot({ path: path.join(artifacts, `${shot}-pending-image.png`) });
        const [x, y] = await imageSpot(page, p.pixel);
        await page.mouse.click(x, y);
      }
      await until(`pair ${i + 1} complete`, async () => (await hintState(page)) === "idle" && (await rows(page).count()) === i + 1, 10000);
      const got = await rowWorld(page, i);
      assert.ok(Math.hypot(got[0] - p.world[0], got[1] - p.world[1]) < 0.15, `pair ${i + 1}: map gave ${got}, truth ${p.world}`);
      const marker = page.locator(`.calib-map-point[data-point-index="${i}"]`);
      assert.equal((await marker.textContent()).trim(), String(i + 1), "the map marker has the table's number");
    }
  }

  // Solves and applies; returns the rms and the stored calibration.
  async function solveAndApply(page, cameraId) {
    await page.click("#calib-solve");
    const rms = Number(await until("the quality report", () => page.locator("#calib-report").getAttribute("data-rms-px"), 30000));
    await page.click("#calib-apply");
    await page.waitForSelector("#calib-applied");
    const stored = await rest(fx.server, "GET", `/api/v1/cameras/${cameraId}/calibration`);
    assert.equal(stored.status, 200);
    return { rms, stored: stored.json };
  }

  test("camera 1 is calibrated by clicking pixel/map pairs only (1400x900); the pairs can be dragged and removed", async () => {
    const truth = (await rest(fx.server, "GET", "/api/v1/cameras/1/calibration")).json;
    const points = groundPoints(truth.calibration, SPREAD.slice(0, 6));
    const extra = groundPoints(truth.calibration, SPREAD.slice(6));
    const { page, context, ...seen } = await openWizard(1, { width: 1400, height: 900 });
    // The simulator's calibration was not solved here: nothing to re-edit, and the page says so.
    assert.equal(await rows(page).count(), 0);
    assert.match(await page.locator("#calib-draft-note").textContent(), /none to re-edit/);
    // The wide layout: the snapshot and the map side by side, the table to their right.
    const c = await page.locator("#calib-canvas").boundingBox(), m = await page.locator("#calib-map").boundingBox();
    const table = await page.locator(".calib-side").boundingBox();
    assert.ok(m.x >= c.x + c.width - 1 && Math.abs(m.y - c.y) < 2 && c.width > 350 && m.width > 350, `side by side: ${JSON.stringify([c, m])}`);
    assert.ok(table.x >= m.x + m.width - 1, "the table beside the map");

    await zoomMapTo(page, [...points, ...extra].map((p) => p.world));
    await clickPairs(page, points, 0, "calibrate");

    // Drag marker 1 on the map 40 px right: its X follows; then back onto its true place.
    const before = await rowWorld(page, 0);
    let [mx, my] = await mapSpot(page, before);
    await page.mouse.move(mx, my);
    await page.mouse.down();
    await page.mouse.move(mx + 20, my, { steps: 4 });
    await page.mouse.move(mx + 40, my, { steps: 4 });
    await page.mouse.up();
    const moved = await rowWorld(page, 0);
    assert.ok(moved[0] - before[0] > 0.3, `dragged X from ${before[0]} to ${moved[0]}`);
    [mx, my] = await mapSpot(page, moved);
    const [tx, ty] = await mapSpot(page, points[0].world);
    await page.mouse.move(mx, my);
    await page.mouse.down();
    await page.mouse.move((mx + tx) / 2, (my + ty) / 2, { steps: 4 });
    await page.mouse.move(tx, ty, { steps: 4 });
    await page.mouse.up();
    const back = await rowWorld(page, 0);
    assert.ok(Math.hypot(back[0] - points[0].world[0], back[1] - points[0].world[1]) < 0.15, `dragged back to ${back}`);

    // A seventh pair, removed on the map (right click), and an eighth, removed in the table.
    await clickPairs(page, extra, 6);
    const [ex, ey] = await mapSpot(page, extra[0].world);
    await page.mouse.click(ex, ey, { button: "right" });
    await until("the pair removed", async () => (await rows(page).count()) === 6 && (await page.locator("#calib-map").getAttribute("data-points")) === "6", 10000);
    await clickPairs(page, extra, 6);
    await page.locator('tr[data-point-index="6"] button.calib-delete').click();
    await until("the pair removed", async () => (await rows(page).count()) === 6 && (await page.locator("#calib-map").getAttribute("data-points")) === "6", 10000);

    const { rms, stored } = await solveAndApply(page, 1);
    await page.screenshot({ path: path.join(artifacts, "calibrate-map-pairs.png") });
    console.log(`camera 1 by map pairs: reprojection rms ${rms.toFixed(3)} px`);
    assert.ok(rms < 2, `reprojection rms ${rms} px`);
    assert.equal(stored.method, "points");
    assert.ok(stored.version > truth.version);
    const moved3d = centreDistance(stored.calibration.camera_centre_m, truth.calibration.camera_centre_m);
    console.log(`camera 1 by map pairs: the solved centre is ${moved3d.toFixed(3)} m from the truth`);
    assert.ok(moved3d < 0.5, `the solved camera is ${moved3d.toFixed(3)} m from the truth`);
    // The stored inputs are the clicked pairs: pixels from the snapshot, X and Y from the map.
    assert.equal(stored.inputs.correspondences.length, 6);
    for (const [i, cp] of stored.inputs.correspondences.entries()) {
      assert.ok(Math.hypot(cp.x - points[i].world[0], cp.y - points[i].world[1]) < 0.15, `input ${i + 1}`);
      assert.equal(cp.z, 0);
    }

    // The grid and axes of what is now the active calibration, over the snapshot; toggled.
    const canvas = page.locator("#calib-canvas");
    assert.ok(Number(await canvas.getAttribute("data-grid-lines")) > 0, "grid lines drawn");
    await page.click("#calib-grid");
    assert.equal(await canvas.getAttribute("data-grid"), "off");
    assert.equal(await canvas.getAttribute("data-grid-lines"), "0");
    await page.click("#calib-grid");
    assert.ok(Number(await canvas.getAttribute("data-grid-lines")) > 0, "grid lines drawn again");
    await canvas.screenshot({ path: path.join(artifacts, "calibrate-grid-solved.png") });
    assertClean(seen);
    await context.close();
  });

  test("the narrow layout (1000x800) keeps the snapshot and the map side by side; camera 2 by pairs", async () => {
    const truth = (await rest(fx.server, "GET", "/api/v1/cameras/2/calibration")).json;
    const points = groundPoints(truth.calibration, SPREAD.slice(0, 6));
    const { page, context, ...seen } = await openWizard(2, { width: 1000, height: 800 });
    const c = await page.locator("#calib-canvas").boundingBox(), m = await page.locator("#calib-map").boundingBox();
    assert.ok(m.x >= c.x + c.width - 1 && Math.abs(m.y - c.y) < 2 && c.width > 350 && m.width > 350, `side by side: ${JSON.stringify([c, m])}`);
    const side = await page.locator(".calib-side").boundingBox();
    assert.ok(side.y >= c.y + c.height, "the table below the pair");
    await zoomMapTo(page, points.map((p) => p.world));
    await clickPairs(page, points);
    await page.screenshot({ path: path.join(artifacts, "calibrate-narrow.png"), fullPage: true });
    const { rms, stored } = await solveAndApply(page, 2);
    const moved = centreDistance(stored.calibration.camera_centre_m, truth.calibration.camera_centre_m);
    console.log(`camera 2 by map pairs (narrow): reprojection rms ${rms.toFixed(3)} px, centre ${moved.toFixed(3)} m from the truth`);
    assert.ok(rms < 2, `reprojection rms ${rms} px`);
    assert.ok(moved < 0.5, `the solved camera is ${moved.toFixed(3)} m from the truth`);
    assertClean(seen);
    await context.close();
  });

  test("the wizard opens with the active calibration's inputs: points", async () => {
    const stored = (await rest(fx.server, "GET", "/api/v1/cameras/1/calibration")).json;
    assert.equal(stored.method, "points", "the first test applied a points calibration");
    const { page, context, ...seen } = await openWizard(1);
    await until("the inputs in the table", async () => (await rows(page).count()) === stored.inputs.correspondences.length, 10000);
    assert.match(await page.locator("#calib-draft-note").textContent(), new RegExp(`version ${stored.version}`));
    assert.equal(await page.locator('[data-method="points"]').isChecked(), true);
    for (const [i, cp] of stored.inputs.correspondences.entries()) {
      const [x, y] = await rowWorld(page, i);
      assert.ok(Math.abs(x - cp.x) < 1e-9 && Math.abs(y - cp.y) < 1e-9, `row ${i + 1}: ${x}, ${y} vs ${cp.x}, ${cp.y}`);
      const u = Number(await page.locator(`tr[data-point-index="${i}"] [data-field="u"]`).textContent());
      assert.ok(Math.abs(u - cp.u) < 0.06, `row ${i + 1} u`);
    }
    await until("every pair on the map", async () => (await page.locator("#calib-map").getAttribute("data-points")) === String(stored.inputs.correspondences.length), 10000);
    assert.equal(await page.locator("#calib-pair-hint").getAttribute("data-state"), "idle");
    // The grid is the active calibration's.
    assert.equal(await page.locator("#calib-canvas").getAttribute("data-grid"), "active");
    assert.ok(Number(await page.locator("#calib-canvas").getAttribute("data-grid-lines")) > 0);
    await page.screenshot({ path: path.join(artifacts, "calibrate-reopened.png") });
    assertClean(seen);
    await context.close();
  });

  test("re-editing keeps the solve fields the wizard does not edit", async () => {
    // A points solve made through the API with ground_z_m: the wizard lists it and sends it again.
    const truth = (await rest(fx.server, "GET", "/api/v1/cameras/2/calibration")).json.calibration;
    const correspondences = groundPoints(truth, SPREAD.slice(0, 6)).map((p) => ({ u: p.pixel[0], v: p.pixel[1], x: p.world[0], y: p.world[1], z: 0 }));
    const applied = Date.now();
    const solved = await rest(fx.server, "POST", "/api/v1/cameras/2/calibration/solve",
      { method: "points", image_size: truth.image_size, correspondences, ground_z_m: 0, apply: true });
    assert.equal(solved.status, 200, JSON.stringify(solved.json));
    await until("camera 2 restarted and streaming", async () => {
      const st = await rest(fx.server, "GET", "/api/v1/cameras/2/status");
      return st.status === 200 && st.json.state === "streaming" && Date.parse(st.json.since) >= applied - 1000;
    }, 60000);
    const { page, context, ...seen } = await openWizard(2);
    await until("the inputs in the table", async () => (await rows(page).count()) === 6, 10000);
    assert.match(await page.locator("#calib-carried").textContent(), /ground_z_m/);
    const request = page.waitForRequest((r) => r.method() === "POST" && r.url().endsWith("/api/v1/cameras/2/calibration/solve"));
    await page.click("#calib-solve");
    const body = JSON.parse((await request).postData());
    assert.equal(body.ground_z_m, 0);
    assert.equal(body.correspondences.length, 6);
    await until("the quality report", () => page.locator("#calib-report").getAttribute("data-rms-px"), 30000);
    assertClean(seen);
    await context.close();
  });

  test("the wizard opens with the active calibration's inputs: vanishing lines", async () => {
    // Lines on the ground along two perpendicular directions 45 degrees either side of camera
    // 3's view, through a ground point in the lower middle of its image (the origin), projected
    // exactly; the scale from the camera's height.
    const truth = (await rest(fx.server, "GET", "/api/v1/cameras/3/calibration")).json.calibration;
    const { width, height } = truth.image_size;
    const R = truth.camera_from_world.rotation;
    const f = Math.hypot(R[2][0], R[2][1]);
    const fwd = [R[2][0] / f, R[2][1] / f];
    const rot = (a) => [fwd[0] * Math.cos(a) - fwd[1] * Math.sin(a), fwd[0] * Math.sin(a) + fwd[1] * Math.cos(a)];
    const d1 = rot(Math.PI / 4), d2 = rot(-Math.PI / 4);
    const g = groundAt(truth, 0.5 * width, 0.75 * height);
    const at = (s, dS, t, dT) => project(truth, [g[0] + s * dS[0] + t * dT[0], g[1] + s * dS[1] + t * dT[1], 0]);
    const seg = (s, dS, dT) => [...at(s, dS, -1.5, dT), ...at(s, dS, 1.5, dT)];
    const lines = {
      x: [seg(-1, d2, d1), seg(1, d2, d1)],
      y: [seg(-1, d1, d2), seg(1, d1, d2)],
      origin_px: project(truth, g),
      reference: { camera_height_m: truth.camera_centre_m[2] },
    };
    for (const s of [...lines.x, ...lines.y]) {
      assert.ok(s.every((c, i) => c >= 0 && c < (i % 2 === 0 ? width : height)), `segment ${s} in the image`);
    }
    const applied = Date.now();
    const solved = await rest(fx.server, "POST", "/api/v1/cameras/3/calibration/solve", { method: "vanishing", image_size: { width, height }, lines, apply: true });
    assert.equal(solved.status, 200, JSON.stringify(solved.json));
    // A new calibration restarts the camera: open the wizard once it streams again.
    await until("camera 3 restarted and streaming", async () => {
      const st = await rest(fx.server, "GET", "/api/v1/cameras/3/status");
      return st.status === 200 && st.json.state === "streaming" && st.json.frame_size && Date.parse(st.json.since) >= applied - 1000;
    }, 60000);
    const { page, context, ...seen } = await openPage("#/calibrate/3");
    await until("the vanishing inputs", async () => await page.locator('[data-method="vanishing"]').isChecked(), 30000);
    await until("the lines listed", async () => (await page.locator('ul[data-axis="x"] li').count()) === 2, 10000);
    assert.equal(await page.locator('ul[data-axis="y"] li').count(), 2);
    assert.equal(await page.locator('[data-scale="height"]').isChecked(), true);
    assert.equal(Number(await page.locator('[data-field="camera-height"]').inputValue()), truth.camera_centre_m[2]);
    assert.match(await page.locator("#calib-missing").textContent(), /All inputs are there/);
    assert.match(await page.locator("#calib-draft-note").textContent(), new RegExp(`version ${solved.json.version}`));
    assert.equal(await page.locator("#calib-map").isVisible(), false, "no map for vanishing lines");
    await until("the snapshot", async () => /^Snapshot of/.test(await page.locator("#calib-snapshot-msg").textContent()), 90000);
    await page.screenshot({ path: path.join(artifacts, "calibrate-reopened-vanishing.png") });
    assertClean(seen);
    await context.close();
  });

  test("the ground grid and axes of a simulated camera's calibration over its snapshot", async () => {
    const { page, context, ...seen } = await openWizard(4);
    const canvas = page.locator("#calib-canvas");
    await until("the grid", async () => Number(await canvas.getAttribute("data-grid-lines")) > 0, 10000);
    assert.equal(await canvas.getAttribute("data-grid"), "active");
    const step = await canvas.getAttribute("data-grid-step");
    assert.ok(["1", "2", "5"].includes(step), `grid spacing ${step} m`);
    assert.match(await page.locator("#calib-grid-note").textContent(), new RegExp(`${step} m squares`));
    await canvas.screenshot({ path: path.join(artifacts, "calibrate-grid.png") });
    await page.click("#calib-grid");
    assert.equal(await canvas.getAttribute("data-grid-lines"), "0");
    assertClean(seen);
    await context.close();
  });

  test("the grid projects through the calibration's lens model (Tsai's, PETS 2009 View_001)", async () => {
    // The published PETS calibration (Tsai's radial distortion) given to camera 4, whose images
    // have the same size: the wizard's projection must be the engine's (campos project).
    const cal = path.join(fx.dir, "pets.json");
    execFileSync(bin, ["calibration", "import", "--tsai", path.join(repo, "tests/data/calib/pets2009/View_001.xml"), "--out", cal], { stdio: "ignore" });
    const pets = JSON.parse(readFileSync(cal, "utf8"));
    assert.equal(pets.distortion.model, "tsai");
    const applied = Date.now();
    assert.equal((await rest(fx.server, "PUT", "/api/v1/cameras/4/calibration", pets)).status, 201);
    await until("camera 4 restarted and streaming", async () => {
      const st = await rest(fx.server, "GET", "/api/v1/cameras/4/status");
      return st.status === 200 && st.json.state === "streaming" && Date.parse(st.json.since) >= applied - 1000;
    }, 60000);
    // Ground points and points 1.5 m up around the point the image centre sees.
    const [gx, gy] = groundAt(pets, 384, 400);
    const world = [];
    for (const dx of [-4, 0, 4]) for (const dy of [-4, 0, 4]) world.push([gx + dx, gy + dy, 0], [gx + dx, gy + dy, 1.5]);
    const engine = execFileSync(bin, ["project", "--calibration", cal, "--inverse"], { input: world.map((p) => p.join(",")).join("\n") + "\n" })
      .toString().trim().split("\n").map((l) => l.split(",").map(Number));
    const { page, context, ...seen } = await openWizard(4);
    await until("the PETS grid", async () => (await page.locator("#calib-active-version").getAttribute("data-version")) !== null &&
      Number(await page.locator("#calib-canvas").getAttribute("data-grid-lines")) > 0, 10000);
    let worst = 0;
    for (const [i, w] of world.entries()) {
      const mine = await page.evaluate(([x, y, z]) => window.campos.calibrate.project(x, y, z), w);
      worst = Math.max(worst, Math.hypot(mine[0] - engine[i][0], mine[1] - engine[i][1]));
    }
    assert.ok(worst < 0.01, `the wizard's projection is within ${worst} px of the engine's`);
    await page.locator("#calib-canvas").screenshot({ path: path.join(artifacts, "calibrate-grid-tsai.png") });
    assertClean(seen);
    await context.close();
  });
});
