// Small helpers shared by the panels.

export function el<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  attrs: Record<string, string> = {},
  ...children: (Node | string)[]
): HTMLElementTagNameMap[K] {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

// A stable, well-separated colour per marker ID (golden-angle hues).
export function idColor(id: number): string {
  const hue = (id * 137.508) % 360;
  return `hsl(${hue.toFixed(0)}, 80%, 60%)`;
}

export function idHue(id: number): number {
  return ((id * 137.508) % 360) / 360;
}

export function fmt(v: number | undefined | null, digits = 1): string {
  if (v === undefined || v === null || !Number.isFinite(v)) return "–";
  const s = v.toFixed(digits);
  return /^-0\.?0*$/.test(s) ? s.slice(1) : s; // no "-0.0"

}

let toastTimer = 0;
export function toast(message: string, kind: "ok" | "error" = "ok"): void {
  const t = document.getElementById("toast")!;
  t.textContent = message;
  t.className = `show ${kind}`;
  clearTimeout(toastTimer);
  toastTimer = window.setTimeout(() => (t.className = ""), kind === "error" ? 6000 : 2500);
}

export function errorText(e: unknown): string {
  return e instanceof Error ? e.message : String(e);
}
