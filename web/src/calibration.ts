// Calibration from the page: choose Zhang or Tsai, capture board views (each image's
// coverage so far as a heat map), run, see the parameters, RMS and residuals, apply.
import { get, post } from "./api";
import { el, errorText, fmt, toast } from "./util";

const CAMERA_COLORS = ["#38bdf8", "#f472b6", "#a3e635", "#fbbf24", "#c084fc", "#fb7185", "#2dd4bf", "#f97316"];

export class CalibrationPanel {
  private method = "zhang";
  private state: any = null;
  private coverage = el("div", { class: "coverage-grid" });
  private progress = el("div", { class: "muted" });
  private result = el("div", { class: "calib-result" });
  private buttons: HTMLButtonElement[] = [];
  private lastResultKey = "";

  constructor(root: HTMLElement) {
    const methods = el("div", { class: "segmented", id: "calib-method" });
    for (const [m, label] of [
      ["zhang", "Zhang (plane, several views)"],
      ["tsai", "Tsai (radial alignment)"],
    ]) {
      const b = el("button", { "data-method": m, class: m === this.method ? "active" : "" }, label);
      b.addEventListener("click", () => {
        this.method = m;
        for (const x of methods.querySelectorAll("button")) x.classList.toggle("active", x === b);
      });
      methods.append(b);
    }
    const action = (id: string, label: string, fn: () => Promise<void>, cls = "") => {
      const b = el("button", { id, class: cls }, label);
      b.addEventListener("click", async () => {
        try {
          await fn();
          await this.load();
        } catch (e) {
          toast(errorText(e), "error");
        }
      });
      this.buttons.push(b);
      return b;
    };
    root.replaceChildren(
      el("h3", {}, "Method"),
      methods,
      el("h3", {}, "Board views"),
      el(
        "div",
        { class: "row wrap" },
        action("btn-capture-1", "Capture 1", () => post("api/calibration/capture", { count: 1 })),
        // Live cameras: 20 captures half a second apart, the time to move the board.
        action("btn-capture-20", "Capture 20", () => post("api/calibration/capture", { count: 20, interval_ms: 500 })),
        action("btn-capture-all", "Capture the whole plan", () =>
          post("api/calibration/capture", { count: Math.max(1, (this.state?.planned_captures ?? 180) - (this.state?.captures ?? 0)) }),
        ),
        action("btn-calib-reset", "Reset", () => post("api/calibration/reset"), "ghost"),
      ),
      this.progress,
      this.coverage,
      el(
        "div",
        { class: "row" },
        action("btn-calib-run", "Run calibration", () => post("api/calibration/run", { method: this.method }), "primary"),
        action("btn-calib-apply", "Apply the new rig", async () => {
          const r = await post("api/calibration/apply");
          toast((r.path ? `Rig written to ${r.path}` : "Rig applied") + (r.tracker ? `; tracker ${r.tracker}` : ""));
        }),
      ),
      this.result,
    );
  }

  async load(): Promise<void> {
    const s = await get("api/calibration");
    this.state = s;
    const busy = !!s.job;
    // Only the simulator has a view plan to run through; live views are the user's poses.
    const planned = String(s.source ?? "").startsWith("simulator");
    for (const b of this.buttons) {
      const capture = b.id.startsWith("btn-capture");
      b.toggleAttribute("disabled", busy || (capture && !s.can_capture) || (b.id === "btn-capture-all" && !planned));
    }
    this.progress.textContent = busy
      ? `${s.job}… ${s.job_done} / ${s.job_total}`
      : `${s.captures} captures${s.planned_captures ? ` of ${s.planned_captures} planned` : ""}, ${s.board_views} board views found` +
        (s.views_not_found ? `, ${s.views_not_found} not found` : "") +
        ` · source: ${s.source}` +
        (s.error ? ` · last error: ${s.error}` : "");
    this.progress.className = s.error ? "refusal" : "muted";
    this.drawCoverage(s);
    const key = JSON.stringify([s.result?.method, s.result?.rms_px, s.result?.observations, s.applied]);
    if (key !== this.lastResultKey) {
      this.lastResultKey = key;
      this.drawResult(s);
    }
  }

  private drawCoverage(s: any): void {
    const { cols, rows } = s.coverage_grid;
    const tiles = s.cameras.map((c: any) => {
      const canvas = el("canvas", { width: String(cols * 10), height: String(rows * 10) });
      const ctx = canvas.getContext("2d")!;
      const max = Math.max(1, ...c.coverage);
      for (let r = 0; r < rows; r++) {
        for (let q = 0; q < cols; q++) {
          const v = c.coverage[r * cols + q];
          ctx.fillStyle = v === 0 ? "#1e293b" : `rgba(34, 211, 238, ${0.25 + 0.75 * (v / max)})`;
          ctx.fillRect(q * 10, r * 10, 9, 9);
        }
      }
      return el(
        "div",
        { class: "coverage-tile" },
        el("div", { class: "small" }, el("b", {}, `camera ${c.id}`), ` · ${c.views} views · ${fmt(100 * c.coverage_fraction, 0)} % covered`),
        canvas,
      );
    });
    this.coverage.replaceChildren(...tiles);
  }

  private drawResult(s: any): void {
    const r = s.result;
    if (!r) {
      this.result.replaceChildren(el("p", { class: "muted" }, "No calibration yet: capture views, then run."));
      return;
    }
    const table = el(
      "table",
      { class: "table", id: "calib-table" },
      el("tr", {}, ...["camera", "views", "fx", "fy", "cx", "cy", "RMS px", "Δf %", "Δc px", "Δcentre mm"].map((h) => el("th", {}, h))),
      ...r.cameras.map((c: any) =>
        el(
          "tr",
          {},
          el("td", {}, String(c.id)),
          el("td", {}, String(c.views)),
          el("td", {}, fmt(c.fx, 2)),
          el("td", {}, fmt(c.fy, 2)),
          el("td", {}, fmt(c.cx, 2)),
          el("td", {}, fmt(c.cy, 2)),
          el("td", {}, fmt(c.rms_px, 4)),
          el("td", {}, fmt(100 * c.vs_rig_in_use.fx_rel, 4)),
          el("td", {}, fmt(Math.hypot(c.vs_rig_in_use.cx_px, c.vs_rig_in_use.cy_px), 3)),
          el("td", {}, fmt(c.vs_rig_in_use.center_mm, 3)),
        ),
      ),
    );
    // Residual scatter: every sampled corner's (projected - observed), per camera.
    const size = 220;
    const canvas = el("canvas", { width: String(size), height: String(size), id: "calib-residuals" });
    const ctx = canvas.getContext("2d")!;
    let maxR = 0;
    for (const c of r.cameras) for (const [x, y] of c.residuals_px) maxR = Math.max(maxR, Math.abs(x), Math.abs(y));
    const range = maxR > 0 ? maxR * 1.1 : 1;
    ctx.fillStyle = "#0f172a";
    ctx.fillRect(0, 0, size, size);
    ctx.strokeStyle = "#334155";
    ctx.beginPath();
    ctx.moveTo(size / 2, 0);
    ctx.lineTo(size / 2, size);
    ctx.moveTo(0, size / 2);
    ctx.lineTo(size, size / 2);
    ctx.stroke();
    r.cameras.forEach((c: any, i: number) => {
      ctx.fillStyle = CAMERA_COLORS[i % CAMERA_COLORS.length];
      for (const [x, y] of c.residuals_px) {
        ctx.fillRect(size / 2 + (x / range) * (size / 2) - 1, size / 2 + (y / range) * (size / 2) - 1, 2, 2);
      }
    });
    ctx.fillStyle = "#94a3b8";
    ctx.font = "11px system-ui, sans-serif";
    ctx.fillText(`±${range.toPrecision(2)} px`, 6, 14);
    const legend = el(
      "div",
      { class: "legend" },
      ...r.cameras.map((c: any, i: number) =>
        el("span", {}, el("i", { style: `background:${CAMERA_COLORS[i % CAMERA_COLORS.length]}` }), `camera ${c.id}`),
      ),
    );
    this.result.replaceChildren(
      el("h3", {}, `Result: ${r.method === "zhang" ? "Zhang + rig adjustment" : "Tsai"} · RMS ${fmt(r.rms_px, 4)} px over ${r.observations} views`),
      el("p", { class: "muted small" }, "Δ: against the rig in use. The world is the reference view's board (its centre on the origin)."),
      table,
      el("div", { class: "row top" }, el("div", {}, el("div", { class: "small muted" }, "Residuals (projected − observed)"), canvas), legend),
      s.applied ? el("p", { class: "ok" }, `Applied${s.applied_path ? `: ${s.applied_path}` : ""}. Restart the main with this rig to track with it.`) : el("span"),
    );
  }
}
