// The site's map settings: a floor-plan image with its scale and one anchor point, and an optional
// geo-reference (the world origin's latitude and longitude and the bearing of +X) that puts the
// world frame on a street map. Saved in this browser (see site.ts). The street map's tiles are the
// server's (campos serve --map-tiles), shown here, not chosen: the page's Content-Security-Policy
// allows images from that host only. A viewer sees the settings and cannot change them.
import { canWrite, mapTiles } from "../session";
import { loadSite, saveSite, type SiteSettings } from "../site";
import { append, errorText, h, notify } from "../ui";
import type { View } from "./view";

export const siteView: View = (root) => {
  const site: SiteSettings = loadSite();
  const writable = canWrite();
  const num = (name: string, label: string, value: number | string, step = "any") =>
    h("label", { class: "inline" }, label, h("input", { type: "number", name, value: String(value), step, "data-field": name, style: "width:8em" }));
  const fp = site.floor_plan;
  const file = h("input", { type: "file", accept: "image/png,image/jpeg,image/svg+xml,image/webp", id: "site-plan-file" });
  const preview = h("img", { class: "snapshot", style: "max-height:16em;background:#fff", alt: "floor plan" });
  if (fp) preview.src = fp.image;
  let image: { url: string; width: number; height: number } | null = fp ? { url: fp.image, width: fp.width_px, height: fp.height_px } : null;
  file.addEventListener("change", () => {
    const f = file.files?.[0];
    if (!f) return;
    const reader = new FileReader();
    reader.onload = () => {
      const url = String(reader.result);
      const probe = new Image();
      probe.onload = () => {
        image = { url, width: probe.naturalWidth, height: probe.naturalHeight };
        preview.src = url;
      };
      probe.onerror = () => notify("That file is not an image the browser can read", "error");
      probe.src = url;
    };
    reader.readAsDataURL(f);
  });
  const planForm = h("form", { class: "card", id: "site-plan" },
    h("h2", { style: "margin-top:0" }, "Floor plan"),
    h("p", { class: "muted small" }, "An image drawn under the live map. Give its scale and one anchor: a pixel of the plan (from its top-left corner) and the world point in metres that it shows. The plan's rows run along world −Y."),
    file,
    h("div", { class: "toolbar" },
      num("metres_per_px", "Metres per pixel ", fp?.metres_per_px ?? 0.05),
      num("anchor_u", "Anchor pixel x ", fp?.anchor_px[0] ?? 0),
      num("anchor_v", "y ", fp?.anchor_px[1] ?? 0),
      num("anchor_x", "World X (m) ", fp?.anchor_world[0] ?? 0),
      num("anchor_y", "Y (m) ", fp?.anchor_world[1] ?? 0),
      num("opacity", "Opacity ", fp?.opacity ?? 0.6, "0.05")),
    preview,
    h("div", { class: "buttons" },
      h("button", { type: "submit", class: "primary" }, "Save floor plan"),
      h("button", { type: "button", onclick: () => { site.floor_plan = null; store("Floor plan removed"); preview.removeAttribute("src"); image = null; } }, "Remove")));
  planForm.addEventListener("submit", (ev) => {
    ev.preventDefault();
    if (!image) {
      notify("Choose an image first", "error");
      return;
    }
    const v = (n: string) => Number(planForm.querySelector<HTMLInputElement>(`[name="${n}"]`)!.value);
    const scale = v("metres_per_px");
    if (!(scale > 0) || !Number.isFinite(scale)) {
      notify("Metres per pixel must be a positive number", "error");
      return;
    }
    site.floor_plan = {
      image: image.url, width_px: image.width, height_px: image.height, metres_per_px: scale,
      anchor_px: [v("anchor_u"), v("anchor_v")], anchor_world: [v("anchor_x"), v("anchor_y")],
      opacity: Math.min(1, Math.max(0, v("opacity"))),
    };
    store("Floor plan saved");
  });

  const g = site.geo;
  const geoForm = h("form", { class: "card", id: "site-geo" },
    h("h2", { style: "margin-top:0" }, "Geo-reference"),
    h("p", { class: "muted small" }, "With one, the live map is a street map (when its tiles can be reached) with the targets on it. The world frame is a local tangent plane at the origin: accurate to centimetres over a campus."),
    h("label", { class: "inline" }, h("input", { type: "checkbox", name: "enabled", checked: g !== null }), "Geo-referenced"),
    h("div", { class: "toolbar" },
      num("lat", "Origin latitude ", g?.lat ?? 0),
      num("lon", "longitude ", g?.lon ?? 0),
      num("bearing", "Bearing of +X (° clockwise from north) ", g?.x_bearing_deg ?? 90)),
    h("p", { class: "small" }, "Street map tiles: ", h("code", { id: "site-tiles" }, mapTiles()),
      h("span", { class: "muted" }, " (set on the server: campos serve --map-tiles; the page loads map images from that host only)")),
    h("div", { class: "buttons" }, h("button", { type: "submit", class: "primary" }, "Save geo-reference")));
  geoForm.addEventListener("submit", (ev) => {
    ev.preventDefault();
    const q = (n: string) => geoForm.querySelector<HTMLInputElement>(`[name="${n}"]`)!;
    if (q("enabled").checked) {
      const lat = Number(q("lat").value), lon = Number(q("lon").value), bearing = Number(q("bearing").value);
      if (!(Math.abs(lat) <= 85) || !(Math.abs(lon) <= 180) || !Number.isFinite(bearing)) {
        notify("Latitude must be within ±85°, longitude within ±180°, and the bearing a number", "error");
        return;
      }
      site.geo = { lat, lon, x_bearing_deg: bearing };
    } else {
      site.geo = null;
    }
    store(site.geo ? "Geo-reference saved" : "Geo-reference off: the live map is a metric plane");
  });

  const store = (done: string) => {
    if (!writable) {
      notify("A viewer cannot change the site's settings", "error");
      return;
    }
    try {
      saveSite(site);
      notify(done);
    } catch (e) {
      notify(`Cannot save in this browser: ${errorText(e)} (a smaller plan image may fit)`, "error");
    }
  };

  if (!writable) {
    // Shown, not editable: every field and button off (and store() refuses).
    for (const form of [planForm, geoForm]) {
      for (const el of Array.from(form.querySelectorAll<HTMLInputElement | HTMLButtonElement>("input, button"))) el.disabled = true;
    }
  }
  append(root, h("div", { class: "page" }, h("h2", {}, "Site"),
    writable ? null : h("p", { class: "card read-only-note", id: "site-read-only" },
      "A viewer sees the site's settings and cannot change them: that needs an operator's token."),
    planForm, geoForm));
  return () => undefined;
};
