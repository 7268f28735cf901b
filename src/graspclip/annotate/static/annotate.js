// graspclip annotate: draw and adjust grasp rectangles, tick the tasks they afford.
// Grasps use graspclip.grasp's convention: image pixels, x right, y down, theta the closing
// axis counter-clockwise on screen (pixel vector (cos t, -sin t)), width the opening, height the
// jaw size. Every change is sent to the server, which saves it before answering.
"use strict";

const MAX_CANVAS = [960, 720];  // largest drawn size; the image is scaled to fit
const HANDLE_PX = 7;            // handle radius on screen
const HANDLE_GAP_PX = 12;       // handle centre beyond the rectangle's edge, on screen
const MIN_NEW_PX = 4;           // a shorter drag is a click, not a new grasp
const DEFAULT_JAW_PX = 20;      // jaw size of a new grasp when the scene has none to copy
const COLOURS = { positive: "#2ecc40", negative: "#ff4136", selected: "#ffdc00", jaw: "#111" };

const $ = (id) => document.getElementById(id);
const canvas = $("canvas");
const ctx = canvas.getContext("2d");
const state = { info: null, index: 0, scene: null, image: null, scale: 1, selected: null, object: 0, drag: null };
window.annotator = state;  // for tests and the console

// ---- server --------------------------------------------------------------------------------
async function api(method, url, body) {
  const options = { method, headers: {} };
  if (body !== undefined) {
    options.headers["Content-Type"] = "application/json";
    options.body = JSON.stringify(body);
  }
  const r = await fetch(url, options);
  if (!r.ok) {
    let message = `${r.status} ${r.statusText}`;
    try { message = (await r.json()).detail || message; } catch (e) { /* not JSON */ }
    throw new Error(message);
  }
  return r.status === 204 ? null : r.json();
}

function setStatus(text, ok = true) {
  const s = $("status");
  s.textContent = text;
  s.className = ok ? "ok" : "error";
}

// {ok, value}; on failure the scene is reloaded so the page shows what the server holds.
async function save(what, method, url, body) {
  setStatus(`saving ${what}…`);
  try {
    const value = await api(method, url, body);
    setStatus(`saved ${what}`);
    return { ok: true, value };
  } catch (err) {
    await loadScene(state.index, state.selected);
    setStatus(`not saved (${what}): ${err.message}`, false);
    return { ok: false, value: null };
  }
}

// ---- geometry (image pixels) ------------------------------------------------------------------
function frame(rect) {
  const [x, y, t, w, h] = rect;
  const axis = [Math.cos(t), -Math.sin(t)];
  const normal = [-axis[1], axis[0]];
  return { c: [x, y], axis, normal, w, h };
}

function corners(rect) {  // Cornell order: 0 -> 1 along the closing axis
  const { c, axis, normal, w, h } = frame(rect);
  const p = (sa, sn) => [c[0] + sa * axis[0] * w / 2 + sn * normal[0] * h / 2,
                         c[1] + sa * axis[1] * w / 2 + sn * normal[1] * h / 2];
  return [p(-1, -1), p(1, -1), p(1, 1), p(-1, 1)];
}

// Handles sit just outside the rectangle, so even a thin grasp can be grabbed in the middle.
const handleOffset = () => HANDLE_GAP_PX / state.scale;

function handles(rect) {
  const { c, axis, normal, w, h } = frame(rect);
  const a = w / 2 + handleOffset(), n = h / 2 + handleOffset();
  return { width: [c[0] + axis[0] * a, c[1] + axis[1] * a], height: [c[0] + normal[0] * n, c[1] + normal[1] * n] };
}

function inside(rect, p) {
  const { c, axis, normal, w, h } = frame(rect);
  const d = [p[0] - c[0], p[1] - c[1]];
  return Math.abs(d[0] * axis[0] + d[1] * axis[1]) <= w / 2 && Math.abs(d[0] * normal[0] + d[1] * normal[1]) <= h / 2;
}

const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1]);

function rectFromJaws(a, b, height) {
  const dx = b[0] - a[0], dy = b[1] - a[1];
  return [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, Math.atan2(-dy, dx), Math.hypot(dx, dy), height];
}

function jawSize() {
  const gs = state.scene.grasps;
  return gs.length ? gs[gs.length - 1].rect[4] : DEFAULT_JAW_PX;
}

// ---- drawing ----------------------------------------------------------------------------------
function drawRect(rect, colour, selected) {
  const s = state.scale;
  const c = corners(rect).map(([x, y]) => [x * s, y * s]);
  const edge = (i, j, col, width) => {
    ctx.strokeStyle = col; ctx.lineWidth = width;
    ctx.beginPath(); ctx.moveTo(...c[i]); ctx.lineTo(...c[j]); ctx.stroke();
  };
  edge(0, 1, colour, selected ? 3 : 2);
  edge(2, 3, colour, selected ? 3 : 2);
  edge(1, 2, COLOURS.jaw, selected ? 4 : 3);  // the jaws, where the fingers sit
  edge(3, 0, COLOURS.jaw, selected ? 4 : 3);
  if (selected) {
    const h = handles(rect);
    ctx.fillStyle = colour;
    ctx.beginPath(); ctx.arc(h.width[0] * s, h.width[1] * s, HANDLE_PX, 0, 2 * Math.PI); ctx.fill();
    ctx.fillRect(h.height[0] * s - HANDLE_PX, h.height[1] * s - HANDLE_PX, 2 * HANDLE_PX, 2 * HANDLE_PX);
  }
}

function draw() {
  ctx.drawImage(state.image, 0, 0, canvas.width, canvas.height);
  for (const o of state.scene.objects) {
    if (!o.bbox_px) continue;
    const [x0, y0, x1, y1] = o.bbox_px.map((v) => v * state.scale);
    ctx.setLineDash([4, 4]); ctx.strokeStyle = o.index === state.object ? "#fff" : "#999"; ctx.lineWidth = 1;
    ctx.strokeRect(x0, y0, x1 - x0, y1 - y0); ctx.setLineDash([]);
  }
  for (const g of state.scene.grasps) {
    const rect = state.drag && state.drag.id === g.id ? state.drag.rect : g.rect;
    const selected = g.id === state.selected;
    drawRect(rect, selected ? COLOURS.selected : g.negative ? COLOURS.negative : COLOURS.positive, selected);
  }
  if (state.drag && state.drag.kind === "new" && state.drag.rect) drawRect(state.drag.rect, COLOURS.selected, false);
}

// ---- side panel -------------------------------------------------------------------------------
function option(value, text, selected) {
  const o = document.createElement("option");
  o.value = value; o.textContent = text; o.selected = selected;
  return o;
}

const selectedGrasp = () => state.scene.grasps.find((g) => g.id === state.selected) || null;
const objectOf = (g) => state.scene.objects[g ? g.object : state.object];

function renderObjects() {
  const sel = $("object");
  sel.replaceChildren(...state.scene.objects.map((o) =>
    option(o.index, `${o.index}: ${o.source_class || o.instance_id}`, o.index === state.object)));
  const obj = objectOf(selectedGrasp());
  const cats = Object.keys(state.info.categories);
  const cat = $("category");
  cat.replaceChildren(...(cats.includes(obj.category) ? [] : [option("", `(dataset) ${obj.category}`, true)]),
                      ...cats.map((c) => option(c, c, c === obj.category)));
}

function renderGrasp() {
  const g = selectedGrasp();
  $("grasp-panel").hidden = !g;
  if (!g) return;
  $("grasp-id").textContent = `#${g.id}`;
  $("negative").checked = g.negative;
  const category = state.info.categories[objectOf(g).category];
  const parts = category ? category.parts : state.info.parts;
  $("part").replaceChildren(option("", "(none)", g.part === null), ...parts.map((p) => option(p, p, p === g.part)));
  const afforded = category && g.part ? category.tasks[g.part] : [];
  $("tasks").replaceChildren(...state.info.tasks.map((t) => {
    const label = document.createElement("label");
    const box = document.createElement("input");
    box.type = "checkbox"; box.value = t; box.checked = g.tasks.includes(t); box.dataset.task = t;
    box.addEventListener("change", onTasks);
    label.className = afforded.includes(t) ? "afforded" : "";
    label.append(box, ` ${t}`);
    return label;
  }));
}

function render() {
  $("scene-label").textContent = `image ${state.index + 1} / ${state.info.scenes}: ${state.scene.name}`;
  renderObjects();
  renderGrasp();
  draw();
}

// ---- loading ----------------------------------------------------------------------------------
async function loadScene(index, keepSelected = null) {
  const n = state.info.scenes;
  index = Math.max(0, Math.min(n - 1, index));
  const scene = await api("GET", `api/scenes/${index}`);
  if (index !== state.index || !state.image) {
    const image = new Image();
    image.src = `api/scenes/${index}/image`;
    await image.decode();
    state.image = image;
    state.object = 0;
  }
  state.index = index;
  state.scene = scene;
  state.selected = scene.grasps.some((g) => g.id === keepSelected) ? keepSelected : null;
  const [mw, mh] = MAX_CANVAS;
  state.scale = Math.min(mw / scene.image.width, mh / scene.image.height, 2);
  canvas.width = Math.round(scene.image.width * state.scale);
  canvas.height = Math.round(scene.image.height * state.scale);
  render();
  document.body.dataset.scene = String(index);
  setStatus(`image ${index + 1} loaded`);
}

// ---- editing ----------------------------------------------------------------------------------
function replaceGrasp(rec) {
  const i = state.scene.grasps.findIndex((g) => g.id === rec.id);
  if (i >= 0) state.scene.grasps[i] = rec; else state.scene.grasps.push(rec);
  state.selected = rec.id;
  render();
}

async function updateSelected(fields, what) {
  const g = selectedGrasp();
  if (!g) return;
  const r = await save(what, "PUT", `api/scenes/${state.index}/grasps/${g.id}`, fields);
  if (r.ok) replaceGrasp(r.value);
}

function onTasks() {
  const tasks = [...document.querySelectorAll("#tasks input:checked")].map((b) => b.value);
  updateSelected({ tasks }, "tasks");
}

async function deleteSelected() {
  const g = selectedGrasp();
  if (!g) return;
  const r = await save(`deletion of grasp #${g.id}`, "DELETE", `api/scenes/${state.index}/grasps/${g.id}`);
  if (r.ok) {
    state.scene.grasps = state.scene.grasps.filter((x) => x.id !== g.id);
    state.selected = null;
    render();
  }
}

function point(ev) {
  const r = canvas.getBoundingClientRect();
  return [(ev.clientX - r.left) / state.scale, (ev.clientY - r.top) / state.scale];
}

function onDown(ev) {
  if (!state.scene) return;
  canvas.focus();
  const p = point(ev);
  const near = (q) => dist(p, q) * state.scale <= HANDLE_PX + 2;
  const g = selectedGrasp();
  if (g && near(handles(g.rect).width)) {
    state.drag = { kind: "width", id: g.id, rect: [...g.rect] };
  } else if (g && near(handles(g.rect).height)) {
    state.drag = { kind: "height", id: g.id, rect: [...g.rect] };
  } else {
    const hit = [...state.scene.grasps].reverse().find((x) => inside(x.rect, p));
    if (hit) {
      state.selected = hit.id;
      state.object = hit.object;
      state.drag = { kind: "move", id: hit.id, start: p, origin: [...hit.rect], rect: [...hit.rect] };
      render();
    } else {
      state.drag = { kind: "new", start: p, rect: null };
    }
  }
}

function onMove(ev) {
  const d = state.drag;
  if (!d) return;
  const p = point(ev);
  if (d.kind === "new") {
    d.rect = dist(p, d.start) * state.scale >= MIN_NEW_PX ? rectFromJaws(d.start, p, jawSize()) : null;
  } else if (d.kind === "move") {
    d.rect = [d.origin[0] + p[0] - d.start[0], d.origin[1] + p[1] - d.start[1], ...d.origin.slice(2)];
  } else if (d.kind === "width") {
    const [x, y] = d.rect;
    d.rect = [x, y, Math.atan2(-(p[1] - y), p[0] - x), 2 * Math.max(dist(p, [x, y]) - handleOffset(), 0), d.rect[4]];
  } else if (d.kind === "height") {
    const { c, normal } = frame(d.rect);
    d.rect[4] = 2 * Math.max(Math.abs((p[0] - c[0]) * normal[0] + (p[1] - c[1]) * normal[1]) - handleOffset(), 0);
  }
  draw();
}

async function onUp() {
  const d = state.drag;
  state.drag = null;
  if (!d) return;
  if (d.kind === "new") {
    if (!d.rect) { state.selected = null; render(); return; }
    const r = await save("new grasp", "POST", `api/scenes/${state.index}/grasps`, { object: state.object, rect: d.rect });
    if (r.ok) replaceGrasp(r.value);
    return;
  }
  const g = state.scene.grasps.find((x) => x.id === d.id);
  if (g && d.rect.some((v, i) => v !== g.rect[i])) {
    await updateSelected({ rect: d.rect }, `grasp #${d.id}`);
  } else {
    draw();
  }
}

// ---- wiring -----------------------------------------------------------------------------------
canvas.addEventListener("mousedown", onDown);
window.addEventListener("mousemove", onMove);
window.addEventListener("mouseup", onUp);
$("prev").addEventListener("click", () => loadScene(state.index - 1));
$("next").addEventListener("click", () => loadScene(state.index + 1));
$("goto").addEventListener("change", (ev) => loadScene(Number(ev.target.value) - 1));
$("object").addEventListener("change", (ev) => { state.object = Number(ev.target.value); state.selected = null; render(); });
$("negative").addEventListener("change", (ev) => updateSelected({ negative: ev.target.checked }, "negative flag"));
$("part").addEventListener("change", (ev) => updateSelected({ part: ev.target.value || null }, "part"));
$("delete").addEventListener("click", deleteSelected);
$("category").addEventListener("change", async (ev) => {
  if (!ev.target.value) return;
  const obj = objectOf(selectedGrasp()).index;
  const r = await save("category", "PUT", `api/scenes/${state.index}/objects/${obj}`, { category: ev.target.value });
  if (r.ok) { await loadScene(state.index, state.selected); setStatus("saved category"); }
});
window.addEventListener("keydown", (ev) => {
  if (ev.target.tagName === "INPUT" || ev.target.tagName === "SELECT") return;
  if (ev.key === "Delete" || ev.key === "Backspace") { ev.preventDefault(); deleteSelected(); }
  if (ev.key === "ArrowLeft") loadScene(state.index - 1);
  if (ev.key === "ArrowRight") loadScene(state.index + 1);
});

(async () => {
  try {
    state.info = await api("GET", "api/info");
    await loadScene(0);
  } catch (err) {
    setStatus(`cannot load: ${err.message}`, false);
  }
})();
