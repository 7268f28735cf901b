// The grasp service's demo page: plain JS, no build step. It sends the chosen image and the
// instruction to POST /v1/grasps (multipart, heatmap=true) and draws the answer on a canvas
// the way graspclip.viz.overlay does: heatmap blended in, grasps as rectangles, fingers in blue.
"use strict";

const BEST_COLOR = "rgb(230, 30, 30)";   // graspclip.viz.BEST_COLOR
const OTHER_COLOR = "rgb(255, 190, 0)";  // graspclip.viz.OTHER_COLOR
const JAW_COLOR = "rgb(30, 90, 255)";    // graspclip.viz.JAW_COLOR
const HEATMAP_ALPHA = 0.45;              // graspclip.viz.HEATMAP_ALPHA
const LINE_WIDTH = 2;                    // image pixels, as viz.overlay draws
const JSON_B64_SHOWN = 60;               // characters of the heatmap's base64 shown in the JSON view

const $ = (id) => document.getElementById(id);
const demo = { examples: [], image: null, blob: null, name: null, result: null };
window.graspDemo = demo;  // for tests and for poking at in the console

function setStatus(text, isError = false) {
  $("status").textContent = text;
  $("status").classList.toggle("error", isError);
}

function setState(state) { document.body.dataset.state = state; }

// ---- heatmap and grasps ------------------------------------------------------------------------
function ramp(v) {  // graspclip.viz.heatmap_rgb: dark -> red -> yellow
  const c = (x) => Math.min(1, Math.max(0, x));
  const b = c(3 * v - 2) * 0.8 + (v > 0.02 ? 0.2 * (1 - v) : 0);
  return [c(3 * v) * 255, c(3 * v - 1) * 255, b * 255];
}

async function heatmapLayer(b64, width, height, stretchTo) {
  const img = new Image();
  img.src = "data:image/png;base64," + b64;
  await img.decode();
  const layer = document.createElement("canvas");
  layer.width = width; layer.height = height;
  const ctx = layer.getContext("2d");
  ctx.drawImage(img, 0, 0, width, height);
  const data = ctx.getImageData(0, 0, width, height);
  const scale = stretchTo > 0 ? 1 / stretchTo : 1;
  for (let i = 0; i < data.data.length; i += 4) {
    const v = Math.min(1, (data.data[i] / 255) * scale);
    const [r, g, bl] = ramp(v);
    data.data[i] = r; data.data[i + 1] = g; data.data[i + 2] = bl;
    data.data[i + 3] = v * HEATMAP_ALPHA * 255;  // source-over then blends as viz.overlay does
  }
  ctx.putImageData(data, 0, 0);
  return layer;
}

function corners(g) {  // graspclip.grasp.Grasp.corners: closing axis (cos t, -sin t), y down
  const ax = [Math.cos(g.theta), -Math.sin(g.theta)];
  const a = [ax[0] * g.width / 2, ax[1] * g.width / 2];
  const n = [-ax[1] * g.height / 2, ax[0] * g.height / 2];
  return [[g.x - a[0] - n[0], g.y - a[1] - n[1]], [g.x + a[0] - n[0], g.y + a[1] - n[1]],
          [g.x + a[0] + n[0], g.y + a[1] + n[1]], [g.x - a[0] + n[0], g.y - a[1] + n[1]]];
}

function line(ctx, p, q, color, width) {
  ctx.strokeStyle = color; ctx.lineWidth = width;
  ctx.beginPath(); ctx.moveTo(p[0], p[1]); ctx.lineTo(q[0], q[1]); ctx.stroke();
}

function drawGrasp(ctx, g, color) {
  const c = corners(g);
  line(ctx, c[0], c[1], color, LINE_WIDTH);
  line(ctx, c[2], c[3], color, LINE_WIDTH);
  line(ctx, c[1], c[2], JAW_COLOR, LINE_WIDTH + 1);
  line(ctx, c[3], c[0], JAW_COLOR, LINE_WIDTH + 1);
}

async function draw() {
  const canvas = $("canvas");
  const ctx = canvas.getContext("2d");
  if (!demo.image) return;
  canvas.width = demo.image.naturalWidth; canvas.height = demo.image.naturalHeight;
  ctx.drawImage(demo.image, 0, 0);
  const r = demo.result;
  if (!r) return;
  if (r.heatmap_png_b64 && $("heatmap").checked) {
    const stretch = $("stretch").checked ? r.heatmap_max : 1;
    ctx.drawImage(await heatmapLayer(r.heatmap_png_b64, canvas.width, canvas.height, stretch), 0, 0);
  }
  for (let i = r.grasps.length - 1; i >= 0; i--) {  // the best last, so it stays on top
    drawGrasp(ctx, r.grasps[i], i === 0 ? BEST_COLOR : OTHER_COLOR);
  }
}

function showResult(r) {
  const list = $("grasp-list");
  list.replaceChildren(...r.grasps.map((g) => {
    const li = document.createElement("li");
    li.textContent = `(${g.x.toFixed(1)}, ${g.y.toFixed(1)}) px, ${(g.theta * 180 / Math.PI).toFixed(1)} deg, ` +
                     `${g.width.toFixed(1)} px wide, score ${g.score.toFixed(3)}`;
    return li;
  }));
  const shown = { ...r };
  if (shown.heatmap_png_b64) {
    shown.heatmap_png_b64 = shown.heatmap_png_b64.slice(0, JSON_B64_SHOWN) +
                            `... (${r.heatmap_png_b64.length} characters)`;
  }
  $("json").textContent = JSON.stringify(shown, null, 2);
}

// ---- choosing an image -------------------------------------------------------------------------
async function useImage(blob, name, instructions) {
  const url = URL.createObjectURL(blob);
  const img = new Image();
  img.src = url;
  await img.decode();
  demo.image = img; demo.blob = blob; demo.name = name; demo.result = null;
  $("grasp-list").replaceChildren();
  $("json").textContent = "{}";
  const box = $("suggestions");
  box.replaceChildren(...instructions.map((text) => {
    const b = document.createElement("button");
    b.type = "button"; b.textContent = text;
    b.addEventListener("click", () => { $("instruction").value = text; predict(); });
    return b;
  }));
  await draw();
  setStatus(`${name}: ${img.naturalWidth} x ${img.naturalHeight} px; type an instruction`);
  setState("ready");
}

async function chooseExample(ex, button) {
  document.querySelectorAll("#examples button").forEach((b) => b.setAttribute("aria-pressed", "false"));
  button.setAttribute("aria-pressed", "true");
  document.body.dataset.scene = ex.id;
  const response = await fetch(ex.image_url);
  await useImage(await response.blob(), ex.name, ex.instructions);
}

async function loadExamples() {
  const response = await fetch("/v1/examples");
  demo.examples = await response.json();
  $("examples").replaceChildren(...demo.examples.map((ex) => {
    const b = document.createElement("button");
    b.type = "button"; b.title = ex.name; b.dataset.example = ex.id; b.setAttribute("aria-pressed", "false");
    const img = document.createElement("img");
    img.src = ex.image_url; img.alt = ex.name;
    b.append(img);
    b.addEventListener("click", () => chooseExample(ex, b));
    return b;
  }));
}

// ---- asking the service ------------------------------------------------------------------------
async function predict() {
  const instruction = $("instruction").value.trim();
  if (!demo.blob) { setStatus("choose a scene or upload an image first", true); return; }
  if (!instruction) { setStatus("type an instruction first", true); return; }
  const form = new FormData();
  form.append("image", demo.blob, demo.name || "image.png");
  form.append("instruction", instruction);
  form.append("top_k", $("top-k").value || "1");
  form.append("heatmap", "true");
  setState("busy"); $("predict").disabled = true; setStatus("predicting...");
  const started = performance.now();
  try {
    const response = await fetch("/v1/grasps", { method: "POST", body: form });
    const body = await response.json();
    if (!response.ok) throw new Error(body.error ? `${body.error.code}: ${body.error.message}` : response.statusText);
    demo.result = body;
    showResult(body);
    await draw();
    const ms = Math.round(performance.now() - started);
    setStatus(`${body.grasps.length} grasp(s) in ${ms} ms; best score ${body.grasps.length ? body.grasps[0].score.toFixed(3) : "-"}`);
    setState("done");
  } catch (err) {
    setStatus(String(err.message || err), true);
    setState("error");
  } finally {
    $("predict").disabled = false;
  }
}

async function main() {
  $("predict-form").addEventListener("submit", (e) => { e.preventDefault(); predict(); });
  $("upload").addEventListener("change", async (e) => {
    const file = e.target.files[0];
    if (!file) return;
    document.querySelectorAll("#examples button").forEach((b) => b.setAttribute("aria-pressed", "false"));
    document.body.dataset.scene = "upload";
    try { await useImage(file, file.name, []); } catch (err) { setStatus(`cannot show ${file.name}: ${err}`, true); }
  });
  for (const id of ["heatmap", "stretch"]) $(id).addEventListener("change", draw);
  try {
    const health = await (await fetch("/v1/health")).json();
    $("model-info").textContent = `model: ${health.encoder} encoder, ${health.preset} preset, graspclip ${health.version}`;
    await loadExamples();
    const first = document.querySelector("#examples button");
    if (first) await chooseExample(demo.examples[0], first);
    else setState("ready");
  } catch (err) {
    setStatus(`the service did not answer: ${err}`, true);
    setState("error");
  }
}

main();
