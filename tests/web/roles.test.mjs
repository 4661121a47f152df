// The dashboard and its role, in headless Chromium against the real campos binary serving its demo
// site with an operator's token (--api-token) and a viewer's (--viewer-token): the top bar says
// the role; a viewer's live map works and no write control is shown (the cameras' add, edit,
// enable and delete, the calibration wizard, the site's settings), and a write tried through the
// page's own API client is refused (403) and changes nothing; an operator sees every control.
// The street map's tiles come from the host campos serve --map-tiles names (here a small tile
// server of this test on loopback), which the page's Content-Security-Policy allows, and from no
// other. Screenshots go to CAMPOS_WEB_ARTIFACTS.
import { createServer } from "node:http";
import path from "node:path";
import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { artifacts, assertClean, openPage, rest, until, useCampos } from "./support.mjs";

const OPERATOR = "operator-t0ken";
const VIEWER = "viewer-t0ken";

// A tile server: every /{z}/{x}/{y}.svg is a square with its address written on it.
function startTiles() {
  return new Promise((resolve) => {
    const asked = [];
    const server = createServer((req, res) => {
      const m = /^\/(\d+)\/(\d+)\/(\d+)\.svg$/.exec(req.url ?? "");
      if (!m) {
        res.writeHead(404).end();
        return;
      }
      asked.push(req.url);
      res.writeHead(200, { "Content-Type": "image/svg+xml", "Cache-Control": "no-store" });
      res.end(`<svg xmlns="http://www.w3.org/2000/svg" width="256" height="256"><rect width="256" height="256" fill="#e8efe0" stroke="#9ab"/>` +
        `<text x="8" y="20" font-size="14" fill="#567">${m[1]}/${m[2]}/${m[3]}</text></svg>`);
    });
    server.listen(0, "127.0.0.1", () => resolve({ server, asked, origin: `http://127.0.0.1:${server.address().port}` }));
  });
}

// What a role can see of the write controls, on the page as it is now.
const writeControls = (page) => page.evaluate(() => ({
  add: document.querySelectorAll("#camera-add").length,
  actions: [...document.querySelectorAll("#camera-rows [data-action]")].map((e) => e.dataset.action),
}));

describe("the dashboard's roles", () => {
  let tiles;
  before(async () => { tiles = await startTiles(); });
  after(() => tiles?.server.close());
  const fx = useCampos("campos-web-roles-", () => ["--demo", "true", "--demo-video", "none", "--workers", "2",
    "--api-token", OPERATOR, "--viewer-token", VIEWER, "--map-tiles", `${tiles.origin}/{z}/{x}/{y}.svg`]);
  const cameraOne = async () => (await rest(fx.server, "GET", "/api/v1/cameras/1", undefined, OPERATOR)).json;

  test("the session names each token's role", async () => {
    const none = await rest(fx.server, "GET", "/api/v1/session");
    assert.equal(none.status, 401);
    const viewer = await rest(fx.server, "GET", "/api/v1/session", undefined, VIEWER);
    assert.equal(viewer.status, 200);
    assert.equal(viewer.json.role, "viewer");
    assert.equal(viewer.json.token_required, true);
    assert.equal(viewer.json.map_tiles, `${tiles.origin}/{z}/{x}/{y}.svg`);
    const operator = await rest(fx.server, "GET", "/api/v1/session", undefined, OPERATOR);
    assert.equal(operator.json.role, "operator");
  });

  test("a viewer sees the live map and the cameras, and no control that changes them", async () => {
    const seen = await openPage(fx.browser, `${fx.server.url}/#/live`, { token: VIEWER });
    const { page, context } = seen;
    await until("the role in the top bar", async () => (await page.locator("#role").textContent()) === "viewer", 30000);
    await until("the stream to open", () => page.evaluate(() => window.campos.stream.status === "open"), 30000);
    await until("targets drawn", async () => (await page.locator("#live-map .target-dot").count()) > 0, 60000);
    await page.screenshot({ path: path.join(artifacts, "roles-viewer-live.png") });

    await page.evaluate(() => { location.hash = "#/cameras"; });
    await until("the demo's cameras listed", async () => (await page.locator("#camera-rows tr[data-camera-id]").count()) >= 4, 30000);
    const controls = await writeControls(page);
    assert.deepEqual(controls, { add: 0, actions: controls.actions.filter((a) => a === "live") });
    assert.ok(controls.actions.length >= 4, "each camera keeps its Live button");
    await page.screenshot({ path: path.join(artifacts, "roles-viewer-cameras.png"), fullPage: true });

    // The wizard, opened by its address, says why it does nothing, and asks nothing of the server.
    await page.evaluate(() => { location.hash = "#/calibrate/1"; });
    await page.waitForSelector("#calib-read-only");
    assert.equal(await page.locator("#calib-canvas, #calib-solve, #calib-apply").count(), 0);
    await page.screenshot({ path: path.join(artifacts, "roles-viewer-calibrate.png") });

    // The site's settings show and cannot be changed.
    await page.evaluate(() => { location.hash = "#/site"; });
    await page.waitForSelector("#site-read-only");
    const enabled = await page.locator("#site-plan input:enabled, #site-plan button:enabled, #site-geo input:enabled, #site-geo button:enabled").count();
    assert.equal(enabled, 0);
    assert.equal(await page.locator("#site-tiles").textContent(), `${tiles.origin}/{z}/{x}/{y}.svg`);
    await page.screenshot({ path: path.join(artifacts, "roles-viewer-site.png") });

    // A write tried anyway, through the page's own client with the viewer's token: refused.
    const before = await cameraOne();
    const status = await page.evaluate(() => window.campos.api.send("PATCH", "/api/v1/cameras/1", { enabled: false }).then(() => 200, (e) => e.status));
    assert.equal(status, 403);
    assert.deepEqual(await cameraOne(), before);
    assertClean(seen, [{ method: "PATCH", path: "/api/v1/cameras/1", status: 403 }]);
    await context.close();
  });

  test("an operator sees every control", async () => {
    const seen = await openPage(fx.browser, `${fx.server.url}/#/cameras`, { token: OPERATOR });
    const { page, context } = seen;
    await until("the demo's cameras listed", async () => (await page.locator("#camera-rows tr[data-camera-id]").count()) >= 4, 30000);
    assert.equal(await page.locator("#role").textContent(), "operator");
    const controls = await writeControls(page);
    const rows = await page.locator("#camera-rows tr[data-camera-id]").count();
    assert.equal(controls.add, 1);
    for (const action of ["live", "calibrate", "edit", "toggle", "delete"]) {
      assert.equal(controls.actions.filter((a) => a === action).length, rows, action);
    }
    await page.screenshot({ path: path.join(artifacts, "roles-operator-cameras.png"), fullPage: true });
    await page.evaluate(() => { location.hash = "#/calibrate/1"; });
    await page.waitForSelector("#calib-canvas");
    assert.equal(await page.locator("#calib-read-only").count(), 0);
    await page.evaluate(() => { location.hash = "#/site"; });
    await page.waitForSelector("#site-geo");
    assert.equal(await page.locator("#site-read-only").count(), 0);
    assert.equal(await page.locator("#site-geo button[type=submit]:enabled").count(), 1);
    assertClean(seen);
    await context.close();
  });

  test("without a token the dashboard asks for one, and the token's role shows", async () => {
    const seen = await openPage(fx.browser, `${fx.server.url}/#/cameras`);
    const { page, context } = seen;
    await page.waitForSelector('.dialog-form input[name="token"]', { timeout: 30000 });
    assert.equal(await page.locator("#role").isHidden(), true);
    await page.fill('.dialog-form input[name="token"]', VIEWER);
    await page.click('.dialog-form button[type="submit"]');
    await until("the role in the top bar", async () => (await page.locator("#role").textContent()) === "viewer", 30000);
    await until("the demo's cameras listed", async () => (await page.locator("#camera-rows tr[data-camera-id]").count()) >= 4, 30000);
    assert.equal((await writeControls(page)).add, 0);
    // The token travels in a header: the page keeps no cookie.
    assert.deepEqual(await context.cookies(), []);
    assert.equal(await page.evaluate(() => document.cookie), "");
    // Before the token, the session (and what else the page asked for) was refused with a 401,
    // and so was the stream's upgrade (Chromium's console says so in its own words): nothing else.
    const unauthorized = seen.refused.filter((r) => r.status === 401);
    assert.ok(unauthorized.some((r) => r.url.endsWith("/api/v1/session")));
    const upgrade = /^WebSocket connection to '.*\/api\/v1\/stream' failed: HTTP Authentication failed/;
    assert.ok(seen.problems.some((p) => upgrade.test(p.text)));
    assertClean({ ...seen, problems: seen.problems.filter((p) => !upgrade.test(p.text)) },
      [...new Map(unauthorized.map((r) => [new URL(r.url).pathname, r])).values()]
        .map((r) => ({ method: r.method, path: new URL(r.url).pathname, status: 401 })));
    await context.close();
  });

  test("the street map's tiles come from the configured host, and no other host's are shown", async () => {
    const seen = await openPage(fx.browser, `${fx.server.url}/#/live`, { token: VIEWER });
    const { page, context } = seen;
    assert.match(seen.policy, new RegExp(`(^|; )img-src 'self' data: blob: ${tiles.origin.replace(/[.]/g, "\\.")}(;|$)`));
    // A geo-reference kept in this browser turns the live map into a street map.
    await page.evaluate(() => localStorage.setItem("campos.site", JSON.stringify({ floor_plan: null, geo: { lat: 52.52, lon: 13.405, x_bearing_deg: 80 } })));
    await page.reload();
    await until("tiles drawn", async () => (await page.locator("#live-map img.leaflet-tile-loaded").count()) > 0, 30000);
    assert.ok(tiles.asked.length > 0);
    const sources = await page.locator("#live-map img.leaflet-tile").evaluateAll((imgs) => imgs.map((i) => i.src));
    assert.ok(sources.every((s) => s.startsWith(`${tiles.origin}/`)), JSON.stringify(sources.slice(0, 3)));
    await until("the stream to open", () => page.evaluate(() => window.campos.stream.status === "open"), 30000);
    await page.screenshot({ path: path.join(artifacts, "roles-street-map.png") });
    assertClean(seen);
    // The same tile server under another name is another host: refused, and reported.
    await page.evaluate((other) => {
      const img = document.createElement("img");
      img.src = `${other}/1/0/0.svg`;
      document.body.appendChild(img);
    }, tiles.origin.replace("127.0.0.1", "localhost"));
    await until("the violation reported", () => seen.problems.some((p) => p.kind === "csp" && p.directive === "img-src"), 10000, 100);
    await context.close();
  });
});
