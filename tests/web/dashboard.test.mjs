// End-to-end tests of the dashboard (web/) in headless Chromium against the real campos binary
// serving its demo site of simulated cameras. Each view is photographed into CAMPOS_WEB_ARTIFACTS.
// What the tests share is in support.mjs.
import path from "node:path";
import { describe, test } from "node:test";
import assert from "node:assert/strict";
import { artifacts, assertClean, groundAt, openPage as open, project, rest, stopCampos, until, useCampos } from "./support.mjs";

describe("dashboard", () => {
  const fx = useCampos("campos-web-", ["--demo", "true", "--demo-video", "none", "--workers", "2"]);

  const openPage = (hash, size) => open(fx.browser, `${fx.server.url}/${hash}`, size);

  test("the live map loads with no console errors, and targets appear and move", async () => {
    const { page, context, ...seen } = await openPage("#/live");
    await page.waitForSelector("#live-map .leaflet-pane", { state: "attached" });
    await until("the stream to open", () => page.evaluate(() => window.campos.stream.status === "open"), 30000);
    // Targets on the map, then one of them, later, somewhere else (the demo's people walk at
    // about 1.3 m/s). Any of them: fusion ends a short-lived track now and then.
    const first = await until("a target on the map", () => page.evaluate(() => {
      const t = window.campos.stream.targets;
      return t.length > 0 ? t.map((x) => ({ id: x.id, x: x.x, y: x.y })) : null;
    }));
    const moved = await until("a target to move", () => page.evaluate((earlier) => {
      for (const f of earlier) {
        const t = window.campos.stream.targets.find((x) => x.id === f.id);
        if (t && Math.hypot(t.x - f.x, t.y - f.y) > 0.5) return { id: t.id, x: t.x, y: t.y };
      }
      return null;
    }, first), 60000);
    assert.ok(moved);
    await until("the dots drawn", async () => (await page.locator(".target-dot").count()) > 0);
    assert.ok(Number(await page.locator("#target-count").textContent()) > 0);
    // The demo's four cameras are calibrated: their footprints and states are listed.
    await until("the camera list", async () => (await page.locator("#live-cameras li").count()) >= 4);
    // A server without tokens: the top bar says anyone may change everything.
    assert.equal(await page.locator("#role").textContent(), "open");
    await page.screenshot({ path: path.join(artifacts, "live.png") });
    assertClean(seen);
    await context.close();
  });

  // The page's policy, from the server's headers, holds in the browser: what it forbids is
  // refused and reported (so that every test's assertClean fails on a violation), and the
  // dashboard's own styles, set through the CSSOM, are not refused.
  test("the page runs under its Content-Security-Policy, and a violation is reported", async () => {
    const res = await fetch(`${fx.server.url}/`);
    const policy = res.headers.get("content-security-policy");
    assert.match(policy, /(^|; )script-src 'self'(;|$)/);
    assert.match(policy, /(^|; )style-src 'self'(;|$)/);
    assert.match(policy, /(^|; )img-src 'self' data: blob: https:\/\/tile\.openstreetmap\.org(;|$)/);
    assert.match(policy, /(^|; )frame-ancestors 'none'(;|$)/);
    assert.equal(res.headers.get("x-frame-options"), "DENY");
    const seen = await openPage("#/live");
    const { page, context } = seen;
    assert.equal(seen.policy, policy);
    await until("the camera list", async () => (await page.locator("#live-cameras li .dot").count()) >= 4, 30000);
    // The colour dots' backgrounds come through h()'s style, the CSSOM: applied, and not refused.
    const dot = await page.locator("#live-cameras li .dot").first().evaluate((e) => getComputedStyle(e).backgroundColor);
    assert.notEqual(dot, "rgba(0, 0, 0, 0)");
    assert.deepEqual(seen.problems, []);

    // An inline script, an inline handler, a string evaluated as code (a string timer: code that
    // page.evaluate runs itself is exempt from the policy, what it schedules is not), a style
    // attribute and an image from another host.
    await page.evaluate(() => {
      const script = document.createElement("script");
      script.textContent = "window.inlineRan = true;";
      document.body.appendChild(script);
      const button = document.createElement("button");
      button.setAttribute("onclick", "window.handlerRan = true");
      document.body.appendChild(button);
      button.click();
      setTimeout("window.evalRan = true", 0);
      const styled = document.createElement("div");
      styled.id = "styled-by-attribute";
      styled.setAttribute("style", "width: 123px");
      document.body.appendChild(styled);
      const img = document.createElement("img");
      img.src = "https://tiles.elsewhere.invalid/1/2/3.png";
      document.body.appendChild(img);
    });
    const violations = await until("the five violations reported", () => {
      const v = seen.problems.filter((p) => p.kind === "csp");
      const d = new Set(v.map((p) => p.directive));
      return ["script-src-elem", "script-src-attr", "script-src", "style-src-attr", "img-src"].every((x) => d.has(x)) ? v : null;
    }, 10000, 100);
    assert.ok(violations.some((p) => p.directive === "script-src" && p.blocked === "eval"));
    assert.ok(violations.some((p) => p.directive === "img-src" && p.blocked.startsWith("https://tiles.elsewhere.invalid/")));
    assert.ok(violations.every((p) => p.disposition === "enforce"));
    // Refused, not only reported: none of it took effect.
    assert.deepEqual(await page.evaluate(() => ({
      inline: window.inlineRan ?? false, handler: window.handlerRan ?? false, evaluated: window.evalRan ?? false,
      styled: document.getElementById("styled-by-attribute").getBoundingClientRect().width === 123,
    })), { inline: false, handler: false, evaluated: false, styled: false });
    assert.throws(() => assertClean(seen), /style-src-attr/);
    await context.close();
  });

  test("another site cannot frame the dashboard", async () => {
    const context = await fx.browser.newContext();
    const page = await context.newPage();
    const refusals = [];
    page.on("console", (m) => { if (/frame-ancestors/.test(m.text())) refusals.push(m.text()); });
    await page.setContent(`<iframe id="f" src="${fx.server.url}/#/live" width="600" height="400"></iframe>`);
    await until("the framing refused", () => refusals.length > 0, 10000, 100);
    // The frame holds the browser's error page, never the dashboard.
    const frame = page.frames().find((f) => f !== page.mainFrame());
    assert.ok(frame);
    assert.ok(!frame.url().startsWith(fx.server.url), frame.url());
    assert.equal(await frame.locator("#view").count(), 0);
    await context.close();
  });

  test("a camera added through the UI shows its live picture", async () => {
    const { page, context, ...seen } = await openPage("#/cameras");
    await page.click("#camera-add");
    await page.fill('#camera-form [data-field="name"]', "Entrance (UI)");
    await page.fill('#camera-form [data-field="url"]', "sim://demo?camera=cam2");
    await page.click("#camera-save");
    await page.waitForSelector('#camera-rows tr:has-text("Entrance (UI)")');
    const list = await rest(fx.server, "GET", "/api/v1/cameras");
    const added = list.json.cameras.find((c) => c.name === "Entrance (UI)");
    assert.ok(added, "the camera is stored");
    assert.equal(added.url, "sim://demo?camera=cam2");
    // The new camera's live picture (its MJPEG) opens enlarged by itself and fills in once it
    // streams; its thumbnail joins the grid.
    await page.waitForSelector(`#live-view-card[data-camera-id="${added.id}"]`);
    await page.waitForSelector('#live-view-image[data-loaded="true"]', { timeout: 90000 });
    const size = await page.evaluate(() => {
      const img = document.getElementById("live-view-image");
      return [img.naturalWidth, img.naturalHeight];
    });
    assert.deepEqual(size, [768, 576]);
    assert.match(await page.locator("#live-view-image").getAttribute("src"), new RegExp(`/cameras/${added.id}/live\\.mjpeg\\?`));
    await page.waitForSelector(`#camera-grid .camera-tile[data-camera-id="${added.id}"] img[data-loaded="true"]`, { timeout: 90000 });
    // A bad URL is refused with the server's words, and nothing is added.
    await page.click("#camera-add");
    await page.fill('#camera-form [data-field="name"]', "Broken");
    await page.fill('#camera-form [data-field="url"]', "gopher://nowhere");
    await page.click("#camera-save");
    await until("the form's error", async () => ((await page.locator("#camera-form-error").textContent()) ?? "").length > 0);
    const after = await rest(fx.server, "GET", "/api/v1/cameras");
    assert.equal(after.json.cameras.length, list.json.cameras.length);
    await page.screenshot({ path: path.join(artifacts, "cameras.png"), fullPage: true });
    assertClean(seen, [{ method: "POST", path: "/api/v1/cameras", status: 400 }]);
    await context.close();
  });

  test("the calibration wizard solves from control points and applies", async () => {
    const before = await rest(fx.server, "GET", "/api/v1/cameras/1/calibration");
    assert.equal(before.status, 200);
    const truth = before.json.calibration;
    const { width, height } = truth.image_size;
    // Six ground points, spread over the lower two thirds of the image, at centimetre coordinates.
    const pixels = [[0.2, 0.55], [0.8, 0.55], [0.15, 0.9], [0.85, 0.9], [0.5, 0.7], [0.35, 0.8]];
    const points = pixels.map(([fu, fv]) => {
      const w = groundAt(truth, fu * width, fv * height).map((c) => Math.round(c * 100) / 100);
      return { world: w, pixel: project(truth, w) };
    });
    const { page, context, ...seen } = await openPage("#/calibrate/1");
    await page.click('[data-method="points"]');
    const canvas = page.locator("#calib-canvas");
    await until("the snapshot on the canvas", async () => (await canvas.evaluate((c) => c.width)) === width, 90000);
    // Start from no points (the wizard may have pre-filled the previous inputs).
    while ((await page.locator("tr[data-point-index] button").count()) > 0) {
      await page.locator("tr[data-point-index] button").first().click();
    }
    for (const [i, p] of points.entries()) {
      const box = await canvas.boundingBox();
      const x = box.x + ((p.pixel[0] + 0.5) * box.width) / width;
      const y = box.y + ((p.pixel[1] + 0.5) * box.height) / height;
      await page.mouse.click(x, y);
      const row = page.locator(`tr[data-point-index="${i}"]`);
      await row.waitFor();
      await row.locator('[data-field="x"]').fill(String(p.world[0]));
      await row.locator('[data-field="y"]').fill(String(p.world[1]));
      await row.locator('[data-field="z"]').fill("0");
    }
    // Typed metres put the points on the map beside the snapshot too.
    await until("the typed points on the map", async () => (await page.locator("#calib-map").getAttribute("data-points")) === String(points.length), 10000);
    await page.click("#calib-solve");
    const rms = Number(await until("the quality report", () => page.locator("#calib-report").getAttribute("data-rms-px"), 30000));
    assert.ok(rms < 2.0, `reprojection rms ${rms} px (clicks on a scaled canvas are within a pixel)`);
    await page.screenshot({ path: path.join(artifacts, "calibrate.png"), fullPage: true });
    await page.click("#calib-apply");
    await page.waitForSelector("#calib-applied");
    const now = await rest(fx.server, "GET", "/api/v1/cameras/1/calibration");
    assert.equal(now.json.method, "points");
    assert.ok(now.json.version > before.json.version);
    // The solved camera sits where the true one is, to a few centimetres.
    const c0 = before.json.calibration.camera_centre_m, c1 = now.json.calibration.camera_centre_m;
    assert.ok(Math.hypot(c0[0] - c1[0], c0[1] - c1[1], c0[2] - c1[2]) < 0.3, `camera centre moved ${JSON.stringify([c0, c1])}`);
    assertClean(seen);
    await context.close();
  });

  test("the history view replays a stored track", async () => {
    const stored = await until("a stored track of 20 points", async () => {
      const r = await rest(fx.server, "GET", "/api/v1/tracks?limit=1000");
      return r.json.tracks.find((t) => t.point_count >= 20) ?? null;
    }, 120000, 1000);
    const { page, context, ...seen } = await openPage("#/history");
    await page.click("#history-load");
    await until("the loaded tracks", async () => Number(await page.locator("#history-summary").getAttribute("data-tracks")) > 0, 60000);
    // Move the slider into the stored track's life: it is drawn there.
    const mid = (Date.parse(stored.start) + Date.parse(stored.last)) / 2;
    // The slider runs in ms from the window's start (data-from on the summary).
    const from = Number(await page.locator("#history-summary").getAttribute("data-from"));
    const offset = mid - from;
    const max = Number(await page.locator("#history-slider").getAttribute("max"));
    assert.ok(offset >= 0 && offset <= max, `the track (at ${mid}) lies in the loaded window (${from} + ${max} ms)`);
    await page.locator("#history-slider").evaluate((el, v) => {
      el.value = String(v);
      el.dispatchEvent(new Event("input", { bubbles: true }));
    }, offset);
    await until("a target at the slider's time", async () => Number(await page.locator("#history-count").textContent()) > 0, 10000);
    await page.screenshot({ path: path.join(artifacts, "history.png") });
    assertClean(seen);
    await context.close();
  });

  test("the 3-D view draws the cameras and the live targets", async () => {
    const { page, context, ...seen } = await openPage("#/3d");
    await until("the frusta", async () => Number(await page.locator("#view3d").getAttribute("data-cameras")) >= 4, 30000);
    assert.equal(await page.locator("#view3d-error").count(), 0);
    await until("targets in 3-D", async () => Number(await page.locator("#view3d").getAttribute("data-targets")) > 0, 60000);
    await page.waitForTimeout(500);
    await page.screenshot({ path: path.join(artifacts, "3d.png") });
    assertClean(seen);
    await context.close();
  });
});

describe("dashboard against a server with a token", () => {
  const fx = useCampos("campos-web-token-", ["--api-token", "s3cret-token"]);

  test("asks for the token, then streams; says so when the server goes away", async () => {
    const context = await fx.browser.newContext();
    const page = await context.newPage();
    await page.goto(`${fx.server.url}/#/live`);
    await page.waitForSelector('.dialog-form input[name="token"]', { timeout: 30000 });
    await page.fill('.dialog-form input[name="token"]', "s3cret-token");
    await page.click('.dialog-form button[type="submit"]');
    await until("the stream to open", () => page.evaluate(() => window.campos.stream.status === "open"), 30000);
    assert.equal(await page.locator("#connection").textContent(), "live");
    // The token given is the operator's (--api-token): the top bar says so.
    await until("the role in the top bar", async () => (await page.locator("#role").textContent()) === "operator", 30000);
    await page.screenshot({ path: path.join(artifacts, "token.png") });
    await stopCampos(fx.server);
    await until("the indicator to say the stream is down", async () =>
      (await page.locator("#connection").getAttribute("class"))?.includes("down"), 30000);
    await page.screenshot({ path: path.join(artifacts, "unreachable.png") });
    await context.close();
  });
});
