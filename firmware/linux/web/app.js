// ridgeline head: the web page's script. Polls the head's JSON endpoints (firmware/linux/README.md
// "Web page"): the latest profile several times a second, the health, settings and last scan once
// a second; settings go to POST /api/command, the same command path as the wire protocol.
// No libraries, no network beyond the head. For tests, <body> carries data-* attributes saying
// what has been drawn and where (data-profiles, data-plot-rect, data-map-scan, data-map-rect, data-bar-rect).
'use strict';

const TRACE = '#e4002b';  // the profile trace: a red the colour scale does not contain
const NO_DATA = [48, 48, 48];
// viridis (matplotlib), 9 stops from low to high.
const VIRIDIS = [[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
                 [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]];
const $ = (id) => document.getElementById(id);

function colour(t) {
  t = Math.min(Math.max(t, 0), 1) * (VIRIDIS.length - 1);
  const i = Math.min(Math.floor(t), VIRIDIS.length - 2), f = t - i;
  const a = VIRIDIS[i], b = VIRIDIS[i + 1];
  return [0, 1, 2].map((k) => Math.round(a[k] + (b[k] - a[k]) * f));
}

async function getJSON(url, options) {
  const r = await fetch(url, Object.assign({cache: 'no-store'}, options || {}));
  const j = await r.json();
  if (!r.ok) throw Object.assign(new Error(j.error || ('HTTP ' + r.status)), {body: j});
  return j;
}

function rectOf(el) {
  const r = el.getBoundingClientRect();
  return [Math.round(r.left + window.scrollX), Math.round(r.top + window.scrollY), Math.round(r.width),
          Math.round(r.height)].join(',');
}

// Tick positions: about n "nice" steps (1, 2, 5 x 10^k) over [lo, hi].
function ticks(lo, hi, n) {
  const raw = (hi - lo) / n, p = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw);
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(+v.toFixed(6));
  return out;
}

// ---- the live profile
let profilesDrawn = 0, lastSequence = null, zRange = null;

function drawProfile(p) {
  const c = $('profile'), g = c.getContext('2d');
  const W = c.width, H = c.height, L = 56, R = 12, T = 10, B = 34;
  g.fillStyle = '#fff';
  g.fillRect(0, 0, W, H);
  const xs = p.x_mm, zs = p.z_mm;
  let x0 = Infinity, x1 = -Infinity, z0 = Infinity, z1 = -Infinity;
  for (let i = 0; i < xs.length; ++i) {
    if (zs[i] === null) continue;
    x0 = Math.min(x0, xs[i]); x1 = Math.max(x1, xs[i]);
    z0 = Math.min(z0, zs[i]); z1 = Math.max(z1, zs[i]);
  }
  if (!(x1 > x0)) { x0 = xs.length ? Math.min(...xs) : 0; x1 = xs.length ? Math.max(...xs) : 1; }
  if (!(x1 > x0)) x1 = x0 + 1;
  if (!(z1 >= z0)) { z0 = 0; z1 = 1; }
  // Z grows to take a higher part in and shrinks slowly, so the axis does not jump per profile.
  const pad = Math.max((z1 - z0) * 0.1, 0.5);
  if (zRange === null) zRange = [z0 - pad, z1 + pad];
  zRange = [Math.min(z0 - pad, zRange[0] * 0.95 + (z0 - pad) * 0.05), Math.max(z1 + pad, zRange[1] * 0.95 + (z1 + pad) * 0.05)];
  const [za, zb] = zRange;
  const px = (x) => L + (x - x0) / (x1 - x0) * (W - L - R);
  const pz = (z) => H - B - (z - za) / (zb - za) * (H - T - B);
  g.strokeStyle = '#e0e0e0'; g.fillStyle = '#444'; g.lineWidth = 1; g.font = '12px sans-serif';
  g.textAlign = 'center';
  for (const v of ticks(x0, x1, 8)) {
    g.beginPath(); g.moveTo(px(v), T); g.lineTo(px(v), H - B); g.stroke();
    g.fillText(v.toString(), px(v), H - B + 14);
  }
  g.fillText('X, mm', (L + W - R) / 2, H - 4);
  g.textAlign = 'right';
  for (const v of ticks(za, zb, 5)) {
    g.beginPath(); g.moveTo(L, pz(v)); g.lineTo(W - R, pz(v)); g.stroke();
    g.fillText(v.toString(), L - 6, pz(v) + 4);
  }
  g.save(); g.translate(14, (T + H - B) / 2); g.rotate(-Math.PI / 2); g.textAlign = 'center';
  g.fillText('Z, mm', 0, 0); g.restore();
  g.strokeStyle = '#888'; g.strokeRect(L, T, W - L - R, H - T - B);
  // The trace, broken where the line had no point.
  g.strokeStyle = TRACE; g.lineWidth = 2; g.beginPath();
  let pen = false;
  for (let i = 0; i < xs.length; ++i) {
    if (zs[i] === null) { pen = false; continue; }
    if (pen) g.lineTo(px(xs[i]), pz(zs[i])); else g.moveTo(px(xs[i]), pz(zs[i]));
    pen = true;
  }
  g.stroke();
  ++profilesDrawn;
  document.body.dataset.profiles = profilesDrawn;
  document.body.dataset.plotRect = [Math.round(c.getBoundingClientRect().left + L), Math.round(c.getBoundingClientRect().top + T),
                                    W - L - R, H - T - B].join(',');
}

let profileBusy = false;
async function pollProfile() {
  if (profileBusy) return;
  profileBusy = true;
  try {
    const p = await getJSON('/api/profile');
    if (p.sequence !== null && p.sequence !== lastSequence) {
      lastSequence = p.sequence;
      drawProfile(p);
      const valid = p.z_mm.filter((z) => z !== null).length;
      $('profile-info').textContent = 'sequence ' + p.sequence + ', ' + valid + ' of ' + p.points + ' points, exposure ' +
                                      p.exposure_us + ' \u00b5s';
    }
  } catch (e) {
    $('state').textContent = 'no connection';
    $('state').className = 'badge';
  } finally {
    profileBusy = false;
  }
}

// ---- the last scan: map, colour scale, results
let mapScan = null;

function fmt(v, d) { return v === null || v === undefined ? '\u2013' : v.toFixed(d); }

async function drawMap(s) {
  const r = await fetch('/api/scan/map', {cache: 'no-store'});
  if (!r.ok) return;
  const cells = new Int32Array(await r.arrayBuffer());
  const w = s.width_cells, h = s.height_cells;
  if (cells.length !== w * h || w === 0) return;
  const lo = s.z_min_mm === null ? 0 : s.z_min_mm, hi = s.z_max_mm === null ? 1 : s.z_max_mm;
  const span = hi > lo ? hi - lo : 1;
  const img = new ImageData(w, h);
  for (let i = 0; i < cells.length; ++i) {
    const c = cells[i] === -2147483648 ? NO_DATA : colour((cells[i] / 1000 - lo) / span);
    img.data[4 * i] = c[0]; img.data[4 * i + 1] = c[1]; img.data[4 * i + 2] = c[2]; img.data[4 * i + 3] = 255;
  }
  const off = document.createElement('canvas');
  off.width = w; off.height = h;
  off.getContext('2d').putImageData(img, 0, 0);
  const c = $('map'), g = c.getContext('2d');
  // Square cells in mm: X across, the scan's Y down.
  const wmm = w * s.dx_mm, hmm = h * s.dy_mm, k = Math.min(668 / wmm, 400 / hmm);
  c.width = Math.round(wmm * k);
  c.height = Math.max(Math.round(hmm * k), 160);
  g.fillStyle = '#fff'; g.fillRect(0, 0, c.width, c.height);
  g.imageSmoothingEnabled = false;
  g.drawImage(off, 0, 0, Math.round(wmm * k), Math.round(hmm * k));
  // The colour bar: the highest value at the top.
  const b = $('colourbar'), bg = b.getContext('2d');
  for (let y = 0; y < b.height; ++y) {
    const col = colour(1 - y / (b.height - 1));
    bg.fillStyle = 'rgb(' + col.join(',') + ')';
    bg.fillRect(0, y, b.width, 1);
  }
  $('bar-max').textContent = fmt(s.z_max_mm, 3) + ' mm';
  $('bar-min').textContent = fmt(s.z_min_mm, 3) + ' mm';
  $('bar-unit').textContent = s.levelled ? 'height above the datum' : 'Z of the map as built';
  document.body.dataset.mapScan = s.scan_id;
  document.body.dataset.barRect = rectOf(b);
  document.body.dataset.mapRect = rectOf(c);
}

function showResults(s) {
  const body = $('results').tBodies[0];
  body.textContent = '';
  for (const m of s.regions) {
    const tr = body.insertRow();
    for (const v of [String(m.id), fmt(m.volume_mm3, 3), fmt(m.area_mm2, 2), fmt(m.min_height_mm, 3),
                     fmt(m.max_height_mm, 3), fmt(m.mean_height_mm, 3)])
      tr.insertCell().textContent = v;
  }
  const foot = $('results').tFoot;
  foot.textContent = '';
  const tr = foot.insertRow();
  tr.insertCell().textContent = 'Total';
  tr.insertCell().textContent = fmt(s.volume_mm3, 3);
  const note = tr.insertCell();
  note.colSpan = 4;
  note.textContent = s.true_volume_mm3 === null ? '' : 'simulated part: ' + fmt(s.true_volume_mm3, 3) + ' mm\u00b3';
  if (!s.measured) note.textContent = 'not measured';
}

async function pollScan() {
  try {
    const s = await getJSON('/api/scan');
    if (s.scan_id === null || s.scan_id === mapScan) return;
    mapScan = s.scan_id;
    $('scan-info').textContent = 'scan ' + s.scan_id + ', ' + s.frames + ' profiles, ' + s.width_cells + ' x ' +
                                 s.height_cells + ' cells of ' + s.dx_mm + ' x ' + s.dy_mm + ' mm';
    showResults(s);
    await drawMap(s);
  } catch (e) { /* shown by the profile's poll */ }
}

// ---- health and settings
const HEALTH = [['uptime_ms', 'uptime, ms'], ['frames_captured', 'frames captured'], ['frames_dropped', 'frames dropped'],
                ['frames_queue_full', 'dropped: frame queue full'], ['frames_failed', 'frames failed'],
                ['profiles_sent', 'profiles sent'], ['scans_completed', 'scans completed'],
                ['scans_unmeasured', 'scans unmeasured'], ['frames_lost_in_analysis', 'frames lost in analysis'],
                ['frames_skipped', 'frames no edge took'], ['edge_timeouts', 'edges without a frame'],
                ['frames_rejected', 'frames rejected (links)'], ['frame_queue_depth', 'frame queue depth'],
                ['commands', 'commands'], ['commands_refused', 'commands refused'],
                ['chain_ms_per_frame', 'chain, ms per frame'], ['finish_ms_per_scan', 'scan finish, ms'],
                ['web_profiles_skipped', 'profiles the page skipped']];

async function pollHealth() {
  try {
    const h = await getJSON('/api/health');
    const body = $('health').tBodies[0];
    body.textContent = '';
    for (const [key, label] of HEALTH) {
      const tr = body.insertRow();
      tr.insertCell().textContent = label;
      const td = tr.insertCell();
      td.textContent = h[key] === null ? '\u2013' : String(h[key]);
      td.id = 'health-' + key;
    }
    document.body.dataset.health = '1';
    $('summary').textContent = h.profiles_sent + ' profiles, ' + h.scans_completed + ' scans';
  } catch (e) { /* shown by the profile's poll */ }
}

let settingsShown = false;
function showSettings(s) {
  $('state').textContent = s.running ? 'running' : 'stopped';
  $('state').className = 'badge ' + (s.running ? 'running' : 'stopped');
  if (!settingsShown || document.activeElement !== $('exposure')) $('exposure').value = s.exposure_us;
  if (!settingsShown || document.activeElement !== $('threshold')) $('threshold').value = s.thresholds.gradient_threshold_dn;
  $('exposure').min = s.limits.min_exposure_us;
  $('exposure').max = s.limits.max_exposure_us;
  $('threshold').max = s.limits.max_level_dn;
  settingsShown = true;
}

async function pollSettings() {
  try { showSettings(await getJSON('/api/settings')); } catch (e) { /* shown by the profile's poll */ }
}

async function command(body) {
  const out = $('command-result');
  try {
    const r = await getJSON('/api/command', {method: 'POST', headers: {'Content-Type': 'application/json'},
                                             body: JSON.stringify(body)});
    out.className = 'note';
    out.textContent = body.command + ': ' + r.reply;
    showSettings(r.settings);
  } catch (e) {
    out.className = 'note error';
    out.textContent = body.command + ': ' + e.message;
  }
}

$('set-exposure').onclick = () => command({command: 'set_exposure', exposure_us: Number($('exposure').value)});
$('set-threshold').onclick = () => command({command: 'set_thresholds', gradient_threshold_dn: Number($('threshold').value)});
$('start').onclick = () => command({command: 'start'});
$('stop').onclick = () => command({command: 'stop'});

// ?frames=N: N profile polls one after the other, everything else once, then nothing more
// (<body data-done>): what a headless browser's test loads, so that no timer keeps it running.
const frames = Number(new URLSearchParams(location.search).get('frames') || 0);
if (frames > 0) {
  (async () => {
    await pollSettings();
    await pollHealth();
    await pollScan();
    for (let k = 0; k < frames; ++k) await pollProfile();
    document.body.dataset.done = '1';
  })();
} else {
  pollSettings(); pollHealth(); pollProfile(); pollScan();
  setInterval(pollProfile, 150);
  setInterval(pollHealth, 1000);
  setInterval(pollSettings, 1000);
  setInterval(pollScan, 1000);
}
