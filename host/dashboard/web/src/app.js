// SPDX-License-Identifier: Apache-2.0
// The dashboard page: state over Server-Sent Events (20-30 Hz), a stale alarm when nothing
// live arrived for 500 ms, the reels, platforms, 3D view, timing and event log, and the
// operator's commands (E-STOP always, arming ones with the operator token). Three.js is a
// bundle of its own (view3d.js), loaded once the geometry is known: the E-STOP and the reels
// must work before half a megabyte of 3D library has been parsed on a slow machine.

const STALE_MS = 500;
const $ = (id) => document.getElementById(id);
const fmt = (v, d = 1) => (v === null || v === undefined || Number.isNaN(v) ? '--' : Number(v).toFixed(d));

let lastMsgMs = 0;
let lastState = null;
let view = null;
let geometry = null;
window.cdliStats = { messages: 0, staleSince: null };

function buildReels() {
  for (let p = 0; p < 2; ++p) {
    const row = $(`reels-${p}`);
    for (let n = 0; n < 8; ++n) {
      const d = document.createElement('div');
      d.className = 'reel state-UNKNOWN';
      d.id = `reel-${p}-${n}`;
      d.innerHTML = `<span class="name">${p === 0 ? 'L' : 'R'}${n}</span><span class="state">--</span>
        <div class="bar"><div class="fill"></div><div class="lim lo"></div><div class="lim hi"></div><div class="sp"></div></div>
        <div class="nums"><span class="t">--</span> / <span class="s">--</span> N</div>
        <div class="nums">L <span class="len">--</span> m, v <span class="v">--</span> m/s</div>
        <div class="fault"></div>
        <div class="wd" title="the age of its last status in bridge cycles; the receive errors on its bus">age <span class="age">--</span> cyc, bus err <b class="rej">--</b></div>
        <div class="wd wdc" title="the reel's own watchdog counters (its heartbeat): host timeouts, late control periods, rejected frames, withheld IWDG kicks, cause of its last reset">
          hto <b class="hto">--</b> late <b class="late">--</b> rx <b class="rxe">--</b> wdg <b class="wdg">--</b> <span class="boot">--</span></div>`;
      row.appendChild(d);
    }
  }
}

function buildPlatforms() {
  const host = $('platforms');
  for (let p = 0; p < 2; ++p) {
    const d = document.createElement('div');
    d.className = 'plat';
    d.id = `plat-${p}`;
    d.innerHTML = `<h3>${p === 0 ? 'Left' : 'Right'}: <span class="summary">--</span></h3>
      <div>reels alive <b class="alive">--</b>, stop phase <span class="stop">--</span></div>
      <div>p <span class="pos">--</span> m</div><div>q <span class="quat">--</span></div>
      <svg class="top" width="220" height="160" viewBox="0 0 220 160"></svg>
      <div>OTD margin <b class="otd">--</b> N, hazards <span class="haz">--</span></div>
      <table><tr><th></th><th>x</th><th>y</th><th>z</th><th>rx</th><th>ry</th><th>rz</th></tr>
      <tr class="cls"><td>class</td></tr><tr class="ha"><td>h_a</td></tr><tr class="hr"><td>h_r</td></tr></table>`;
    for (const r of ['cls', 'ha', 'hr']) {
      const tr = d.querySelector(`tr.${r}`);
      for (let i = 0; i < 6; ++i) tr.appendChild(document.createElement('td'));
    }
    host.appendChild(d);
  }
}

function renderReel(p, r, tauMin, tauMax, busErrors) {
  const d = $(`reel-${p}-${r.node}`);
  if (!d) return;
  d.className = `reel state-${r.state}${r.live ? '' : ' dead'}`;
  d.querySelector('.state').textContent = r.state;
  const scale = (tauMax || 1000) * 1.1;
  const pct = (v) => `${Math.max(0, Math.min(100, (100 * v) / scale))}%`;
  d.querySelector('.fill').style.width = pct(r.tension_N);
  d.querySelector('.sp').style.left = pct(r.setpoint_N);
  d.querySelector('.lim.lo').style.left = pct(tauMin);
  d.querySelector('.lim.hi').style.left = pct(tauMax);
  d.querySelector('.t').textContent = fmt(r.tension_N);
  d.querySelector('.s').textContent = fmt(r.setpoint_N);
  d.querySelector('.len').textContent = fmt(r.length_m, 3);
  d.querySelector('.v').textContent = fmt(r.speed_m_s, 3);
  d.querySelector('.fault').textContent = r.fault_names ? `fault: ${r.fault_names}` : '';
  d.dataset.faults = String(r.faults);
  d.querySelector('.age').textContent = r.age_cycles;
  const rej = d.querySelector('.rej');
  rej.textContent = busErrors;
  rej.className = `rej${busErrors > 0 ? ' warn' : ''}`;
  const wdc = d.querySelector('.wdc');
  const setCount = (cls, v) => {
    const b = wdc.querySelector(cls);
    b.textContent = v;
    b.className = `${cls.slice(1)}${v > 0 ? ' warn' : ''}`;
  };
  setCount('.hto', r.host_timeouts);
  setCount('.late', r.period_misses);
  setCount('.rxe', r.reel_rx_errors);
  setCount('.wdg', r.wdg_withheld);
  wdc.querySelector('.boot').textContent = r.reset_cause;
  wdc.classList.toggle('old', !r.heartbeat_live);
  d.dataset.hostTimeouts = String(r.host_timeouts);
  d.title = `fw ${r.fw_version.toString(16)} config ${r.config_hash.toString(16)}`;
}

function quatToYaw(q) {
  const [w, x, y, z] = q;
  return Math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
}

function renderTopView(svg, p, ps) {
  if (!geometry || !geometry.valid) return;
  const g = geometry.platforms[p];
  const lo = g.ws_lo_m, hi = g.ws_hi_m;
  const fx = geometry.frame_m[0], fy = geometry.frame_m[1];
  // The whole frame footprint, centred; y up on screen.
  const s = Math.min(200 / fx, 140 / fy);
  const X = (x) => 110 + x * s, Y = (y) => 80 - y * s;
  const anchors = g.anchor_m;
  const cx = anchors.reduce((a, v) => a + v[0], 0) / 8, cy = anchors.reduce((a, v) => a + v[1], 0) / 8;
  const tx = (x) => X(x - cx), ty = (y) => Y(y - cy);
  const pos = ps.p_m;
  const yaw = quatToYaw(ps.q_wxyz);
  const px = tx(pos[0]), py = ty(pos[1]);
  const ex = px + 12 * Math.cos(yaw), ey = py - 12 * Math.sin(yaw);
  svg.innerHTML = `<rect x="${tx(Math.min(lo[0], hi[0]))}" y="${ty(Math.max(lo[1], hi[1]))}" width="${Math.abs(hi[0] - lo[0]) * s}"
      height="${Math.abs(hi[1] - lo[1]) * s}" fill="none" stroke="#5dade2" stroke-dasharray="4 2"/>
    ${anchors.map((a) => `<circle cx="${tx(a[0])}" cy="${ty(a[1])}" r="2" fill="#888"/>`).join('')}
    <circle class="platform-dot" cx="${px}" cy="${py}" r="5" fill="#f5b041"/>
    <line x1="${px}" y1="${py}" x2="${ex}" y2="${ey}" stroke="#f5b041" stroke-width="2"/>
    <text x="4" y="12" fill="#9aa7b4" font-size="10">top view, workspace box dashed</text>`;
}

const STOP_PHASES = ['none', 'hold', 'ramp', 'disarm', 'stopped'];
function renderPlatform(p, ps, slow) {
  const d = $(`plat-${p}`);
  // What is true of this platform: its reels' states, how many are alive, its stop phase. The
  // host state is the machine's and shown once, in the header.
  const sum = d.querySelector('.summary');
  sum.textContent = ps.reel_summary;
  const n = ps.reels.length;
  sum.className = `summary${n === 8 && ps.reels.every((r) => r.state === ps.reels[0].state) ? '' : ' bad'}`;
  const alive = d.querySelector('.alive');
  alive.textContent = `${ps.reels_alive}/8`;
  alive.className = `alive${ps.reels_alive === 8 ? '' : ' bad'}`;
  d.querySelector('.stop').textContent = STOP_PHASES[ps.stop_phase] || ps.stop_phase;
  d.querySelector('.pos').textContent = ps.p_m.map((v) => fmt(v, 3)).join(', ');
  d.querySelector('.quat').textContent = ps.q_wxyz.map((v) => fmt(v, 3)).join(', ');
  d.querySelector('.otd').textContent = fmt(ps.otd_margin_N);
  d.querySelector('.haz').textContent = `0x${(ps.hazards >>> 0).toString(16).padStart(4, '0')}`;
  const fill = (cls, vals, f) => {
    const tds = d.querySelectorAll(`tr.${cls} td`);
    for (let i = 0; i < 6; ++i) f(tds[i + 1], vals[i]);
  };
  fill('cls', ps.dof_class, (td, v) => { td.textContent = v; td.className = `cls-${v}`; });
  fill('ha', ps.h_a, (td, v) => { td.textContent = fmt(v); });
  fill('hr', ps.h_r, (td, v) => { td.textContent = fmt(v); });
  if (slow) renderTopView(d.querySelector('svg.top'), p, ps);
}

function renderMachine(m) {
  const h = $('machine-state');
  h.textContent = m.host_state;
  h.className = `host hs-${m.host_state}`;
}

function renderTiming(s) {
  const b = s.bridge;
  const rows = [
    ['cycles', b.cycles], ['deadline misses (5 %)', b.misses], ['skipped', b.skipped],
    ['period p50 / p99.9', `${fmt(b.period_p50_us)} / ${fmt(b.period_p999_us)} us`],
    ['jitter p99.9', `${fmt(b.jitter_p999_us)} us`],
    ['compute p50 / p99 / p99.9 / max', `${fmt(b.compute_p50_us)} / ${fmt(b.compute_p99_us)} / ${fmt(b.compute_p999_us)} / ${fmt(b.compute_max_us)} us`],
    ['CAN tx errors / rx errors', `${b.can_tx_errors} / ${b.can_rx_errors}`],
    ['CAN rx not errors: before a heartbeat / for others', `${b.can_rx_no_epoch} / ${b.can_rx_foreign}`],
    ['DDS queue drops', b.dds_queue_drops], ['SCHED_FIFO / mlock', `${b.rt_fifo} / ${b.rt_memory_locked}`],
  ];
  $('timing').innerHTML = rows.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join('');
  // The bridge's receive path per bus, by reason: only errors are errors.
  const busRows = [];
  s.platforms.forEach((ps, p) => ps.buses.forEach((bus, k) => {
    busRows.push(`<tr id="bus-${p}-${k}"><td>${p === 0 ? 'L' : 'R'}${k} (reels ${4 * k}-${4 * k + 3})</td><td>${bus.frames}</td>
      <td class="err err-${bus.errors > 0 ? 'yes' : 'no'}">${bus.errors}</td><td>${bus.no_epoch}</td><td>${bus.foreign}</td></tr>`);
  }));
  $('buses').innerHTML = `<tr><th>bus</th><th>frames</th><th>errors</th><th>before heartbeat</th><th>for others</th></tr>${busRows.join('')}`;
  const live = (ok) => `<span class="${ok ? 'live-yes' : 'live-no'}">${ok ? 'alive' : 'LOST'}</span>`;
  let reelsLive = 0;
  for (const p of s.platforms) for (const r of p.reels) if (r.live) ++reelsLive;
  $('liveliness').innerHTML = `bridge ${live(b.live)} (stats ${fmt(b.age_ms, 0)} ms ago) &nbsp; VEM ${live(s.vem.live)}
    &nbsp; reels <b id="reels-live">${reelsLive}</b>/16 alive &nbsp; CAN e-stop ${s.can_estop ? 'on' : 'off'}`;
}

let eventsKey = '';
function renderEvents(evs) {
  // Rebuilt only when the log changed: the list is the page's largest piece of DOM.
  const key = evs.length ? `${evs.length}/${evs[0].seq}/${evs[0].t_ms}` : '0';
  if (key === eventsKey) return;
  eventsKey = key;
  $('events').innerHTML = evs.map((e) => {
    const t = new Date(e.t_ms).toISOString().substring(11, 23);
    const esc = e.text.replace(/[&<>]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;' })[c]);
    return `<li class="sev-${e.severity}">${t} [${['bridge', 'VEM', 'dashboard', 'ctl', 'sim'][e.source] || e.source}] ${esc}</li>`;
  }).join('');
}

let renders = 0;
function render(s) {
  lastState = s;
  // The reels and states at the full rate; the slower panels (top views, timing) at a quarter.
  const slow = renders++ % 4 === 0;
  renderMachine(s.machine);
  for (let p = 0; p < 2; ++p) {
    const ps = s.platforms[p];
    for (const r of ps.reels) renderReel(p, r, ps.tau_min_N, ps.tau_max_N, ps.buses[r.node >> 2].errors);
    renderPlatform(p, ps, slow);
  }
  if (slow) renderTiming(s);
  renderEvents(s.events);
  if (view) view.update(s);
}

// Live means: a message arrived within 500 ms AND the bridge's data in it is itself fresh.
function checkStale() {
  const now = Date.now();
  let why = null;
  if (now - lastMsgMs > STALE_MS) {
    why = lastMsgMs === 0 ? 'no data from the dashboard yet' : `no update from the dashboard for ${now - lastMsgMs} ms`;
  } else if (lastState && !lastState.platforms.some((p) => p.live || p.reels_live)) {
    const age = Math.max(...lastState.platforms.map((p) => p.age_ms));
    why = age < 0 ? 'no data from the bridge yet' : `bridge silent for ${fmt(age, 0)} ms: values are NOT live`;
  }
  const stale = why !== null;
  document.body.classList.toggle('stale', stale);
  if (stale) {
    $('stale-banner').textContent = `STALE: ${why}`;
    if (window.cdliStats.staleSince === null) window.cdliStats.staleSince = now;
  } else {
    window.cdliStats.staleSince = null;
  }
}

function connect() {
  const es = new EventSource('/api/stream');
  es.onmessage = (ev) => {
    lastMsgMs = Date.now();
    window.cdliStats.messages += 1;
    try { render(JSON.parse(ev.data)); } catch (e) { console.error(e); }
    if (!geometry) loadGeometry();
  };
  es.onerror = () => { /* EventSource reconnects by itself; the stale alarm covers the gap */ };
}

let geometryPending = false;
async function loadGeometry() {
  if (geometryPending) return;
  geometryPending = true;
  try {
    const g = await (await fetch('/api/geometry')).json();
    if (g.valid) {
      geometry = g;
      const sc = document.createElement('script');
      sc.src = 'view3d.js';
      sc.onload = () => {
        try { view = new window.CdliView3d($('view3d'), g); } catch (e) { console.error('3D view:', e); }
      };
      document.body.appendChild(sc);
    }
  } catch (e) { /* retried on the next message */ }
  geometryPending = false;
}

function nonce() {
  const a = new Uint32Array(2);
  crypto.getRandomValues(a);
  return (a[0] & 0x1fffff) * 4294967296 + a[1] + 1;
}

function showResult(ok, text) {
  const r = $('cmd-result');
  r.className = ok ? 'ok' : 'err';
  r.textContent = text;
}

async function command(op) {
  const token = $('token').value.trim();
  const body = { op, nonce: nonce(), expires_ms: Date.now() + 5000 };
  if (token) body.token = token;
  try {
    const res = await fetch('/api/command', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
    const j = await res.json();
    showResult(res.ok, res.ok ? `${op}: ${j.text || 'ok'}` : `${op} refused (${res.status}): ${j.error}`);
  } catch (e) {
    showResult(false, `${op}: dashboard unreachable`);
  }
}

async function estop() {
  window.cdliStats.estopClickMs = Date.now();
  try {
    const res = await fetch('/api/estop', { method: 'POST', keepalive: true });
    const j = await res.json();
    window.cdliStats.estopHandledMs = j.handled_unix_ms;
    showResult(res.ok, `E-STOP sent (DDS ${j.dds ? 'ok' : 'FAILED'}, CAN frames ${j.can_frames})`);
  } catch (e) {
    showResult(false, 'E-STOP: dashboard unreachable: use the hardwired stop');
  }
}

buildReels();
buildPlatforms();
$('estop').addEventListener('click', estop);
$('btn-enable').addEventListener('click', () => command('enable'));
$('btn-activate').addEventListener('click', () => command('set_mode'));
$('btn-clear').addEventListener('click', () => command('clear_faults'));
$('btn-disable').addEventListener('click', () => command('disable'));
document.addEventListener('keydown', (e) => { if (e.key === 'Escape') estop(); });
setInterval(checkStale, 50);
connect();
