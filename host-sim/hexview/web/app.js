// hexview's page: the gateway's WebSocket (/ws) -> a three.js pose of the hexapod, uPlot plots of the
// tracking error and the jack lengths, the tables, the event log and (with a --control gateway) the
// operator's commands. Every number shown comes from the ACU's TLM record (docs/icd.md).
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import uPlot from "uplot";

const D2R = Math.PI / 180;
const HISTORY_S = 300;
const $ = (id) => document.getElementById(id);
const fmt = (v, d) => (typeof v === "number" && isFinite(v) ? v.toFixed(d) : "-");

// What the tests and an engineer's console can read.
const hexview = (window.hexview = {
  ws: null, wsOpen: false, link: false, control: false, geometry: null, rec: null, frames: 0,
  drawn: [], residual_mm: NaN, webgl: false, replies: [], send: null,
});

// ---- corrections (bits as corr::kPitch ...; values from corr_arcsec= and dl_um=) -------------------
const CORR = [
  ["PITCH", "B1 screw pitch", 0], ["THERMAL", "B2 thermal", 1], ["ROTATION", "B3 rotation", 2],
  ["CONE", "B4/B5 cone", 3], ["REFRACTION", "B6/B7 refraction", 4], ["OT", "B8/B9 optical telescope", 5],
  ["IT", "interpolation table", 6], ["MODEL", "model terms", 7],
];
function corrValue(name, r) {
  const c = r.corr_arcsec, dl = r.dl_um;
  if (!Array.isArray(c)) return "-";
  switch (name) {
    case "REFRACTION": return `dEl ${fmt(c[0], 2)} arcsec`;
    case "OT": return `dAz ${fmt(c[1], 2)}, dEl ${fmt(c[2], 2)} arcsec`;
    case "IT": return `dAz ${fmt(c[3], 2)}, dEl ${fmt(c[4], 2)} arcsec`;
    case "MODEL": return `dAz ${fmt(c[5], 2)}, dEl ${fmt(c[6], 2)} arcsec`;
    case "PITCH":
      return Array.isArray(dl) ? `B1-B3 sum: max |dL| ${fmt(Math.max(...dl.map(Math.abs)), 1)} \u00b5m` : "-";
    case "THERMAL": case "ROTATION": return "in the B1-B3 sum";
    default: return "";
  }
}
function buildCorrTable() {
  const t = $("corr");
  t.innerHTML = "<tr><th>correction</th><th>switch</th><th>value in force</th></tr>";
  for (const [name, label] of CORR)
    t.insertAdjacentHTML("beforeend", `<tr><td>${label}</td><td id="corr_sw_${name}">-</td><td id="corr_v_${name}">-</td></tr>`);
}

// ---- jacks table -------------------------------------------------------------------------------
function buildJackTable() {
  const t = $("jacks");
  for (let i = 0; i < 6; ++i)
    t.insertAdjacentHTML("beforeend",
      `<tr><td>${i + 1}</td><td id="len${i}">-</td>` +
      `<td><div class="bar" id="bar${i}"><div class="fill" id="fill${i}"></div><div class="tgt" id="tgtm${i}"></div></div></td>` +
      `<td id="tgt${i}">-</td><td id="spd${i}">-</td><td id="ferr${i}">-</td></tr>`);
}

// ---- 3D ------------------------------------------------------------------------------------------
let scene, camera, renderer, controls, jacks = [], platform, platformEdge, axisAct, axisCmd, baseDots;
function mountRotation(az, el, hp) {
  // R = Rz(-Az) Rx(-(90 deg - El)) Rz(Az + hexpol), the ACU's convention (kinematics/mount.hpp).
  const m = new THREE.Matrix4().makeRotationZ(-az);
  m.multiply(new THREE.Matrix4().makeRotationX(-(Math.PI / 2 - el)));
  m.multiply(new THREE.Matrix4().makeRotationZ(az + hp));
  return m;
}
function init3d(g) {
  const box = $("view3d");
  try {
    renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    box.textContent = "no WebGL in this browser: " + e.message;
    return;
  }
  hexview.webgl = true;
  renderer.setSize(box.clientWidth, box.clientHeight);
  renderer.setClearColor(0xeef1f6);
  box.appendChild(renderer.domElement);
  scene = new THREE.Scene();
  camera = new THREE.PerspectiveCamera(40, box.clientWidth / box.clientHeight, 0.1, 100);
  camera.up.set(0, 0, 1);
  camera.position.set(-8.8, -8.2, 6.6);
  controls = new OrbitControls(camera, renderer.domElement);
  controls.target.set(0, 0, 3.0);
  controls.update();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(5, -8, 12);
  scene.add(sun);
  const grid = new THREE.GridHelper(12, 12, 0x99a3b3, 0xc8ced8);
  grid.rotation.x = Math.PI / 2;
  grid.position.z = -2.0;
  scene.add(grid);
  // The support cone: from the ground up to the lower joints' circle.
  const rb = Math.max(...g.base.map((b) => Math.hypot(b[0], b[1])));
  const cone = new THREE.Mesh(new THREE.CylinderGeometry(rb * 1.05, rb * 1.9, 2.0, 48, 1, true),
    new THREE.MeshStandardMaterial({ color: 0x8c96a8, side: THREE.DoubleSide, metalness: 0.2, roughness: 0.7 }));
  cone.rotation.x = Math.PI / 2;
  cone.position.z = -1.0;
  scene.add(cone);
  const ring = new THREE.Mesh(new THREE.TorusGeometry(rb * 1.05, 0.05, 8, 48), new THREE.MeshStandardMaterial({ color: 0x5b6475 }));
  scene.add(ring);
  baseDots = g.base.map((b) => {
    const s = new THREE.Mesh(new THREE.SphereGeometry(0.09, 16, 12), new THREE.MeshStandardMaterial({ color: 0x343a40 }));
    s.position.set(b[0], b[1], b[2]);
    scene.add(s);
    return s;
  });
  for (let i = 0; i < 6; ++i) {
    const m = new THREE.Mesh(new THREE.CylinderGeometry(0.07, 0.07, 1, 16),
      new THREE.MeshStandardMaterial({ color: 0x4263eb, metalness: 0.4, roughness: 0.4 }));
    scene.add(m);
    jacks.push(m);
  }
  const pg = new THREE.BufferGeometry();
  pg.setAttribute("position", new THREE.BufferAttribute(new Float32Array(7 * 3), 3));
  pg.setIndex([0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 0, 5, 6, 0, 6, 1]);
  platform = new THREE.Mesh(pg, new THREE.MeshStandardMaterial({ color: 0xf2c14e, side: THREE.DoubleSide, metalness: 0.1, roughness: 0.6 }));
  scene.add(platform);
  const eg = new THREE.BufferGeometry();
  eg.setAttribute("position", new THREE.BufferAttribute(new Float32Array(7 * 3), 3));
  platformEdge = new THREE.Line(eg, new THREE.LineBasicMaterial({ color: 0x7a5a00 }));
  scene.add(platformEdge);
  axisAct = arrow(2.6, 0.045, 0xc92a2a);
  axisCmd = arrow(3.4, 0.025, 0x2b8a3e);
  scene.add(axisAct, axisCmd);
  // Drawn when a record arrives or the view is turned, not at the display's frame rate: a software
  // renderer (no GPU on an operator's thin client) stays cheap with many browsers open.
  controls.addEventListener("change", requestRender);
}

// A solid arrow along +y of its group (a line arrow is one pixel wide).
function arrow(len, r, color) {
  const g = new THREE.Group(), mat = new THREE.MeshStandardMaterial({ color });
  const shaft = new THREE.Mesh(new THREE.CylinderGeometry(r, r, len, 12), mat);
  shaft.position.y = len / 2;
  const head = new THREE.Mesh(new THREE.ConeGeometry(r * 3.5, r * 9, 16), mat);
  head.position.y = len + r * 4.5;
  g.add(shaft, head);
  g.setDirection = (v) => g.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), v.clone().normalize());
  return g;
}

let renderQueued = false;
function requestRender() {
  if (renderQueued || !renderer) return;
  renderQueued = true;
  requestAnimationFrame(() => { renderQueued = false; renderer.render(scene, camera); });
}

// Upper joints from the actual (Az, El, hexpol) about the rotation point, plus an axial translation
// along the pointing axis fitted to the six reported lengths (the stow height is such a translation).
function pose(g, r) {
  const R = mountRotation(r.act[0] * D2R, r.act[1] * D2R, r.act[2] * D2R);
  const c = new THREE.Vector3(...g.rotation_point);
  const n = new THREE.Vector3(0, 0, 1).applyMatrix4(R);
  const d = g.platform.map((p, i) => new THREE.Vector3(...p).sub(c).applyMatrix4(R).add(c).sub(new THREE.Vector3(...g.base[i])));
  let s = 0;
  for (let it = 0; it < 8; ++it) {
    let num = 0, den = 0;
    for (let i = 0; i < 6; ++i) {
      const v = d[i].clone().addScaledVector(n, s), L = v.length();
      const J = v.dot(n) / L;
      num += (L - r.len[i]) * J;
      den += J * J;
    }
    s -= num / den;
  }
  const upper = d.map((v, i) => v.clone().addScaledVector(n, s).add(new THREE.Vector3(...g.base[i])));
  return { upper, n, s };
}

function update3d(g, r) {
  if (!hexview.webgl || !Array.isArray(r.act) || !Array.isArray(r.len)) return;
  const { upper, n, s } = pose(g, r);
  const yAxis = new THREE.Vector3(0, 1, 0);
  let res = 0;
  hexview.drawn = [];
  const span = g.leg_max_m - g.leg_min_m;
  for (let i = 0; i < 6; ++i) {
    const b = new THREE.Vector3(...g.base[i]);
    const v = upper[i].clone().sub(b), L = v.length();
    const m = jacks[i];
    m.position.copy(b).addScaledVector(v, 0.5);
    m.quaternion.setFromUnitVectors(yAxis, v.clone().normalize());
    m.scale.set(1, L, 1);
    const margin = Math.min(r.len[i] - g.leg_min_m, g.leg_max_m - r.len[i]) / span;
    m.material.color.set(margin < 0.03 ? 0xc92a2a : margin < 0.1 ? 0xe67700 : 0x4263eb);
    hexview.drawn.push(L);
    res = Math.max(res, Math.abs(L - r.len[i]));
  }
  hexview.residual_mm = res * 1e3;
  $("residual").textContent = fmt(res * 1e3, 3);
  $("axial").textContent = fmt(s * 1e3, 1);
  const ctr = new THREE.Vector3();
  upper.forEach((u) => ctr.add(u));
  ctr.multiplyScalar(1 / 6);
  // Joints sorted by angle about the centre: a convex outline of the platform.
  const order = [0, 1, 2, 3, 4, 5].sort((a, b) => {
    const ua = upper[a].clone().sub(ctr), ub = upper[b].clone().sub(ctr);
    const e1 = new THREE.Vector3(1, 0, 0).projectOnPlane(n).normalize(), e2 = n.clone().cross(e1);
    return Math.atan2(ua.dot(e2), ua.dot(e1)) - Math.atan2(ub.dot(e2), ub.dot(e1));
  });
  const pp = platform.geometry.attributes.position, ep = platformEdge.geometry.attributes.position;
  pp.setXYZ(0, ctr.x, ctr.y, ctr.z);
  order.forEach((k, j) => { pp.setXYZ(j + 1, upper[k].x, upper[k].y, upper[k].z); ep.setXYZ(j, upper[k].x, upper[k].y, upper[k].z); });
  ep.setXYZ(6, upper[order[0]].x, upper[order[0]].y, upper[order[0]].z);
  pp.needsUpdate = ep.needsUpdate = true;
  platform.geometry.computeVertexNormals();
  platform.geometry.computeBoundingSphere();
  platformEdge.geometry.computeBoundingSphere();
  axisAct.position.copy(ctr);
  axisAct.setDirection(n);
  if (Array.isArray(r.cmd)) {
    const ce = Math.cos(r.cmd[1] * D2R);
    axisCmd.position.copy(ctr);
    axisCmd.setDirection(new THREE.Vector3(ce * Math.sin(r.cmd[0] * D2R), ce * Math.cos(r.cmd[0] * D2R), Math.sin(r.cmd[1] * D2R)));
  }
  requestRender();
}

// ---- plots ---------------------------------------------------------------------------------------
const errData = [[], []];
const lenData = [[], [], [], [], [], [], []];
let errPlot, lenPlot;
const COLORS = ["#4263eb", "#e8590c", "#2b8a3e", "#ae3ec9", "#1098ad", "#c92a2a"];
function initPlots(g) {
  const w = 940;
  errPlot = new uPlot({
    width: w, height: 150, legend: { live: true },
    scales: { x: { time: true }, y: { range: (u, lo, hi) => [0, Math.max(0.05, hi * 1.2)] } },
    series: [{ label: "UTC" }, { label: "tracking error", stroke: "#c92a2a", width: 1.5, value: (u, v) => v == null ? "-" : v.toFixed(3) + " arcsec" }],
    axes: [{}, { label: "arcsec", size: 60 }],
  }, errData, $("plot_err"));
  lenPlot = new uPlot({
    width: w, height: 150, legend: { live: true },
    scales: { x: { time: true }, y: { range: (u, lo, hi) => [Math.max(g.leg_min_m, lo - 0.05), Math.min(g.leg_max_m, hi + 0.05)] } },
    series: [{ label: "UTC" }, ...COLORS.map((c, i) => ({ label: `L${i + 1}`, stroke: c, width: 1.2, value: (u, v) => v == null ? "-" : v.toFixed(4) + " m" }))],
    axes: [{}, { label: "m", size: 60 }],
  }, lenData, $("plot_len"));
}
function redrawPlots() {
  if (!errPlot) return;
  errPlot.setData(errData);
  lenPlot.setData(lenData);
  // The legend shows the newest values (uPlot shows the cursor's otherwise).
  if (errData[0].length) errPlot.setLegend({ idx: errData[0].length - 1 });
  if (lenData[0].length) lenPlot.setLegend({ idx: lenData[0].length - 1 });
}
function pushPlot(utc, r) {
  const cut = utc - HISTORY_S;
  errData[0].push(utc); errData[1].push(r.track_err_arcsec);
  while (errData[0].length && errData[0][0] < cut) { errData[0].shift(); errData[1].shift(); }
  if (Array.isArray(r.len)) {
    lenData[0].push(utc);
    for (let i = 0; i < 6; ++i) lenData[i + 1].push(r.len[i]);
    while (lenData[0].length && lenData[0][0] < cut) lenData.forEach((a) => a.shift());
  }
}

// ---- telemetry -> page --------------------------------------------------------------------------
const stamps = [];
let pending = null;
// Every record goes into the plots' data; the page is drawn from the newest one 5 times a second
// (tables, bars, 3D and plots together, so that they show the same record; drawing each 10 Hz
// record costs a software-rendered browser more than it shows).
function ingest(r) {
  hexview.frames += 1;
  if (stamps.length && r.t < stamps[stamps.length - 1]) stamps.length = 0;  // a restarted ACU
  stamps.push(r.t);
  while (stamps.length > 2 && stamps[0] < r.t - 2.0) stamps.shift();
  pushPlot(r.utc, r);
  pending = r;
}
setInterval(() => {
  if (!pending || !hexview.geometry) return;
  const r = pending;
  pending = null;
  show(r);
  redrawPlots();
}, 200);
function show(r) {
  const g = hexview.geometry;
  hexview.rec = r;
  // The records' rate on the ACU's own clock (arrival here is bursty).
  if (stamps.length > 2 && r.t > stamps[0]) $("rate").textContent = fmt((stamps.length - 1) / (r.t - stamps[0]), 1);
  $("mode").textContent = r.mode;
  $("safety").textContent = r.safety ?? "-";
  $("safety").className = r.safety && r.safety !== "Normal" ? "fault" : "";
  const f = typeof r.faults === "number" ? r.faults : 0;
  $("faults").textContent = "0x" + f.toString(16).padStart(8, "0") + (r.cause && r.cause !== "None" ? ` (${r.cause})` : "");
  $("faults").className = f ? "fault" : "";
  $("control").textContent = r.control;
  $("utc").textContent = new Date(r.utc * 1000).toISOString().slice(11, 22) + " (tick " + r.tick + ")";
  const names = ["az", "el", "hexpol"];
  names.forEach((n, i) => {
    $("cmd_" + n).textContent = fmt(r.cmd?.[i], 4);
    $("act_" + n).textContent = fmt(r.act?.[i], 4);
  });
  $("cmd_skypol").textContent = fmt(r.skypol?.[0], 4);
  $("act_skypol").textContent = fmt(r.skypol?.[1], 4);
  $("track_err").textContent = fmt(r.track_err_arcsec, 3);
  $("onsource").textContent = r.onsource ? "yes" : "no";
  $("track").textContent = r.track;
  $("ttl").textContent = r.ttl_s < 0 ? "no limit ahead" : fmt(r.ttl_s, 1);
  $("corrmode").textContent = r.corrmode;
  for (const [name, , bit] of CORR) {
    const on = (r.corr >> bit) & 1;
    const sw = $("corr_sw_" + name);
    sw.textContent = on ? "ON" : "off";
    sw.className = on ? "on" : "off";
    $("corr_v_" + name).textContent = corrValue(name, r);
  }
  if (g && Array.isArray(r.len)) {
    const span = g.leg_max_m - g.leg_min_m;
    for (let i = 0; i < 6; ++i) {
      $("len" + i).textContent = fmt(r.len[i], 4);
      const frac = Math.min(1, Math.max(0, (r.len[i] - g.leg_min_m) / span));
      const fill = $("fill" + i);
      fill.style.width = (100 * frac).toFixed(2) + "%";
      fill.dataset.length = r.len[i];
      $("tgt" + i).textContent = fmt(r.tgt?.[i], 4);
      if (Array.isArray(r.tgt)) $("tgtm" + i).style.left = (100 * Math.min(1, Math.max(0, (r.tgt[i] - g.leg_min_m) / span))).toFixed(2) + "%";
      $("spd" + i).textContent = fmt(r.spd_mm_s?.[i], 3);
      $("ferr" + i).textContent = fmt(r.ferr_um?.[i], 1);
    }
    update3d(g, r);
  }
}

function setLink(wsOpen, up, why) {
  hexview.wsOpen = wsOpen;
  hexview.link = wsOpen && up;
  const b = $("link");
  if (!wsOpen) { b.textContent = "gateway disconnected"; b.className = "badge bad"; }
  else if (!up) { b.textContent = "ACU disconnected" + (why ? ": " + why : ""); b.className = "badge bad"; }
  else { b.textContent = "connected"; b.className = "badge ok"; }
  document.body.classList.toggle("disconnected", !hexview.link);
}

function addEvent(e) {
  const li = document.createElement("li");
  li.textContent = new Date(e.utc * 1000).toISOString().slice(11, 19) + "  " + e.text;
  if (e.level === "fault") li.className = "fault";
  const ol = $("events");
  ol.insertBefore(li, ol.firstChild);
  while (ol.children.length > 200) ol.removeChild(ol.lastChild);
}

// ---- commands ------------------------------------------------------------------------------------
let nextId = 1;
function argsFor(verb) {
  const v = (id) => $(id).value.trim();
  switch (verb) {
    case "PRESET": return [v("p_az"), v("p_el"), v("p_hp")];
    case "TRACK": return [v("t_ra"), v("t_dec")];
    case "OFFSET": return [v("o_az"), v("o_el")];
    default: return [];
  }
}
function send(verb, args) {
  if (!hexview.ws || hexview.ws.readyState !== WebSocket.OPEN) return null;
  const id = nextId++;
  hexview.ws.send(JSON.stringify({ type: "cmd", id, verb, args: args ?? argsFor(verb) }));
  $("reply").textContent = `${verb}: waiting for the ACU`;
  return id;
}
hexview.send = send;
for (const b of document.querySelectorAll("#commands button")) b.addEventListener("click", () => send(b.dataset.verb));
function setControl(on) {
  hexview.control = on;
  for (const b of document.querySelectorAll("#commands button")) b.disabled = !on;
  $("access").textContent = on ? "control enabled" : "read-only";
  $("access").className = on ? "badge warn" : "badge";
  $("cmdstate").textContent = on ? "(passed to the ACU; its allowlist applies)" : "(read-only gateway: commands are refused)";
}

// ---- the gateway's WebSocket -------------------------------------------------------------------
let started = false;
function connect() {
  const ws = new WebSocket(`ws://${location.host}/ws`);
  hexview.ws = ws;
  ws.onmessage = (ev) => {
    const m = JSON.parse(ev.data);
    if (m.type === "hello") {
      hexview.geometry = m.geometry;
      $("acu").textContent = m.acu;
      $("limits").textContent = `${fmt(m.geometry.leg_min_m, 2)}..${fmt(m.geometry.leg_max_m, 2)} m`;
      setControl(m.control);
      setLink(true, m.link);
      if (!started) {
        started = true;
        buildJackTable();
        buildCorrTable();
        init3d(m.geometry);
        initPlots(m.geometry);
        for (const [t, e, len] of m.history) {
          errData[0].push(t); errData[1].push(e);
          if (Array.isArray(len)) { lenData[0].push(t); for (let i = 0; i < 6; ++i) lenData[i + 1].push(len[i]); }
        }
      }
      $("events").innerHTML = "";
      m.events.forEach(addEvent);
    } else if (m.type === "tlm") {
      ingest(m.rec);
      if (!hexview.link) setLink(true, true);
    } else if (m.type === "link") {
      setLink(true, m.up, m.why);
    } else if (m.type === "event") {
      addEvent(m);
    } else if (m.type === "reply") {
      hexview.replies.push(m);
      $("reply").textContent = `${m.line ?? ""} -> ${m.reply}`;
    }
  };
  ws.onclose = () => { setLink(false, false); setTimeout(connect, 1000); };
}
connect();
