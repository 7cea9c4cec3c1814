// grainflow dashboard: job list, job page (live particles, probe plots, results) and submit page.
import { linePlot, colourBar, colourMap, fmt } from './plots.js';

const API = '/api/v1';
const STATES = ['queued', 'running', 'cancelling', 'succeeded', 'failed', 'cancelled'];
const TERMINAL = new Set(['succeeded', 'failed', 'cancelled']);
const FIELDS = [
  { key: 'speed', label: 'speed |u| (m/s)', names: ['speed_m_s'] },
  { key: 'pressure', label: 'pressure p (Pa)', names: ['pressure_pa'] },
  { key: 'mu', label: 'friction μ', names: ['friction_mu'] },
  { key: 'I', label: 'inertial number I', names: ['inertial_number'] },
];

// ---------- small DOM helpers ----------
function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith('on')) el.addEventListener(k.slice(2), v);
    else if (k === 'class') el.className = v;
    else if (k === 'text') el.textContent = v;
    else el.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    el.appendChild(typeof c === 'string' || typeof c === 'number' ? document.createTextNode(String(c)) : c);
  }
  return el;
}
const main = () => document.getElementById('main');
function setStatus(text) { document.getElementById('status-line').textContent = text || ''; }
function shortTime(s) { return s ? s.slice(0, 19).replace('T', ' ') : '–'; }
function wallSeconds(job) {
  if (!job.started_at) return null;
  const end = job.finished_at ? Date.parse(job.finished_at) : Date.now();
  return Math.max(0, (end - Date.parse(job.started_at)) / 1000);
}
function duration(s) {
  if (s === null || !Number.isFinite(s)) return '–';
  if (s < 60) return `${s.toFixed(1)} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${String(Math.round(s % 60)).padStart(2, '0')} s`;
  return `${Math.floor(s / 3600)} h ${String(Math.floor(s / 60) % 60).padStart(2, '0')} min`;
}
function bytes(n) {
  if (n === null || n === undefined) return '–';
  const u = ['B', 'KiB', 'MiB', 'GiB'];
  let i = 0; while (n >= 1024 && i < u.length - 1) { n /= 1024; i++; }
  return `${i ? n.toFixed(1) : n} ${u[i]}`;
}
function badge(state) { return h('span', { class: `badge state-${state}`, 'data-state': state }, state); }
function progressBar(fraction, label) {
  const pct = Math.round((fraction || 0) * 1000) / 10;
  return h('span', { class: 'progress-cell' },
    h('progress', { max: '1', value: String(fraction || 0), 'aria-label': label }), ` ${pct.toFixed(1)}%`);
}

// ---------- API access, with a token prompt on 401 ----------
const TOKEN_KEY = 'grainflow-token';
export function token() { return sessionStorage.getItem(TOKEN_KEY); }
let asking = null;
function askToken(why) {
  if (asking) return asking;
  const dialog = document.getElementById('token-dialog');
  const input = document.getElementById('token-input');
  document.getElementById('token-why').textContent = why || '';
  input.value = '';
  asking = new Promise((resolve) => {
    dialog.addEventListener('close', () => {
      if (input.value) sessionStorage.setItem(TOKEN_KEY, input.value.trim());
      asking = null;
      resolve();
    }, { once: true });
  });
  dialog.showModal();
  input.focus();
  return asking;
}
class ApiError extends Error {
  constructor(status, body) {
    super(body?.error?.message || `HTTP ${status}`);
    this.status = status; this.body = body;
  }
}
async function api(path, opts = {}) {
  for (let attempt = 0; ; attempt++) {
    const headers = new Headers(opts.headers || {});
    const t = token();
    if (t) headers.set('Authorization', `Bearer ${t}`);
    let r;
    try {
      r = await fetch(API + path, { ...opts, headers });
    } catch (e) {
      setStatus('server unreachable – retrying');
      throw new ApiError(0, { error: { code: 'network', message: `cannot reach the server (${e.message})` } });
    }
    if (r.status === 401 && attempt < 3) {
      const body = await r.json().catch(() => null);
      await askToken(body?.error?.message || 'The server answered 401 Unauthorized.');
      continue;
    }
    setStatus('');
    return r;
  }
}
async function apiJson(path, opts) {
  const r = await api(path, opts);
  const body = await r.json().catch(() => null);
  if (!r.ok) throw new ApiError(r.status, body);
  return body;
}
function wsUrl(path) {
  const u = new URL(API + path, location.href);
  u.protocol = u.protocol === 'https:' ? 'wss:' : 'ws:';
  if (token()) u.searchParams.set('token', token());
  return u.toString();
}

// ---------- views ----------
let cleanup = [];
function onLeave(fn) { cleanup.push(fn); }
function route() {
  cleanup.forEach((f) => { try { f(); } catch (_) { /* ignore */ } });
  cleanup = [];
  const hash = location.hash || '#/';
  const m = hash.match(/^#\/jobs\/([^/?]+)/);
  document.querySelectorAll('nav a').forEach((a) => a.removeAttribute('aria-current'));
  if (m) return jobView(decodeURIComponent(m[1]));
  if (hash.startsWith('#/submit')) { document.getElementById('nav-submit').setAttribute('aria-current', 'page'); return submitView(); }
  document.getElementById('nav-jobs').setAttribute('aria-current', 'page');
  return listView(new URLSearchParams(hash.split('?')[1] || '').get('state') || '');
}
window.addEventListener('hashchange', route);
window.addEventListener('DOMContentLoaded', route);

/** Calls `fn` every `ms` while the tab is visible, and at once when it becomes visible. */
function poll(fn, ms) {
  let timer = null;
  const tick = async () => {
    timer = null;
    if (document.hidden) return;
    try { await fn(); } catch (e) { setStatus(e.message); }
    if (!stopped && !document.hidden) timer = setTimeout(tick, ms);
  };
  let stopped = false;
  const visible = () => { if (!document.hidden && timer === null) tick(); };
  document.addEventListener('visibilitychange', visible);
  tick();
  onLeave(() => { stopped = true; clearTimeout(timer); document.removeEventListener('visibilitychange', visible); });
}

// ----- job list -----
const perfCache = new Map(); // job id -> particle-steps/s of a finished job

function listView(filter) {
  const select = h('select', { id: 'state-filter', 'aria-label': 'Filter by state' },
    h('option', { value: '' }, 'all states'),
    STATES.map((s) => h('option', { value: s, selected: s === filter }, s)));
  select.addEventListener('change', () => { location.hash = select.value ? `#/?state=${select.value}` : '#/'; });
  const body = h('tbody', { id: 'job-rows' });
  const summary = h('p', { class: 'muted', id: 'job-count' });
  main().replaceChildren(
    h('div', { class: 'toolbar' }, h('h1', {}, 'Jobs'),
      h('label', { for: 'state-filter' }, 'Show '), select,
      h('a', { href: '#/submit', class: 'button' }, 'Submit a scene')),
    h('table', { class: 'jobs', 'aria-label': 'Jobs' },
      h('thead', {}, h('tr', {}, ['Job', 'State', 'Progress', 'Owner', 'Submitted', 'Finished', 'Wall time', 'Particle-steps/s']
        .map((c) => h('th', { scope: 'col' }, c)))),
      body),
    summary);
  poll(async () => {
    const list = await apiJson(`/jobs?limit=100${filter ? `&state=${filter}` : ''}`);
    body.replaceChildren(...list.jobs.map((j) => h('tr', { 'data-job-id': j.id, 'data-state': j.state },
      h('td', {}, h('a', { href: `#/jobs/${j.id}`, class: 'job-link' }, j.scene_name), h('br'), h('code', { class: 'muted' }, j.id.slice(0, 8))),
      h('td', {}, badge(j.state)),
      h('td', {}, progressBar(j.progress.fraction, `progress of ${j.scene_name} ${j.id.slice(0, 8)}`)),
      h('td', {}, j.owner),
      h('td', {}, shortTime(j.submitted_at)),
      h('td', {}, shortTime(j.finished_at)),
      h('td', {}, duration(wallSeconds(j))),
      h('td', { class: 'num perf', 'data-job-id': j.id }, perfCache.has(j.id) ? fmt(perfCache.get(j.id)) : '–'))));
    if (!list.jobs.length) body.appendChild(h('tr', {}, h('td', { colspan: 8, class: 'muted' }, 'No jobs. ', h('a', { href: '#/submit' }, 'Submit one.'))));
    summary.textContent = `${list.jobs.length} of ${list.total} job(s), refreshed ${new Date().toLocaleTimeString()}`;
    // Throughput lives in the manifest of a finished job: fetch it once per job.
    const missing = list.jobs.filter((j) => TERMINAL.has(j.state) && j.result_location && !perfCache.has(j.id)).slice(0, 6);
    await Promise.all(missing.map(async (j) => {
      try {
        const res = await apiJson(`/jobs/${j.id}/results`);
        perfCache.set(j.id, res.manifest?.cost?.particle_steps_per_second ?? NaN);
      } catch (_) { perfCache.set(j.id, NaN); }
      const cell = body.querySelector(`td.perf[data-job-id="${j.id}"]`);
      if (cell) cell.textContent = fmt(perfCache.get(j.id));
    }));
  }, 2000);
}

// ----- frames -----
/** Decodes a binary snapshot frame (layout in api/src/frame.rs). */
export function decodeFrame(buf) {
  const dv = new DataView(buf);
  if (String.fromCharCode(dv.getUint8(0), dv.getUint8(1), dv.getUint8(2), dv.getUint8(3)) !== 'GFFR') throw new Error('not a frame');
  const version = dv.getUint16(4, true);
  if (version !== 1) throw new Error(`frame version ${version}`);
  const time = dv.getFloat64(6, true);
  const step = Number(dv.getBigUint64(14, true));
  const n = dv.getUint32(22, true);
  const m = dv.getUint16(26, true);
  let o = 28;
  const names = [];
  const dec = new TextDecoder();
  for (let i = 0; i < m; i++) {
    const len = dv.getUint16(o, true); o += 2;
    names.push(dec.decode(new Uint8Array(buf, o, len))); o += len;
  }
  const xy = new Float32Array(buf.slice(o, o + 8 * n)); o += 8 * n;
  const kinds = new Uint8Array(buf.slice(o, o + n)); o += n;
  const fields = {};
  for (const name of names) { fields[name] = new Float32Array(buf.slice(o, o + 4 * n)); o += 4 * n; }
  return { time, step, n, xy, kinds, fields };
}

/** Reads an ASCII VTU snapshot as written by the solver into the frame shape. */
function parseVtu(text, time) {
  const doc = new DOMParser().parseFromString(text, 'application/xml');
  const nums = (el) => el.textContent.trim().split(/\s+/).filter(Boolean).map(Number);
  const pts = nums(doc.querySelector('Points > DataArray'));
  const n = pts.length / 3;
  const xy = new Float32Array(2 * n);
  for (let i = 0; i < n; i++) { xy[2 * i] = pts[3 * i]; xy[2 * i + 1] = pts[3 * i + 1]; }
  const fields = {};
  let kinds = new Uint8Array(n);
  for (const arr of doc.querySelectorAll('PointData > DataArray')) {
    const name = arr.getAttribute('Name');
    const comps = Number(arr.getAttribute('NumberOfComponents') || 1);
    const v = nums(arr);
    if (name === 'kind') { kinds = Uint8Array.from(v); continue; }
    if (name === 'id') continue; // the particle's id, for following it across snapshots
    if (comps === 1) fields[name] = Float32Array.from(v);
    else {
      fields[`${name}_x`] = Float32Array.from({ length: n }, (_, i) => v[comps * i]);
      fields[`${name}_y`] = Float32Array.from({ length: n }, (_, i) => v[comps * i + 1]);
    }
  }
  return { time, step: null, n, xy, kinds, fields };
}

function fieldValues(frame, key) {
  const spec = FIELDS.find((f) => f.key === key);
  for (const name of spec.names) if (frame.fields[name]) return frame.fields[name];
  if (key === 'speed' && frame.fields.velocity_m_s_x) {
    const vx = frame.fields.velocity_m_s_x, vy = frame.fields.velocity_m_s_y;
    return Float32Array.from(vx, (x, i) => Math.hypot(x, vy[i]));
  }
  return null;
}

// ----- scene overlays: outlets, inlets, moving walls -----
/** Where a moving wall's reference point x0 is at time t: x = c + R(ω τ)(x0 − c) + v τ, τ = max(0, t − start) (solver/src/stages/wall_motion.rs). */
function posed(motion, t, x0) {
  const tau = Math.max(0, t - (motion.start_s || 0));
  const c = motion.centre_m || [0, 0], v = motion.translate_m_s || [0, 0];
  const a = (motion.rotate_rad_s || 0) * tau, cos = Math.cos(a), sin = Math.sin(a);
  const dx = x0[0] - c[0], dy = x0[1] - c[1];
  return [c[0] + cos * dx - sin * dy + v[0] * tau, c[1] + sin * dx + cos * dy + v[1] * tau];
}
function boxPoints(b) { return [b.min_m, [b.max_m[0], b.min_m[1]], b.max_m, [b.min_m[0], b.max_m[1]], b.min_m]; }
/** An outlet's box within the domain (an outlet may reach past it). */
function clippedBox(b, domain) {
  if (!domain) return b;
  const lo = [Math.max(b.min_m[0], domain.min_m[0]), Math.max(b.min_m[1], domain.min_m[1])];
  const hi = [Math.min(b.max_m[0], domain.max_m[0]), Math.min(b.max_m[1], domain.max_m[1])];
  return { min_m: lo, max_m: [Math.max(lo[0], hi[0]), Math.max(lo[1], hi[1])] };
}
/** An inlet's segment: from its origin across the stream (the velocity's left normal) by its thickness. */
function inletSegment(inlet) {
  const u = inlet.velocity_m_s, s = Math.hypot(u[0], u[1]) || 1;
  const along = [u[0] / s, u[1] / s], across = [-along[1], along[0]], o = inlet.origin_m;
  return { a: o, b: [o[0] + inlet.thickness_m * across[0], o[1] + inlet.thickness_m * across[1]], along };
}
/** A moving wall's outline at time t (a box's corners or the polyline's vertices, posed). */
function wallOutline(w, t) {
  const ref = w.box ? boxPoints(w.box) : (w.polyline || []);
  return ref.map((p) => posed(w.motion, t, p));
}
/** The scene's points the view must include at time t: outlets (within the domain), inlets, moving walls. */
function overlayPoints(scene, t) {
  if (!scene) return [];
  const pts = [];
  for (const o of scene.outlets || []) { const b = clippedBox(o.box, scene.domain); pts.push(b.min_m, b.max_m); }
  for (const i of scene.inlets || []) { const g = inletSegment(i); pts.push(g.a, g.b); }
  for (const w of scene.walls || []) if (w.motion) pts.push(...wallOutline(w, t));
  return pts;
}
function label(x, k, name) { return name || `${x}s.${k}`; }

/** Draws outlets, inlets and moving walls over the particles; lists them in `legend`. */
function drawOverlays(ctx, scene, t, toPx, scale, legend) {
  const items = [];
  const path = (pts) => { ctx.beginPath(); pts.forEach((p, i) => { const [x, y] = toPx(p); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); }); };
  (scene.outlets || []).forEach((o, k) => {
    const b = clippedBox(o.box, scene.domain);
    path(boxPoints(b));
    ctx.fillStyle = 'rgba(214, 39, 40, 0.10)'; ctx.fill();
    ctx.setLineDash([6, 4]); ctx.strokeStyle = '#d62728'; ctx.lineWidth = 1.5; ctx.stroke(); ctx.setLineDash([]);
    const [x, y] = toPx([b.min_m[0], b.max_m[1]]);
    ctx.fillStyle = '#d62728'; ctx.font = '11px system-ui, sans-serif'; ctx.fillText(`outlet ${label('outlet', k, o.name)}`, x + 3, y + 12);
    items.push({ element: 'outlet', name: label('outlet', k, o.name), text: `outlet ${label('outlet', k, o.name)} (dashed red): material inside it leaves` });
  });
  (scene.inlets || []).forEach((inlet, k) => {
    const g = inletSegment(inlet);
    path([g.a, g.b]); ctx.strokeStyle = '#2ca02c'; ctx.lineWidth = 3; ctx.stroke();
    // An arrow along the feed from the segment's middle, a thickness long (at least 12 px).
    const m = [(g.a[0] + g.b[0]) / 2, (g.a[1] + g.b[1]) / 2];
    const len = Math.max(inlet.thickness_m, 12 / scale);
    const tip = [m[0] + g.along[0] * len, m[1] + g.along[1] * len];
    path([m, tip]); ctx.lineWidth = 1.5; ctx.stroke();
    const [tx, ty] = toPx(tip), [mx, my] = toPx(m), ang = Math.atan2(ty - my, tx - mx);
    ctx.beginPath(); ctx.moveTo(tx, ty);
    ctx.lineTo(tx - 6 * Math.cos(ang - 0.45), ty - 6 * Math.sin(ang - 0.45));
    ctx.lineTo(tx - 6 * Math.cos(ang + 0.45), ty - 6 * Math.sin(ang + 0.45)); ctx.closePath();
    ctx.fillStyle = '#2ca02c'; ctx.fill();
    const speed = Math.hypot(inlet.velocity_m_s[0], inlet.velocity_m_s[1]);
    items.push({ element: 'inlet', name: label('inlet', k, inlet.name), text: `inlet ${label('inlet', k, inlet.name)} (green): ${fmt(speed)} m/s, ${fmt(inlet.thickness_m)} m thick` });
  });
  (scene.walls || []).forEach((w, k) => {
    if (!w.motion) return;
    const now = wallOutline(w, t);
    if (!now.length) return;
    path(now); ctx.strokeStyle = '#1f77b4'; ctx.lineWidth = 2; ctx.stroke();
    let what;
    if (w.motion.rotate_rad_s) {
      // A spoke from the centre to the first vertex shows the turn of a round wall.
      const c = posed(w.motion, t, w.motion.centre_m || [0, 0]);
      path([c, now[0]]); ctx.setLineDash([4, 3]); ctx.lineWidth = 1; ctx.stroke(); ctx.setLineDash([]);
      const turned = w.motion.rotate_rad_s * Math.max(0, t - (w.motion.start_s || 0));
      what = `rotating at ${fmt(w.motion.rotate_rad_s)} rad/s, turned ${fmt(turned * 180 / Math.PI)}°`;
    } else {
      const v = w.motion.translate_m_s || [0, 0];
      what = `moving at (${fmt(v[0])}, ${fmt(v[1])}) m/s`;
    }
    items.push({ element: 'moving_wall', name: label('wall', k, w.name), text: `moving wall ${label('wall', k, w.name)} (blue, at t = ${fmt(t)} s): ${what}` });
  });
  if (legend) legend.replaceChildren(...items.map((i) => h('li', { 'data-element': i.element, 'data-name': i.name }, i.text)));
  return items;
}

/** Draws particles on the canvas: walls grey, material coloured by the field; the scene's outlets, inlets and moving walls on top. */
function drawFrame(canvas, bar, frame, key, timeLabel, note, scene, legend) {
  const ctx = canvas.getContext('2d');
  const W = canvas.width, H = canvas.height;
  ctx.fillStyle = '#fbfbfd'; ctx.fillRect(0, 0, W, H);
  // View: the material with a margin, only ever growing for this canvas, so the
  // picture does not jump; the walls are drawn where they fall inside it.
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (let i = 0; i < frame.n; i++) {
    if (frame.kinds[i] !== 0) continue;
    const x = frame.xy[2 * i], y = frame.xy[2 * i + 1];
    if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y;
  }
  for (const [x, y] of overlayPoints(scene, frame.time)) {
    if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y;
  }
  if (!Number.isFinite(x0)) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
  const margin = 0.35 * Math.max(x1 - x0, y1 - y0, 1e-3);
  x0 -= margin; x1 += margin; y0 -= margin * 0.5; y1 += margin * 0.5;
  const prev = canvas._view;
  if (prev) { x0 = Math.min(x0, prev[0]); x1 = Math.max(x1, prev[1]); y0 = Math.min(y0, prev[2]); y1 = Math.max(y1, prev[3]); }
  canvas._view = [x0, x1, y0, y1];
  const pad = 8;
  const scale = Math.min((W - 2 * pad) / (x1 - x0), (H - 2 * pad) / (y1 - y0));
  const ox = pad + ((W - 2 * pad) - (x1 - x0) * scale) / 2, oy = H - pad - ((H - 2 * pad) - (y1 - y0) * scale) / 2;
  // Lattice spacing from the two first material particles, for the dot size.
  let spacing = 0;
  const mat = [];
  for (let i = 0; i < frame.n && mat.length < 2; i++) if (frame.kinds[i] === 0) mat.push(i);
  if (mat.length === 2) spacing = Math.hypot(frame.xy[2 * mat[1]] - frame.xy[2 * mat[0]], frame.xy[2 * mat[1] + 1] - frame.xy[2 * mat[0] + 1]);
  const dot = Math.max(1.5, Math.min(8, spacing * scale || 2));
  const values = fieldValues(frame, key);
  let lo = Infinity, hi = -Infinity;
  if (values) for (let i = 0; i < frame.n; i++) if (frame.kinds[i] === 0 && Number.isFinite(values[i])) { lo = Math.min(lo, values[i]); hi = Math.max(hi, values[i]); }
  if (!(hi > lo)) { hi = (Number.isFinite(lo) ? lo : 0) + 1e-12; lo = Number.isFinite(lo) ? lo : 0; }
  ctx.fillStyle = '#9aa0a6';
  for (let i = 0; i < frame.n; i++) {
    if (frame.kinds[i] !== 1) continue;
    ctx.fillRect(ox + (frame.xy[2 * i] - x0) * scale - dot / 2, oy - (frame.xy[2 * i + 1] - y0) * scale - dot / 2, dot, dot);
  }
  for (let i = 0; i < frame.n; i++) {
    if (frame.kinds[i] !== 0) continue;
    const [r, g, b] = values ? colourMap((values[i] - lo) / (hi - lo)) : [200, 120, 40];
    ctx.fillStyle = `rgb(${r},${g},${b})`;
    ctx.fillRect(ox + (frame.xy[2 * i] - x0) * scale - dot / 2, oy - (frame.xy[2 * i + 1] - y0) * scale - dot / 2, dot, dot);
  }
  if (scene) {
    const drawn = drawOverlays(ctx, scene, frame.time, (p) => [ox + (p[0] - x0) * scale, oy - (p[1] - y0) * scale], scale, legend);
    for (const e of ['outlet', 'inlet', 'moving_wall']) canvas.dataset[`${e.replace('_w', 'W')}s`] = String(drawn.filter((d) => d.element === e).length);
  }
  const spec = FIELDS.find((f) => f.key === key);
  colourBar(bar, lo, hi, spec.label.split(' ')[0]);
  canvas.dataset.drawnParticles = String(frame.n);
  timeLabel.textContent = `t = ${frame.time.toFixed(4)} s${frame.step !== null ? `, step ${frame.step}` : ''}${values ? '' : ` – ${spec.label} is not in this run's output fields`}`;
  note.textContent = '';
}

// ----- probes -----
function parseCsv(text) {
  const lines = text.trim().split('\n');
  const header = lines.shift().split(',');
  return { header, rows: lines.map((l) => l.split(',').map(Number)) };
}
function col(t, name) { const i = t.header.indexOf(name); return i < 0 ? null : t.rows.map((r) => r[i]); }

async function probePlots(container, jobId, results) {
  const probes = results.files.filter((f) => f.path.startsWith('probes/') && f.path.endsWith('.csv'));
  if (!probes.length) { container.replaceChildren(h('p', { class: 'muted' }, 'This run wrote no probe files.')); return; }
  const fetchCsv = async (path) => parseCsv(await (await api(`/jobs/${jobId}/results/files/${path}`)).text());
  const tables = [];
  for (const f of probes) {
    const t = await fetchCsv(f.path).catch(() => null);
    if (t && t.rows.length) tables.push({ name: f.path.slice('probes/'.length, -4), t });
  }
  container.replaceChildren();
  delete container.dataset.live;
  probeFigures(container, tables, results.analytic);
}

/** The live curves so far (rows from the `probes` stream messages) as plots. */
function liveProbePlots(container, live) {
  const tables = [...live.values()].map((p) => ({
    name: p.name, t: { header: p.columns, rows: p.rows.map((r) => r.map((v) => (v === null ? NaN : v))) },
  }));
  if (!tables.length) return;
  container.replaceChildren();
  container.dataset.live = 'true';
  probeFigures(container, tables, null);
  container.appendChild(h('p', { class: 'muted' }, 'Live: the curves grow while the job runs; profiles and surfaces appear when it has finished.'));
}

function probeFigure(name, quantity, plot, points) {
  return h('figure', { class: 'probe', 'data-probe': name, 'data-quantity': quantity, 'data-points': String(points) }, linePlot(plot));
}

/** Figures of probe tables [{name, t: {header, rows}}]: one per time series, velocity profiles, surfaces. */
function probeFigures(container, tables, analyticProfiles) {
  const profiles = [];
  for (const { name, t } of tables) {
    const time = col(t, 'time_s');
    const over = (c) => time.map((x, i) => [x, col(t, c)[i]]);
    if (t.header.includes('front_x_m')) {
      const series = [{ name: 'front x', points: over('front_x_m') }];
      if (t.header.includes('rear_x_m')) series.push({ name: 'rear x', points: over('rear_x_m'), dashed: true });
      container.appendChild(probeFigure(name, 'front', { title: `Front position (${name})`, xLabel: 't (s)', yLabel: 'x (m)', series }, time.length));
    } else if (t.header.includes('kinetic_energy_j_per_m')) {
      container.appendChild(probeFigure(name, 'energy', {
        title: `Energy (${name})`, xLabel: 't (s)', yLabel: 'J/m',
        series: [{ name: 'kinetic', points: over('kinetic_energy_j_per_m') },
          { name: 'gravity work', points: over('gravity_work_j_per_m'), dashed: true }],
      }, time.length));
    } else if (t.header.includes('mass_kg_per_m')) {
      container.appendChild(probeFigure(name, 'discharged_mass', {
        title: `Discharged mass (${name})`, xLabel: 't (s)', yLabel: 'mass (kg/m)',
        series: [{ name: 'mass through the outlet', points: over('mass_kg_per_m') }],
      }, time.length));
      container.appendChild(probeFigure(name, 'discharge_rate', {
        title: `Discharge rate (${name})`, xLabel: 't (s)', yLabel: 'rate (kg/m/s)',
        series: [{ name: 'rate', points: over('rate_kg_per_m_s') }],
      }, time.length));
    } else if (t.header.includes('force_x_n_per_m')) {
      container.appendChild(probeFigure(name, 'wall_force', {
        title: `Wall force (${name})`, xLabel: 't (s)', yLabel: 'force (N/m)',
        series: [{ name: 'F x', points: over('force_x_n_per_m') }, { name: 'F y', points: over('force_y_n_per_m'), dashed: true }],
      }, time.length));
    } else if (t.header.includes('rms_normal_velocity_m_s')) {
      container.appendChild(probeFigure(name, 'normal_velocity', {
        title: `Bed-normal velocity (${name})`, xLabel: 't (s)', yLabel: 'v (m/s)',
        series: [{ name: 'rms v', points: over('rms_normal_velocity_m_s') },
          { name: 'largest |v|', points: over('max_normal_velocity_m_s'), dashed: true }],
      }, time.length));
    } else if (t.header.includes('max_density_deviation')) {
      container.appendChild(probeFigure(name, 'compression', {
        title: `Compression (${name})`, xLabel: 't (s)', yLabel: 'n/n0 − 1',
        series: [{ name: 'largest |n/n0 − 1|', points: over('max_density_deviation') },
          { name: 'largest n*/n0 − 1', points: over('max_compression'), dashed: true }],
      }, time.length));
    } else if (t.header.includes('u_m_s') && t.header.includes('y_m')) {
      profiles.push({ name, t });
    } else if (t.header.includes('surface_y_m')) {
      const times = [...new Set(time)];
      container.appendChild(probeFigure(name, 'free_surface', {
        title: `Free surface (${name})`, xLabel: 'x (m)', yLabel: 'y (m)',
        series: times.map((tt) => ({ name: `t = ${fmt(tt)} s`, points: t.rows.filter((r) => r[0] === tt).map((r) => [r[1], r[2]]) })),
      }, t.rows.length));
    }
  }
  // Velocity profiles: u against height, one curve per probe time; up to 4 probes.
  for (const { name, t } of profiles.slice(0, 4)) {
    const times = [...new Set(col(t, 'time_s'))];
    const iy = t.header.indexOf('y_m'), iu = t.header.indexOf('u_m_s'), ic = t.header.indexOf('count');
    const series = times.map((tt) => ({
      name: `t = ${fmt(tt)} s`,
      points: t.rows.filter((r) => r[0] === tt && (ic < 0 || r[ic] > 0)).map((r) => [r[iu], r[iy]]),
    }));
    const analytic = analyticProfiles?.[name];
    if (analytic) series.push({ name: 'analytic', points: analytic, dashed: true });
    container.appendChild(probeFigure(name, 'profile', { title: `Velocity profile (${name})`, xLabel: 'u (m/s)', yLabel: 'y (m)', series }, t.rows.length));
  }
  if (profiles.length > 4) container.appendChild(h('p', { class: 'muted' }, `${profiles.length - 4} more profile probe(s) in the archive.`));
}

function keyValues(title, rows) {
  return h('table', { class: 'kv', 'aria-label': title }, h('caption', {}, title),
    h('tbody', {}, rows.filter(([, v]) => v !== undefined).map(([k, v]) => h('tr', {}, h('th', { scope: 'row' }, k), h('td', {}, v)))));
}

function manifestTables(m) {
  const a = m.accuracy || {}, c = m.cost || {}, p = m.particles || {};
  const acc = keyValues('Accuracy', [
    ['max |n*/n0 − 1|', fmt(a.max_density_deviation)],
    ['max compression', fmt(a.max_compression)],
    ['energy ratio', a.energy_ratio === null ? '–' : fmt(a.energy_ratio)],
    ['max speed (m/s)', fmt(a.max_speed_m_s)],
    ['final max speed (m/s)', fmt(a.final_max_speed_m_s)],
    ['steady-state residual', a.steady_state_residual === null ? '–' : fmt(a.steady_state_residual)],
    ['unconverged viscous steps', String(a.viscous_unconverged_steps ?? '–')],
    ['pressure ringing (rms, largest / final)', a.pressure_ringing === undefined ? undefined : `${fmt(a.pressure_ringing)} / ${fmt(a.final_pressure_ringing)}`],
  ]);
  const cost = keyValues('Cost', [
    ['wall time', duration(c.wall_time_s)],
    ['threads', String(c.threads ?? '–')],
    ['steps', String(c.steps ?? '–')],
    ['particle-steps', fmt(c.particle_steps)],
    ['particle-steps/s', fmt(c.particle_steps_per_second)],
    ['particles', `${p.material ?? '–'} material, ${p.wall ?? '–'} wall, ${p.ghost ?? '–'} ghost`],
    ['Δt mean (s)', fmt(m.statistics?.dt_mean_s)],
    ['simulated (s)', `${fmt(m.simulated_time_s)} of ${fmt(m.end_time_s)}`],
  ]);
  const stages = (c.stages || []).map((s) => [s.name, `${fmt(s.seconds)} s`]);
  return [acc, cost, stages.length ? keyValues('Stage wall time', stages) : null];
}

// ----- job page -----
function jobView(id) {
  let job = null, results = null, frame = null, field = localStorage.getItem('grainflow-field') || 'speed';
  let socket = null, finished = false, loadedResults = false, scene = null;
  // Live probe curves: name -> {name, kind, columns, rows}, at the stream's epoch.
  const liveProbes = new Map();
  let probeEpoch = null, probeTimer = null;
  const title = h('h1', {}, 'Job');
  const stateEl = h('span', { id: 'job-state' });
  const progressEl = h('div', { id: 'job-progress' });
  const meta = h('dl', { class: 'meta' });
  const cancelBtn = h('button', { id: 'cancel-button', type: 'button', 'aria-label': 'Cancel this job', class: 'danger' }, 'Cancel');
  const download = h('a', { id: 'download-link', class: 'button', 'aria-label': 'Download the results as a tar archive', href: `${API}/jobs/${id}/results/archive`, download: `${id}.tar` }, 'Download results');
  const problem = h('div', { id: 'job-problem' });
  const canvas = h('canvas', { id: 'particles', width: 760, height: 320, role: 'img', 'aria-label': 'Particle view' });
  const bar = h('canvas', { id: 'colour-bar', width: 90, height: 320, role: 'img', 'aria-label': 'Colour bar' });
  const timeLabel = h('p', { id: 'frame-time', class: 'muted' }, 'waiting for a snapshot…');
  const note = h('p', { class: 'muted' });
  const fieldSelect = h('select', { id: 'field-select', 'aria-label': 'Colour particles by' },
    FIELDS.map((f) => h('option', { value: f.key, selected: f.key === field }, f.label)));
  fieldSelect.addEventListener('change', () => {
    field = fieldSelect.value; localStorage.setItem('grainflow-field', field);
    redraw();
  });
  const plots = h('div', { id: 'probe-plots', class: 'plots' }, h('p', { class: 'muted' }, 'Time-series probes (front, energy, discharge, wall force) appear here as the run samples them; profiles and surfaces when the job has finished.'));
  const legend = h('ul', { id: 'scene-legend', class: 'legend-list', 'aria-label': 'Boundaries in the particle view' });
  const redraw = () => { if (frame) drawFrame(canvas, bar, frame, field, timeLabel, note, scene, legend); };
  const figures = h('div', { id: 'manifest', class: 'figures' });
  const files = h('div', { id: 'files' });
  main().replaceChildren(
    h('p', {}, h('a', { href: '#/' }, '← all jobs')),
    h('div', { class: 'toolbar' }, title, stateEl, h('span', { class: 'spacer' }), cancelBtn, download),
    progressEl, problem, meta,
    h('section', { class: 'live', 'aria-label': 'Particles' },
      h('div', { class: 'toolbar' }, h('h2', {}, 'Particles'), h('label', { for: 'field-select' }, 'Colour by'), fieldSelect),
      h('div', { class: 'viewer' }, canvas, bar), timeLabel, legend, note),
    h('section', { 'aria-label': 'Probes' }, h('h2', {}, 'Probes'), plots),
    h('section', { 'aria-label': 'Results' }, h('h2', {}, 'Results'), figures, files));

  const render = () => {
    title.textContent = job.scene_name;
    stateEl.replaceChildren(badge(job.state));
    progressEl.replaceChildren(progressBar(job.progress.fraction, 'job progress'),
      ` t = ${fmt(job.progress.time_s)} s, step ${job.progress.step}`);
    meta.replaceChildren(...[
      ['id', h('code', {}, job.id)], ['owner', job.owner], ['submitted', shortTime(job.submitted_at)],
      ['started', shortTime(job.started_at)], ['finished', shortTime(job.finished_at)],
      ['wall time', duration(wallSeconds(job))], ['attempts', `${job.attempts} of ${job.max_attempts}`],
      ['results', bytes(job.result_size_bytes)],
    ].flatMap(([k, v]) => [h('dt', {}, k), h('dd', {}, v)]));
    cancelBtn.disabled = TERMINAL.has(job.state) || job.state === 'cancelling';
    download.classList.toggle('disabled', !job.result_location);
    if (job.error || job.diagnosis) {
      problem.replaceChildren(h('div', { class: `alert ${job.state === 'failed' ? 'error' : 'info'}`, role: 'alert' },
        h('strong', {}, job.state === 'failed' ? 'The run failed: ' : `Job ${job.state}: `), job.error || '',
        job.diagnosis ? h('table', { class: 'kv', 'aria-label': 'Diagnosis' }, h('caption', {}, 'Guard diagnosis'),
          h('tbody', {}, Object.entries(job.diagnosis).map(([k, v]) => h('tr', {}, h('th', { scope: 'row' }, k), h('td', {}, typeof v === 'number' ? fmt(v) : (typeof v === 'object' ? JSON.stringify(v) : String(v)))))))
          : null));
    } else problem.replaceChildren();
  };

  const loadResults = async () => {
    if (loadedResults) return;
    loadedResults = true;
    try { results = await apiJson(`/jobs/${id}/results`); } catch (e) { figures.replaceChildren(h('p', { class: 'muted' }, `No results: ${e.message}`)); return; }
    files.replaceChildren(h('details', {}, h('summary', {}, `${results.files.length} files, ${bytes(results.total_size_bytes)}`),
      h('ul', {}, results.files.map((f) => h('li', {}, h('a', { href: `${API}/jobs/${id}/results/files/${f.path}`, class: 'file-link' }, f.path), ` (${bytes(f.size_bytes)})`)))));
    if (results.manifest) figures.replaceChildren(...manifestTables(results.manifest).filter(Boolean));
    await probePlots(plots, id, results);
    // Without a live frame, show the last stored snapshot.
    if (!frame) {
      const snaps = results.files.filter((f) => f.path.endsWith('.vtu')).map((f) => f.path).sort();
      const last = snaps[snaps.length - 1];
      if (last) {
        try {
          const text = await (await api(`/jobs/${id}/results/files/${last}`)).text();
          frame = parseVtu(text, results.manifest?.simulated_time_s ?? job.progress.time_s);
          scene = scene || results.manifest?.scene || null;
          redraw();
          timeLabel.textContent += ` (last stored snapshot, ${last})`;
        } catch (e) { note.textContent = `cannot read ${last}: ${e.message}`; }
      }
    }
  };

  const refresh = async () => {
    job = await apiJson(`/jobs/${id}`);
    render();
    if (!scene) {
      // The scene's outlets, inlets and moving walls are drawn over the particles.
      try { scene = await apiJson(`/jobs/${id}/scene`); redraw(); } catch (_) { /* drawn without them */ }
    }
    if (TERMINAL.has(job.state)) { finished = true; await loadResults(); }
  };

  let retry = 0, retryTimer = null, closed = false;
  const connect = () => {
    if (finished || closed) return;
    socket = new WebSocket(wsUrl(`/jobs/${id}/stream`));
    socket.binaryType = 'arraybuffer';
    socket.onopen = () => { retry = 0; setStatus(''); };
    socket.onmessage = (ev) => {
      if (typeof ev.data !== 'string') {
        try { frame = decodeFrame(ev.data); redraw(); } catch (e) { note.textContent = e.message; }
        return;
      }
      const msg = JSON.parse(ev.data);
      if (msg.type === 'state' || msg.type === 'final') { job = msg.job; render(); }
      if (msg.type === 'progress') {
        const p = msg.progress;
        job.progress = { time_s: p.time_s, step: p.step, fraction: p.fraction };
        progressEl.replaceChildren(progressBar(p.fraction, 'job progress'),
          ` t = ${fmt(p.time_s)} / ${fmt(p.end_time_s)} s, step ${p.step}, ${fmt(p.steps_per_second)} steps/s, ETA ${duration(p.eta_s)}`);
      }
      if (msg.type === 'probes' && !loadedResults) {
        if (msg.epoch !== probeEpoch) { liveProbes.clear(); probeEpoch = msg.epoch; }
        for (const p of msg.probes) {
          const have = liveProbes.get(p.name)?.rows || [];
          liveProbes.set(p.name, { name: p.name, kind: p.kind, columns: p.columns, rows: have.slice(0, p.start).concat(p.rows) });
        }
        // At most a few redraws a second, however fast rows come.
        if (probeTimer === null) probeTimer = setTimeout(() => { probeTimer = null; if (!loadedResults) liveProbePlots(plots, liveProbes); }, 250);
      }
      if (msg.type === 'final') { finished = true; loadResults(); }
    };
    socket.onclose = () => {
      if (finished || closed) return;
      retry += 1;
      setStatus(`live stream lost; reconnecting (attempt ${retry})`);
      retryTimer = setTimeout(connect, Math.min(10000, 500 * 2 ** Math.min(retry, 5)));
    };
  };
  onLeave(() => { closed = true; clearTimeout(retryTimer); clearTimeout(probeTimer); if (socket) socket.close(); });

  cancelBtn.addEventListener('click', async () => {
    cancelBtn.disabled = true;
    try {
      const reply = await apiJson(`/jobs/${id}/cancel`, { method: 'POST' });
      // The stream may already have delivered the final state: never step back from it.
      if (!finished) { job = reply; render(); }
    } catch (e) { setStatus(`cancel failed: ${e.message}`); cancelBtn.disabled = false; }
  });
  download.addEventListener('click', async (ev) => {
    if (!token()) return; // a plain link works without a token
    ev.preventDefault();
    const r = await api(`/jobs/${id}/results/archive`);
    const url = URL.createObjectURL(await r.blob());
    const a = h('a', { href: url, download: `${id}.tar` });
    document.body.appendChild(a); a.click(); a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  });

  refresh().then(() => { if (!finished) connect(); }).catch((e) => {
    main().replaceChildren(h('div', { class: 'alert error', role: 'alert' }, e.status === 404 ? `No job ${id} on this server.` : e.message), h('p', {}, h('a', { href: '#/' }, '← all jobs')));
  });
  // The stream covers live updates; a slow poll keeps the page right if it cannot connect.
  poll(async () => { if (job && !finished && (!socket || socket.readyState !== WebSocket.OPEN)) await refresh(); }, 5000);
}

// ----- submit page -----
function submitView() {
  const caseSelect = h('select', { id: 'case-select', 'aria-label': 'Example scene' }, h('option', { value: '' }, 'choose a case…'));
  const loadBtn = h('button', { type: 'button', id: 'load-case' }, 'Load case');
  const upload = h('input', { type: 'file', id: 'scene-file', accept: '.toml,.json,text/plain,application/json', 'aria-label': 'Upload a scene file' });
  const text = h('textarea', { id: 'scene-text', spellcheck: 'false', rows: 24, 'aria-label': 'Scene text (TOML or JSON)', placeholder: 'Paste a scene (TOML or JSON), upload a file or load a case.' });
  const overrides = h('textarea', { id: 'overrides', rows: 4, spellcheck: 'false', 'aria-label': 'Overrides, one key=value per line', placeholder: 'time.end_s=0.05\nnumerics.particle_spacing_m=0.005' });
  const owner = h('input', { id: 'owner', type: 'text', 'aria-label': 'Owner', value: localStorage.getItem('grainflow-owner') || '' });
  const checkBtn = h('button', { type: 'button', id: 'validate-button' }, 'Check and estimate');
  const submitBtn = h('button', { type: 'submit', id: 'submit-button', class: 'primary' }, 'Submit job');
  const issues = h('div', { id: 'issues', 'aria-live': 'polite' });
  const annotated = h('ol', { id: 'annotated', class: 'annotated', 'aria-label': 'Scene with problems marked' });
  const estimate = h('div', { id: 'estimate', 'aria-live': 'polite' });
  const form = h('form', { id: 'submit-form', class: 'submit' },
    h('div', { class: 'editor' },
      h('div', { class: 'toolbar' },
        h('label', { for: 'case-select' }, 'Start from'), caseSelect, loadBtn,
        h('label', { for: 'scene-file' }, 'or upload'), upload),
      h('label', { for: 'scene-text' }, 'Scene'), text,
      h('label', { for: 'overrides' }, 'Overrides (key=value per line, like --set)'), overrides,
      h('label', { for: 'owner' }, 'Owner'), owner,
      h('div', { class: 'buttons' }, checkBtn, submitBtn)),
    h('div', { class: 'side' }, h('h2', {}, 'Check'), issues, estimate, annotated));
  main().replaceChildren(h('h1', {}, 'Submit a scene'), form);

  apiJson('/cases').then((list) => {
    for (const c of list.cases) caseSelect.appendChild(h('option', { value: c.name, title: c.summary }, c.name));
  }).catch((e) => setStatus(`cases: ${e.message}`));
  const loadCase = async () => {
    if (!caseSelect.value) return;
    const r = await api(`/cases/${caseSelect.value}`);
    text.value = await r.text();
    text.dataset.format = 'toml';
    check();
  };
  loadBtn.addEventListener('click', loadCase);
  caseSelect.addEventListener('change', loadCase);
  upload.addEventListener('change', async () => {
    const f = upload.files[0]; if (!f) return;
    text.value = await f.text();
    text.dataset.format = f.name.endsWith('.json') ? 'json' : 'toml';
    check();
  });
  const request = () => {
    const headers = new Headers();
    const isJson = text.dataset.format === 'json' || text.value.trim().startsWith('{');
    headers.set('content-type', isJson ? 'application/json' : 'application/toml');
    const sets = overrides.value.split('\n').map((l) => l.trim()).filter(Boolean);
    // One JSON header: the browser would join repeated x-grainflow-override headers with ", ".
    if (sets.length) headers.set('x-grainflow-overrides', JSON.stringify(sets));
    if (owner.value.trim()) headers.set('x-grainflow-owner', owner.value.trim());
    return { method: 'POST', headers, body: text.value };
  };
  const showIssues = (list) => {
    const byLine = new Map();
    for (const i of list) if (i.line) byLine.set(i.line, [...(byLine.get(i.line) || []), i]);
    issues.replaceChildren(h('div', { class: 'alert error', role: 'alert' }, `${list.length} problem(s):`,
      h('ul', { class: 'issue-list' }, list.map((i) => h('li', {},
        i.line ? h('a', { href: '#', class: 'goto', onclick: (ev) => { ev.preventDefault(); selectLine(text, i.line); } }, `line ${i.line}${i.column ? `:${i.column}` : ''}`) : h('span', {}, 'overrides'),
        ': ', i.path ? h('code', {}, i.path) : '', i.path ? ': ' : '', i.message)))));
    const lines = text.value.split('\n');
    annotated.replaceChildren(...lines.map((l, k) => {
      const here = byLine.get(k + 1);
      return h('li', { class: here ? 'bad' : '', 'data-line': k + 1 }, h('code', {}, l || ' '),
        here ? here.map((i) => h('div', { class: 'issue', role: 'note' }, `↑ ${i.path ? `${i.path}: ` : ''}${i.message}`)) : null);
    }).filter((li, k) => byLine.size && [...byLine.keys()].some((n) => Math.abs(n - 1 - k) <= 2)));
  };
  const check = async () => {
    if (!text.value.trim()) return null;
    const r = await api('/scenes/validate', request());
    const body = await r.json().catch(() => null);
    if (r.ok) {
      issues.replaceChildren(h('div', { class: 'alert ok', role: 'status' }, `Valid: ${body.scene_name}`));
      annotated.replaceChildren();
      const e = body.estimate || {};
      estimate.replaceChildren(keyValues('Estimated cost', [
        ['particles', `${e.material_particles} material, ${e.total_particles} in all`],
        ['time step', `${fmt(e.dt_s)} s (${e.dt_limit} limit)`],
        ['steps', String(e.steps)],
        ['particle-steps', fmt(e.particle_steps)],
        ['predicted wall time', e.predicted_wall_s ? duration(e.predicted_wall_s) : 'not calibrated on this server'],
      ]));
      return true;
    }
    estimate.replaceChildren();
    if (r.status === 422 && body?.error?.code === 'invalid_scene') showIssues(body.error.details || []);
    else issues.replaceChildren(h('div', { class: 'alert error', role: 'alert' }, body?.error?.message || `HTTP ${r.status}`));
    return false;
  };
  let debounce = null;
  const later = () => { clearTimeout(debounce); debounce = setTimeout(check, 700); };
  text.addEventListener('input', later);
  overrides.addEventListener('input', later);
  checkBtn.addEventListener('click', check);
  form.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    localStorage.setItem('grainflow-owner', owner.value.trim());
    submitBtn.disabled = true;
    try {
      const r = await api('/jobs', request());
      const body = await r.json().catch(() => null);
      if (r.status === 201) { location.hash = `#/jobs/${body.id}`; return; }
      if (r.status === 422 && body?.error?.code === 'invalid_scene') showIssues(body.error.details || []);
      else issues.replaceChildren(h('div', { class: 'alert error', role: 'alert' }, body?.error?.message || `HTTP ${r.status}`));
    } catch (e) {
      issues.replaceChildren(h('div', { class: 'alert error', role: 'alert' }, e.message));
    } finally { submitBtn.disabled = false; }
  });
  onLeave(() => clearTimeout(debounce));
}

function selectLine(textarea, line) {
  const lines = textarea.value.split('\n');
  const start = lines.slice(0, line - 1).reduce((n, l) => n + l.length + 1, 0);
  textarea.focus();
  textarea.setSelectionRange(start, start + (lines[line - 1] || '').length);
  const lh = textarea.scrollHeight / Math.max(1, lines.length);
  textarea.scrollTop = Math.max(0, (line - 3) * lh);
}
