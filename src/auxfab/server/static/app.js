// The auxfab editor: every number on this page is computed by the server (auxfab's own Python);
// the page only draws, edits the points and keeps the undo history.
const SVGNS = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);
const state = {
  doc: null,          // the auxfab.tessellation/1 document being edited
  metric: null,
  history: [], future: [],
  deploy: null, grid: [4, 4],
  job: null,
  metricTimes: [],    // ms from an edit to its metric on the page (read by the browser test)
  progress: [],       // the progress fractions a job reported
};
window.auxfab = state;

// The server's per-launch token, in the page it served: every request that changes state carries it
// (a page on another origin cannot read it).
const TOKEN = document.querySelector('meta[name="auxfab-token"]').content;
const tokenHeader = { "X-Auxfab-Token": TOKEN };

async function api(path, body, method) {
  const m = method || (body === undefined ? "GET" : "POST");
  const opts = body === undefined ? { method: m, headers: m === "GET" ? {} : tokenHeader } :
    { method: m, headers: { ...tokenHeader, "Content-Type": "application/json" }, body: JSON.stringify(body) };
  const r = await fetch(path, opts);
  const doc = await r.json().catch(() => ({ error: `HTTP ${r.status}` }));
  if (!r.ok) { const e = new Error(doc.error || `HTTP ${r.status}`); e.status = r.status; throw e; }
  return doc;
}

function status(text, isError) {
  const s = $("status"); s.textContent = text; s.style.color = isError ? "#ffb4a2" : "";
}

function el(tag, attrs, parent) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

const pathOf = (pts, closed) => "M" + pts.map((p) => `${p[0]},${p[1]}`).join("L") + (closed ? "Z" : "");

function fitView(svg, pts, pad) {
  let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
  for (const [x, y] of pts) { x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); }
  const m = pad * Math.max(x1 - x0, y1 - y0, 1e-9);
  svg.setAttribute("viewBox", `${x0 - m} ${-(y1 + m)} ${x1 - x0 + 2 * m} ${y1 - y0 + 2 * m}`);
  return Math.max(x1 - x0, y1 - y0);
}

// CDD of an edge -> colour: green when deployable (0), through yellow, to red at 0.1 and above
function cddColour(c) {
  const t = Math.max(0, Math.min(1, c / 0.1));
  return `hsl(${120 * (1 - t)}, 75%, 40%)`;
}

function edgesOf(shape) {
  const n = shape.points.length, out = [];
  for (let k = 0; k < 4; k++) {
    const a = shape.anchors[k], b = shape.anchors[(k + 1) % 4], pts = [];
    for (let i = a; ; i = (i + 1) % n) { pts.push(shape.points[i]); if (i === b) break; }
    out.push(pts);
  }
  return out;
}

function drawShape(idx) {
  const svg = $("shape" + idx), shape = state.doc.shapes[idx], m = state.metric.shapes[idx];
  svg.replaceChildren();
  const size = fitView(svg, shape.points, 0.08);
  const g = el("g", { transform: "scale(1,-1)" }, svg);
  el("path", { d: pathOf(shape.points, true), class: "fill" + idx }, g);
  el("path", { d: pathOf(m.template, true), class: "template" }, g);
  el("path", { d: pathOf(m.anchor_points, true), class: "frame" }, g);
  edgesOf(shape).forEach((pts, k) => {
    el("path", { d: pathOf(pts, false), class: "edge", stroke: cddColour(m.cdd_edges[k]), "data-edge": k,
      "data-cdd": m.cdd_edges[k] }, g);
  });
  const anchors = new Set(shape.anchors);
  shape.points.forEach((p, i) => {
    const isAnchor = anchors.has(i);
    el("circle", { cx: p[0], cy: p[1], r: size * (isAnchor ? 0.022 : 0.008), class: isAnchor ? "anchor" : "point",
      "data-shape": idx, "data-index": i }, g);
  });
  const t = el("text", { x: svg.viewBox.baseVal.x + size * 0.03, y: svg.viewBox.baseVal.y + size * 0.08,
    class: "label", "font-size": size * 0.055 }, svg);
  t.textContent = `${shape.name}: ${m.frame} template`;
}

function drawMetric() {
  const body = $("metric").querySelector("tbody");
  body.replaceChildren();
  for (const s of state.metric.shapes) {
    const tr = document.createElement("tr");
    for (const v of [s.name, s.frame, s.fdd.toFixed(4), s.cdd.toFixed(4), s.depdis.toFixed(4)]) {
      const td = document.createElement("td"); td.textContent = v; tr.appendChild(td);
    }
    body.appendChild(tr);
  }
  $("depdis").textContent = state.metric.depdis.toFixed(5);
  $("depdis").dataset.value = state.metric.depdis;
}

function drawAll() {
  drawShape(0); drawShape(1); drawMetric();
  $("undo").disabled = state.history.length === 0;
  $("redo").disabled = state.future.length === 0;
  $("optimize").disabled = !state.doc || !!state.job;
  $("run").disabled = !state.doc || !!state.job;
}

// -- loading, undo and redo ------------------------------------------------------

function load(view, keepHistory) {
  if (state.doc && !keepHistory) { state.history.push(JSON.stringify(state.doc)); state.future = []; }
  state.doc = view.tessellation;
  state.metric = view.metric;
  drawAll();
  refreshDeploy();
}

async function restore(text) {
  state.doc = JSON.parse(text);
  state.metric = await api("/api/metric", { tessellation: state.doc });
  drawAll();
  refreshDeploy();
}

$("undo").onclick = async () => {
  if (!state.history.length) return;
  state.future.push(JSON.stringify(state.doc));
  await restore(state.history.pop());
};
$("redo").onclick = async () => {
  if (!state.future.length) return;
  state.history.push(JSON.stringify(state.doc));
  await restore(state.future.pop());
};

$("open-example").onclick = async () => {
  status("loading the example ...");
  load(await api("/api/example"));
  status("example loaded");
};

$("upload").onchange = async (ev) => {
  const files = [...ev.target.files];
  ev.target.value = "";
  if (!files.length) return;
  const form = new FormData();
  for (const f of files) form.append("file", f, f.name);
  status("uploading ...");
  const r = await fetch("/api/upload", { method: "POST", headers: tokenHeader, body: form });
  const doc = await r.json().catch(() => ({ error: `HTTP ${r.status}` }));
  if (!r.ok) { status(doc.error, true); return; }
  if (doc.tessellation) { load(doc); status(`${files.map((f) => f.name).join(", ")} loaded`); return; }
  follow(doc, "tessellate");
};

$("open-glyph").onclick = async () => {
  try { follow(await api("/api/glyph", { char: $("glyph").value.trim() }), "tessellate"); }
  catch (e) { status(e.message, true); }
};

// -- live metric while dragging -------------------------------------------------

let drag = null, inFlight = false, pending = null;
state.settled = () => !inFlight && pending === null && !drag;  // no metric request outstanding

async function sendMetric(t0) {
  if (inFlight) { pending = t0; return; }
  inFlight = true;
  try {
    state.metric = await api("/api/metric", { tessellation: state.doc });
    drawAll();
    const ms = performance.now() - t0;
    state.metricTimes.push(ms);
    $("metric-time").textContent = `metric updated ${ms.toFixed(1)} ms after the edit`;
  } catch (e) { status(e.message, true); }
  inFlight = false;
  if (pending !== null) { const t = pending; pending = null; sendMetric(t); }
}

function toShape(svg, ev) {
  const g = svg.querySelector("g"), pt = svg.createSVGPoint();
  pt.x = ev.clientX; pt.y = ev.clientY;
  const p = pt.matrixTransform(g.getScreenCTM().inverse());
  return [p.x, p.y];
}

for (const idx of [0, 1]) {
  const svg = $("shape" + idx);
  svg.addEventListener("pointerdown", (ev) => {
    const c = ev.target.closest("circle");
    if (!c || !state.doc) return;
    drag = { idx, i: +c.dataset.index, before: JSON.stringify(state.doc) };
    svg.setPointerCapture(ev.pointerId);
  });
  svg.addEventListener("pointermove", (ev) => {
    if (!drag || drag.idx !== idx) return;
    const t0 = performance.now();
    state.doc.shapes[idx].points[drag.i] = toShape(svg, ev);
    delete state.doc.frame;  // an edited tessellation has no fitted frame any more
    drawShape(idx);
    sendMetric(t0);
  });
  const end = () => {
    if (!drag) return;
    if (JSON.stringify(state.doc) !== drag.before) {
      state.history.push(drag.before); state.future = [];
      refreshDeploy();
    }
    drag = null; drawAll();
  };
  svg.addEventListener("pointerup", end);
  svg.addEventListener("pointercancel", end);
}

// -- jobs: optimize, tessellate, run ---------------------------------------------

function follow(job, kind) {
  state.job = job;
  $("cancel").hidden = false;
  drawAllIfLoaded();
  const bar = $("run-progress");
  state.progress = [];
  if (kind === "run") { bar.hidden = false; bar.value = 0; $("download").hidden = true; $("files").replaceChildren(); }
  const source = new EventSource(`/api/jobs/${job.id}/events`);
  source.onmessage = async (ev) => {
    const s = JSON.parse(ev.data);
    state.progress.push(s.fraction);
    status(`${kind}: ${s.message} (${Math.round(100 * s.fraction)}%)`);
    if (kind === "run") { bar.value = s.fraction; $("run-status").textContent = s.message; }
    if (s.state === "running") return;
    source.close();
    state.job = null;
    $("cancel").hidden = true;
    if (s.state !== "done") { status(`${kind}: ${s.error}`, true); if (kind === "run") $("run-status").textContent = s.error; drawAllIfLoaded(); return; }
    const done = await api(`/api/jobs/${job.id}`);
    finished(kind, job, done.result);
  };
}

function drawAllIfLoaded() { if (state.doc) drawAll(); }

function finished(kind, job, result) {
  if (kind === "tessellate") { load(result); status("tessellated"); return; }
  if (kind === "optimize") {
    load(result);
    drawStages(result.stages, result.report);
    status(`optimized: DepDis ${result.metric.depdis.toExponential(2)}`);
    return;
  }
  $("run-status").textContent = `done: ${result.files.length} files, joint ${result.joint}`;
  const a = $("download");
  a.href = `/api/jobs/${job.id}/download`; a.download = "auxfab-run.zip"; a.hidden = false;
  const ul = $("files"); ul.replaceChildren();
  result.files.forEach((name, k) => {
    const li = document.createElement("li"); li.textContent = name + " ";
    if (name.endsWith(".stl")) {
      const b = document.createElement("button"); b.textContent = "preview"; b.className = "preview";
      b.onclick = () => preview(`/api/jobs/${job.id}/files/${k}`, name);
      li.appendChild(b);
    }
    ul.appendChild(li);
  });
  status("run finished");
  drawAll();
}

$("cancel").onclick = async () => { if (state.job) await api(`/api/jobs/${state.job.id}`, undefined, "DELETE"); };

$("optimize").onclick = async () => {
  try { follow(await api("/api/jobs", { kind: "optimize", tessellation: state.doc }), "optimize"); }
  catch (e) { status(e.message, true); }
};

function drawStages(stages, report) {
  const box = $("stage-panels"); box.replaceChildren();
  for (const st of stages) {
    const fig = document.createElement("figure"), svg = el("svg", {});
    fitView(svg, st.shapes.flat(), 0.05);
    const g = el("g", { transform: "scale(1,-1)" }, svg);
    st.shapes.forEach((pts, i) => el("path", { d: pathOf(pts, true), class: "fill" + (i % 2),
      stroke: i % 2 ? "#2a9d8f" : "#e76f51", "vector-effect": "non-scaling-stroke" }, g));
    st.frames.forEach((f) => el("path", { d: pathOf(f, true), class: "frame" }, g));
    const cap = document.createElement("figcaption"); cap.textContent = st.title;
    fig.appendChild(svg); fig.appendChild(cap); box.appendChild(fig);
  }
  $("report").textContent = `frame ${report.frame}, FDD ${Math.max(...report.fdd_before).toFixed(3)} → ` +
    `${Math.max(...report.fdd_after).toExponential(0)}, λ ${report.lambda.toFixed(2)}, ` +
    `CDD ${Math.max(...report.cdd_before).toFixed(3)} → ${Math.max(...report.cdd_after)}`;
  $("stages").hidden = false;
}

// -- deployment ------------------------------------------------------------------

async function refreshDeploy() {
  const slider = $("angle");
  try {
    state.deploy = await api("/api/deploy", { tessellation: state.doc, grid: state.grid });
  } catch (e) {
    state.deploy = null; slider.disabled = true;
    $("deploy-note").textContent = e.message; $("pose").replaceChildren(); $("poisson").replaceChildren();
    $("range-text").textContent = ""; ["free-range", "auxetic-range"].forEach((id) => ($(id).style.width = "0"));
    $("limit-mark").style.display = "none";
    return;
  }
  const d = state.deploy, top = d.max_angle_deg;
  $("deploy-note").textContent = "";
  slider.max = top; slider.disabled = false;
  const pct = (a) => `${(100 * a) / top}%`;
  $("free-range").style.left = pct(d.free_range_deg[0]);
  $("free-range").style.width = pct(d.free_range_deg[1] - d.free_range_deg[0]);
  const aux = d.auxetic_range_deg;
  $("auxetic-range").style.left = aux ? pct(aux[0]) : "0"; $("auxetic-range").style.width = aux ? pct(aux[1] - aux[0]) : "0";
  const lm = $("limit-mark");
  if (d.limit) { lm.style.display = "block"; lm.style.left = pct(d.limit.angle_deg); } else lm.style.display = "none";
  $("range-text").textContent = `free 0–${d.max_free_angle_deg.toFixed(1)}° (green)` +
    (aux ? `, auxetic ${aux[0].toFixed(1)}–${aux[1].toFixed(1)}° (blue)` : ", not auxetic") +
    (d.limit ? `; limited by a ${d.limit.kind} collision of tiles ${d.limit.cells.map((c) => c.join(",")).join(" and ")}` +
      ` at ${d.limit.angle_deg.toFixed(1)}°` : `; no collision up to ${top}°`);
  drawPoisson(d);
  pose(+slider.value);
}

let poseFlight = false, posePending = null;
async function pose(angle) {
  if (!state.deploy) return;
  if (poseFlight) { posePending = angle; return; }
  poseFlight = true;
  try {
    const p = await api("/api/pose", { tessellation: state.doc, grid: state.grid, angle_deg: angle });
    drawPose(p);
  } catch (e) { $("deploy-note").textContent = e.message; }
  poseFlight = false;
  if (posePending !== null) { const a = posePending; posePending = null; pose(a); }
}

function drawPose(p) {
  const svg = $("pose"); svg.replaceChildren();
  fitView(svg, p.polygons.flat(), 0.03);
  const g = el("g", { transform: "scale(1,-1)" }, svg);
  const limit = state.deploy && state.deploy.limit;
  const hit = limit && p.angle_deg >= limit.angle_deg - 1e-9 ? new Set(limit.tiles) : new Set();
  p.polygons.forEach((pts, k) => el("path", { d: pathOf(pts, true), "data-tile": k,
    class: `tile${p.kinds[k]}` + (hit.has(k) ? " limit" : "") }, g));
  svg.dataset.angle = p.angle_deg;
  $("angle-value").textContent = `${p.angle_deg.toFixed(1)}°`;
}

$("angle").addEventListener("input", (ev) => pose(+ev.target.value));

function drawPoisson(d) {
  const svg = $("poisson"); svg.replaceChildren();
  const pts = d.poisson.filter((p) => p.nu_xy !== null && p.nu_yx !== null);
  if (!pts.length) return;
  const top = d.max_angle_deg;
  // a ratio is singular where a strain rate vanishes: the plot shows -3 to 3
  const clip = (v) => Math.max(-3, Math.min(3, v));
  pts.forEach((p) => { p.nu_xy = clip(p.nu_xy); p.nu_yx = clip(p.nu_yx); });
  const vals = pts.flatMap((p) => [p.nu_xy, p.nu_yx]).concat([0]);
  const lo = Math.min(...vals), hi = Math.max(...vals), span = Math.max(hi - lo, 1e-6);
  svg.setAttribute("viewBox", "0 0 300 160"); svg.setAttribute("preserveAspectRatio", "none");
  const X = (a) => 30 + (260 * a) / top, Y = (v) => 140 - (120 * (v - lo)) / span;
  el("line", { x1: 30, x2: 290, y1: Y(0), y2: Y(0), stroke: "#aaa" }, svg);
  for (const [key, colour] of [["nu_xy", "#e76f51"], ["nu_yx", "#2a9d8f"]]) {
    el("path", { d: pathOf(pts.map((p) => [X(p.angle_deg), Y(p[key])]), false), class: "nu", stroke: colour }, svg);
  }
  const t = el("text", { x: 34, y: 14, class: "label" }, svg);
  t.textContent = `Poisson's ratio ν_xy (red), ν_yx (green), ${lo.toFixed(2)} to ${hi.toFixed(2)}`;
}

// -- the joint form and the run ------------------------------------------------------

let presets = [];
function formValues() {
  const f = $("joint-form"), keys = {};
  for (const inp of $("preset-keys").querySelectorAll("input")) if (inp.value !== inp.dataset.default) keys[inp.name] = inp.value;
  return { joint: f.joint.value, grid: f.grid.value, cell: f.cell.value, height: f.height.value,
    angle: f.angle.value, kerf: f.kerf.value, keys };
}

function showKeys() {
  const p = presets.find((x) => x.name === $("joint").value), box = $("preset-keys");
  box.replaceChildren();
  for (const k of p.keys) {
    const lab = document.createElement("label"), inp = document.createElement("input");
    inp.name = k.key; inp.value = inp.dataset.default = String(k.value); inp.size = 6; inp.title = k.doc;
    lab.append(`${k.key} `, inp); box.appendChild(lab);
  }
}

async function checkForm() {
  try { await api("/api/presets/check", formValues()); $("form-error").textContent = ""; return true; }
  catch (e) { $("form-error").textContent = e.message; return false; }
}

$("joint-form").addEventListener("change", (ev) => { if (ev.target.id === "joint") showKeys(); checkForm(); });
$("joint-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  if (!(await checkForm())) return;
  try {
    follow(await api("/api/jobs", { kind: "run", tessellation: state.doc, form: formValues() }), "run");
  } catch (e) { $("form-error").textContent = e.message; }
});

async function preview(url, name) {
  const THREE = await import("./vendor/three.module.min.js");
  const { STLLoader } = await import("./vendor/STLLoader.js");
  const { OrbitControls } = await import("./vendor/OrbitControls.js");
  const geometry = new STLLoader().parse(await (await fetch(url)).arrayBuffer());
  const box = $("viewer");
  box.dataset.triangles = geometry.attributes.position.count / 3;
  box.dataset.name = name;
  box.replaceChildren();
  let renderer;
  try { renderer = new THREE.WebGLRenderer({ antialias: true }); }
  catch (e) { box.textContent = `${name}: ${box.dataset.triangles} triangles (no WebGL here to draw them)`; return; }
  renderer.setSize(box.clientWidth, box.clientHeight);
  box.appendChild(renderer.domElement);
  geometry.computeBoundingSphere(); geometry.center();
  const r = geometry.boundingSphere.radius;
  const scene = new THREE.Scene(); scene.background = new THREE.Color(0xf4f4f4);
  scene.add(new THREE.Mesh(geometry, new THREE.MeshStandardMaterial({ color: 0xe76f51, flatShading: true })));
  scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 2.5));
  const camera = new THREE.PerspectiveCamera(40, box.clientWidth / box.clientHeight, r / 100, r * 100);
  camera.position.set(r * 1.6, -r * 1.6, r * 1.8);
  const controls = new OrbitControls(camera, renderer.domElement);
  (function loop() { controls.update(); renderer.render(scene, camera); requestAnimationFrame(loop); })();
}

async function start() {
  presets = (await api("/api/presets")).presets;
  const sel = $("joint");
  for (const p of presets) { const o = document.createElement("option"); o.value = o.textContent = p.name; sel.appendChild(o); }
  sel.value = "snap-ring";
  showKeys();
  document.body.dataset.ready = "1";
}
start();
