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
const MIN_MARKER_PX = 11;

const MAX_ID_DIGITS = 6;
const GLYPH_PX = 15;

// Marker IDs as point sprites of single digits cut from a 10-glyph atlas, shifted in
// screen space beside their marker: a crowd of IDs costs one draw call.
class LabelLayer {
  readonly points: THREE.Points;
  private geometry = new THREE.BufferGeometry();
  private positions: Float32Array;
  private digits: Float32Array;
  private slots: Float32Array;
  private colors: Float32Array;
  private material: THREE.ShaderMaterial;

  constructor(private capacity: number) {
    this.positions = new Float32Array(capacity * 3);
    this.digits = new Float32Array(capacity);
    this.slots = new Float32Array(capacity);
    this.colors = new Float32Array(capacity * 3);
    const attr = (a: Float32Array, n: number) =>
      new THREE.BufferAttribute(a, n).setUsage(THREE.DynamicDrawUsage);
    this.geometry.setAttribute("position", attr(this.positions, 3));
    this.geometry.setAttribute("digit", attr(this.digits, 1));
    this.geometry.setAttribute("slot", attr(this.slots, 1));
    this.geometry.setAttribute("color", attr(this.colors, 3));
    this.geometry.setDrawRange(0, 0);
    const atlas = document.createElement("canvas");
    atlas.width = 320;
    atlas.height = 32;
    const ctx = atlas.getContext("2d")!;
    ctx.font = "700 26px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    ctx.lineJoin = "round";
    for (let d = 0; d < 10; d++) {
      // A dark outline keeps a light digit readable over grid, trails and markers.
      ctx.lineWidth = 6;
      ctx.strokeStyle = "#000";
      ctx.strokeText(String(d), d * 32 + 16, 17);
      ctx.fillStyle = "#fff";
      ctx.fillText(String(d), d * 32 + 16, 17);
    }
    const tex = new THREE.CanvasTexture(atlas);
    tex.minFilter = THREE.LinearFilter;
    tex.generateMipmaps = false;
    this.material = new THREE.ShaderMaterial({
      uniforms: {
        atlas: { value: tex },
        viewport: { value: new THREE.Vector2(1, 1) },
        glyphPx: { value: GLYPH_PX },
      },
      transparent: true,
      depthTest: false,
      depthWrite: false,
      vertexShader: `
        uniform vec2 viewport;
        uniform float glyphPx;
        attribute float digit;
        attribute float slot;
        attribute vec3 color;
        varying float vDigit;
        varying vec3 vColor;
        void main() {
          vDigit = digit;
          vColor = color;
          vec4 clip = projectionMatrix * modelViewMatrix * vec4(position, 1.0);
          vec2 offsetPx = vec2(glyphPx * (0.9 + 0.62 * slot), glyphPx * 0.9);
          clip.xy += offsetPx * 2.0 / viewport * clip.w;
          gl_Position = clip;
          gl_PointSize = glyphPx;
        }`,
      fragmentShader: `
        uniform sampler2D atlas;
        varying float vDigit;
        varying vec3 vColor;
        void main() {
          vec4 t = texture2D(atlas, vec2((vDigit + gl_PointCoord.x) / 10.0, 1.0 - gl_PointCoord.y));
          if (t.a < 0.05) discard;
          gl_FragColor = vec4(mix(vec3(0.03, 0.05, 0.1), vColor, t.r), t.a);
        }`,
    });
    this.points = new THREE.Points(this.geometry, this.material);
    this.points.frustumCulled = false;
    this.points.renderOrder = 20;
  }

  setViewport(widthPx: number, heightPx: number, ratio: number): void {
    this.material.uniforms.viewport.value.set(widthPx, heightPx);
    this.material.uniforms.glyphPx.value = GLYPH_PX * ratio;
  }

  update(markers: { id: number; p: [number, number, number] }[]): void {
    const color = new THREE.Color();
    let n = 0;
    for (const m of markers) {
      const text = String(Math.max(0, m.id)).slice(0, MAX_ID_DIGITS);
      color.setHSL(idHue(m.id), 0.85, 0.7);
      for (let k = 0; k < text.length && n < this.capacity; k++, n++) {
        this.positions.set(m.p, n * 3);
        this.digits[n] = text.charCodeAt(k) - 48;
        this.slots[n] = k;
        this.colors[n * 3] = color.r;
        this.colors[n * 3 + 1] = color.g;
        this.colors[n * 3 + 2] = color.b;
      }
    }
    this.geometry.setDrawRange(0, n);
    for (const name of ["position", "digit", "slot", "color"])
      (this.geometry.attributes[name] as THREE.BufferAttribute).needsUpdate = true;
  }
}

function isSoftwareGl(): boolean {
  const gl = document.createElement("canvas").getContext("webgl2");
  if (!gl) return true;
  const info = gl.getExtension("WEBGL_debug_renderer_info");
  const renderer = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : "";
  gl.getExtension("WEBGL_lose_context")?.loseContext();
  return /swiftshader|llvmpipe|software/i.test(renderer);
}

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
  private markers: THREE.Points;
  private markerGeometry = new THREE.BufferGeometry();
  private markerPositions: Float32Array;
  private markerColors: Float32Array;
  private markerMaterial: THREE.ShaderMaterial;
  private trails = new Map<number, Trail>();
  private trailGeometry = new THREE.BufferGeometry();
  private trailPositions: Float32Array;
  private trailColors: Float32Array;
  private trailLines: THREE.LineSegments;
  private labelLayer = new LabelLayer(MAX_MARKERS * MAX_ID_DIGITS);
  private software: boolean;
  private rigGroup = new THREE.Group();
  private frame: LiveFrame | null = null;
  private dirty = true;
  private frameTimes: number[] = [];
  readonly cost = { rebuildMs: 0, renderMs: 0, labelsMs: 0 };
  private trailsOn = true;
  get showTrails(): boolean {
    return this.trailsOn;
  }
  set showTrails(v: boolean) {
    this.trailsOn = v;
    this.dirty = true;
  }
  private labelsOn = true;
  get showLabels(): boolean {
    return this.labelsOn;
  }
  set showLabels(v: boolean) {
    this.labelsOn = v;
    this.dirty = true;
  }

  constructor(private container: HTMLElement) {
    // Multisampling costs a software renderer (no GPU: SwiftShader) several times the
    // fragment work; it is kept for real GPUs only.
    this.software = isSoftwareGl();
    this.renderer = new THREE.WebGLRenderer({ antialias: !this.software, powerPreference: "high-performance" });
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

    // Markers as screen-space discs: their true size (20 mm) when near, never below
    // MIN_MARKER_PX, so a marker across the room stays visible; one draw call for all.
    this.markerPositions = new Float32Array(MAX_MARKERS * 3);
    this.markerColors = new Float32Array(MAX_MARKERS * 3);
    this.markerGeometry.setAttribute(
      "position",
      new THREE.BufferAttribute(this.markerPositions, 3).setUsage(THREE.DynamicDrawUsage),
    );
    this.markerGeometry.setAttribute(
      "color",
      new THREE.BufferAttribute(this.markerColors, 3).setUsage(THREE.DynamicDrawUsage),
    );
    this.markerGeometry.setDrawRange(0, 0);
    this.markerMaterial = new THREE.ShaderMaterial({
      uniforms: { scale: { value: 1 }, minPx: { value: MIN_MARKER_PX } },
      vertexShader: `
        uniform float scale;
        uniform float minPx;
        attribute vec3 color;
        varying vec3 vColor;
        void main() {
          vColor = color;
          vec4 mv = modelViewMatrix * vec4(position, 1.0);
          gl_Position = projectionMatrix * mv;
          gl_PointSize = max(minPx, scale * ${(2 * MARKER_RADIUS_MM).toFixed(1)} / -mv.z);
        }`,
      fragmentShader: `
        varying vec3 vColor;
        void main() {
          vec2 d = gl_PointCoord * 2.0 - 1.0;
          float r2 = dot(d, d);
          if (r2 > 1.0) discard;
          // A lit sphere's look: light from the upper left, a dark rim.
          float z = sqrt(1.0 - r2);
          float light = 0.35 + 0.65 * max(0.0, dot(vec3(d.x, -d.y, z), normalize(vec3(-0.4, 0.5, 0.8))));
          gl_FragColor = vec4(vColor * light + 0.25 * pow(light, 12.0), 1.0);
        }`,
    });
    this.markers = new THREE.Points(this.markerGeometry, this.markerMaterial);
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
    this.scene.add(this.rigGroup);
    this.scene.add(this.labelLayer.points);

    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    const loop = () => {
      this.render();
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  // Looks at the world origin from outside the rig, far enough to see every camera.
  resetView(): void {
    const r = Math.max(600, this.rigRadius);
    const dir = new THREE.Vector3(0.75, -1.1, 0.62).normalize();
    this.camera.position.copy(dir.multiplyScalar(r * 1.45));
    this.controls.target.set(0, 0, r * 0.1);
    this.controls.update();
    this.dirty = true;
  }
  private rigRadius = 0;

  setRig(rig: Rig): void {
    this.rigGroup.clear();
    this.rigRadius = Math.max(0, ...rig.cameras.map((c) => Math.hypot(...c.center_in_world)));
    this.resetView();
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
        new THREE.MeshLambertMaterial({ color: 0xfbbf24, emissive: 0x4a3500 }),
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

  private resize(): void {
    const w = this.container.clientWidth, h = this.container.clientHeight;
    if (w === 0 || h === 0) return;
    this.renderer.setSize(w, h, false);
    const ratio = this.renderer.getPixelRatio();
    // Pixels per mm at 1 mm depth: the point size of a 20 mm sphere is scale * 20 / depth.
    this.markerMaterial.uniforms.scale.value =
      (h * ratio) / (2 * Math.tan((this.camera.fov * Math.PI) / 360));
    this.markerMaterial.uniforms.minPx.value = MIN_MARKER_PX * ratio;
    this.labelLayer.setViewport(w * ratio, h * ratio, ratio);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  private rebuild(): void {
    const markers = this.frame?.markers ?? [];
    const n = Math.min(markers.length, MAX_MARKERS);
    const color = new THREE.Color();
    for (let i = 0; i < n; i++) {
      const m = markers[i];
      this.markerPositions.set(m.p, i * 3);
      color.setHSL(idHue(m.id), 0.8, m.predicted ? 0.35 : 0.6);
      this.markerColors[i * 3] = color.r;
      this.markerColors[i * 3 + 1] = color.g;
      this.markerColors[i * 3 + 2] = color.b;
    }
    this.markerGeometry.setDrawRange(0, n);
    (this.markerGeometry.attributes.position as THREE.BufferAttribute).needsUpdate = true;
    (this.markerGeometry.attributes.color as THREE.BufferAttribute).needsUpdate = true;

    let v = 0;
    if (this.showTrails) {
      const pos = this.trailPositions, col = this.trailColors;
      const limit = pos.length / 3 - TRAIL_LENGTH * 2;
      for (const [id, t] of this.trails) {
        color.setHSL(idHue(id), 0.8, 0.6);
        // Oldest to newest: alpha rises from 0 to 0.9 (the fade).
        const oldest = (t.next - t.count + TRAIL_LENGTH) % TRAIL_LENGTH;
        for (let k = 1; k < t.count; k++) {
          for (let e = 0; e < 2; e++) {
            const age = k - 1 + e;
            const idx = ((oldest + age) % TRAIL_LENGTH) * 3;
            pos[v * 3] = t.points[idx];
            pos[v * 3 + 1] = t.points[idx + 1];
            pos[v * 3 + 2] = t.points[idx + 2];
            col[v * 4] = color.r;
            col[v * 4 + 1] = color.g;
            col[v * 4 + 2] = color.b;
            col[v * 4 + 3] = (0.9 * age) / (t.count - 1);
            v++;
          }
        }
        if (v >= limit) break;
      }
    }
    this.trailGeometry.setDrawRange(0, v);
    (this.trailGeometry.attributes.position as THREE.BufferAttribute).needsUpdate = true;
    (this.trailGeometry.attributes.color as THREE.BufferAttribute).needsUpdate = true;
  }

  // The IDs beside the markers: digits from a glyph atlas, one draw call for all.
  private updateLabels(): void {
    const markers = this.labelsOn && this.frame ? this.frame.markers : [];
    this.labelLayer.update(markers.slice(0, MAX_MARKERS));
  }

  private render(): void {
    this.controls.update();
    if (this.dirty) {
      const t0 = performance.now();
      this.rebuild();
      const t1 = performance.now();
      this.updateLabels();
      const t2 = performance.now();
      this.renderer.render(this.scene, this.camera);
      const t3 = performance.now();
      this.dirty = false;
      // Exponential averages of the CPU time of each part (for the benchmark).
      const a = 0.05;
      this.cost.rebuildMs += a * (t1 - t0 - this.cost.rebuildMs);
      this.cost.labelsMs += a * (t2 - t1 - this.cost.labelsMs);
      this.cost.renderMs += a * (t3 - t2 - this.cost.renderMs);
    }
    this.frameTimes.push(performance.now());
  }
}
