// SPDX-License-Identifier: Apache-2.0
// The dashboard in a real headless Chromium (Debian's, driven by playwright-core) against a
// running system: 16 cdli-reel processes on four UDP CAN buses (one behind a HIL slot whose
// plant can cut its cable), cdli-bridge, cdli-dashboard with the CAN e-stop on every bus, and
// an independent CAN observer that reports each reel's own state frames. Checks, in order:
//   the page loads and shows 16 reels whose values change;
//   arming without the token is refused (page, HTTP API and cdli-ctl), with no change;
//   bad requests get their 4xx (bad JSON, unknown command, oversized, replayed, expired);
//   enable and activate with the token bring both platforms to ACTIVE;
//   the machine's host state is shown once; each platform shows its own reels' summary;
//   a healthy machine shows 0 CAN receive errors on every bus and 0 watchdog counts on every reel;
//   a cut cable turns that reel red with its reason;
//   a killed bridge turns the page stale, and the reels it left energised count the host
//   timeout: once a bridge runs again the page shows each reel's count, equal to the one in the
//   reel's own heartbeat on CAN;
//   E-STOP puts every reel in ESTOP within 100 ms of the click (the reels' own CAN frames),
//   and the page shows it.
// Screenshots go to docs/. Any missing piece (npm modules, Chromium) is a failure, never a skip.
'use strict';
const { spawn, spawnSync } = require('child_process');
const fs = require('fs');
const os = require('os');
const path = require('path');
const readline = require('readline');

const env = (k) => {
  const v = process.env[k];
  if (!v) throw new Error(`environment variable ${k} is not set (run this through ctest)`);
  return v;
};
const BIN = {
  reel: env('CDLI_REEL'), bridge: env('CDLI_BRIDGE'), dashboard: env('CDLI_DASHBOARD'), ctl: env('CDLI_CTL'),
  hil: env('CDLI_HIL_PLANT'), observer: env('CDLI_OBSERVER'),
};
const CONFIG = env('CDLI_CONFIG');
const DOCS = env('CDLI_DOCS');
const NODE_MODULES = env('CDLI_NODE_MODULES');
const OUT = env('CDLI_OUT');
env('CYCLONEDDS_URI');
const CHROMIUM = '/usr/bin/chromium';

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const t0 = Date.now();
const log = (...a) => console.log(`[${((Date.now() - t0) / 1000).toFixed(2)} s]`, ...a);
let results = { checks: [] };
let failures = 0;
// What the machine did on its own before any fault was injected: a reel in TIMEOUT/FAULT or a
// hazard of the bridge. On this shared 2-core box a scheduling stall can do that; the scenario
// then runs once more (and says so). A failure of the dashboard on a healthy machine does not.
let injected = false;
const machineTrouble = [];
let ATTEMPT = 1;
function check(cond, what, detail = '') {
  results.checks.push({ what, ok: !!cond, detail: String(detail) });
  console.log(`${cond ? '[  PASSED  ]' : '[  FAILED  ]'} ${((Date.now() - t0) / 1000).toFixed(1)} s: ${what}${detail !== '' ? ` (${detail})` : ''}`);
  if (!cond) failures += 1;
  return !!cond;
}
function must(cond, what, detail = '') {
  if (!check(cond, what, detail)) throw new Error(`fatal: ${what}`);
}

const children = [];
function start(name, args, opts = {}) {
  const p = spawn(args[0], args.slice(1), { stdio: ['ignore', 'pipe', 'pipe'], ...opts });
  p.name = name;
  p.lines = [];
  p.exited = null;
  const rl = readline.createInterface({ input: p.stdout });
  rl.on('line', (l) => { p.lines.push(l); if (p.onLine) p.onLine(l); });
  p.stderr.on('data', (d) => { p.err = (p.err || '') + d.toString(); });
  p.on('exit', (code, sig) => { p.exited = { code, sig }; });
  children.push(p);
  return p;
}
async function waitFor(pred, timeoutMs, stepMs = 50) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    // An attempt on a machine that faulted on its own stops at once (the rerun needs the time).
    if (ATTEMPT < MAX_ATTEMPTS && !injected && machineTrouble.length > 0) throw new Error(`machine trouble: ${machineTrouble[0]}`);
    const v = await pred();
    if (v) return v;
    if (Date.now() > end) return null;
    await sleep(stepMs);
  }
}
function cleanup() {
  for (const p of children) if (p.exited === null) { try { p.kill('SIGTERM'); } catch (e) { /* gone */ } }
}
process.on('exit', cleanup);

let pageRef = null;
async function main() {
  must(fs.existsSync(CHROMIUM), `Chromium is at ${CHROMIUM}`, 'scripts/setup.sh installs Debian\'s chromium');
  let chromium;
  try {
    ({ chromium } = require(path.join(NODE_MODULES, 'playwright-core')));
  } catch (e) {
    must(false, 'playwright-core is installed', `${NODE_MODULES}: ${e.message} (the build runs npm ci)`);
  }

  const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'cdli-dash-'));
  const tokenPath = path.join(tmp, 'operator.token');
  const base = 20000 + ((process.pid + ATTEMPT * 1777) % 4000) * 4;
  const buses = [0, 1, 2, 3].map((b) => `udp:239.255.0.1:${base + b}`);
  const hilInstance = `dash${process.pid}a${ATTEMPT}`;
  const CUT = { platform: 1, node: 5 };

  // The HIL plant of the reel whose cable is cut later.
  const hil = start('hil', [BIN.hil, '--instance', hilInstance, '--slot', String(CUT.platform * 8 + CUT.node)]);
  must(await waitFor(() => hil.lines.some((l) => l.includes('ready')), 5000), 'the HIL plant is up', hil.err || '');

  // The browser starts while the machine boots (both take seconds on a loaded machine).
  const browserP = chromium.launch({
    executablePath: CHROMIUM,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
      '--disable-sync', '--no-first-run'],
  });
  browserP.catch(() => {});
  // 16 reels, provisioned like a factory flash, then running with their own plants.
  const reelArgs = [];
  for (let p = 0; p < 2; ++p) {
    for (let n = 0; n < 8; ++n) {
      const params = path.join(tmp, `reel-${p}-${n}.nvm`);
      reelArgs.push({ p, n, common: [BIN.reel, '--node', String(n), '--platform', String(p), '--params', params, '--bus', buses[p * 2 + (n >> 2)]] });
    }
  }
  // The live system's factory flash for the 1 kHz board when it is built (host/live), else the
  // reel's own (the MCU's gains, which ring on a 1 kHz loop).
  let provisioned;
  if (process.env.CDLI_PROVISION) {
    const pr = spawnSync(process.env.CDLI_PROVISION, [CONFIG, ...reelArgs.map(({ common }) => common[common.indexOf('--params') + 1])], { encoding: 'utf8' });
    provisioned = [pr.status];
    results.provisioning = 'host/live (1 kHz gains)';
  } else {
    provisioned = await Promise.all(reelArgs.map(({ common }) => new Promise((resolve) => {
      const c = spawn(common[0], [...common.slice(1), '--watchdog-ms', '5000', '--provision'], { stdio: 'ignore' });
      c.on('exit', (code) => resolve(code));
    })));
    results.provisioning = 'cdli-reel --provision';
  }
  must(provisioned.every((c) => c === 0), `all 16 reels provisioned (${results.provisioning})`, provisioned.join(','));
  for (const { p, n, common } of reelArgs) {
    const extra = p === CUT.platform && n === CUT.node ? ['--hil', hilInstance] : [];
    start(`reel-${p}-${n}`, [...common, '--watchdog-ms', '5000', '--run-for-s', '120', ...extra]);
  }
  const obs = start('observer', [BIN.observer, ...buses]);
  const reelState = {};  // "p-n" -> [{t_ms, state, faults}]
  const reelCounters = {};  // "p-n" -> [{t_ms, host_timeouts, period_misses, rx_errors, reset_cause}]
  const estopFrames = [];
  obs.onLine = (l) => {
    try {
      const j = JSON.parse(l);
      if (j.state !== undefined) (reelState[`${j.platform}-${j.node}`] ||= []).push(j);
      if (j.host_timeouts !== undefined) (reelCounters[`${j.platform}-${j.node}`] ||= []).push(j);
      if (j.state !== undefined && (j.state === 5 || j.state === 6) && !injected) {
        machineTrouble.push(`reel ${j.platform}/${j.node} state ${j.state} faults 0x${j.faults.toString(16)}`);
      }
      if (j.estop_sender !== undefined) estopFrames.push(j);
    } catch (e) { /* not JSON */ }
  };
  must(await waitFor(() => obs.lines.length > 0, 5000), 'the CAN observer is up', obs.err || '');

  // Exposure: a non-loopback bind needs --allow-remote and a token, or the dashboard refuses to
  // start (it binds nothing: the refusal comes first).
  const home = { ...process.env, HOME: tmp };
  const r1 = spawnSync(BIN.dashboard, ['--bind', '0.0.0.0', '--port', '0'], { encoding: 'utf8', env: home, timeout: 10000 });
  check(r1.status === 1 && r1.stderr.includes('--allow-remote'), 'a non-loopback bind without --allow-remote is refused', r1.stderr.trim());
  const r2 = spawnSync(BIN.dashboard, ['--bind', '0.0.0.0', '--port', '0', '--allow-remote'], { encoding: 'utf8', env: home, timeout: 10000 });
  check(r2.status === 1 && r2.stderr.includes('no operator token'), 'a non-loopback bind without a token is refused', r2.stderr.trim());
  check(!fs.existsSync(path.join(tmp, '.config')), 'a refused start creates no token file');
  const dash = start('dashboard', [BIN.dashboard, '--port', '0', '--token', tokenPath, ...buses.flatMap((b) => ['--can', b])]);
  const urlLine = await waitFor(() => dash.lines.find((l) => l.includes('http://')), 10000);
  must(urlLine, 'cdli-dashboard listens', dash.err || '');
  const url = urlLine.match(/http:\/\/[0-9.:]+\//)[0];
  log(`dashboard at ${url}`);
  const tokenLine = dash.lines.findIndex((l) => l.includes('new operator token'));
  must(tokenLine >= 0, 'the dashboard created the operator token and printed it once');
  const token = dash.lines[tokenLine + 1].trim();
  const mode = fs.statSync(tokenPath).mode & 0o777;
  check(mode === 0o600, 'the token file is 0600', mode.toString(8));
  check(/^[0-9a-f]{64}$/.test(token), 'the printed token is 64 hex digits', token.length);

  const bridgeArgs = [BIN.bridge, '--config', CONFIG, '--udp-base', String(base), '--no-sensors', '--no-mlock',
    '--token', tokenPath, '--run-for-s', '100'];
  const bridge = start('bridge', bridgeArgs);

  const browser = await browserP;
  log('Chromium is up');
  try {
    const page = await browser.newPage({ viewport: { width: 1600, height: 1250 } });
    pageRef = page;
    log('page created');
    page.on('console', (m) => { if (m.type() === 'error') log('page console:', m.text()); });
    await page.goto(url, { waitUntil: 'domcontentloaded' });
    log('page loaded');
    const api = (method, p, body, headers = { 'Content-Type': 'application/json' }) =>
      page.evaluate(async ([m, u, b, h]) => {
        const r = await fetch(u, { method: m, headers: h, body: b });
        return { status: r.status, body: await r.text() };
      }, [method, p, body, headers]);
    const shot = async (name) => {
      const ts = Date.now();
      await page.screenshot({ path: path.join(DOCS, name) });
      log(`screenshot docs/${name} (${Date.now() - ts} ms)`);
    };
    // The host's state is the machine's (one state machine for both platforms): shown once.
    const hostStates = () => page.evaluate(() => [document.getElementById('machine-state').textContent]);
    const platSummary = () => page.evaluate(() => [0, 1].map((p) => ({
      summary: document.querySelector(`#plat-${p} .summary`).textContent,
      alive: document.querySelector(`#plat-${p} .alive`).textContent,
    })));
    const reelCountersOnPage = () => page.evaluate(() => Object.fromEntries([...document.querySelectorAll('.reel')].map((d) => [
      d.id.replace('reel-', ''), { hto: Number(d.querySelector('.hto').textContent), rxe: Number(d.querySelector('.rxe').textContent),
        late: Number(d.querySelector('.late').textContent), boot: d.querySelector('.boot').textContent }])));
    const busesOnPage = () => page.evaluate(() => [...document.querySelectorAll('#buses tr[id]')].map((tr) => ({
      id: tr.id, cells: [...tr.querySelectorAll('td')].map((td) => td.textContent) })));

    // 1. The page loads and shows 16 reels whose values change.
    must(await waitFor(async () => (await page.locator('.reel').count()) === 16, 20000), 'the page shows 16 reels');
    const live = await waitFor(async () => !(await page.evaluate(() => document.body.classList.contains('stale'))), 20000, 50);
    must(live, 'the page goes live once the bridge publishes');
    const ready = await waitFor(async () => (await hostStates()).every((s) => s.endsWith('READY')), 20000, 100);
    must(ready, 'both platforms reach READY (self-test passed)', (await hostStates()).join(' '));
    const seen = {};
    for (let k = 0; k < 20; ++k) {
      const vals = await page.evaluate(() => [...document.querySelectorAll('.reel')].map((d) => [d.id,
        d.querySelector('.t').textContent, d.querySelector('.state').textContent]));
      for (const [id, t, st] of vals) (seen[id] ||= { t: new Set(), st }).t.add(t);
      if (Object.values(seen).filter((v) => v.t.size > 1).length === 16) break;
      await sleep(100);
    }
    const changing = Object.values(seen).filter((v) => v.t.size > 1).length;
    const withState = Object.values(seen).filter((v) => v.st !== '--').length;
    check(withState === 16, 'every reel shows a reported state', withState);
    check(changing === 16, 'every reel\'s measured tension changes on the page within 2 s', `${changing}/16`);
    const geometryReady = await waitFor(() => page.evaluate(() => document.querySelector('#view3d canvas') !== null), 20000);
    check(geometryReady, 'the 3D view is built from the Geometry topic');
    check(await page.evaluate(() => document.querySelectorAll('#host-states .host').length === 1 && !document.getElementById('host-0')),
      'the host state is shown once, as the machine\'s, not per platform');
    const sumReady = await waitFor(async () => {
      const ps = await platSummary();
      return ps.every((x) => x.summary === '8 IDLE' && x.alive === '8/8') ? ps : null;
    }, 5000, 100);
    check(sumReady, 'each platform shows its own reels: "8 IDLE", 8/8 alive', JSON.stringify(await platSummary()));
    // A healthy machine: no receive error on any bus (frames for other listeners and the
    // start-up frames before a heartbeat are counted apart), no watchdog count on any reel.
    const busesReady = await waitFor(async () => {
      const b = await busesOnPage();
      return b.length === 4 && b.every((x) => Number(x.cells[1]) > 0) ? b : null;
    }, 5000, 100);
    check(busesReady && busesReady.every((x) => x.cells[2] === '0'), 'the page shows 0 CAN receive errors on all 4 buses of a healthy machine',
      JSON.stringify(busesReady));
    results.buses_at_ready = busesReady;
    const countersReady = await waitFor(async () => {
      const c = await reelCountersOnPage();
      return Object.keys(c).length === 16 && Object.values(c).every((x) => x.boot !== '--') ? c : null;
    }, 5000, 100);
    check(countersReady && Object.values(countersReady).every((x) => x.hto === 0 && x.rxe === 0 && x.boot === 'power-on'),
      'every reel shows its watchdog counters: 0 host timeouts, 0 rx errors, last reset power-on', JSON.stringify(countersReady));
    await shot('dashboard-ready.png');

    // 2. Arming without the token is refused, everywhere, and nothing changes.
    await page.fill('#token', '');
    await page.click('#btn-enable');
    const refused = await waitFor(async () => {
      const t = await page.textContent('#cmd-result');
      return t.includes('refused') ? t : null;
    }, 3000);
    check(refused && refused.includes('401'), 'the page: Enable without the token is refused with 401', refused);
    const n = () => Math.floor(Math.random() * 2 ** 50) + 1;
    const wrong = await api('POST', '/api/command', JSON.stringify({ op: 'enable', token: '00'.repeat(32), nonce: n(), expires_ms: Date.now() + 5000 }));
    check(wrong.status === 403, 'HTTP: enable with a wrong token gets 403', wrong.body);
    const ctlNoToken = spawnSync(BIN.ctl, ['enable', '--token', path.join(tmp, 'absent.token'), '--json'], { encoding: 'utf8', timeout: 10000 });
    check(ctlNoToken.status === 4, 'cdli-ctl enable without a token file exits 4', `${ctlNoToken.status} ${ctlNoToken.stdout}${ctlNoToken.stderr}`);
    await sleep(300);
    check((await hostStates()).every((s) => s.endsWith('READY')), 'after the refusals both platforms are still READY',
      (await hostStates()).join(' '));
    // Bad requests.
    const bad = await api('POST', '/api/command', '{"op": "enable",');
    check(bad.status === 400 && bad.body.includes('bad JSON'), 'HTTP: bad JSON gets 400', bad.body);
    const unk = await api('POST', '/api/command', JSON.stringify({ op: 'self_destruct' }));
    check(unk.status === 400 && unk.body.includes('unknown command'), 'HTTP: an unknown command gets 400', unk.body);
    const big = await api('POST', '/api/command', JSON.stringify({ op: 'disable', name: 'x'.repeat(5000) }));
    check(big.status === 413, 'HTTP: an oversized body gets 413', big.status);
    const expired = await api('POST', '/api/command', JSON.stringify({ op: 'enable', token, nonce: n(), expires_ms: Date.now() - 1000 }));
    check(expired.status === 410, 'HTTP: an expired command gets 410', expired.body);
    const ctype = await api('POST', '/api/command', '{"op":"disable"}', { 'Content-Type': 'text/plain' });
    check(ctype.status === 415, 'HTTP: a body that is not application/json gets 415', ctype.body);
    check((await hostStates()).every((s) => s.endsWith('READY')), 'after the bad requests both platforms are still READY');

    // cdli-ctl against the live system.
    const st = spawnSync(BIN.ctl, ['status', '--json'], { encoding: 'utf8', timeout: 10000 });
    let stj = null;
    try { stj = JSON.parse(st.stdout); } catch (e) { /* checked below */ }
    check(st.status === 0 && stj && stj.platforms.length === 2 && stj.platforms.every((p) => p.reels.length === 8),
      'cdli-ctl status --json lists 2 x 8 reels', `${st.status} ${st.stderr}`);
    check(stj && stj.machine_state === 'READY' && stj.platforms.every((p) => p.reels.every((r) => r.watchdog && r.watchdog.host_timeouts === 0)
      && p.buses.every((b) => b.errors === 0)),
    'cdli-ctl status --json: the machine READY, each reel\'s watchdog counters at 0, 0 errors on each bus', st.stdout.slice(0, 300));
    const info = spawnSync(BIN.ctl, ['info'], { encoding: 'utf8', timeout: 10000 });
    check(info.status === 0 && (info.stdout.match(/^[LR][0-7] {2}firmware \d+\.\d+\.\d+ {2}config 0x[0-9a-f]{8} .* host timeouts 0 /gm) || []).length === 16,
      'cdli-ctl info prints firmware version, config hash and watchdog counters of 16 reels', info.status);
    // Parameters through the bridge to a reel's own parameter service (the reels are IDLE).
    const ctl = (...a) => spawnSync(BIN.ctl, ['--token', tokenPath, '--json', ...a], { encoding: 'utf8', timeout: 10000 });
    const pj = (r) => { try { return JSON.parse(r.stdout); } catch (e) { return {}; } };
    // A reel that is IDLE on its own CAN status now (the parameter service refuses others).
    const idle = Object.entries(reelState).filter(([, v]) => v[v.length - 1].state === 2).map(([k]) => k).sort();
    const pick = idle.includes('1-2') ? '1-2' : idle[0] || '1-2';
    const R = `${pick[0] === '0' ? 'L' : 'R'}${pick[2]}`;
    log(`parameters on ${R}`);
    const g0 = ctl('params', 'get', R, 'reel.pretension');
    const v0 = pj(g0).value;
    check(g0.status === 0 && Number.isFinite(v0) && v0 > 0, `cdli-ctl params get ${R} reel.pretension reads a value`, `${g0.status} ${g0.stdout}${g0.stderr}`);
    const v1 = v0 + 1.5;  // exact in float for these magnitudes
    const s1 = ctl('params', 'set', R, 'reel.pretension', String(v1));
    const g1 = ctl('params', 'get', R, 'reel.pretension');
    check(s1.status === 0 && g1.status === 0 && pj(g1).value === v1, `params set then get reads back ${v1} N`,
      `${s1.stdout}${s1.stderr} ${g1.stdout}`);
    const s2 = ctl('params', 'set', R, 'reel.pretension', '5000');
    check(s2.status === 1 && pj(s2).text.includes('out of range'), 'params set out of range is refused by the reel (exit 1)', `${s2.status} ${s2.stdout}`);
    const s3 = ctl('params', 'set', R, 'no.such', '1');
    check(s3.status === 1 && pj(s3).text.includes('unknown parameter'), 'an unknown parameter is refused (exit 1)', `${s3.status} ${s3.stdout}`);
    const s4 = ctl('params', 'set', R, 'reel.pretension', String(v0));
    check(s4.status === 0, `params set restores ${v0} N`, s4.stdout);
    const sv = ctl('params', 'save', R);
    check(sv.status === 0, 'params save stores the set on the reel', `${sv.status} ${sv.stdout}`);
    const w = spawnSync(BIN.ctl, ['watch', '--count', '2', '--json'], { encoding: 'utf8', timeout: 10000 });
    check(w.status === 0 && w.stdout.trim().split('\n').length === 2, 'cdli-ctl watch --count 2 refreshes twice', `${w.status}`);
    results.ctl_status = st.stdout;
    results.ctl_info = info.stdout;

    // A replay of an accepted arming command is refused (a parameter save of an idle reel: the
    // one arming command that changes nothing here).
    const nonce = n();
    const saveBody = JSON.stringify({ op: 'param_save', platform: Number(pick[0]), node: Number(pick[2]), token, nonce, expires_ms: Date.now() + 5000 });
    const first = await api('POST', '/api/command', saveBody);
    const again = await api('POST', '/api/command', saveBody);
    check(first.status === 200 && again.status === 409 && again.body.includes('replayed'),
      'HTTP: an accepted arming command sent again gets 409', `${first.status} ${first.body} then ${again.status} ${again.body}`);

    // 3. Enable and activate with the token: signed here, verified by the bridge.
    await page.fill('#token', token);
    await page.click('#btn-enable');
    const reelsNow = () => Object.entries(reelState).map(([k, v]) => `${k}:${v[v.length - 1].state}/0x${v[v.length - 1].faults.toString(16)}`).join(' ');
    const stoppedOnItsOwn = async (hs) => {
      if (hs.some((x) => x.endsWith('SAFE_STOP'))) machineTrouble.push(`host SAFE_STOP before any injection: ${(await page.textContent('#events')).slice(0, 200)}`);
    };
    const armed = await waitFor(async () => {
      const hs = await hostStates();
      await stoppedOnItsOwn(hs);
      return hs.every((x) => x.endsWith('ARMED'));
    }, 15000, 100);
    must(armed, 'Enable with the token arms both platforms',
      `${await page.textContent('#cmd-result')} ${(await hostStates()).join(' ')}; reels ${reelsNow()}; events: ${(await page.textContent('#events')).slice(0, 300)}`);
    await page.click('#btn-activate');
    const active = await waitFor(async () => {
      const hs = await hostStates();
      await stoppedOnItsOwn(hs);
      return hs.every((x) => x.endsWith('ACTIVE'));
    }, 10000, 100);
    must(active, 'Activate with the token brings both platforms to ACTIVE',
      `${(await hostStates()).join(' ')}; reels ${reelsNow()}; events: ${(await page.textContent('#events')).slice(0, 300)}`);
    const sumActive = await waitFor(async () => {
      const ps = await platSummary();
      return ps.every((x) => x.summary === '8 ACTIVE' && x.alive === '8/8') ? ps : null;
    }, 3000, 50);
    check(sumActive, 'each platform shows "8 ACTIVE", 8/8 alive', JSON.stringify(await platSummary()));

    // 4. A cut cable turns that reel red with its reason. At once: the cut needs a reel that
    //    is tracking a tension (an idle reel's brake holds nothing to lose).
    const cutId = `#reel-${CUT.platform}-${CUT.node}`;
    // The cut reel's setpoint and tension at the cut (the firmware's collapse rule needs a
    // command of at least safety.cut_min_command, 150 N; below it a cut reads as tension-low).
    results.cut_reel_at_cut = await page.evaluate((id) => ({
      tension_N: document.querySelector(`${id} .t`).textContent, setpoint_N: document.querySelector(`${id} .s`).textContent }), cutId);
    const tCut = Date.now();
    injected = true;
    process.kill(hil.pid, 'SIGUSR1');
    const red = await waitFor(() => page.evaluate((id) => {
      const d = document.querySelector(id);
      return d.classList.contains('state-FAULT') ? d.querySelector('.fault').textContent : null;
    }, cutId), 5000);
    check(red !== null, 'the cut reel turns FAULT on the page', red !== null ? red : JSON.stringify(reelState[`${CUT.platform}-${CUT.node}`]));
    // The reason on the page is the one the reel itself reports on CAN (the observer's copy).
    const cutKey = `${CUT.platform}-${CUT.node}`;
    const same = await waitFor(async () => {
      const h = reelState[cutKey] || [];
      const own = h.length ? h[h.length - 1].faults : -1;
      const shown = await page.evaluate((id) => Number(document.querySelector(id).dataset.faults), cutId);
      return own > 0 && own === shown ? { own, text: await page.textContent(`${cutId} .fault`) } : null;
    }, 3000);
    check(same !== null && same.text.startsWith('fault: '), 'the page names the fault the reel reports on CAN',
      same ? `0x${same.own.toString(16)} = ${same.text}` : JSON.stringify((reelState[cutKey] || []).slice(-2)));
    const colour = await page.evaluate((id) => getComputedStyle(document.querySelector(id)).borderLeftColor, cutId);
    check(colour === 'rgb(255, 31, 31)', 'the cut reel is drawn red', colour);
    results.cut_to_page_ms = Date.now() - tCut;
    results.cut_reason = same ? same.text : null;
    // Per platform what is true per platform: the cut platform's reels show the fault and its
    // stop, the other platform's reels stay ACTIVE; the host state stays one, the machine's.
    const sumCut = await waitFor(async () => {
      const ps = await platSummary();
      return ps[CUT.platform].summary.includes('1 FAULT') && ps[1 - CUT.platform].summary === '8 ACTIVE' ? ps : null;
    }, 3000, 50);
    check(sumCut, `after the cut: ${CUT.platform ? 'right' : 'left'} platform shows its FAULT reel, the other "8 ACTIVE"`,
      `${JSON.stringify(await platSummary())}, machine ${(await hostStates()).join(' ')}`);
    results.machine_after_cut = (await hostStates())[0];
    const others = await page.evaluate(() => [...document.querySelectorAll('.reel.state-FAULT')].map((d) => d.id));
    log(`reels in FAULT after the cut: ${others.join(' ')}`);
    // The screenshot waits until after the bridge's restart: rendering it takes Chromium about a
    // second of both cores, long enough for the other platform's reels to time out on their own
    // before the kill that this test wants them to see.

    // 5. A killed bridge turns the page stale; the reels it left energised time out on their own.
    const tKill = Date.now();
    process.kill(bridge.pid, 'SIGKILL');
    const stale = await waitFor(() => page.evaluate(() => document.body.classList.contains('stale')), 5000, 25);
    const staleSince = await page.evaluate(() => window.cdliStats.staleSince);
    results.kill_to_stale_ms = staleSince - tKill;  // the page's own moment of turning stale
    check(stale, 'a killed bridge turns the page stale', `${results.kill_to_stale_ms} ms after the kill`);
    const banner = await page.evaluate(() => {
      const b = document.getElementById('stale-banner');
      return getComputedStyle(b).display !== 'none' ? b.textContent : null;
    });
    check(banner && banner.includes('STALE'), 'the stale banner is shown', banner);
    const grey = await page.evaluate(() => getComputedStyle(document.querySelector('main')).filter);
    check(grey.includes('grayscale'), 'the stale page is greyed out', grey);
    const estopUsable = await page.evaluate(() => {
      const b = document.getElementById('estop');
      return !b.disabled && getComputedStyle(b).filter === 'none';
    });
    check(estopUsable, 'E-STOP stays available on a stale page');
    await shot('dashboard-stale.png');
    const noBridge = spawnSync(BIN.ctl, ['status', '--timeout-s', '1'], { encoding: 'utf8', timeout: 10000 });
    check(noBridge.status === 3, 'cdli-ctl status without a bridge exits 3', `${noBridge.status} ${noBridge.stderr.trim()}`);

    // 6. The host-timeout counters. The oracle is the reel's state machine on CAN: a reel's
    //    host-timeout count in its heartbeat must equal the number of times its own ReelStatus
    //    entered TIMEOUT (two frames, both from the observer), the reels left energised by the
    //    kill (TIMEOUT after it) must be at least one, and a reel idle or latched for 100 ms
    //    before the kill (it cannot be caught mid-disarm) must not time out; once a bridge runs
    //    again the page shows each reel's count, and it is the reel's own.
    // Which reels were still energised depends on the machine (the cut platform has stopped and
    // disarmed, or is disarming; on a loaded box the other platform may have stopped on its own,
    // which the controller should not do: machine trouble, as before the injection).
    const timeoutsSeen = (k) => (reelState[k] || []).filter((x) => x.state === 5).length;
    const stateAt = (h, t) => { let st = null; for (const x of h) if (x.t_ms <= t) st = x; return st; };
    const energisedAtKill = Object.entries(reelState).filter(([, h]) => h.some((x) => x.state === 5 && x.t_ms > tKill))
      .map(([k]) => k).sort();
    const idleBeforeKill = Object.entries(reelState).filter(([, h]) => {
      const a = stateAt(h, tKill - 100);
      return a && a === stateAt(h, tKill) && ![3, 4].includes(a.state);
    }).map(([k]) => k).sort();
    check(idleBeforeKill.every((k) => !energisedAtKill.includes(k)), 'no reel that was idle or latched before the kill times out',
      `idle/latched ${idleBeforeKill.join(' ')}; timed out ${energisedAtKill.join(' ')}`);
    if (energisedAtKill.length === 0 && ATTEMPT < MAX_ATTEMPTS) {
      machineTrouble.push(`no reel energised at the kill: the platform not cut stopped on its own (${reelsNow()})`);
    }
    check(energisedAtKill.length >= 1, 'reels were energised when the bridge died (TIMEOUT on their own CAN status after the kill)',
      `${energisedAtKill.join(' ')}; reels ${reelsNow()}`);
    const ownCount = (k) => { const h = reelCounters[k] || []; return h.length ? h[h.length - 1].host_timeouts : -1; };
    const keys16 = [0, 1].flatMap((p) => [0, 1, 2, 3, 4, 5, 6, 7].map((n) => `${p}-${n}`));
    const rose = await waitFor(() => keys16.every((k) => ownCount(k) === timeoutsSeen(k)), 3000);
    check(rose, 'each reel\'s host-timeout count in its own heartbeat equals its entries into TIMEOUT on its own status',
      keys16.map((k) => `${k}:${ownCount(k)}/${timeoutsSeen(k)}${energisedAtKill.includes(k) ? '*' : ''}`).join(' '));
    const bridge2 = start('bridge2', bridgeArgs);
    const liveAgain = await waitFor(async () => !(await page.evaluate(() => document.body.classList.contains('stale'))), 15000, 50);
    must(liveAgain, 'a restarted bridge makes the page live again', bridge2.err || '');
    const shownOwn = await waitFor(async () => {
      const c = await reelCountersOnPage();
      const own = Object.fromEntries(Object.entries(reelCounters).map(([k, v]) => [k, v[v.length - 1].host_timeouts]));
      return Object.keys(own).length === 16 && Object.entries(own).every(([k, v]) => c[k] && c[k].hto === v) ? { c, own } : null;
    }, 5000, 100);
    // Discriminating: the count follows each reel's own TIMEOUT entries, so a reel not
    // energised at the kill (idle, or latched in FAULT) shows no more than before it.
    check(shownOwn && keys16.every((k) => shownOwn.c[k].hto === timeoutsSeen(k)) && energisedAtKill.every((k) => shownOwn.c[k].hto >= 1),
      'the page shows each reel\'s host-timeout count as the reel reports it: its entries into TIMEOUT, one more on each reel that timed out after the kill, no change on the others',
      shownOwn ? Object.entries(shownOwn.c).map(([k, v]) => `${k}:${v.hto}`).join(' ') : JSON.stringify(await reelCountersOnPage()));
    results.host_timeouts_after_kill = shownOwn ? Object.fromEntries(Object.entries(shownOwn.c).map(([k, v]) => [k, v.hto])) : null;
    results.reels_energised_at_kill = energisedAtKill;
    const info2 = spawnSync(BIN.ctl, ['info', '--json'], { encoding: 'utf8', timeout: 10000 });
    let i2 = null;
    try { i2 = JSON.parse(info2.stdout); } catch (e) { /* checked below */ }
    check(i2 && i2.reels.length === 16 && i2.reels.every((r) => {
      const k = `${r.reel[0] === 'L' ? 0 : 1}-${r.reel[1]}`;
      return r.watchdog.host_timeouts === (shownOwn ? shownOwn.own[k] : -1);
    }), 'cdli-ctl info --json shows the same host-timeout count for each reel', info2.stdout.slice(0, 300));
    const stAfter = spawnSync(BIN.ctl, ['status'], { encoding: 'utf8', timeout: 10000 });
    results.ctl_status_after_kill = stAfter.stdout;
    await shot('dashboard-cable-cut.png');

    // 7. E-STOP (with the restarted bridge): every reel reports ESTOP on its own CAN status within 100 ms of the click.
    const before = Object.fromEntries(Object.entries(reelState).map(([k, v]) => [k, v.length]));
    const tBefore = Date.now();
    await page.click('#estop');
    // The click's own moment: the page's handler stamps it (Date.now(), the observer's clock).
    const tClick = await page.evaluate(() => window.cdliStats.estopClickMs);
    results.estop_click_dispatch_ms = tClick - tBefore;
    const allEstop = await waitFor(() => {
      const t = [];
      for (let p = 0; p < 2; ++p) {
        for (let k = 0; k < 8; ++k) {
          const hist = (reelState[`${p}-${k}`] || []).slice(before[`${p}-${k}`] || 0);
          const e = hist.find((h) => h.state === 7);
          if (!e) return null;
          t.push(e.t_ms);
        }
      }
      return t;
    }, 3000, 2);
    must(allEstop, 'every reel reports ESTOP on CAN after the click',
      JSON.stringify(Object.fromEntries(Object.entries(reelState).map(([k, v]) => [k, v[v.length - 1]]))));
    const latency = Math.max(...allEstop) - tClick;
    const firstFrame = estopFrames.filter((f) => f.t_ms >= tClick - 5);
    const fromDash = firstFrame.filter((f) => f.estop_sender === 1).map((f) => f.t_ms - tClick);
    const fromBridge = firstFrame.filter((f) => f.estop_sender === 0).map((f) => f.t_ms - tClick);
    results.estop_latency_ms = latency;
    const handled = await waitFor(() => page.evaluate(() => window.cdliStats.estopHandledMs), 2000);
    results.estop_click_to_handler_ms = handled ? handled - tClick : null;
    results.estop_first_reel_ms = Math.min(...allEstop) - tClick;
    results.estop_frame_dashboard_ms = fromDash.length ? Math.min(...fromDash) : null;
    results.estop_frame_bridge_ms = fromBridge.length ? Math.min(...fromBridge) : null;
    check(latency < 100, 'E-STOP: all 16 reels in ESTOP within 100 ms of the click', `${latency.toFixed(1)} ms (click to the dashboard's handler ${results.estop_click_to_handler_ms?.toFixed(1)} ms; first e-stop frame: dashboard ${results.estop_frame_dashboard_ms?.toFixed(1)} ms, bridge ${results.estop_frame_bridge_ms?.toFixed(1)} ms)`);
    const pageShows = await waitFor(() => page.evaluate(() => document.querySelectorAll('.reel.state-ESTOP').length === 16), 3000);
    check(pageShows, 'the page shows all 16 reels in ESTOP');
    const hsE = await waitFor(async () => (await hostStates()).every((s) => s.endsWith('ESTOP')), 3000);
    check(hsE, 'the page shows the machine in ESTOP', (await hostStates()).join(' '));
    const logged = await page.textContent('#events');
    check(logged.includes('operator e-stop'), 'the event log shows the operator e-stop', logged.slice(0, 200));
    await shot('dashboard-estop.png');

    const bogus = spawnSync(BIN.ctl, ['launch-missiles'], { encoding: 'utf8', timeout: 10000 });
    check(bogus.status === 2 && bogus.stderr.includes('unknown command'), 'cdli-ctl with an unknown command exits 2', bogus.status);
  } finally {
    if (!injected) {
      try {
        const ev = await pageRef.textContent('#events');
        if (ev && ev.includes('hazards')) machineTrouble.push(`bridge hazards before any injection: ${ev.slice(0, 200)}`);
      } catch (e) { /* the page may be gone */ }
    }
    await browser.close();
  }
}

// The live system under the page still faults on its own at arming now and then on this loaded
// 2-core machine (a setpoint timeout or a reel reported silent: issue 8's open false-alarm rate,
// not the dashboard); such an attempt, before any injection, is run again, at most twice.
const MAX_ATTEMPTS = 3;
async function runAll() {
  for (ATTEMPT = 1; ATTEMPT <= MAX_ATTEMPTS; ++ATTEMPT) {
    results = { checks: [], attempt: ATTEMPT };
    failures = 0;
    injected = false;
    machineTrouble.length = 0;
    children.length = 0;
    try {
      await main();
    } catch (e) {
      failures += 1;
      console.error(e.stack || e);
    }
    cleanup();
    // Every process of this attempt gone before the next starts (or the test ends): SIGTERM,
    // then SIGKILL after 3 s.
    for (let k = 0; k < 60 && !children.every((c) => c.exited !== null); ++k) await sleep(50);
    for (const c of children) if (c.exited === null) { try { c.kill('SIGKILL'); } catch (e) { /* gone */ } }
    const failed = results.checks.filter((c) => !c.ok).length + (failures > results.checks.filter((c) => !c.ok).length ? 1 : 0);
    results.failures = failed;
    results.machine_trouble = [...machineTrouble];
    try { fs.writeFileSync(path.join(OUT, 'dashboard-browser-test.json'), JSON.stringify(results, null, 2)); } catch (e) { /* report only */ }
    console.log(`attempt ${ATTEMPT}: ${results.checks.filter((c) => c.ok).length} passed, ${failed} failed`);
    if (failed === 0) break;
    if (ATTEMPT < MAX_ATTEMPTS && machineTrouble.length > 0) {
      console.log(`[ RETRY    ] the machine faulted on its own before any injection (${machineTrouble.slice(0, 3).join('; ')}): once more`);
      await sleep(500);
      continue;
    }
    break;
  }
  console.log(`${results.checks.filter((c) => c.ok).length} passed, ${results.failures} failed`);
  process.exit(results.failures === 0 ? 0 : 1);
}
runAll();
