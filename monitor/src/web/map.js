// The safeswarm map: draws the frames of /stream (live) or /recording.json
// (replay) on a canvas. window.safeswarm.state() is the page's debug hook:
// what is drawn, in world and pixel coordinates.
"use strict";
(function () {
  const $ = (id) => document.getElementById(id);
  const canvas = $("map"), ctx = canvas.getContext("2d");
  const TRAIL = 400, HISTORY = 600;
  const S = { info: null, frame: null, frames: [], history: [], trails: [], selected: -1,
              drawn: [], box: null, ended: null, index: 0, playing: false, view: null, axis: null };

  const num = (x) => (x === null || x === undefined ? Infinity : x);
  const fmt = (x, d = 3) => (x === null || x === undefined || !isFinite(x) ? "–" : Number(x).toFixed(d));

  // The tightest margin of an agent: min(c_i, d − r, B_i).
  function tightest(a) { return Math.min(num(a.c), num(a.min_d) - S.info.r, num(a.B)); }
  function colour(a) {
    if (a.state === "FAULT" || a.state === "DEAD") return "#d62728";
    const m = tightest(a);
    if (!(m > 0)) return "#d62728";
    const w = Math.min(1, m);            // 0 → orange, ≥ 1 → green
    const hue = 30 + 90 * w;
    return `hsl(${hue}, 75%, 40%)`;
  }

  function growBox(x, y, pad) {
    const b = S.box || (S.box = { x0: x, x1: x, y0: y, y1: y });
    b.x0 = Math.min(b.x0, x - pad); b.x1 = Math.max(b.x1, x + pad);
    b.y0 = Math.min(b.y0, y - pad); b.y1 = Math.max(b.y1, y + pad);
  }
  function fitBox(f) {
    const info = S.info;
    for (const a of f.agents) growBox(a.p[0], a.p[1], info.r + 0.3);
    for (const o of f.obstacles) growBox(o[0], o[1], info.r + 0.3);
    for (const t of info.targets) if (t) growBox(t[0], t[1], 0.3);
    for (const c of info.constraint_sets) if (c.kind === "disc" && c.radius < 50) growBox(0, 0, c.radius + 0.2);
  }
  function transform() {
    const w = canvas.clientWidth, h = canvas.clientHeight, dpr = window.devicePixelRatio || 1;
    if (canvas.width !== w * dpr || canvas.height !== h * dpr) { canvas.width = w * dpr; canvas.height = h * dpr; }
    const b = S.box, s = Math.min(w / (b.x1 - b.x0), h / (b.y1 - b.y0)) * 0.94;
    const cx = (b.x0 + b.x1) / 2, cy = (b.y0 + b.y1) / 2;
    return { s, dpr, px: (x) => w / 2 + (x - cx) * s, py: (y) => h / 2 - (y - cy) * s };
  }

  function line(v, a, b, style, width, dash) {
    ctx.strokeStyle = style; ctx.lineWidth = width; ctx.setLineDash(dash || []);
    ctx.beginPath(); ctx.moveTo(v.px(a[0]), v.py(a[1])); ctx.lineTo(v.px(b[0]), v.py(b[1])); ctx.stroke();
    ctx.setLineDash([]);
  }
  function circle(v, p, radius, stroke, fill, dash) {
    ctx.beginPath(); ctx.arc(v.px(p[0]), v.py(p[1]), Math.max(1, radius * v.s), 0, 2 * Math.PI);
    ctx.setLineDash(dash || []);
    if (fill) { ctx.fillStyle = fill; ctx.fill(); }
    if (stroke) { ctx.strokeStyle = stroke; ctx.lineWidth = 1; ctx.stroke(); }
    ctx.setLineDash([]);
  }

  function drawSets(v) {
    for (const c of S.info.constraint_sets) {
      if (c.kind === "disc") circle(v, [0, 0], c.radius, "#6a8fc7", "rgba(106,143,199,0.06)", [6, 4]);
      if (c.kind === "half_plane") {
        const [nx, ny] = c.normal, o = c.offset, L = 1e3;
        const p0 = [nx * o - ny * L, ny * o + nx * L], p1 = [nx * o + ny * L, ny * o - nx * L];
        line(v, p0, p1, "#6a8fc7", 1.5, [6, 4]);
      }
    }
  }
  function drawPairs(v, f) {
    const R = S.info.sensing_range !== undefined ? S.info.sensing_range : S.info.R, ag = f.agents;
    if ($("show-sensed").checked) {
      for (let i = 0; i < ag.length; i++) for (let j = i + 1; j < ag.length; j++) {
        const d = Math.hypot(ag[i].p[0] - ag[j].p[0], ag[i].p[1] - ag[j].p[1]);
        if (d < R) line(v, ag[i].p, ag[j].p, "rgba(120,120,120,0.35)", 1, [2, 3]);
      }
    }
    if ($("show-links").checked) for (const [i, j] of S.info.edges) if (ag[i] && ag[j]) line(v, ag[i].p, ag[j].p, "#2b7bb9", 2);
  }
  function drawAgent(v, a, i) {
    const col = colour(a), R = S.info.R;
    if ($("show-R").checked) circle(v, a.p, R, "rgba(0,0,0,0.15)", null, [3, 3]);
    circle(v, a.p, S.info.r / 2, col, col);
    const sp = Math.hypot(a.q[0], a.q[1]);
    if (sp > 1e-9) line(v, a.p, [a.p[0] + a.q[0] * 0.5, a.p[1] + a.q[1] * 0.5], col, 2);
    ctx.fillStyle = "#000"; ctx.font = "11px sans-serif";
    ctx.fillText(String(i), v.px(a.p[0]) + 6, v.py(a.p[1]) - 6);
    if (i === S.selected) circle(v, a.p, S.info.r, "#000", null);
    // The near-Assumption-1 indicator: a dashed amber ring while flagged.
    if (a.near_assumption1) circle(v, a.p, S.info.r * 0.8, "#e69500", null, [4, 2]);
    return { id: i, x: a.p[0], y: a.p[1], px: v.px(a.p[0]), py: v.py(a.p[1]), colour: col,
             red: col === "#d62728", margin: tightest(a), near: a.near_assumption1 === true };
  }

  function draw() {
    const f = S.frame;
    if (!f || !S.info) return;
    fitBox(f);
    const v = transform(); S.view = v;
    ctx.setTransform(v.dpr, 0, 0, v.dpr, 0, 0);
    ctx.clearRect(0, 0, canvas.clientWidth, canvas.clientHeight);
    if ($("show-sets").checked) drawSets(v);
    S.info.targets.forEach((t, i) => { if (t) { line(v, [t[0] - 0.08, t[1] - 0.08], [t[0] + 0.08, t[1] + 0.08], "#999", 1.5);
      line(v, [t[0] - 0.08, t[1] + 0.08], [t[0] + 0.08, t[1] - 0.08], "#999", 1.5); } });
    if ($("show-trails").checked) S.trails.forEach((tr) => { for (let k = 1; k < tr.length; k++) line(v, tr[k - 1], tr[k], "rgba(90,90,160,0.35)", 1); });
    for (const o of f.obstacles) circle(v, o, S.info.r / 2, "#333", "#555");
    if (f.leader) { circle(v, f.leader, 0.12, "#7b3fa0", null); ctx.fillStyle = "#7b3fa0"; ctx.fillText("leader", v.px(f.leader[0]) + 8, v.py(f.leader[1])); }
    drawPairs(v, f);
    S.drawn = f.agents.map((a, i) => drawAgent(v, a, i));
    drawSide(f);
  }

  function chart(id, key, guide) {
    const c = $(id), g = c.getContext("2d"), w = c.clientWidth, h = c.clientHeight;
    c.width = w; c.height = h; g.clearRect(0, 0, w, h);
    const pts = S.history.filter((p) => p[key] !== null && isFinite(p[key]));
    if (pts.length < 2) return;
    let lo = Math.min(...pts.map((p) => p[key])), hi = Math.max(...pts.map((p) => p[key]));
    if (guide !== undefined) { lo = Math.min(lo, guide); hi = Math.max(hi, guide); }
    if (hi - lo < 1e-9) { hi += 1; lo -= 1; }
    const t0 = S.history[0].t, t1 = S.history[S.history.length - 1].t || t0 + 1;
    const X = (t) => ((t - t0) / Math.max(1e-9, t1 - t0)) * (w - 4) + 2, Y = (y) => h - 3 - ((y - lo) / (hi - lo)) * (h - 6);
    if (guide !== undefined) { g.strokeStyle = "#c33"; g.setLineDash([4, 3]); g.beginPath(); g.moveTo(0, Y(guide)); g.lineTo(w, Y(guide)); g.stroke(); g.setLineDash([]); }
    g.strokeStyle = "#2b5d9b"; g.lineWidth = 1.3; g.beginPath();
    pts.forEach((p, k) => (k ? g.lineTo(X(p.t), Y(p[key])) : g.moveTo(X(p.t), Y(p[key]))));
    g.stroke(); g.fillStyle = "#555"; g.font = "10px sans-serif"; g.fillText(fmt(hi, 2), 3, 10); g.fillText(fmt(lo, 2), 3, h - 4);
    // The time axis: the span drawn, at the bottom right.
    g.textAlign = "right"; g.fillText(`t ${fmt(t0, 1)} – ${fmt(t1, 1)} s`, w - 3, h - 4); g.textAlign = "left";
    S.axis = [t0, t1];
  }

  function rows(table, pairs) { table.innerHTML = pairs.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join(""); }
  function nearText(a) {
    if (a.near_assumption1 === null) return "– (replay)";
    if (a.near_assumption1) return `NOW (since tick ${a.near_since})`;
    return a.near_since === null ? "no" : `was, from tick ${a.near_since}`;
  }
  function drawSide(f) {
    const vd = $("verdict");
    vd.textContent = S.ended ? `${f.verdict} (${S.ended})` : f.verdict; vd.dataset.verdict = f.verdict;
    rows($("figures"), [["tick / t", `${f.tick} / ${fmt(f.t, 3)} s`], ["min distance now", `${fmt(f.min_d)} m`],
      ["ln H", fmt(f.ln_h)], ["certificate margin", fmt(f.margin)],
      ["violations (safety / certificate)", `${f.violations[0]} / ${f.violations[1]}`],
      ["tick rate", f.rate_hz === null ? "– (replay)" : `${fmt(f.rate_hz, 0)} ticks/s`],
      ["round trip", f.round_trip_us === null ? "–" : `${fmt(f.round_trip_us, 0)} µs`], ["deadline misses", String(f.deadline_misses)],
      ["agents near Assumption 1", f.near_assumption1_agents === null ? "– (replay)" : String(f.near_assumption1_agents)]]);
    chart("chart-d", "min_d", S.info.r); chart("chart-h", "ln_h"); chart("chart-m", "margin", 0);
    const a = f.agents[S.selected];
    if (a) rows($("agent"), [["agent", String(S.selected)], ["c_i", fmt(a.c)], ["h⁰_i", fmt(a.h0)], ["B_i", fmt(a.B)],
      ["‖δ_i‖", fmt(a.delta)], ["closest d", fmt(a.min_d)], ["tightest margin", fmt(tightest(a))], ["misses", String(a.misses)], ["state", a.state],
      ["near Assumption 1", nearText(a)]]);
  }

  function show(f, replayIndex) {
    S.frame = f;
    if (replayIndex === undefined) {
      f.agents.forEach((a, i) => { const tr = S.trails[i] || (S.trails[i] = []); tr.push(a.p); if (tr.length > TRAIL) tr.shift(); });
      S.history.push({ t: f.t, min_d: f.min_d, ln_h: f.ln_h, margin: f.margin }); if (S.history.length > HISTORY) S.history.shift();
    } else {
      const from = Math.max(0, replayIndex - TRAIL);
      S.trails = f.agents.map((_, i) => S.frames.slice(from, replayIndex + 1).map((g) => g.agents[i].p));
      S.history = S.frames.slice(0, replayIndex + 1).map((g) => ({ t: g.t, min_d: g.min_d, ln_h: g.ln_h, margin: g.margin }));
    }
    draw();
  }

  canvas.addEventListener("click", (e) => {
    const r = canvas.getBoundingClientRect(), x = e.clientX - r.left, y = e.clientY - r.top;
    let best = -1, bd = 15;
    for (const d of S.drawn) { const dd = Math.hypot(d.px - x, d.py - y); if (dd < bd) { bd = dd; best = d.id; } }
    S.selected = best; draw();
  });
  document.querySelectorAll("#controls input").forEach((el) => el.addEventListener("change", draw));
  window.addEventListener("resize", draw);

  function live() {
    const es = new EventSource("/stream");
    es.onopen = () => { $("status").textContent = "live"; };
    es.onerror = () => { $("status").textContent = S.ended ? "" : "reconnecting…"; };
    es.onmessage = (m) => {
      const msg = JSON.parse(m.data);
      if (msg.history) { S.history = msg.history; return; }
      if (msg.end) { S.ended = msg.end; $("status").textContent = msg.end; if (S.frame) { S.frame.verdict = msg.verdict || S.frame.verdict; draw(); } es.close(); return; }
      show(msg.frame);
    };
  }
  function replay() {
    $("replay").style.display = "block"; $("status").textContent = "replay";
    fetch("/recording.json").then((r) => r.json()).then((frames) => {
      S.frames = frames; const sl = $("slider"); sl.max = String(frames.length - 1);
      const go = (k) => { S.index = k; sl.value = String(k); show(frames[k], k); };
      sl.addEventListener("input", () => go(Number(sl.value)));
      let timer = null;
      $("play").addEventListener("click", () => {
        S.playing = !S.playing; $("play").textContent = S.playing ? "pause" : "play";
        if (S.playing) { if (S.index >= frames.length - 1) go(0); timer = setInterval(() => {
          if (S.index >= frames.length - 1) { S.playing = false; $("play").textContent = "play"; clearInterval(timer); return; }
          go(S.index + 1); }, 40); } else clearInterval(timer);
      });
      go(0);
    });
  }
  function start() {
    fetch("/static.json").then((r) => { if (!r.ok) throw new Error("not yet"); return r.json(); }).then((info) => {
      S.info = info; $("title").textContent = `safeswarm · ${info.scenario} · ${info.n_agents} agents`;
      if (info.mode === "replay") replay(); else live();
    }).catch(() => { $("status").textContent = "waiting for the run…"; setTimeout(start, 250); });
  }

  window.safeswarm = {
    state: () => ({ mode: S.info && S.info.mode, ready: !!S.frame, tick: S.frame && S.frame.tick, t: S.frame && S.frame.t,
      verdict: $("verdict").textContent, ended: S.ended, frames: S.frames.length, index: S.index, selected: S.selected,
      agents: S.drawn, history: S.history.length, axis: S.axis }),
    seek: (k) => { if (S.frames[k]) { S.index = k; $("slider").value = String(k); show(S.frames[k], k); } },
    select: (i) => { S.selected = i; draw(); },
  };
  start();
})();
