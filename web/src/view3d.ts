// The live 3-D view: world axes, floor grid (the world's z = 0 plane, z up, mm), the
// rig's camera frustums, markers with their IDs and fading trails, orbit controls.
// Frames only replace the newest state; drawing happens once per display refresh, so
// a burst of frames never queues work.
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import type { LiveFrame, Rig } from "./types";
import { idHue } from "./util";

const MAX_MARKERS = 1024;
const TRAIL_LENGTH = 90; // positions per marker (3 s at 30 frame sets/s)
const MARKER_RADIUS_MM = 10;

interface Trail {
  points: Float32Array; // TRAIL_LENGTH x 3, ring
  next: number;
  count: number;
  lastSequence: number;
}

export class View3d {
  private renderer: THREE.WebGLRenderer;
  private scene = new THREE.Scene();
  private camera: THREE.PerspectiveCamera;
  private controls: OrbitControls;
  private markers: THREE.InstancedMesh;
  private trails = new Map<number, Trail>();
  private trailGeometry = new THREE.BufferGeometry();
  private trailPositions: Float32Array;
  private trailColors: Float32Array;
  private trailLines: THREE.LineSegments;
  private labels = new Map<number, THREE.Sprite>();
  private labelGroup = new THREE.Group();
  private rigGroup = new THREE.Group();
  private frame: LiveFrame | null = null;
  private dirty = true;
  private frameTimes: number[] = [];
  showTrails = true;
  showLabels = true;

  constructor(private container: HTMLElement) {
    this.renderer = new THREE.WebGLRenderer({ antialias: true, powerPreference: "high-performance" });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.renderer.setClearColor(0x0b1220);
    container.appendChild(this.renderer.domElement);
    this.camera = new THREE.PerspectiveCamera(45, 1, 5, 20000);
    this.camera.up.set(0, 0, 1);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = true;
    this.controls.addEventListener("change", () => (this.dirty = true));
    this.resetView();

    this.scene.add(new THREE.AmbientLight(0xffffff, 0.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(500, -800, 1500);
    this.scene.add(sun);

    // Floor grid in the world's xy plane: 1 m square, 50 mm cells.
    const grid = new THREE.GridHelper(1000, 20, 0x334155, 0x1e293b);
    grid.rotation.x = Math.PI / 2;
    this.scene.add(grid);
    const axes = new THREE.AxesHelper(150); // x red, y green, z blue
    this.scene.add(axes);
    for (const [text, pos, color] of [
      ["x", new THREE.Vector3(170, 0, 0), "#f87171"],
      ["y", new THREE.Vector3(0, 170, 0), "#4ade80"],
      ["z", new THREE.Vector3(0, 0, 170), "#60a5fa"],
    ] as const) {
      const s = this.makeLabel(text, color, 34);
      s.position.copy(pos);
      this.scene.add(s);
    }

    const sphere = new THREE.SphereGeometry(MARKER_RADIUS_MM, 16, 12);
    const material = new THREE.MeshStandardMaterial({ roughness: 0.35, metalness: 0.1 });
    this.markers = new THREE.InstancedMesh(sphere, material, MAX_MARKERS);
    this.markers.count = 0;
    this.markers.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
    this.markers.frustumCulled = false;
    this.scene.add(this.markers);

    const maxVerts = MAX_MARKERS * (TRAIL_LENGTH - 1) * 2;
    this.trailPositions = new Float32Array(maxVerts * 3);
    this.trailColors = new Float32Array(maxVerts * 4);
    this.trailGeometry.setAttribute(
      "position",
      new THREE.BufferAttribute(this.trailPositions, 3).setUsage(THREE.DynamicDrawUsage),
    );
    this.trailGeometry.setAttribute(
      "color",
      new THREE.BufferAttribute(this.trailColors, 4).setUsage(THREE.DynamicDrawUsage),
    );
    this.trailGeometry.setDrawRange(0, 0);
    this.trailLines = new THREE.LineSegments(
      this.trailGeometry,
      new THREE.LineBasicMaterial({ vertexColors: true, transparent: true, depthWrite: false }),
    );
    this.trailLines.frustumCulled = false;
    this.scene.add(this.trailLines);
    this.scene.add(this.labelGroup);
    this.scene.add(this.rigGroup);

    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    const loop = () => {
      this.render();
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  resetView(): void {
    this.camera.position.set(900, -1300, 900);
    this.controls.target.set(0, 0, 0);
    this.controls.update();
    this.dirty = true;
  }

  setRig(rig: Rig): void {
    this.rigGroup.clear();
    for (const cam of rig.cameras) {
      const c = new THREE.Vector3(...cam.center_in_world);
      const depth = 220; // mm along each corner ray
      const corners = cam.corner_rays_in_world.map((r) =>
        c.clone().add(new THREE.Vector3(...r).multiplyScalar(depth)),
      );
      const pts: THREE.Vector3[] = [];
      for (let i = 0; i < 4; i++) pts.push(c, corners[i], corners[i], corners[(i + 1) % 4]);
      const g = new THREE.BufferGeometry().setFromPoints(pts);
      this.rigGroup.add(new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0xfbbf24 })));
      // The image's top edge marked, so the camera's roll reads at a glance.
      const top = new THREE.BufferGeometry().setFromPoints([
        corners[0].clone().lerp(corners[1], 0.35),
        corners[0].clone().lerp(corners[1], 0.5).add(
          corners[0].clone().sub(corners[3]).multiplyScalar(0.25),
        ),
        corners[0].clone().lerp(corners[1], 0.65),
      ]);
      this.rigGroup.add(new THREE.Line(top, new THREE.LineBasicMaterial({ color: 0xfbbf24 })));
      const body = new THREE.Mesh(
        new THREE.SphereGeometry(14, 12, 8),
        new THREE.MeshStandardMaterial({ color: 0xfbbf24, emissive: 0x4a3500 }),
      );
      body.position.copy(c);
      this.rigGroup.add(body);
      const label = this.makeLabel(`cam ${cam.id}`, "#fbbf24", 30);
      label.position.copy(c).add(new THREE.Vector3(0, 0, 40));
      this.rigGroup.add(label);
    }
    this.dirty = true;
  }

  set showFrustums(v: boolean) {
    this.rigGroup.visible = v;
    this.dirty = true;
  }

  // The newest frame; trails grow by one point per marker per new sequence.
  update(frame: LiveFrame): void {
    if (this.frame && frame.sequence === this.frame.sequence) return;
    if (this.frame && frame.sequence < this.frame.sequence) this.trails.clear(); // a new run
    this.frame = frame;
    const seen = new Set<number>();
    for (const m of frame.markers) {
      seen.add(m.id);
      let t = this.trails.get(m.id);
      if (!t) {
        t = { points: new Float32Array(TRAIL_LENGTH * 3), next: 0, count: 0, lastSequence: 0 };
        this.trails.set(m.id, t);
      }
      t.points.set(m.p, t.next * 3);
      t.next = (t.next + 1) % TRAIL_LENGTH;
      t.count = Math.min(t.count + 1, TRAIL_LENGTH);
      t.lastSequence = frame.sequence;
    }
    // Trails of markers gone for a while fade out by not growing; drop them after that.
    for (const [id, t] of this.trails) {
      if (!seen.has(id) && frame.sequence - t.lastSequence > TRAIL_LENGTH) this.trails.delete(id);
    }
    this.dirty = true;
  }

  // Display frames per second over the last second (for the status bar and tests).
  get fps(): number {
    const now = performance.now();
    while (this.frameTimes.length && now - this.frameTimes[0] > 1000) this.frameTimes.shift();
    return this.frameTimes.length;
  }

  // Markers drawn in the newest frame, and their IDs (for tests).
  get drawn(): { id: number; p: [number, number, number] }[] {
    return (this.frame?.markers ?? []).slice(0, MAX_MARKERS).map((m) => ({ id: m.id, p: m.p }));
  }

  private makeLabel(text: string, color: string, sizePx: number): THREE.Sprite {
    const canvas = document.createElement("canvas");
    const ctx = canvas.getContext("2d")!;
    ctx.font = `600 ${sizePx}px system-ui, sans-serif`;
    const w = Math.ceil(ctx.measureText(text).width) + 16;
    canvas.width = w;
    canvas.height = sizePx + 14;
    ctx.font = `600 ${sizePx}px system-ui, sans-serif`;
    ctx.fillStyle = "rgba(11,18,32,0.75)";
    ctx.beginPath();
    ctx.roundRect(0, 0, canvas.width, canvas.height, 8);
    ctx.fill();
    ctx.fillStyle = color;
    ctx.textBaseline = "middle";
    ctx.fillText(text, 8, canvas.height / 2 + 1);
    const tex = new THREE.CanvasTexture(canvas);
    tex.colorSpace = THREE.SRGBColorSpace;
    const s = new THREE.Sprite(new THREE.SpriteMaterial({ map: tex, depthTest: false }));
    const scale = 1.2; // mm per canvas pixel
    s.scale.set(canvas.width * scale, canvas.height * scale, 1);
    s.renderOrder = 10;
    return s;
  }

  private labelFor(id: number): THREE.Sprite {
    let s = this.labels.get(id);
    if (!s) {
      const c = new THREE.Color().setHSL(idHue(id), 0.8, 0.65);
      s = this.makeLabel(String(id), `#${c.getHexString()}`, 28);
      this.labels.set(id, s);
    }
    return s;
  }

  private resize(): void {
    const w = this.container.clientWidth, h = this.container.clientHeight;
    if (w === 0 || h === 0) return;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  private rebuild(): void {
    const markers = this.frame?.markers ?? [];
    const n = Math.min(markers.length, MAX_MARKERS);
    const m4 = new THREE.Matrix4();
    const color = new THREE.Color();
    this.labelGroup.clear();
    for (let i = 0; i < n; i++) {
      const m = markers[i];
      m4.makeTranslation(m.p[0], m.p[1], m.p[2]);
      this.markers.setMatrixAt(i, m4);
      color.setHSL(idHue(m.id), 0.8, m.predicted ? 0.35 : 0.6);
      this.markers.setColorAt(i, color);
      if (this.showLabels) {
        const s = this.labelFor(m.id);
        s.position.set(m.p[0], m.p[1], m.p[2] + 26);
        this.labelGroup.add(s);
      }
    }
    this.markers.count = n;
    this.markers.instanceMatrix.needsUpdate = true;
    if (this.markers.instanceColor) this.markers.instanceColor.needsUpdate = true;

    let v = 0;
    if (this.showTrails) {
      const bg = new THREE.Color(0x0b1220);
      for (const [id, t] of this.trails) {
        color.setHSL(idHue(id), 0.8, 0.6);
        // Oldest to newest: alpha rises from 0 to 0.9 (the fade).
        for (let k = 1; k < t.count; k++) {
          const a = (t.next - t.count + k - 1 + TRAIL_LENGTH) % TRAIL_LENGTH;
          const b = (a + 1) % TRAIL_LENGTH;
          for (const [idx, age] of [
            [a, k - 1],
            [b, k],
          ]) {
            this.trailPositions.set(t.points.subarray(idx * 3, idx * 3 + 3), v * 3);
            const alpha = (0.9 * age) / (t.count - 1);
            const c = bg.clone().lerp(color, 0.4 + 0.6 * alpha);
            this.trailColors.set([c.r, c.g, c.b, alpha], v * 4);
            v++;
          }
        }
        if (v >= this.trailPositions.length / 3 - TRAIL_LENGTH * 2) break;
      }
    }
    this.trailGeometry.setDrawRange(0, v);
    (this.trailGeometry.attributes.position as THREE.BufferAttribute).needsUpdate = true;
    (this.trailGeometry.attributes.color as THREE.BufferAttribute).needsUpdate = true;
  }

  private render(): void {
    this.controls.update();
    if (this.dirty) {
      this.rebuild();
      this.renderer.render(this.scene, this.camera);
      this.dirty = false;
    }
    this.frameTimes.push(performance.now());
  }
}
