// Drawing without libraries: SVG line plots, colour maps and colour bars.

const SVG = 'http://www.w3.org/2000/svg';
const PALETTE = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2'];

function svg(tag, attrs = {}, text) {
  const el = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, v);
  if (text !== undefined) el.textContent = text;
  return el;
}

/** "Nice" tick values covering [lo, hi]. */
export function ticks(lo, hi, count = 5) {
  if (!(hi > lo)) { hi = lo + 1; }
  const raw = (hi - lo) / count;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw) || raw;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return out;
}

export function fmt(v) {
  if (!Number.isFinite(v)) return '–';
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e5)) return v.toExponential(2);
  return Number(v.toPrecision(4)).toString();
}

/**
 * An SVG line plot. `series`: [{name, points: [[x, y], ...], dashed}]. Returns the <svg>.
 */
export function linePlot({ title, xLabel, yLabel, series, width = 460, height = 300 }) {
  const m = { l: 62, r: 14, t: 28, b: 44 };
  const root = svg('svg', { viewBox: `0 0 ${width} ${height}`, class: 'plot', role: 'img', 'aria-label': title });
  root.appendChild(svg('title', {}, title));
  const pts = series.flatMap((s) => s.points).filter(([x, y]) => Number.isFinite(x) && Number.isFinite(y));
  let [x0, x1] = [Math.min(...pts.map((p) => p[0])), Math.max(...pts.map((p) => p[0]))];
  let [y0, y1] = [Math.min(...pts.map((p) => p[1])), Math.max(...pts.map((p) => p[1]))];
  if (!pts.length) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
  if (x1 === x0) { x1 = x0 + 1; }
  if (y1 === y0) { y0 -= 0.5; y1 += 0.5; }
  const pad = (y1 - y0) * 0.05; y0 -= pad; y1 += pad;
  const sx = (x) => m.l + ((x - x0) / (x1 - x0)) * (width - m.l - m.r);
  const sy = (y) => height - m.b - ((y - y0) / (y1 - y0)) * (height - m.t - m.b);
  root.appendChild(svg('text', { x: width / 2, y: 16, 'text-anchor': 'middle', class: 'plot-title' }, title));
  root.appendChild(svg('rect', { x: m.l, y: m.t, width: width - m.l - m.r, height: height - m.t - m.b, class: 'plot-frame' }));
  for (const t of ticks(x0, x1)) {
    root.appendChild(svg('line', { x1: sx(t), x2: sx(t), y1: m.t, y2: height - m.b, class: 'grid' }));
    root.appendChild(svg('text', { x: sx(t), y: height - m.b + 14, 'text-anchor': 'middle', class: 'tick' }, fmt(t)));
  }
  for (const t of ticks(y0, y1)) {
    root.appendChild(svg('line', { x1: m.l, x2: width - m.r, y1: sy(t), y2: sy(t), class: 'grid' }));
    root.appendChild(svg('text', { x: m.l - 5, y: sy(t) + 4, 'text-anchor': 'end', class: 'tick' }, fmt(t)));
  }
  root.appendChild(svg('text', { x: (m.l + width - m.r) / 2, y: height - 8, 'text-anchor': 'middle', class: 'axis-label' }, xLabel));
  root.appendChild(svg('text', { x: 14, y: (m.t + height - m.b) / 2, 'text-anchor': 'middle', class: 'axis-label', transform: `rotate(-90 14 ${(m.t + height - m.b) / 2})` }, yLabel));
  series.forEach((s, i) => {
    const colour = s.colour || PALETTE[i % PALETTE.length];
    const points = s.points.filter(([x, y]) => Number.isFinite(x) && Number.isFinite(y));
    const line = svg('polyline', {
      points: points.map(([x, y]) => `${sx(x).toFixed(1)},${sy(y).toFixed(1)}`).join(' '),
      fill: 'none', stroke: colour, 'stroke-width': 1.8, class: 'series',
    });
    if (s.dashed) line.setAttribute('stroke-dasharray', '5 3');
    line.appendChild(svg('title', {}, s.name));
    root.appendChild(line);
    if (points.length < 40) {
      for (const [x, y] of points) root.appendChild(svg('circle', { cx: sx(x), cy: sy(y), r: 2.2, fill: colour }));
    }
    if (series.length > 1) {
      const ly = m.t + 14 + i * 14;
      root.appendChild(svg('line', { x1: width - m.r - 120, x2: width - m.r - 104, y1: ly - 4, y2: ly - 4, stroke: colour, 'stroke-width': 2, 'stroke-dasharray': s.dashed ? '5 3' : '' }));
      root.appendChild(svg('text', { x: width - m.r - 100, y: ly, class: 'legend' }, s.name));
    }
  });
  return root;
}

// Viridis, sampled.
const STOPS = [
  [68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
  [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37],
];

/** Colour of t in [0, 1] as [r, g, b]. */
export function colourMap(t) {
  if (!Number.isFinite(t)) t = 0;
  t = Math.min(1, Math.max(0, t)) * (STOPS.length - 1);
  const i = Math.min(STOPS.length - 2, Math.floor(t));
  const f = t - i;
  return STOPS[i].map((c, k) => Math.round(c + (STOPS[i + 1][k] - c) * f));
}

/** Draws a vertical colour bar with its range on a canvas. */
export function colourBar(canvas, lo, hi, label) {
  const ctx = canvas.getContext('2d');
  const { width, height } = canvas;
  ctx.clearRect(0, 0, width, height);
  const barW = 16, top = 18, bottom = height - 18;
  for (let y = top; y < bottom; y++) {
    const [r, g, b] = colourMap(1 - (y - top) / (bottom - top));
    ctx.fillStyle = `rgb(${r},${g},${b})`;
    ctx.fillRect(4, y, barW, 1);
  }
  ctx.fillStyle = '#222';
  ctx.font = '11px system-ui, sans-serif';
  ctx.fillText(fmt(hi), barW + 8, top + 8);
  ctx.fillText(fmt((lo + hi) / 2), barW + 8, (top + bottom) / 2 + 4);
  ctx.fillText(fmt(lo), barW + 8, bottom);
  ctx.fillText(label, 2, 12);
}
