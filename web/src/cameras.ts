// One view per camera: the newest thumbnail, with the frame's detections (circles) and
// the 3-D markers projected into the image (their IDs), drawn over it.
import { get } from "./api";
import type { Rig } from "./types";
import { el, idColor } from "./util";

interface CameraView {
  camera: number;
  width: number;
  height: number;
  sequence: number;
  image: string | null;
  detections: { u: number; v: number; r: number; track: number }[];
  markers: { id: number; u: number; v: number; predicted: boolean }[];
}

export class CameraViews {
  private tiles = new Map<number, { canvas: HTMLCanvasElement; info: HTMLElement }>();
  private images = new Map<number, HTMLImageElement>();
  private busy = false;

  constructor(private grid: HTMLElement) {}

  setRig(rig: Rig): void {
    this.grid.replaceChildren();
    this.tiles.clear();
    for (const cam of rig.cameras) {
      const canvas = el("canvas", { width: "320", height: String(Math.round((320 * cam.height) / cam.width)) });
      const info = el("span", { class: "cam-info" }, "no image yet");
      const tile = el(
        "div",
        { class: "cam-tile", "data-camera": String(cam.id) },
        el("div", { class: "cam-head" }, el("b", {}, `cam ${cam.id}`), info),
        canvas,
      );
      this.grid.append(tile);
      this.tiles.set(cam.id, { canvas, info });
      this.drawEmpty(canvas, "waiting for the first thumbnail");
    }
  }

  // Fetches every camera's newest view (one request each, one round at a time).
  async refresh(): Promise<void> {
    if (this.busy) return;
    this.busy = true;
    try {
      await Promise.all(
        [...this.tiles.keys()].map(async (id) => {
          try {
            this.draw(await get<CameraView>(`api/cameras/${id}/view`));
          } catch {
            // The run may be over; the tile keeps its last picture.
          }
        }),
      );
    } finally {
      this.busy = false;
    }
  }

  private drawEmpty(canvas: HTMLCanvasElement, text: string): void {
    const ctx = canvas.getContext("2d")!;
    ctx.fillStyle = "#0f172a";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    ctx.fillStyle = "#64748b";
    ctx.font = "13px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.fillText(text, canvas.width / 2, canvas.height / 2);
    ctx.textAlign = "start";
  }

  private draw(view: CameraView): void {
    const tile = this.tiles.get(view.camera);
    if (!tile || !view.image) return;
    let img = this.images.get(view.camera);
    if (!img) {
      img = new Image();
      this.images.set(view.camera, img);
    }
    const image = img;
    image.onload = () => {
      const { canvas, info } = tile;
      const ctx = canvas.getContext("2d")!;
      ctx.drawImage(image, 0, 0, canvas.width, canvas.height);
      // Detections and markers are in the camera's full-size pixels.
      const s = canvas.width / view.width;
      ctx.lineWidth = 1.5;
      ctx.strokeStyle = "#22d3ee";
      for (const d of view.detections) {
        ctx.beginPath();
        ctx.arc((d.u + 0.5) * s, (d.v + 0.5) * s, Math.max(3, d.r * s + 2), 0, 2 * Math.PI);
        ctx.stroke();
      }
      ctx.font = "600 12px system-ui, sans-serif";
      for (const m of view.markers) {
        const x = (m.u + 0.5) * s, y = (m.v + 0.5) * s;
        const text = String(m.id);
        const w = ctx.measureText(text).width + 8;
        ctx.fillStyle = "rgba(11,18,32,0.8)";
        ctx.fillRect(x + 6, y - 20, w, 16);
        ctx.fillStyle = idColor(m.id);
        ctx.fillText(text, x + 10, y - 8);
      }
      info.textContent = `frame ${view.sequence} · ${view.detections.length} det.`;
      info.title = `${view.detections.length} detections, ${view.markers.length} markers in view`;
    };
    image.src = view.image;
  }
}
