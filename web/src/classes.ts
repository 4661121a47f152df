// What a target is, as the API names it (`class` in the stream's targets and the stored tracks):
// a person or a road vehicle as the CNN detector names it, or "unknown" where the motion detector
// cannot tell. Here: each class's colour and name, and a view's class filter, which is its legend
// too (a checkbox a class with its colour, kept in localStorage like the views' other settings).
import { append, h } from "./ui";

export const OBJECT_CLASSES = ["person", "bicycle", "car", "motorcycle", "bus", "truck", "unknown"] as const;
export type ObjectClass = (typeof OBJECT_CLASSES)[number];

// The ring around a target's dot: one colour a class, apart from the ids' hues by being drawn as a
// thick ring; unknown keeps the plain white edge the dots always had.
const COLOURS: Record<ObjectClass, string> = {
  person: "#1f5fbf",
  bicycle: "#00897b",
  car: "#e65100",
  motorcycle: "#8e24aa",
  bus: "#c2185b",
  truck: "#5d4037",
  unknown: "#ffffff",
};
const LABELS: Record<ObjectClass, string> = {
  person: "person", bicycle: "bicycle", car: "car", motorcycle: "motorcycle", bus: "bus", truck: "truck",
  unknown: "unknown (motion only)",
};

// The class of a target or track as the server sent it; anything else (an older server, data
// stored before classes were) is unknown.
export function classOf(item: { class?: unknown }): ObjectClass {
  const c = item.class;
  return typeof c === "string" && (OBJECT_CLASSES as readonly string[]).includes(c) ? (c as ObjectClass) : "unknown";
}

export function classColour(cls: ObjectClass): string {
  return COLOURS[cls];
}

// A dot's edge for its class: Leaflet path options (a thick coloured ring; a thin white one for unknown).
export function classRing(cls: ObjectClass): { color: string; weight: number } {
  return cls === "unknown" ? { color: COLOURS.unknown, weight: 1.5 } : { color: COLOURS[cls], weight: 3.5 };
}

// A small chip with the class's ring colour and its name, for lists.
export function classChip(cls: ObjectClass): HTMLElement {
  return h("span", { class: `class-chip class-${cls}`, "data-class": cls, title: LABELS[cls] },
    h("span", { class: "class-ring", style: `border-color:${COLOURS[cls]}` }), cls);
}

// The classes a view shows, and its legend: one checkbox a class beside its ring colour, all on at
// first. The choice is kept in localStorage under `storageKey` (the classes left out, so that a
// class added later shows).
export class ClassFilter {
  readonly el: HTMLElement;
  private readonly boxes = new Map<ObjectClass, HTMLInputElement>();
  private hidden: Set<ObjectClass>;

  constructor(private readonly storageKey: string, idPrefix: string, onChange: () => void) {
    this.hidden = ClassFilter.read(storageKey);
    this.el = h("fieldset", { class: "class-filter", id: `${idPrefix}-classes` },
      h("legend", {}, "Classes (ring colour): untick to hide"));
    for (const cls of OBJECT_CLASSES) {
      const box = h("input", { type: "checkbox", "data-class": cls, id: `${idPrefix}-class-${cls}`, checked: !this.hidden.has(cls) });
      box.addEventListener("change", () => {
        if (box.checked) this.hidden.delete(cls);
        else this.hidden.add(cls);
        try {
          localStorage.setItem(this.storageKey, JSON.stringify([...this.hidden]));
        } catch { /* private mode: the choice lasts the page */ }
        onChange();
      });
      this.boxes.set(cls, box);
      append(this.el, h("label", { class: "inline small", "data-class": cls }, box, " ",
        h("span", { class: "class-ring", style: `border-color:${COLOURS[cls]}` }), " ", LABELS[cls]));
    }
  }

  shows(cls: ObjectClass): boolean {
    return !this.hidden.has(cls);
  }

  // Every class is shown: no filter to apply.
  get all(): boolean {
    return this.hidden.size === 0;
  }

  // The classes shown, in the order of OBJECT_CLASSES (for the API's class= filter).
  get shown(): ObjectClass[] {
    return OBJECT_CLASSES.filter((c) => !this.hidden.has(c));
  }

  private static read(key: string): Set<ObjectClass> {
    try {
      const saved = JSON.parse(localStorage.getItem(key) ?? "[]");
      if (Array.isArray(saved)) return new Set(saved.filter((c): c is ObjectClass => (OBJECT_CLASSES as readonly string[]).includes(c)));
    } catch { /* not ours: start with every class */ }
    return new Set();
  }
}
