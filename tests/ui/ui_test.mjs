// The live view in a real browser (docs/liveview.md): build/hexsim serve, the hexview gateway (one with
// --control, one read-only) and Debian's headless chromium driven by puppeteer-core. Each check is
// counted; the last line is "ui: N passed, M failed". Screenshots go to build/ui/.
// usage: node tests/ui/ui_test.mjs BUILD_DIR
import { spawn } from "node:child_process";
import { createRequire } from "node:module";
import fs from "node:fs";
import net from "node:net";
import path from "node:path";

const build = path.resolve(process.argv[2] || "build");
const root = path.resolve(path.dirname(new URL(import.meta.url).pathname), "..", "..");
const require = createRequire(path.join(build, "npm", "index.js"));
const puppeteer = require("puppeteer-core");
const outDir = path.join(build, "ui");
fs.mkdirSync(outDir, { recursive: true });
const PY = "/usr/bin/python3";
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";

let passed = 0, failed = 0;
const T0 = Date.now();
function check(name, ok, detail = "") {
  detail = String(detail).replace(/\s+/g, " ").trim();
  if (ok) passed++; else failed++;
  console.log(`${ok ? "PASS" : "FAIL"} [${((Date.now() - T0) / 1000).toFixed(1)} s] ${name}${detail ? ": " + detail : ""}`);
  return ok;
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const procs = [];
function start(cmd, args, name) {
  const p = spawn(cmd, args, { cwd: root, stdio: ["ignore", "pipe", "pipe"] });
  p.name = name;
  p.out = "";
  p.stdout.on("data", (d) => { p.out += d; });
  p.stderr.on("data", (d) => { p.out += d; });
  p.exited = new Promise((r) => p.on("exit", (code, sig) => r({ code, sig })));
  procs.push(p);
  return p;
}
async function waitFor(fn, ms, step = 100) {
  const end = Date.now() + ms;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) return null;
    await sleep(step);
  }
}
// A real mouse click on the button, in the middle of its box.
async function press(page, sel) {
  const b = await page.$eval(sel, (e) => { const r = e.getBoundingClientRect(); return { x: r.x + r.width / 2, y: r.y + r.height / 2 }; });
  await page.mouse.click(b.x, b.y);
}
async function printed(p, re, ms) {
  return waitFor(() => { const m = p.out.match(re); return m; }, ms);
}

// A TCS client of our own, to see what the ACU says (not through the gateway).
class Icd {
  constructor(port) {
    this.buf = ""; this.replies = []; this.tlm = new Map(); this.last = null;
    this.sock = net.connect(port, "127.0.0.1");
    this.sock.on("data", (d) => {
      this.buf += d;
      let e;
      while ((e = this.buf.indexOf("\n")) >= 0) {
        const line = this.buf.slice(0, e).replace(/\r$/, "");
        this.buf = this.buf.slice(e + 1);
        if (line.startsWith("TLM ")) {
          const r = parseLine(line);
          this.tlm.set(r.tick, r);
          this.last = r;
        } else this.replies.push(line);
      }
    });
    this.sock.on("error", () => {});
  }
  async cmd(text) {
    const n = this.replies.length;
    this.sock.write(text + "\n");
    const ok = await waitFor(() => this.replies.length > n, 3000, 20);
    return ok ? this.replies[n] : "(no reply)";
  }
  async status() { return parseLine(await this.cmd("STATUS")); }
  close() { this.sock.destroy(); }
}
function parseLine(line) {
  const r = {};
  for (const tok of line.split(" ")) {
    const k = tok.indexOf("=");
    if (k < 0) continue;
    const v = tok.slice(k + 1);
    r[tok.slice(0, k)] = v.includes(",") ? v.split(",").map(Number) : (isNaN(Number(v)) ? v : Number(v));
  }
  return r;
}

function startAcu(port) {
  const p = start(path.join(build, "hexsim"), ["serve", "--listen", `127.0.0.1:${port}`, "--start", "neutral"], "hexsim serve");
  return p;
}

const watchdog = setTimeout(() => { console.log("FAIL ui test: over 100 s, stopped"); cleanup(); console.log(`ui: ${passed} passed, ${failed + 1} failed`); process.exit(1); }, 100000);
let browser = null;
function cleanup() {
  for (const p of procs) if (p.exitCode === null && p.signalCode === null) p.kill("SIGTERM");
  if (browser) browser.process()?.kill("SIGKILL");
}

async function main() {
  const t0 = Date.now();
  // ---- the ACU and two gateways ----------------------------------------------------------------
  // The browser starts while the ACU and the gateways do.
  const launching = puppeteer.launch({
    executablePath: CHROMIUM, headless: true,
    args: ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--window-size=1500,1000",
      // Several clients at once: nothing is throttled as a background tab.
      "--disable-renderer-backgrounding", "--disable-background-timer-throttling", "--disable-backgrounding-occluded-windows"],
  });
  let acu = startAcu(0);
  const m = await printed(acu, /listening on 127\.0\.0\.1:(\d+)/, 5000);
  if (!check("hexsim serve starts on a free loopback port", m, acu.out.trim())) return;
  const acuPort = Number(m[1]);
  const gw = start(PY, [path.join(root, "host-sim/hexview/hexview.py"), "--acu", `127.0.0.1:${acuPort}`, "--listen", "127.0.0.1:0",
    "--control", "--hextool", path.join(build, "hextool"), "--modules", path.join(build, "npm", "node_modules")], "hexview --control");
  const ro = start(PY, [path.join(root, "host-sim/hexview/hexview.py"), "--acu", `127.0.0.1:${acuPort}`, "--listen", "127.0.0.1:0",
    "--hextool", path.join(build, "hextool"), "--modules", path.join(build, "npm", "node_modules")], "hexview read-only");
  const gm = await printed(gw, /hexview: (http:\/\/127\.0\.0\.1:\d+\/)/, 8000);
  const rm = await printed(ro, /hexview: (http:\/\/127\.0\.0\.1:\d+\/)/, 8000);
  if (!check("both gateways listen on loopback", gm && rm, gw.out + ro.out)) return;
  const icd = new Icd(acuPort);
  await waitFor(() => icd.sock.readyState === "open", 2000, 20);
  check("our own ICD client subscribes", (await icd.cmd("SUBSCRIBE 10")) === "OK SUBSCRIBE 10");
  // While the browser starts, the mount tilts away from the zenith (so that the pictures show a pose).
  check("a first Preset from our own client", (await icd.cmd("PRESET 150 65 0")).startsWith("OK PRESET"));

  browser = await launching;
  const page = await browser.newPage();
  await page.setViewport({ width: 1500, height: 1000 });
  const pageErrors = [];
  page.on("pageerror", (e) => pageErrors.push(e.message));
  await page.goto(gm[1], { waitUntil: "domcontentloaded" });

  // ---- connects --------------------------------------------------------------------------------
  const conn = await waitFor(() => page.evaluate(() => window.hexview && hexview.link && hexview.frames >= 3 &&
    document.getElementById("link").textContent === "connected"), 10000);
  check("the page connects and receives telemetry", conn);
  check("the page draws with WebGL (three.js)", await page.evaluate(() => hexview.webgl));
  check("control is enabled on the --control gateway", await page.evaluate(() => hexview.control &&
    !document.querySelector('button[data-verb="STOP"]').disabled));
  // More browser clients of the same gateway (WebSockets opened by the page: more pages in one
  // headless browser stall its screenshots): still one ACU session, counted by hexsim serve at exit.
  const extraWs = await page.evaluate(async () => {
    window.extraWs = [0, 1, 2].map(() => new WebSocket(`ws://${location.host}/ws`));
    await new Promise((r) => setTimeout(r, 1500));
    return window.extraWs.filter((w) => w.readyState === WebSocket.OPEN).length;
  });
  check("three more browser connections to the gateway open", extraWs === 3, `${extraWs} open`);

  // ---- Preset from the page: actual Az/El change, the bars follow the telemetry ------------------
  await page.$eval("#p_az", (e) => { e.value = "200"; });
  await page.$eval("#p_el", (e) => { e.value = "50"; });
  await page.$eval("#p_hp", (e) => { e.value = "5"; });
  const before = await page.evaluate(() => ({ az: hexview.rec.act[0], el: hexview.rec.act[1], len: hexview.rec.len.slice() }));
  await press(page, 'button[data-verb="PRESET"]');
  const rep = await waitFor(() => page.evaluate(() => hexview.replies.find((r) => r.line?.startsWith("PRESET"))), 3000);
  check("Preset: the ACU's reply is shown", rep && rep.reply.startsWith("OK PRESET 200.0000000 50.0000000 5.0000000") &&
    (await page.$eval("#reply", (e) => e.textContent)).includes("OK PRESET"), rep ? rep.reply : "no reply");
  const samples = [];
  for (let k = 0; k < 6; ++k) {
    await sleep(500);
    samples.push(await page.evaluate(() => {
      const r = hexview.rec, g = hexview.geometry;
      return {
        tick: r.tick, az: parseFloat(document.getElementById("act_az").textContent), el: parseFloat(document.getElementById("act_el").textContent),
        mode: document.getElementById("mode").textContent,
        len: [0, 1, 2, 3, 4, 5].map((i) => parseFloat(document.getElementById("len" + i).textContent)),
        width: [0, 1, 2, 3, 4, 5].map((i) => parseFloat(document.getElementById("fill" + i).style.width)),
        drawn: hexview.drawn.slice(), min: g.leg_min_m, max: g.leg_max_m,
      };
    }));
  }
  await page.screenshot({ path: path.join(outDir, "slew.png"), captureBeyondViewport: false });
  const last = samples[samples.length - 1];
  check("actual El changes during the Preset (page)", before.el - last.el > 0.2, `El ${before.el.toFixed(3)} -> ${last.el.toFixed(3)} deg`);
  check("actual Az changes during the Preset (page)", last.az - before.az > 0.2,
    `Az ${before.az.toFixed(3)} -> ${samples[0].az.toFixed(3)} -> ${last.az.toFixed(3)} deg`);
  check("mode preset shown during the slew", samples.some((s) => s.mode === "preset"), samples.map((s) => s.mode).join(","));
  let worstLen = 0, worstBar = 0, worstDrawn = 0, matched = 0;
  for (const s of samples) {
    const a = icd.tlm.get(s.tick);
    if (!a) continue;
    matched++;
    for (let i = 0; i < 6; ++i) {
      worstLen = Math.max(worstLen, Math.abs(s.len[i] - a.len[i]));
      worstBar = Math.max(worstBar, Math.abs(s.width[i] - 100 * (a.len[i] - s.min) / (s.max - s.min)));
      worstDrawn = Math.max(worstDrawn, Math.abs(s.drawn[i] - a.len[i]));
    }
  }
  check("page samples matched to the ACU's own records (same tick)", matched >= 4, `${matched} of ${samples.length}`);
  check("jack lengths shown = the ACU's (to the 0.1 mm shown)", matched && worstLen <= 0.00006, `worst ${(worstLen * 1e3).toFixed(3)} mm`);
  check("jack bars at the ACU's length within the limits", matched && worstBar < 0.02, `worst ${worstBar.toFixed(4)} %`);
  check("3D jacks drawn at the ACU's lengths (pose from the telemetry)", matched && worstDrawn < 0.001, `worst ${(worstDrawn * 1e3).toFixed(3)} mm`);
  const moved = Math.max(...last.len.map((l, i) => Math.abs(l - samples[0].len[i])));
  check("the bars follow the motion", moved > 0.005, `largest change ${(moved * 1e3).toFixed(1)} mm`);
  const widthMoved = Math.max(...last.width.map((w, i) => Math.abs(w - samples[0].width[i])));
  check("the bar widths move with the lengths", widthMoved > 0.1, `${widthMoved.toFixed(2)} %`);

  // ---- STOP pressed in the page reaches the ACU ---------------------------------------------------
  await press(page, 'button[data-verb="STOP"]');
  const stopped = await waitFor(async () => { const s = await icd.status(); return ["stop", "hold"].includes(s.mode) ? s : null; }, 3000);
  check("STOP from the page: the ACU's mode becomes stop/hold (over the ICD)", stopped, stopped ? stopped.mode : "still moving");
  const stopRep = await waitFor(() => page.evaluate(() => hexview.replies.find((r) => r.line === "STOP")), 3000);
  check("STOP: the ACU's reply is shown", stopRep && stopRep.reply === "OK STOP", stopRep ? stopRep.reply : "none");

  // ---- Track RA/Dec: an ICRS position about one hour east of the meridian at the ACU's site -------
  const st = await icd.status();
  const lstH = (((280.46061837 + 360.98564736629 * (st.utc / 86400 - 10957.5) - 155.5763) % 360 + 360) % 360) / 15;
  const ra = ((lstH + 1.0) % 24 + 24) % 24;
  await page.$eval("#t_ra", (e, v) => { e.value = v; }, ra.toFixed(4));
  await page.$eval("#t_dec", (e) => { e.value = "10"; });
  await press(page, 'button[data-verb="TRACK"]');
  const trk = await waitFor(() => page.evaluate(() => hexview.replies.find((r) => r.line?.startsWith("TRACK"))), 3000);
  check("Track RA/Dec: the ACU's reply is shown", trk && trk.reply === "OK TRACK", trk ? trk.reply : "none");
  const tracking = await waitFor(() => page.evaluate(() => hexview.rec.mode === "track" && hexview.rec.track === "controller"), 5000);
  check("the page shows mode track", tracking);
  await sleep(3000);
  await press(page, 'button[data-verb="OFFSET"]');
  const off = await waitFor(() => page.evaluate(() => hexview.replies.find((r) => r.line?.startsWith("OFFSET"))), 3000);
  check("Offset: the ACU's reply is shown", off && off.reply === "OK OFFSET", off ? off.reply : "none");
  await sleep(1500);
  const plot = await page.evaluate(() => ({
    n: document.querySelectorAll("#plot_err canvas").length, pts: hexview.rec ? 1 : 0,
    err: hexview.rec.track_err_arcsec, frames: hexview.frames,
  }));
  await page.screenshot({ path: path.join(outDir, "tracking.png"), captureBeyondViewport: false });
  check("the tracking-error plot is drawn (uPlot canvas)", plot.n >= 1 && plot.frames > 100, `frames ${plot.frames}`);
  const acuNow = await icd.status();
  check("tracking: page and ACU agree on the mode", acuNow.mode === "track", acuNow.mode);

  // ---- a read-only gateway refuses commands ---------------------------------------------------------
  // The page opens a WebSocket to the read-only gateway and sends STOP as its buttons do.
  const refused = await page.evaluate((url) => new Promise((resolve) => {
    const ws = new WebSocket(url);
    let hello = null;
    ws.onmessage = (ev) => {
      const m = JSON.parse(ev.data);
      if (m.type === "hello") { hello = m; ws.send(JSON.stringify({ type: "cmd", id: 1, verb: "STOP", args: [] })); }
      if (m.type === "reply") { ws.close(); resolve({ control: hello.control, reply: m.reply }); }
    };
    setTimeout(() => resolve(null), 5000);
  }), rm[1].replace("http:", "ws:") + "ws");
  check("read-only gateway says so (control false)", refused && refused.control === false);
  check("read-only gateway refuses STOP", refused && refused.reply.startsWith("ERR gateway: read-only"), refused ? refused.reply : "none");
  await sleep(300);
  const still = await icd.status();
  check("the refused STOP changed nothing at the ACU (still tracking)", still.mode === "track", still.mode);

  // ---- the ACU restarts -----------------------------------------------------------------------------
  acu.kill("SIGTERM");
  const ex = await acu.exited;
  const cm = acu.out.match(/clients (\d+) \(refused (\d+)\)/);
  check("one ACU session per gateway, whatever the browsers (hexsim serve's client count)", cm && cm[1] === "3" && cm[2] === "0",
    cm ? `clients ${cm[1]}, refused ${cm[2]}, with 5 browser connections to the gateways` : acu.out);
  icd.close();
  const down = await waitFor(() => page.evaluate(() => !hexview.link && document.getElementById("link").textContent.startsWith("ACU disconnected")), 5000);
  check("the page shows the ACU disconnected", down, await page.$eval("#link", (e) => e.textContent));
  await sleep(500);
  acu = startAcu(acuPort);
  const again = await printed(acu, /listening on/, 5000);
  check("the ACU comes back on the same port", again, acu.out);
  const up = await waitFor(() => page.evaluate(() => hexview.link && hexview.rec && hexview.rec.t < 10 &&
    document.getElementById("link").textContent === "connected"), 10000);
  check("the page reconnects and shows the new ACU's telemetry", up, await page.evaluate(() => `${document.getElementById("link").textContent}, t ${hexview.rec.t}`));
  check("no JavaScript errors on the page", pageErrors.length === 0, pageErrors.join("; "));
  const stats = await (await fetch(gm[1] + "stats")).json();
  check("the gateway is connected again", stats.link && stats.connects === 2, JSON.stringify({ link: stats.link, connects: stats.connects }));
  console.log(`ui: wall ${((Date.now() - t0) / 1000).toFixed(1)} s; screenshots ${path.join(outDir, "slew.png")}, ${path.join(outDir, "tracking.png")}`);
}

try {
  await main();
} catch (e) {
  check("ui test ran to its end", false, e.stack || String(e));
}
clearTimeout(watchdog);
if (browser) await browser.close().catch(() => {});
cleanup();
console.log(`ui: ${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
