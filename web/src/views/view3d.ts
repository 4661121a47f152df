// The 3-D view: the world frame (metres, Z up) with a metric ground grid and the world axes, every
// calibrated camera as a frustum coloured by its state (and optionally its ground footprint), and
// the live targets as upright cylinders ringed at their foot in their class's colour, with their
// trajectory of the last seconds on the ground, and a class filter as on the live map.
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { cameraCache, cameraChangeWatcher } from "../cameras_cache";
import { classChip, classColour, ClassFilter, classOf, type ObjectClass } from "../classes";
import { cameraCentre, frustumCorners, groundFootprint } from "../geometry";
import { stream, type TrailPoint } from "../stream";
import type { Calibration, CameraState, StreamTarget } from "../types";
import { append, clear, errorText, formatTime, h, idColour, notify, stateColour } from "../ui";
import type { View } from "./view";

const FRUSTUM_DEPTH_M = 2;        // how far along its axis a camera's pyramid is drawn
const TARGET_RADIUS_M = 0.25;
const RING_INNER_M = 0.32, RING_OUTER_M = 0.5;  // the class ring on the ground around a target's foot
const RING_LIFT_M = 0.015;
const CLASSES_KEY = "campos.view3d.classes";
const DEFAULT_HEIGHT_M = 1.7;     // a target's height when the stream gives none
const TRAIL_LIFT_M = 0.02;        // trails sit this far above the ground, clear of the grid
const FOOTPRINT_LIFT_M = 0.01;
const GRID_MARGIN_M = 5;
const GRID_DEFAULT_HALF_M = 20;   // 40 x 40 m around the origin when no camera is calibrated
const GRID_LIMIT_M = 200;         // the grid never reaches further than this from the origin
const FOOTPRINT_RANGE_M = 50;
const FOCUS_RANGE_M = 20;         // the initial view frames the ground this close to the cameras
const FOV_DEG = 50;
const BACKGROUND = 0xe9eef4;
const GROUND = 0xfbfcfd;

// One calibrated camera, as the scene draws it.
export interface SceneCamera { id: number; name: string; state: CameraState; calibration: Calibration }

// The ground rectangle the grid covers, metres, its edges on multiples of 5 m.
interface Bounds { minX: number; minY: number; maxX: number; maxY: number }

// The three.js objects of one live target, reused from one positions message to the next.
interface TargetObjects {
  group: THREE.Group;
  body: THREE.Mesh<THREE.CylinderGeometry, THREE.MeshLambertMaterial>;
  ring: THREE.Mesh<THREE.RingGeometry, THREE.MeshBasicMaterial>;  // in the class's colour
  cls: ObjectClass;
  trail: THREE.Line<THREE.BufferGeometry, THREE.LineBasicMaterial>;
  label: THREE.Sprite | null;
  colour: THREE.Color;
  capacity: number;  // points the trail's buffers hold
}

// Disposes a material and the texture it shows, if any.
function disposeMaterial(m: THREE.Material | THREE.Material[]): void {
  for (const one of Array.isArray(m) ? m : [m]) {
    const map = (one as THREE.Material & { map?: THREE.Texture | null }).map;
    if (map) map.dispose();
    one.dispose();
  }
}

// Disposes every geometry and material under root, except the shared geometries in keep (and the
// sprites' geometry, which three.js shares between all sprites).
function disposeTree(root: THREE.Object3D, keep: ReadonlySet<THREE.BufferGeometry> = new Set()): void {
  root.traverse((o) => {
    if (o instanceof THREE.Mesh || o instanceof THREE.Line || o instanceof THREE.Points) {
      if (!keep.has(o.geometry)) o.geometry.dispose();
      disposeMaterial(o.material);
    } else if (o instanceof THREE.Sprite) {
      disposeMaterial(o.material);
    }
  });
}

// Removes every child of group, disposing them.
function emptyGroup(group: THREE.Group, keep?: ReadonlySet<THREE.BufferGeometry>): void {
  for (const child of [...group.children]) {
    group.remove(child);
    disposeTree(child, keep);
  }
}

// A text label that keeps its size on screen: a sprite showing a canvas, anchored at its bottom
// centre; `size` is its height as a fraction of the view's height (about), or null without a 2-D
// canvas.
function makeLabel(text: string, colour: string, size = 0.026): THREE.Sprite | null {
  const canvas = document.createElement("canvas");
  const ctx = canvas.getContext("2d");
  if (!ctx) return null;
  const px = 40;
  const font = `600 ${px}px system-ui, "DejaVu Sans", sans-serif`;
  ctx.font = font;
  const pad = Math.round(px * 0.3);
  canvas.width = Math.ceil(ctx.measureText(text).width) + 2 * pad;
  canvas.height = Math.ceil(px * 1.35);
  ctx.font = font;  // resizing the canvas reset it
  ctx.fillStyle = "rgba(255, 255, 255, 0.85)";
  ctx.beginPath();
  ctx.roundRect(0, 0, canvas.width, canvas.height, pad);
  ctx.fill();
  ctx.fillStyle = colour;
  ctx.textBaseline = "middle";
  ctx.fillText(text, pad, canvas.height / 2 + 1);
  const texture = new THREE.CanvasTexture(canvas);
  texture.colorSpace = THREE.SRGBColorSpace;
  texture.generateMipmaps = false;
  texture.minFilter = THREE.LinearFilter;
  const material = new THREE.SpriteMaterial({ map: texture, sizeAttenuation: false, depthTest: false, depthWrite: false, transparent: true });
  const sprite = new THREE.Sprite(material);
  sprite.center.set(0.5, 0);
  sprite.scale.set((size * canvas.width) / canvas.height, size, 1);
  sprite.renderOrder = 10;
  return sprite;
}

// Whether two rectangles are the same.
function sameBounds(a: Bounds, b: Bounds): boolean {
  return a.minX === b.minX && a.minY === b.minY && a.maxX === b.maxX && a.maxY === b.maxY;
}

// Line segments between consecutive pairs of points, in one colour.
function segments(points: number[], colour: THREE.ColorRepresentation, opacity = 1): THREE.LineSegments<THREE.BufferGeometry, THREE.LineBasicMaterial> {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.Float32BufferAttribute(points, 3));
  const material = new THREE.LineBasicMaterial({ color: colour, transparent: opacity < 1, opacity });
  return new THREE.LineSegments(geometry, material);
}

// A colour from a CSS string (hex or hsl(...)).
function cssColour(css: string): THREE.Color {
  return new THREE.Color().setStyle(css);
}

// The scene and everything in it: the renderer, its camera and controls, the animation loop.
class Scene3d {
  readonly canvas: HTMLCanvasElement;
  private readonly scene = new THREE.Scene();
  private readonly camera = new THREE.PerspectiveCamera(FOV_DEG, 1, 0.05, 5000);
  private readonly controls: OrbitControls;
  private readonly ground = new THREE.Group();     // plane, grid
  private readonly axes = new THREE.Group();
  private readonly frusta = new THREE.Group();
  private readonly footprints = new THREE.Group();
  private readonly targetGroup = new THREE.Group();
  private readonly targets = new Map<number, TargetObjects>();
  private readonly cylinder: THREE.CylinderGeometry;  // shared by every target, 1 m tall, base at 0
  private readonly ring: THREE.RingGeometry;          // shared by every target, flat on z = 0
  private readonly shared: Set<THREE.BufferGeometry>;
  private readonly resize: ResizeObserver;
  private readonly background = new THREE.Color(BACKGROUND);
  private bounds: Bounds = { minX: -GRID_DEFAULT_HALF_M, minY: -GRID_DEFAULT_HALF_M, maxX: GRID_DEFAULT_HALF_M, maxY: GRID_DEFAULT_HALF_M };
  private focus: Bounds = { ...this.bounds };  // what the initial view frames
  private groundZ = 0;
  private frame = 0;
  private dirty = true;
  private userMoved = false;
  private contextLost = false;

  // Builds the scene into host; `renderer` is the caller's, created where its failure is caught.
  constructor(private readonly renderer: THREE.WebGLRenderer, private readonly host: HTMLElement, private readonly onContext: (lost: boolean) => void) {
    this.canvas = renderer.domElement;
    this.canvas.id = "view3d-canvas";
    this.canvas.setAttribute("aria-label", "3-D view of the cameras and targets, metres");
    renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    renderer.setClearColor(this.background);
    host.appendChild(this.canvas);

    this.camera.up.set(0, 0, 1);  // before the controls, which orbit about camera.up
    this.scene.background = this.background;
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8f99, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(30, -40, 60);
    this.scene.add(sun);
    this.scene.add(this.ground, this.axes, this.footprints, this.frusta, this.targetGroup);

    this.cylinder = new THREE.CylinderGeometry(TARGET_RADIUS_M, TARGET_RADIUS_M, 1, 24);
    this.cylinder.rotateX(Math.PI / 2);     // its axis along Z
    this.cylinder.translate(0, 0, 0.5);     // standing on z = 0
    this.ring = new THREE.RingGeometry(RING_INNER_M, RING_OUTER_M, 32);  // in the XY plane already
    this.shared = new Set([this.cylinder, this.ring]);

    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.enableDamping = true;
    this.controls.dampingFactor = 0.1;
    this.controls.screenSpacePanning = false;  // pan along the ground
    this.controls.maxPolarAngle = Math.PI / 2 - 0.02;  // stay above the ground
    this.controls.minDistance = 1;
    this.controls.maxDistance = 1500;
    this.controls.addEventListener("start", this.onStart);

    this.canvas.addEventListener("webglcontextlost", this.onLost);
    this.canvas.addEventListener("webglcontextrestored", this.onRestored);

    this.drawGround();
    this.drawAxes();
    this.resetView();
    this.resize = new ResizeObserver(() => this.fit());
    this.resize.observe(host);
    this.fit();
    this.frame = requestAnimationFrame(this.tick);
  }

  // The user took the view: camera loads no longer move it.
  private readonly onStart = (): void => {
    this.userMoved = true;
  };

  // The GPU context went (driver reset, too many contexts): wait for it to come back.
  private readonly onLost = (ev: Event): void => {
    ev.preventDefault();
    this.contextLost = true;
    this.onContext(true);
  };

  // The context is back: three.js re-uploads what it needs on the next render.
  private readonly onRestored = (): void => {
    this.contextLost = false;
    this.dirty = true;
    this.onContext(false);
  };

  // One animation frame: the controls' damping, and a render when anything changed.
  private readonly tick = (): void => {
    this.frame = requestAnimationFrame(this.tick);
    const moved = this.controls.update();
    if ((moved || this.dirty) && !this.contextLost) {
      this.dirty = false;
      this.renderer.render(this.scene, this.camera);
    }
  };

  // Matches the drawing buffer and the camera's aspect to the host's size.
  private fit(): void {
    const w = Math.max(1, this.host.clientWidth), hgt = Math.max(1, this.host.clientHeight);
    this.renderer.setSize(w, hgt, false);
    this.camera.aspect = w / hgt;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  // Looks at the middle of the cameras' near ground (the grid when none) from the south-east,
  // high enough to see all of it.
  resetView(): void {
    const b = this.focus;
    const centre = new THREE.Vector3((b.minX + b.maxX) / 2, (b.minY + b.maxY) / 2, this.groundZ);
    const size = Math.max(b.maxX - b.minX, b.maxY - b.minY);
    const distance = (0.55 * size) / Math.tan(THREE.MathUtils.degToRad(FOV_DEG / 2));
    const dir = new THREE.Vector3(0.75, -0.75, 0.8).normalize();
    this.camera.position.copy(centre).addScaledVector(dir, distance);
    this.controls.target.copy(centre);
    this.controls.update();
    this.userMoved = false;
    this.dirty = true;
  }

  // The ground plane and its grid over the current bounds: 1 m minor and 5 m major lines.
  private drawGround(): void {
    emptyGroup(this.ground);
    const { minX, minY, maxX, maxY } = this.bounds;
    const z = this.groundZ;
    const plane = new THREE.Mesh(new THREE.PlaneGeometry(maxX - minX, maxY - minY),
      new THREE.MeshBasicMaterial({ color: GROUND, side: THREE.DoubleSide, polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1 }));
    plane.position.set((minX + maxX) / 2, (minY + maxY) / 2, z);
    const minor: number[] = [], major: number[] = [];
    for (let x = minX; x <= maxX; x++) (x % 5 === 0 ? major : minor).push(x, minY, z, x, maxY, z);
    for (let y = minY; y <= maxY; y++) (y % 5 === 0 ? major : minor).push(minX, y, z, maxX, y, z);
    const minorLines = segments(minor, 0xdfe3e9);
    const majorLines = segments(major, 0xa9b2bf);
    majorLines.renderOrder = 1;
    this.ground.add(plane, minorLines, majorLines);
    this.dirty = true;
  }

  // The world axes at the origin, 1 m long: X red, Y green, Z blue, each labelled at its tip.
  private drawAxes(): void {
    const z = this.groundZ + 0.005;
    const axes: [string, string, THREE.Vector3][] = [
      ["X", "#d32f2f", new THREE.Vector3(1, 0, 0)],
      ["Y", "#2e9e44", new THREE.Vector3(0, 1, 0)],
      ["Z", "#1f5fd6", new THREE.Vector3(0, 0, 1)],
    ];
    for (const [name, colour, dir] of axes) {
      const line = segments([0, 0, z, dir.x, dir.y, z + dir.z], colour);
      line.material.depthTest = false;
      line.renderOrder = 5;
      this.axes.add(line);
      const label = makeLabel(name, colour, 0.024);
      if (label) {
        label.position.set(dir.x * 1.1, dir.y * 1.1, z + dir.z * 1.1);
        this.axes.add(label);
      }
    }
    this.dirty = true;
  }

  // Redraws the cameras (frusta, labels, footprints), and the grid over what they see.
  setCameras(cameras: SceneCamera[]): void {
    emptyGroup(this.frusta);
    emptyGroup(this.footprints);
    const xs: number[] = [0], ys: number[] = [0];
    const fx: number[] = [], fy: number[] = [];
    const grounds: number[] = [];
    for (const cam of cameras) {
      const cal = cam.calibration;
      const colour = stateColour(cam.state);
      const g = cal.ground_z_m ?? 0;
      grounds.push(g);
      const C = cameraCentre(cal);
      const k = frustumCorners(cal, FRUSTUM_DEPTH_M);
      const pts: number[] = [];
      for (let i = 0; i < 4; i++) pts.push(...C, ...k[i]);
      for (let i = 0; i < 4; i++) pts.push(...k[i], ...k[(i + 1) % 4]);
      // A small triangle on the top edge shows which way is up in the image.
      const lerp = (a: number[], b: number[], f: number) => a.map((v, j) => v + (b[j] - v) * f);
      const up = k[0].map((v, j) => v - k[3][j]);
      const mid = lerp(k[0], k[1], 0.5);
      const tip = mid.map((v, j) => v + up[j] * 0.25);
      pts.push(...lerp(k[0], k[1], 0.35), ...tip, ...tip, ...lerp(k[0], k[1], 0.65));
      const frustum = new THREE.Group();
      frustum.name = `camera-${cam.id}`;
      frustum.add(segments(pts, colour));
      // A faint plumb line from the centre to the ground, to read the camera's height.
      frustum.add(segments([...C, C[0], C[1], g], colour, 0.35));
      const label = makeLabel(cam.name, "#1d2430", 0.026);
      if (label) {
        label.position.set(C[0], C[1], C[2] + 0.15);
        frustum.add(label);
      }
      this.frusta.add(frustum);
      xs.push(C[0]);
      ys.push(C[1]);
      fx.push(C[0]);
      fy.push(C[1]);
      for (const [x, y] of groundFootprint(cal, FOCUS_RANGE_M)) {
        fx.push(x);
        fy.push(y);
      }

      const fp = groundFootprint(cal, FOOTPRINT_RANGE_M);
      if (fp.length >= 3) {
        const geometry = new THREE.BufferGeometry().setFromPoints(fp.map(([x, y]) => new THREE.Vector3(x, y, g + FOOTPRINT_LIFT_M)));
        this.footprints.add(new THREE.LineLoop(geometry, new THREE.LineBasicMaterial({ color: colour, transparent: true, opacity: 0.8 })));
        for (const [x, y] of fp) {
          xs.push(x);
          ys.push(y);
        }
      }
    }
    const groundZ = grounds.length > 0 ? grounds.reduce((a, b) => a + b, 0) / grounds.length : 0;
    const clamp = (v: number) => Math.max(-GRID_LIMIT_M, Math.min(GRID_LIMIT_M, v));
    const bounds: Bounds = cameras.length === 0
      ? { minX: -GRID_DEFAULT_HALF_M, minY: -GRID_DEFAULT_HALF_M, maxX: GRID_DEFAULT_HALF_M, maxY: GRID_DEFAULT_HALF_M }
      : {
          minX: clamp(Math.floor((Math.min(...xs) - GRID_MARGIN_M) / 5) * 5),
          minY: clamp(Math.floor((Math.min(...ys) - GRID_MARGIN_M) / 5) * 5),
          maxX: clamp(Math.ceil((Math.max(...xs) + GRID_MARGIN_M) / 5) * 5),
          maxY: clamp(Math.ceil((Math.max(...ys) + GRID_MARGIN_M) / 5) * 5),
        };
    const focus: Bounds = fx.length === 0 ? { ...bounds } : {
      minX: Math.min(...fx), minY: Math.min(...fy), maxX: Math.max(...fx), maxY: Math.max(...fy),
    };
    const zMoved = groundZ !== this.groundZ;
    if (zMoved || !sameBounds(bounds, this.bounds)) {
      this.bounds = bounds;
      this.groundZ = groundZ;
      this.drawGround();
      if (zMoved) {
        emptyGroup(this.axes);
        this.drawAxes();
      }
    }
    if (!sameBounds(focus, this.focus)) {
      this.focus = focus;
      if (!this.userMoved) this.resetView();
    }
    this.dirty = true;
  }

  // Shows or hides the cameras' ground footprints.
  setFootprints(visible: boolean): void {
    this.footprints.visible = visible;
    this.dirty = true;
  }

  // The live targets and their trails; objects are kept by id and dropped when a target leaves.
  setTargets(targets: StreamTarget[], trails: ReadonlyMap<number, TrailPoint[]>): void {
    const seen = new Set<number>();
    for (const t of targets) {
      seen.add(t.id);
      let o = this.targets.get(t.id);
      if (!o) o = this.addTarget(t.id);
      const cls = classOf(t);
      if (cls !== o.cls) {  // a track's class is a vote, and can change
        o.cls = cls;
        o.ring.material.color.set(cssColour(classColour(cls)));
        o.ring.visible = cls !== "unknown";  // no class, no ring (as the map's plain white edge)
      }
      const height = t.height ?? DEFAULT_HEIGHT_M;
      o.body.position.set(t.x, t.y, this.groundZ);
      o.ring.position.set(t.x, t.y, this.groundZ + RING_LIFT_M);
      o.body.scale.set(1, 1, height);
      o.label?.position.set(t.x, t.y, this.groundZ + height + 0.1);
      this.updateTrail(o, trails.get(t.id) ?? []);
    }
    for (const [id, o] of this.targets) {
      if (seen.has(id)) continue;
      this.targetGroup.remove(o.group);
      disposeTree(o.group, this.shared);
      this.targets.delete(id);
    }
    this.dirty = true;
  }

  // The objects of a new target: its cylinder, its class ring, its trail and its id.
  private addTarget(id: number): TargetObjects {
    const css = idColour(id);
    const colour = cssColour(css);
    const group = new THREE.Group();
    group.name = `target-${id}`;
    const body = new THREE.Mesh(this.cylinder, new THREE.MeshLambertMaterial({ color: colour }));
    const ring = new THREE.Mesh(this.ring, new THREE.MeshBasicMaterial({ color: cssColour(classColour("unknown")), side: THREE.DoubleSide }));
    ring.name = "class-ring";
    ring.visible = false;
    const trail = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ vertexColors: true }));
    trail.frustumCulled = false;  // its bounds change with every message
    const label = makeLabel(String(id), css, 0.024);
    group.add(body, ring, trail);
    if (label) group.add(label);
    this.targetGroup.add(group);
    const o: TargetObjects = { group, body, ring, cls: "unknown", trail, label, colour, capacity: 0 };
    this.targets.set(id, o);
    return o;
  }

  // Refills a trail's buffers (grown when too small), older points fading into the background.
  private updateTrail(o: TargetObjects, trail: TrailPoint[]): void {
    const n = trail.length;
    let geometry = o.trail.geometry;
    if (n > o.capacity) {
      const capacity = Math.max(64, 2 ** Math.ceil(Math.log2(n)));
      geometry.dispose();
      geometry = new THREE.BufferGeometry();
      geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(capacity * 3), 3).setUsage(THREE.DynamicDrawUsage));
      geometry.setAttribute("color", new THREE.BufferAttribute(new Float32Array(capacity * 3), 3).setUsage(THREE.DynamicDrawUsage));
      o.trail.geometry = geometry;
      o.capacity = capacity;
    }
    if (n === 0) {
      geometry.setDrawRange(0, 0);
      return;
    }
    const pos = geometry.getAttribute("position") as THREE.BufferAttribute;
    const col = geometry.getAttribute("color") as THREE.BufferAttribute;
    const c = new THREE.Color();
    const z = this.groundZ + TRAIL_LIFT_M;
    for (let i = 0; i < n; i++) {
      pos.setXYZ(i, trail[i].x, trail[i].y, z);
      c.copy(this.background).lerp(o.colour, 0.15 + (0.85 * (i + 1)) / n);
      col.setXYZ(i, c.r, c.g, c.b);
    }
    pos.needsUpdate = true;
    col.needsUpdate = true;
    geometry.setDrawRange(0, n);
  }

  // Each drawn target's class and its ring's colour (#rrggbb), by id: what the tests read.
  get rings(): { id: number; cls: ObjectClass; colour: string; ringShown: boolean }[] {
    return [...this.targets].map(([id, o]) => ({ id, cls: o.cls, colour: `#${o.ring.material.color.getHexString(THREE.SRGBColorSpace)}`, ringShown: o.ring.visible }));
  }

  // Number of camera frusta drawn.
  get frustumCount(): number {
    return this.frusta.children.length;
  }

  // Stops the loop and releases the GPU: geometries, materials, textures, the context.
  dispose(): void {
    cancelAnimationFrame(this.frame);
    this.resize.disconnect();
    this.controls.removeEventListener("start", this.onStart);
    this.controls.dispose();
    this.canvas.removeEventListener("webglcontextlost", this.onLost);
    this.canvas.removeEventListener("webglcontextrestored", this.onRestored);
    this.targets.clear();
    disposeTree(this.scene, this.shared);
    this.scene.clear();
    this.cylinder.dispose();
    this.renderer.dispose();
    this.renderer.forceContextLoss();  // browsers allow only a few live contexts
    this.canvas.remove();
  }
}

// The route #/3d: the scene on the left, the counts, options and camera states on the right.
export const view3d: View = (root) => {
  const sceneEl = h("div", { class: "scene", id: "view3d-scene" });
  // Unticking a class hides its targets here; kept per browser, apart from the live map's choice.
  const classFilter = new ClassFilter(CLASSES_KEY, "view3d", () => drawTargets());
  const count = h("span", { id: "view3d-count" }, "0");
  const clock = h("span", { class: "muted", id: "view3d-clock" }, "");
  const footprintBox = h("input", { type: "checkbox", id: "view3d-footprints", checked: true });
  const resetButton = h("button", { type: "button", id: "view3d-reset" }, "Reset view");
  const targetList = h("ul", { class: "target-list", id: "view3d-targets" });
  const hiddenCount = h("span", { class: "muted small", id: "view3d-hidden" }, "");
  const cameraList = h("ul", { class: "camera-states", id: "view3d-cameras" });
  const side = h("aside", { class: "side" },
    h("h2", {}, "Targets ", count, " ", hiddenCount, " ", clock),
    targetList,
    classFilter.el,
    h("div", { class: "toolbar" },
      h("label", { class: "inline" }, footprintBox, "Footprints"),
      resetButton),
    h("h2", {}, "Cameras"),
    cameraList,
    h("p", { class: "muted small" }, "Metres, world Z up; grid lines every 1 m, darker every 5 m. Pyramids: the cameras (2 m deep, coloured by state). ",
      "Cylinders: the targets at their height, ringed in their class's colour; lines: their last 10 s. Drag to orbit, right-drag to pan, wheel to zoom."));
  const container = h("div", { class: "split view3d", id: "view3d", "data-targets": "0", "data-cameras": "0" }, sceneEl, side);
  append(root, container);

  let scene: Scene3d | null = null;
  let notice: HTMLElement | null = null;
  // Shows (or, with null, removes) a message over the scene.
  const showNotice = (text: string | null, id = "view3d-notice") => {
    notice?.remove();
    notice = text === null ? null : h("div", { class: "view3d-message", id, role: "alert" }, text);
    if (notice) sceneEl.appendChild(notice);
  };
  try {
    const renderer = new THREE.WebGLRenderer({ antialias: true, powerPreference: "low-power" });
    scene = new Scene3d(renderer, sceneEl, (lost) => showNotice(lost ? "The 3-D view lost its GPU context; waiting for it to come back…" : null));
  } catch (e) {
    scene = null;
    showNotice(`The 3-D view needs WebGL, which this browser cannot provide: ${errorText(e)} ` +
      "Enable hardware acceleration (or WebGL) in the browser, or use the live map.", "view3d-error");
    footprintBox.disabled = true;
    resetButton.disabled = true;
  }

  let alive = true;
  // Redraws the frusta and the camera list from the cache and the stream's states.
  const drawCameras = () => {
    if (!alive) return;
    clear(cameraList);
    const drawn: SceneCamera[] = [];
    for (const cam of cameraCache.cameras) {
      const live = stream.cameras.get(cam.id);
      const state: CameraState = live?.state ?? (cam.enabled ? "connecting" : "disabled");
      const colour = stateColour(state);
      const cal = cameraCache.calibrations.get(cam.id);
      if (cal) drawn.push({ id: cam.id, name: cam.name, state, calibration: cal });
      append(cameraList, h("li", { "data-camera-id": cam.id },
        h("span", { class: "dot", style: `background:${colour}` }), " ", cam.name, " ",
        h("span", { class: `state ${state}` }, state),
        cal ? null : h("span", { class: "muted small" }, " not calibrated"),
        live?.error ? h("div", { class: "err small" }, live.error) : null));
    }
    if (cameraCache.cameras.length === 0) append(cameraList, h("li", { class: "muted" }, "No cameras."));
    if (scene) {
      scene.setCameras(drawn);
      container.dataset.cameras = String(scene.frustumCount);
    } else {
      container.dataset.cameras = "0";
    }
  };

  // Moves the targets of the classes shown and their trails, and updates the counts.
  const drawTargets = () => {
    const targets = stream.targets.filter((t) => classFilter.shows(classOf(t)));
    scene?.setTargets(targets, stream.trails);
    clear(targetList);
    for (const t of targets) {
      const cls = classOf(t);
      append(targetList, h("li", { "data-target-id": t.id, "data-class": cls },
        h("span", { class: "dot", style: `background:${idColour(t.id)}` }), " ",
        h("b", {}, `#${t.id}`), " ", classChip(cls), ` (${t.x.toFixed(1)}, ${t.y.toFixed(1)}) m`,
        h("span", { class: "muted small" }, t.height !== null ? ` ${t.height.toFixed(2)} m tall` : "")));
    }
    count.textContent = String(targets.length);
    const hidden = stream.targets.length - targets.length;
    hiddenCount.textContent = hidden > 0 ? `(${hidden} of classes not shown)` : "";
    clock.textContent = stream.lastTime ? formatTime(stream.lastTime) : "";
    container.dataset.targets = String(targets.length);
    container.dataset.rings = JSON.stringify(scene?.rings ?? []);
  };

  const camerasChanged = cameraChangeWatcher(drawCameras, (e) => alive && notify(errorText(e), "error"));
  // Every stream message: the targets, and the cameras when a state changed.
  const onMessage = () => {
    drawTargets();
    camerasChanged();
  };

  // The footprints checkbox.
  const onFootprints = () => scene?.setFootprints(footprintBox.checked);
  // The reset button.
  const onReset = () => scene?.resetView();
  footprintBox.addEventListener("change", onFootprints);
  resetButton.addEventListener("click", onReset);

  const unsubscribe = stream.subscribe(onMessage);
  cameraCache.refresh().then(drawCameras, (e) => alive && notify(`Cannot read the cameras: ${errorText(e)}`, "error"));
  drawCameras();
  drawTargets();

  return () => {
    alive = false;
    unsubscribe();
    footprintBox.removeEventListener("change", onFootprints);
    resetButton.removeEventListener("click", onReset);
    scene?.dispose();
    scene = null;
  };
};
