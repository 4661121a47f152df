// Small DOM helpers: the dashboard has no framework.

type Child = Node | string | number | null | undefined | false;
type Attrs = Record<string, string | number | boolean | EventListener | null | undefined>;

// h("button", {class: "x", onclick: f}, "Save"): an element with attributes, listeners and children.
// A `style` is set through the CSSOM (element.style), never as a style="" attribute: the page's
// Content-Security-Policy (style-src 'self') refuses style attributes, not the CSSOM.
export function h<K extends keyof HTMLElementTagNameMap>(tag: K, attrs: Attrs = {}, ...children: Child[]): HTMLElementTagNameMap[K] {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs)) {
    if (value === null || value === undefined || value === false) continue;
    if (key.startsWith("on") && typeof value === "function") {
      el.addEventListener(key.slice(2), value as EventListener);
    } else if (key === "style") {
      el.style.cssText = String(value);
    } else if (value === true) {
      el.setAttribute(key, "");
    } else {
      el.setAttribute(key, String(value));
    }
  }
  append(el, ...children);
  return el;
}

export function append(el: Node, ...children: Child[]): void {
  for (const c of children) {
    if (c === null || c === undefined || c === false) continue;
    el.appendChild(typeof c === "string" || typeof c === "number" ? document.createTextNode(String(c)) : c);
  }
}

export function clear(el: Element): void {
  while (el.firstChild) el.removeChild(el.firstChild);
}

// A message at the top of the page: errors stay until closed, others for a few seconds.
export function notify(text: string, kind: "info" | "error" = "info"): void {
  const box = document.getElementById("notices");
  if (!box) return;
  const note = h("div", { class: `notice ${kind}`, role: kind === "error" ? "alert" : "status" }, text);
  const close = h("button", { class: "close", title: "Close", "aria-label": "Close", onclick: () => note.remove() }, "×");
  note.appendChild(close);
  box.appendChild(note);
  if (kind === "info") setTimeout(() => note.remove(), 4000);
}

export function errorText(e: unknown): string {
  return e instanceof Error ? e.message : String(e);
}

export function formatTime(ms: number): string {
  const d = new Date(ms);
  return d.toLocaleTimeString([], { hour12: false }) + "." + String(d.getMilliseconds()).padStart(3, "0").slice(0, 1);
}

export function stateColour(state: string): string {
  switch (state) {
    case "streaming": return "#2e9e44";
    case "connecting": case "reconnecting": case "stalled": return "#d99a00";
    case "failed": return "#c62828";
    default: return "#7a8290";  // disabled, unknown
  }
}

// A colour per id, stable and well spread.
export function idColour(id: number): string {
  const hue = (id * 137.508) % 360;
  return `hsl(${hue.toFixed(0)}, 70%, 45%)`;
}

// A modal dialog with a form; resolves to the form's values, or null when cancelled.
export function prompt(title: string, fields: { name: string; label: string; type?: string; value?: string }[], submit = "OK"): Promise<Record<string, string> | null> {
  return new Promise((resolve) => {
    const form = h("form", { class: "dialog-form" });
    append(form, h("h2", {}, title));
    for (const f of fields) {
      append(form, h("label", {}, f.label, h("input", { name: f.name, type: f.type ?? "text", value: f.value ?? "", "data-field": f.name })));
    }
    const cancel = h("button", { type: "button" }, "Cancel");
    append(form, h("div", { class: "buttons" }, h("button", { type: "submit", class: "primary" }, submit), cancel));
    const backdrop = h("div", { class: "backdrop" }, form);
    document.body.appendChild(backdrop);
    const first = form.querySelector("input");
    first?.focus();
    const done = (v: Record<string, string> | null) => {
      backdrop.remove();
      resolve(v);
    };
    cancel.addEventListener("click", () => done(null));
    form.addEventListener("submit", (ev) => {
      ev.preventDefault();
      const values: Record<string, string> = {};
      for (const input of Array.from(form.querySelectorAll("input"))) values[input.name] = input.value;
      done(values);
    });
  });
}
