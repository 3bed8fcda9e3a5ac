// A live plot of one marker: position (x, y, z) and speed against time, the last 20 s.
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import type { LiveFrame } from "./types";
import { el, fmt } from "./util";

const WINDOW_S = 20;
const SPEED_SPAN = 5;

export class MarkerPlot {
  private select = el("select", { id: "plot-marker" });
  private t: number[] = [];
  private x: number[] = [];
  private y: number[] = [];
  private z: number[] = [];
  private speed: (number | null)[] = [];
  private ids = new Set<number>();
  private chosen: number | null = null;
  private posPlot: uPlot;
  private speedPlot: uPlot;
  private lastDraw = 0;
  private plotsEl = el("div", { class: "plots" });
  private summary = el("div", { class: "muted small" });

  constructor(root: HTMLElement) {
    this.select.addEventListener("change", () => {
      this.chosen = Number(this.select.value);
      this.clear();
    });
    root.replaceChildren(
      el("div", { class: "row" }, el("label", {}, "marker ", this.select), this.summary),
      this.plotsEl,
    );
    const axis = { stroke: "#94a3b8", grid: { stroke: "#1e293b" }, ticks: { stroke: "#334155" } };
    const common = (title: string) => ({
      width: 400,
      height: 180,
      title,
      legend: { show: true },
      cursor: { drag: { x: false, y: false } },
      scales: { x: { time: false } },
      axes: [{ ...axis, label: "time (s)" }, { ...axis, size: 60 }],
    });
    this.posPlot = new uPlot(
      {
        ...common("position (mm)"),
        series: [
          { label: "t" },
          { label: "x", stroke: "#f87171", width: 1.5 },
          { label: "y", stroke: "#4ade80", width: 1.5 },
          { label: "z", stroke: "#60a5fa", width: 1.5 },
        ],
      },
      [[], [], [], []],
      this.plotsEl,
    );
    this.speedPlot = new uPlot(
      {
        ...common(`speed (mm/s, over ${SPEED_SPAN} frames)`),
        series: [{ label: "t" }, { label: "speed", stroke: "#fbbf24", width: 1.5 }],
      },
      [[], []],
      this.plotsEl,
    );
    new ResizeObserver(() => this.resize()).observe(root);
  }

  private resize(): void {
    const w = Math.max(280, this.plotsEl.clientWidth - 4);
    this.posPlot.setSize({ width: w, height: 190 });
    this.speedPlot.setSize({ width: w, height: 170 });
  }

  private clear(): void {
    this.t = [];
    this.x = [];
    this.y = [];
    this.z = [];
    this.speed = [];
  }

  add(frame: LiveFrame): void {
    let newIds = false;
    for (const m of frame.markers) {
      if (!this.ids.has(m.id)) {
        this.ids.add(m.id);
        newIds = true;
      }
    }
    if (newIds) {
      const sorted = [...this.ids].sort((a, b) => a - b);
      this.select.replaceChildren(...sorted.map((id) => el("option", { value: String(id) }, `ID ${id}`)));
      if (this.chosen === null) this.chosen = sorted[0];
      this.select.value = String(this.chosen);
    }
    if (this.t.length && frame.time_s < this.t[this.t.length - 1]) this.clear();
    const m = frame.markers.find((k) => k.id === this.chosen && !k.predicted);
    if (!m) return;
    // Speed over the last SPEED_SPAN samples: frame-to-frame differences of positions
    // good to hundredths of a millimetre would be mostly noise at slow speeds.
    const n = this.t.length;
    let v: number | null = null;
    if (n > 0) {
      const k = Math.max(0, n - SPEED_SPAN);
      const dt = frame.time_s - this.t[k];
      if (dt > 0) v = Math.hypot(m.p[0] - this.x[k], m.p[1] - this.y[k], m.p[2] - this.z[k]) / dt;
    }
    this.t.push(frame.time_s);
    this.x.push(m.p[0]);
    this.y.push(m.p[1]);
    this.z.push(m.p[2]);
    this.speed.push(v);
    while (this.t.length && this.t[this.t.length - 1] - this.t[0] > WINDOW_S) {
      this.t.shift();
      this.x.shift();
      this.y.shift();
      this.z.shift();
      this.speed.shift();
    }
  }

  // Redraws at most 10 times a second (only while the panel is visible).
  draw(visible: boolean): void {
    const now = performance.now();
    if (!visible || now - this.lastDraw < 100) return;
    this.lastDraw = now;
    this.posPlot.setData([this.t, this.x, this.y, this.z]);
    this.speedPlot.setData([this.t, this.speed as number[]]);
    const n = this.t.length;
    if (n) {
      this.summary.textContent = `now (${fmt(this.x[n - 1])}, ${fmt(this.y[n - 1])}, ${fmt(this.z[n - 1])}) mm · ${fmt(this.speed[n - 1] ?? 0)} mm/s`;
    }
  }
}
