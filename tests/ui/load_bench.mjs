// make ui-load: the gateway's load on the ACU. hexsim rt-check (the target's 5 ms loop, TCS poll
// inside each cycle) three times for SECONDS each, the mount tracking (TRACK AZEL 100 80 from a plain
// ICD client): alone, with the hexview gateway subscribed at 10 Hz, and with the gateway and five
// headless-chromium pages of the live view. Prints hexacu's cycle cost and wake-up latency per run.
// usage: node tests/ui/load_bench.mjs BUILD_DIR SECONDS
import { spawn } from "node:child_process";
import { createRequire } from "node:module";
import net from "node:net";
import path from "node:path";
import os from "node:os";

const build = path.resolve(process.argv[2] || "build");
const secs = Number(process.argv[3] || 20);
const root = path.resolve(path.dirname(new URL(import.meta.url).pathname), "..", "..");
const require = createRequire(path.join(build, "npm", "index.js"));
const puppeteer = require("puppeteer-core");
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function run(cmd, args) {
  const p = spawn(cmd, args, { cwd: root, stdio: ["ignore", "pipe", "pipe"] });
  p.out = "";
  p.stdout.on("data", (d) => { p.out += d; });
  p.stderr.on("data", (d) => { p.out += d; });
  p.exited = new Promise((r) => p.on("exit", r));
  return p;
}
async function until(fn, ms) {
  const end = Date.now() + ms;
  while (Date.now() < end) { const v = fn(); if (v) return v; await sleep(50); }
  return null;
}

async function once(kind) {
  const acu = run(path.join(build, "hexsim"), ["rt-check", String(secs + 4), "--start", "neutral", "--listen", "127.0.0.1:0"]);
  const m = await until(() => acu.out.match(/TCS interface on 127\.0\.0\.1:(\d+)/), 5000);
  const port = Number(m[1]);
  await until(() => acu.out.includes("control to the TCS"), 5000);
  const c = net.connect(port, "127.0.0.1");
  await new Promise((r) => c.on("connect", r));
  c.write("TRACK AZEL 100 80\n");
  let gw = null, browser = null;
  if (kind !== "alone") {
    gw = run("/usr/bin/python3", [path.join(root, "host-sim/hexview/hexview.py"), "--acu", `127.0.0.1:${port}`, "--listen", "127.0.0.1:0",
      "--hextool", path.join(build, "hextool"), "--modules", path.join(build, "npm", "node_modules")]);
    const g = await until(() => gw.out.match(/hexview: (http:\S+)/), 10000);
    if (kind === "browsers") {
      browser = await puppeteer.launch({ executablePath: process.env.CHROMIUM || "/usr/bin/chromium", headless: true,
        args: ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--disable-renderer-backgrounding",
          "--disable-background-timer-throttling", "--disable-backgrounding-occluded-windows"] });
      for (let k = 0; k < 5; ++k) {
        const p = await browser.newPage();
        await p.setViewport({ width: 1500, height: 1000 });
        await p.goto(g[1], { waitUntil: "domcontentloaded" });
      }
    }
  }
  const load = os.loadavg()[0];
  await acu.exited;
  c.destroy();
  if (browser) await browser.close();
  if (gw) { gw.kill("SIGTERM"); await gw.exited; }
  const lat = acu.out.match(/wake-up latency \(us\) p50 ([\d.]+) p99 ([\d.]+) p99\.9 ([\d.]+) max ([\d.]+)/);
  const cyc = acu.out.match(/cycle cost \(us\) p50 ([\d.]+) p99 ([\d.]+) p99\.9 ([\d.]+) max ([\d.]+) mean ([\d.]+)/);
  const cl = acu.out.match(/missed deadlines (\d+)/);
  return { kind, load, lat, cyc, missed: cl ? cl[1] : "?", ok: !!cyc };
}

console.log(`ui-load: hexsim rt-check ${secs + 4} --start neutral --listen 127.0.0.1:0, tracking; ${os.cpus().length} CPUs, load average ${os.loadavg()[0].toFixed(1)} at start`);
console.log("| ACU's clients | cycle cost p50 / p99 / p99.9 / max / mean (us) | wake-up latency p50 / p99 / max (us) | missed deadlines | load average |");
console.log("| --- | --- | --- | --- | --- |");
for (const kind of ["alone", "gateway", "browsers"]) {
  const r = await once(kind);
  const name = { alone: "one ICD client (the TRACK)", gateway: "+ hexview (SUBSCRIBE 10, PING)", browsers: "+ hexview with 5 chromium pages" }[kind];
  if (!r.ok) { console.log(`| ${name} | hexacu printed no figures | | | |`); continue; }
  console.log(`| ${name} | ${r.cyc.slice(1, 6).join(" / ")} | ${r.lat[1]} / ${r.lat[2]} / ${r.lat[4]} | ${r.missed} | ${r.load.toFixed(1)} |`);
}
