// The camera form in headless Chromium against the real campos binary: a camera whose source is
// not there (a missing file, a simulator camera its scene lacks) is refused at the door, the url
// field is marked with the server's own words and nothing is stored; editing the field clears
// the mark; the edit form (PATCH) does the same. A camera's password never reaches the page: its
// url is shown masked, and the edit form keeps "***", which stands for the stored password.
// Screenshots go into CAMPOS_WEB_ARTIFACTS.
import path from "node:path";
import { describe, test } from "node:test";
import assert from "node:assert/strict";
import { artifacts, assertClean, openPage as open, rest, until, useCampos } from "./support.mjs";

describe("camera form", () => {
  const fx = useCampos("campos-web-form-", ["--workers", "1"]);

  // What the url field shows: whether it is marked, its outline, and the words beside it.
  const urlField = (page) => page.evaluate(() => {
    const input = document.querySelector('#camera-form [data-field="url"]');
    const note = document.getElementById(input.getAttribute("aria-describedby") ?? "");
    const style = getComputedStyle(input);
    return {
      invalid: input.getAttribute("aria-invalid"),
      outline: `${style.outlineStyle} ${style.outlineColor}`,
      note: note?.textContent ?? null,
      noteBesideField: note ? note.previousElementSibling === input : false,
      marks: document.querySelectorAll("#camera-form [aria-invalid]").length,
    };
  });

  const tryAdd = async (page, name, url) => {
    await page.fill('#camera-form [data-field="name"]', name);
    await page.fill('#camera-form [data-field="url"]', url);
    await page.click("#camera-save");
    await until("the url field marked", async () => (await urlField(page)).invalid === "true", 30000);
    return urlField(page);
  };

  test("adding a camera whose source is not there marks the url field with the server's words and stores nothing", async () => {
    const { page, context, ...seen } = await open(fx.browser, `${fx.server.url}/#/cameras`);
    await page.waitForSelector("#camera-rows");
    await page.click("#camera-add");

    const missing = await tryAdd(page, "Missing file", "file:///nonexistent.mp4");
    assert.equal(missing.note, "url file '/nonexistent.mp4' does not exist");
    assert.ok(missing.noteBesideField, "the message is beside the field");
    assert.equal(missing.outline, "solid rgb(179, 38, 30)");
    assert.equal(missing.marks, 1, "only the url field is marked");
    assert.match(await page.locator("#camera-form-error").textContent(), /correct the field marked in red/);
    await page.screenshot({ path: path.join(artifacts, "camera-form-missing-file.png"), fullPage: true });

    // Editing the field clears its mark.
    await page.locator('#camera-form [data-field="url"]').press("End");
    await page.keyboard.type("x");
    const edited = await urlField(page);
    assert.equal(edited.invalid, null);
    assert.equal(edited.note, null);
    assert.equal(edited.marks, 0);

    const cam9 = await tryAdd(page, "Camera nine", "sim://demo?camera=cam9");
    assert.equal(cam9.note, "url no camera 'cam9' in the scene 'demo' (cameras: cam1, cam2, cam3, cam4)");
    assert.equal(cam9.marks, 1);
    await page.screenshot({ path: path.join(artifacts, "camera-form-sim-cam9.png"), fullPage: true });

    const stored = await rest(fx.server, "GET", "/api/v1/cameras");
    assert.deepEqual(stored.json.cameras, [], "nothing is stored");
    assertClean(seen, [{ method: "POST", path: "/api/v1/cameras", status: 400 }]);
    await context.close();
  });

  test("editing a camera to a source that is not there is refused the same way and changes nothing", async () => {
    const created = await rest(fx.server, "POST", "/api/v1/cameras", { name: "Gate", url: "sim://demo?camera=cam1" });
    assert.equal(created.status, 201);
    const { page, context, ...seen } = await open(fx.browser, `${fx.server.url}/#/cameras`);
    await page.waitForSelector('#camera-rows tr:has-text("Gate")');
    await page.click('#camera-rows tr:has-text("Gate") [data-action="edit"]');
    await page.fill('#camera-form [data-field="url"]', "sim://demo?camera=cam9");
    await page.click("#camera-save");
    await until("the url field marked", async () => (await urlField(page)).invalid === "true", 30000);
    const field = await urlField(page);
    assert.equal(field.note, "url no camera 'cam9' in the scene 'demo' (cameras: cam1, cam2, cam3, cam4)");
    await page.screenshot({ path: path.join(artifacts, "camera-form-edit-cam9.png"), fullPage: true });
    const after = await rest(fx.server, "GET", `/api/v1/cameras/${created.json.id}`);
    assert.equal(after.json.url, "sim://demo?camera=cam1", "the stored camera is unchanged");
    assert.equal(after.json.updated_at, created.json.updated_at);
    assertClean(seen, [{ method: "PATCH", path: `/api/v1/cameras/${created.json.id}`, status: 400 }]);
    await context.close();
  });

  test("a camera's password never reaches the page: masked in the list, *** kept by the edit form with its hint, and saving unchanged keeps it", async () => {
    // Unreachable (nothing listens on port 9), so that its row shows the error FFmpeg made of it.
    const secret = `pw${Date.now().toString(36)}Qx`;
    const url = `rtsp://admin:${secret}%40z@127.0.0.1:9/x`;
    const masked = "rtsp://admin:***@127.0.0.1:9/x";
    const created = await rest(fx.server, "POST", "/api/v1/cameras", { name: "Door", url });
    assert.equal(created.status, 201);
    assert.equal(created.json.url, masked);
    const { page, context, ...seen } = await open(fx.browser, `${fx.server.url}/#/cameras`);
    const sent = [];
    page.on("request", (r) => { if (r.method() === "PATCH") sent.push(r.postDataJSON()); });
    const row = page.locator('#camera-rows tr:has-text("Door")');
    await row.waitFor();
    await until("the camera's error in its row", async () => (await row.locator(".err").count()) > 0, 60000);
    assert.equal(await row.locator(`[title="${masked}"]`).textContent(), masked);
    // Nowhere on the page: not in its text, its attributes, nor its inputs.
    const everything = async () => page.evaluate(() => document.documentElement.outerHTML +
      [...document.querySelectorAll("input")].map((i) => i.value).join("\n"));
    assert.ok(!(await everything()).includes(secret), "the password is not on the page");

    await row.locator('[data-action="edit"]').click();
    assert.equal(await page.inputValue('#camera-form [data-field="url"]'), masked);
    assert.equal(await page.locator("#camera-url-hint").textContent(), "*** keeps the stored password");
    const hintBelowField = await page.evaluate(() => {
      const input = document.querySelector('#camera-form [data-field="url"]').getBoundingClientRect();
      const hint = document.getElementById("camera-url-hint").getBoundingClientRect();
      return hint.top >= input.bottom - 1;
    });
    assert.ok(hintBelowField, "the hint is under the url field");
    assert.ok(!(await everything()).includes(secret), "nor in the edit form");
    await page.screenshot({ path: path.join(artifacts, "camera-form-masked-password.png"), fullPage: true });

    // Saved unchanged but for its description: the form sends the url with ***, and the server
    // keeps the password (it still shows one, and *** still stands for it).
    await page.fill('#camera-form [data-field="description"]', "front door");
    await page.click("#camera-save");
    await until("the form to close", async () => (await page.locator("#camera-form").count()) === 0, 30000);
    assert.equal(sent.length, 1);
    assert.equal(sent[0].url, masked, "the form sent the url as it was shown");
    const after = await rest(fx.server, "GET", `/api/v1/cameras/${created.json.id}`);
    assert.equal(after.json.url, masked);
    assert.equal(after.json.description, "front door");
    const again = await rest(fx.server, "PATCH", `/api/v1/cameras/${created.json.id}`, { url: "rtsp://admin:***@127.0.0.2:9/x" });
    assert.equal(again.status, 200, "a password is still stored for *** to keep");
    // The add form has no hint: a new camera has no password to keep.
    await page.click("#camera-add");
    assert.equal(await page.locator("#camera-url-hint").count(), 0);
    assertClean(seen);
    await context.close();
  });
});
