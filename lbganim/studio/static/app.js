// lbganim studio: the page. Talks to the server over one WebSocket (JSON requests, binary
// point updates) and a few token-guarded HTTP routes. No build step, nothing from the network.
const token = new URLSearchParams(location.search).get("token") || "";
const $ = (id) => document.getElementById(id);
const canvas = $("canvas");
const ctx = canvas.getContext("2d");

// what the page measured, for people and for the browser test
const studio = window.studio = {
  updates: 0, lastGen: -1, dots: 0, iteration: 0, exact: false, files: {}, errors: {},
  opened: null, previewFrames: [], previewPlayed: 0, log: [], drawn: 0, drawMs: 0,
  inks: [{ name: "black", colour: "#000000" }], hidden: new Set(), sizeMap: null,
  // every update received: [ms since the page's start, dots, kind, generation, drawn later?]
  trace: [],
  timing: { firstUpdate: null, updatesPerSecond: null, changeLatency: null },
};
let tOpen = null, tChange = null, runStart = null, runCount = 0, lastLive = null, dotScale = 1.0;

function log(line) {
  studio.log.push(line);
  console.log("studio: " + line);
  $("timing").textContent = studio.log.slice(-3).join(" · ");
}

function url(path) { return path + (path.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(token); }

function say(text) { $("message").textContent = text || ""; }

// -- the socket ----------------------------------------------------------------------
let ws;
function connect() {
  ws = new WebSocket(`ws://${location.host}/ws?token=${encodeURIComponent(token)}`);
  ws.binaryType = "arraybuffer";
  ws.onmessage = (ev) => (typeof ev.data === "string" ? onJson(JSON.parse(ev.data)) : onPoints(ev.data));
  ws.onclose = () => say("the studio closed the connection (reload the page)");
  return new Promise((resolve) => { ws.onopen = resolve; });
}
function request(msg) { ws.send(JSON.stringify(msg)); }

const HEADER = 40;
function decode(buf) {
  const v = new DataView(buf);
  const n = v.getUint32(16, true), inks = v.getUint32(36, true);
  return {
    kind: v.getUint32(4, true), gen: v.getUint32(8, true), iteration: v.getUint32(12, true), n,
    error: v.getFloat32(20, true), width: v.getUint32(24, true), height: v.getUint32(28, true),
    frame: v.getUint32(32, true), inks,
    xy: new Float32Array(buf, HEADER, 2 * n), d: new Float32Array(buf, HEADER + 8 * n, n),
    ink: inks ? new Uint8Array(buf, HEADER + 12 * n, n) : null,
  };
}

// The dots are drawn into pixels directly (no canvas path of 20k arcs): each ink's coverage
// (the share of a pixel under its dots, overlaps counted once, edges anti-aliased), then the
// inks multiplied on white paper as filters, as the exports draw them.
let cov = [], image = null;
function toLinear(c) { return c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4); }
// linear light (4096 steps) to sRGB bytes
const SRGB = Uint8Array.from({ length: 4096 }, (_, i) => {
  const c = i / 4095;
  return Math.round(255 * (c <= 0.0031308 ? 12.92 * c : 1.055 * Math.pow(c, 1 / 2.4) - 0.055));
});
function rgbOf(hex) { const v = parseInt(hex.slice(1), 16); return [(v >> 16) & 255, (v >> 8) & 255, v & 255]; }

function draw(u) {
  const w = u.width, h = u.height;
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  if (!image || image.width !== w || image.height !== h) { image = ctx.createImageData(w, h); cov = []; }
  const xy = u.xy, d = u.d, ink = u.ink, hidden = studio.hidden;
  if (!u.inks) {
    // black ink: each pixel keeps its darkest dot, written straight into the picture
    const px = new Uint32Array(image.data.buffer);
    px.fill(0xffffffff);
    for (let i = 0; i < u.n; i++) dot(xy[2 * i], xy[2 * i + 1], 0.5 * d[i] * dotScale, w, h, null, px);
  } else {
    const layers = u.inks;
    for (let k = 0; k < layers; k++) { if (!cov[k]) cov[k] = new Float32Array(w * h); else cov[k].fill(0); }
    for (let i = 0; i < u.n; i++) {
      const k = ink[i];
      if (!hidden.has(k)) dot(xy[2 * i], xy[2 * i + 1], 0.5 * d[i] * dotScale, w, h, cov[k], null);
    }
    // the colour stills' filter model: each ink absorbs its share of linear light
    const px = image.data, n = w * h;
    const f = studio.inks.map((i) => rgbOf(i.colour).map((v) => 1 - toLinear(v / 255)));
    for (let j = 0, o = 0; j < n; j++, o += 4) {
      let r = 1, g = 1, b = 1;
      for (let k = 0; k < layers; k++) {
        const a = cov[k][j];
        if (a > 0 && f[k]) { r *= 1 - a * f[k][0]; g *= 1 - a * f[k][1]; b *= 1 - a * f[k][2]; }
      }
      px[o] = SRGB[(r * 4095 + 0.5) | 0]; px[o + 1] = SRGB[(g * 4095 + 0.5) | 0];
      px[o + 2] = SRGB[(b * 4095 + 0.5) | 0]; px[o + 3] = 255;
    }
  }
  ctx.putImageData(image, 0, 0);
  $("hint").hidden = true;
}

// one dot of radius r at (x, y): its share of each pixel (1 inside, anti-aliased over the
// edge pixel), kept where larger in a coverage array c or, black ink, as grey in px
function dot(x, y, r, w, h, c, px) {
  const x0 = Math.max(0, Math.floor(x - r - 0.5)), x1 = Math.min(w - 1, Math.ceil(x + r + 0.5));
  const y0 = Math.max(0, Math.floor(y - r - 0.5)), y1 = Math.min(h - 1, Math.ceil(y + r + 0.5));
  const out2 = (r + 0.5) * (r + 0.5), in2 = r > 0.5 ? (r - 0.5) * (r - 0.5) : -1;
  for (let py = y0; py <= y1; py++) {
    const dy = py + 0.5 - y, row = py * w;
    for (let pxi = x0; pxi <= x1; pxi++) {
      const dx = pxi + 0.5 - x, d2 = dx * dx + dy * dy;
      if (d2 >= out2) continue;
      const q = d2 <= in2 ? 1 : Math.min(r + 0.5 - Math.sqrt(d2), 1), j = row + pxi;
      if (c) { if (q > c[j]) c[j] = q; continue; }
      const g = (255.5 - 255 * q) | 0;
      if (g < (px[j] & 255)) px[j] = 0xff000000 | (g << 16) | (g << 8) | g;
    }
  }
}

// the latest update is drawn at the next animation frame; one that a newer one replaced
// before it was drawn is dropped
let latest = null, shown = null, pending = false;
function schedule() { if (!pending) { pending = true; requestAnimationFrame(frame); } }
function frame() {
  pending = false;
  if (!latest || latest === shown) return;
  shown = latest;
  const t0 = performance.now();
  draw(shown);
  studio.drawMs = performance.now() - t0;  // the canvas's cost of the last update
  studio.drawTotal = (studio.drawTotal || 0) + studio.drawMs;
  studio.drawn += 1;
  shown.traced[4] = 1;
}
// the drawing's own cost: the last update drawn k times (ms each, sorted)
studio.drawTimes = (k) => {
  const u = latest || shown, t = [];
  if (!u) return t;
  for (let i = 0; i < k; i++) { const t0 = performance.now(); draw(u); t.push(performance.now() - t0); }
  return t.sort((a, b) => a - b);
};
function redraw() { shown = null; schedule(); if (lastPlot) drawPlot(lastPlot); }

// one checkbox per ink layer: a hidden ink is left out of the canvas and the plotter preview
function showInks(names, colours) {
  studio.inks = names.map((name, k) => ({ name, colour: colours[k] }));
  studio.hidden = new Set();
  const box = $("layers");
  box.hidden = names.length < 2;
  box.replaceChildren(...studio.inks.map((ink, k) => {
    const lab = document.createElement("label");
    const cb = document.createElement("input"); cb.type = "checkbox"; cb.checked = true; cb.name = `ink-${ink.name}`;
    cb.onchange = () => { if (cb.checked) studio.hidden.delete(k); else studio.hidden.add(k); redraw(); };
    const sw = document.createElement("span"); sw.className = "swatch"; sw.style.background = ink.colour;
    lab.append(cb, sw, ink.name);
    return lab;
  }));
}

function onPoints(buf) {
  const u = decode(buf);
  const now = performance.now();
  if (u.kind === 3) { studio.previewFrames[u.frame] = u; return; }
  if (u.gen !== studio.lastGen) {
    // the first update of a new run
    studio.lastGen = u.gen;
    runStart = now; runCount = 0;
    if (tOpen !== null) {
      studio.timing.firstUpdate = (now - tOpen) / 1000;
      log(`first update ${studio.timing.firstUpdate.toFixed(3)} s after opening`);
      tOpen = null;
    }
    if (tChange !== null) {
      studio.timing.changeLatency = (now - tChange) / 1000;
      log(`change to first update ${studio.timing.changeLatency.toFixed(3)} s`);
      tChange = null;
    }
  }
  studio.updates += 1;
  u.traced = [now, u.n, u.kind, u.gen, 0];
  studio.trace.push(u.traced);
  if (u.kind === 1) { runCount += 1; lastLive = now; }
  if (u.kind === 2 && runCount > 2 && lastLive > runStart) {
    // the live updates of this run (a warm run's; the cold run after it is not streamed)
    studio.timing.updatesPerSecond = (runCount - 1) / ((lastLive - runStart) / 1000);
    log(`${studio.timing.updatesPerSecond.toFixed(1)} live updates/s, ending at ${u.n} dots`);
  }
  latest = u; studio.lastUpdate = u; schedule();
  studio.dots = u.n; studio.iteration = u.iteration; studio.exact = u.kind === 2;
  $("iteration").textContent = u.iteration;
  $("dots").textContent = u.n;
  $("error").textContent = u.error.toFixed(4);
  $("state").textContent = u.kind === 2 ? "converged (the command's points)" : "iterating…";
}

function onJson(m) {
  if (m.type === "error") {
    if (m.key) { fieldError(m.key, m.message); } else { say(m.message); }
    studio.errors[m.key || ""] = m.message;
  } else if (m.type === "ok") {
    fieldError(m.key, "");
  } else if (m.type === "opened") {
    studio.opened = m;
    say("");
    $("name").textContent = `${m.name} (${m.width}×${m.height}${m.kind === "video" ? `, ${m.frames ?? "?"} frames` : ""})`;
    $("video").hidden = m.kind !== "video";
    if (m.kind === "video") { $("scrub").max = Math.max((m.frames || 1) - 1, 0); $("scrub").value = 0; $("frameno").textContent = 0; }
  } else if (m.type === "file") {
    studio.files[m.what] = m.url;
    const a = document.createElement("a");
    a.href = url(m.url); a.download = m.name; a.textContent = m.name;
    $("exported").replaceChildren(a);
  } else if (m.type === "preview") {
    if (m.state === "running") { studio.previewFrames = []; $("renderstate").textContent = `preview: rendering ${m.frames} frames…`; pollRender(); }
    if (m.state === "done") play(m.fps);
  } else if (m.type === "render") {
    $("renderstate").textContent = "render: running"; pollRender();
  } else if (m.type === "inks") {
    showInks(m.names, m.colours);
  } else if (m.type === "size_map") {
    studio.sizeMap = m;
    const f = document.querySelector('[name="stipple.size_map"]'), sel = document.querySelector('[name="stipple.size_model"]');
    if (f) f.value = m.name;
    if (sel) sel.value = "map";
    fieldError("stipple.size_map", "");
    say(`size map: ${m.name} (${m.width}×${m.height})`);
  } else if (m.type === "plotter") {
    drawPlot(m);
  } else if (m.type === "done") {
    $("state").textContent = `converged: ${m.dots} dots, ${m.iterations} iterations (the command's points)`;
  }
}

// -- opening -------------------------------------------------------------------------
async function upload(file, use = "input") {
  say(`reading ${file.name}…`);
  const r = await fetch(url(`/api/upload?name=${encodeURIComponent(file.name)}&use=${use}`), { method: "POST", body: file });
  const info = await r.json();
  if (!r.ok) {
    if (use === "map") fieldError("stipple.size_map", info.error); else say(info.error);
    studio.errors[use === "map" ? "stipple.size_map" : "upload"] = info.error; return;
  }
  if (use === "map") { if (studio.opened) tChange = performance.now(); request({ op: "size_map", file: info.id }); }
  else open({ file: info.id });
}
function open(what) {
  tOpen = performance.now();
  request({ op: "open", ...what });
}
$("file").onchange = (e) => e.target.files[0] && upload(e.target.files[0]);
$("sample").onclick = () => open({ sample: true });
const drop = $("drop");
drop.ondragover = (e) => { e.preventDefault(); drop.classList.add("over"); };
drop.ondragleave = () => drop.classList.remove("over");
drop.ondrop = (e) => { e.preventDefault(); drop.classList.remove("over"); if (e.dataTransfer.files[0]) upload(e.dataTransfer.files[0]); };

// -- the panel, from the parameter table ----------------------------------------------
function fieldError(key, text) {
  const f = document.querySelector(`.field[data-key="${key}"]`);
  if (!f) { if (text) say(text); return; }
  f.querySelector(".err").textContent = text;
  f.classList.toggle("bad", !!text);
}

function control(p) {
  let el;
  if (p.kind === "bool") {
    el = document.createElement("input"); el.type = "checkbox"; el.checked = !!p.default;
    el.onchange = () => change(p, el.checked);
  } else if (p.choices) {
    el = document.createElement("select");
    for (const c of p.choices) { const o = document.createElement("option"); o.value = o.textContent = c; el.append(o); }
    el.value = p.default;
    el.onchange = () => change(p, el.value);
  } else {
    el = document.createElement("input"); el.type = "text";
    el.placeholder = p.default === null ? "(auto)" : (Array.isArray(p.default) ? p.default.join(" ") : String(p.default));
    el.onchange = () => change(p, el.value.trim());
  }
  el.name = p.key;
  return el;
}

function change(p, value) {
  if (p.key === "render.dot_scale") { const v = parseFloat(value); dotScale = v > 0 ? v : 1.0; }
  if (studio.opened) tChange = performance.now();
  request({ op: "set", key: p.key, value });
}

async function buildPanel() {
  const r = await fetch(url("/api/params"));
  const { groups } = await r.json();
  const panel = $("panel");
  for (const g of groups) {
    const fs = document.createElement("fieldset");
    const lg = document.createElement("legend"); lg.textContent = g.section; lg.title = g.doc; fs.append(lg);
    const more = document.createElement("details");
    const sm = document.createElement("summary"); sm.textContent = "more"; more.append(sm);
    for (const p of g.fields) {
      const div = document.createElement("div"); div.className = "field"; div.dataset.key = p.key;
      const lab = document.createElement("label");
      const span = document.createElement("span"); span.textContent = p.name; span.title = p.flag;
      lab.append(span, control(p));
      const help = document.createElement("div"); help.className = "help"; help.textContent = p.help;
      const err = document.createElement("div"); err.className = "err";
      div.append(lab, err, help);
      if (p.key === "stipple.size_map") {
        // a picture from this computer as the size map: the same upload path and limits
        const lab2 = document.createElement("label"); lab2.className = "button"; lab2.textContent = "choose a picture…";
        const fi = document.createElement("input"); fi.type = "file"; fi.accept = "image/*,.tif,.tiff"; fi.hidden = true; fi.id = "sizemap";
        fi.onchange = () => fi.files[0] && upload(fi.files[0], "map");
        lab2.append(fi); div.append(lab2);
        div.ondragover = (e) => { e.preventDefault(); div.classList.add("over"); };
        div.ondragleave = () => div.classList.remove("over");
        div.ondrop = (e) => { e.preventDefault(); e.stopPropagation(); div.classList.remove("over"); if (e.dataTransfer.files[0]) upload(e.dataTransfer.files[0], "map"); };
      }
      if (p.key === "stipple.focus") {
        const b = document.createElement("button"); b.textContent = "pick on the picture";
        b.onclick = () => { picking = p; say("click the picture to place the focus point"); };
        div.append(b);
      }
      (p.common ? fs : more).append(div);
    }
    if (more.children.length > 1) fs.append(more);
    panel.append(fs);
  }
}

let picking = null;
canvas.onclick = (e) => {
  if (!picking) return;
  const r = canvas.getBoundingClientRect();
  const x = (e.clientX - r.left) * canvas.width / r.width, y = (e.clientY - r.top) * canvas.height / r.height;
  const v = `${x.toFixed(1)} ${y.toFixed(1)}`;
  document.querySelector(`[name="${picking.key}"]`).value = v;
  change(picking, v); picking = null; say("");
};

// -- exports -------------------------------------------------------------------------
for (const b of document.querySelectorAll("[data-export]")) b.onclick = () => request({ op: "export", what: b.dataset.export });

// -- plotter page preview: page, margins, pen-up travel (faint), the dots, the time ---
$("plotbtn").onclick = () => request({ op: "plotter" });
let lastPlot = null;
function drawPlot(m) {
  lastPlot = m;
  const c = $("plot"), g = c.getContext("2d");
  const [pw, ph] = m.page, s = Math.min(560 / pw, 560 / ph);
  c.width = Math.round(pw * s); c.height = Math.round(ph * s);
  g.fillStyle = "#fff"; g.fillRect(0, 0, c.width, c.height);
  g.strokeStyle = "#aaa"; g.setLineDash([4, 4]);
  g.strokeRect(m.margin * s, m.margin * s, (pw - 2 * m.margin) * s, (ph - 2 * m.margin) * s);
  g.setLineDash([]);
  g.globalCompositeOperation = "multiply";
  m.pens.forEach((pen, k) => {
    if (m.pens.length > 1 && studio.hidden.has(k)) return;
    const xy = pen.xy, n = pen.d.length;
    g.strokeStyle = "rgba(30, 110, 230, 0.25)"; g.lineWidth = 0.5; g.beginPath();
    for (let i = 0; i < n; i++) (i ? g.lineTo : g.moveTo).call(g, xy[2 * i] * s, xy[2 * i + 1] * s);
    g.stroke();
    g.fillStyle = pen.colour; g.beginPath();
    for (let i = 0; i < n; i++) {
      const r = Math.max(0.5 * pen.d[i] * s, 0.3), x = xy[2 * i] * s, y = xy[2 * i + 1] * s;
      g.moveTo(x + r, y); g.arc(x, y, r, 0, 6.283185307179586);
    }
    g.fill();
  });
  g.globalCompositeOperation = "source-over";
  $("plotsummary").textContent = m.summary;
  studio.plot = m.summary;
}

// -- video ---------------------------------------------------------------------------
$("scrub").oninput = () => { $("frameno").textContent = $("scrub").value; };
$("scrub").onchange = () => { tChange = performance.now(); request({ op: "frame", index: +$("scrub").value }); };
$("preview").onclick = () => request({ op: "preview", seconds: +$("span").value });
$("render").onclick = () => request({ op: "render" });
$("cancel").onclick = () => fetch(url("/api/render/cancel"), { method: "POST" });

let polling = false;
async function pollRender() {
  if (polling) return;
  polling = true;
  try {
    for (;;) {
      const s = await (await fetch(url("/api/render"))).json();
      studio.render = s;
      $("progress").value = s.progress ?? 0;
      $("cancel").disabled = s.state !== "running";
      $("renderstate").textContent = `${s.kind || ""}: ${s.state} ${s.frames ?? ""}/${s.total ?? "?"} ${s.message || ""}`;
      if (s.state !== "running") {
        if (s.kind === "render" && s.state === "done") {
          $("downloads").replaceChildren(...s.outputs.map((n) => {
            const a = document.createElement("a"); a.href = url(`/api/render/files/${n}`); a.textContent = n; a.download = n; return a;
          }));
        }
        break;
      }
      await new Promise((r) => setTimeout(r, 300));
    }
  } finally { polling = false; }
}

function play(fps) {
  const frames = studio.previewFrames.filter(Boolean);
  let k = 0;
  const timer = setInterval(() => {
    if (k >= frames.length) { clearInterval(timer); $("renderstate").textContent = `preview: played ${frames.length} frames`; return; }
    draw(frames[k]); studio.previewPlayed = ++k;
    $("dots").textContent = frames[k - 1].n; $("state").textContent = `preview frame ${k}/${frames.length}`;
  }, 1000 / (fps || 24));
}

// -- start ---------------------------------------------------------------------------
await buildPanel();
await connect();
const first = new URLSearchParams(location.search).get("open");
if (first) open(first === "sample" ? { sample: true } : { file: first });
studio.ready = true;
