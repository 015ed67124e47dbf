/* uavplan viewer: draws a scenario and the service's mission answer in SVG.
 *
 * No build step, no dependencies. Talks to the same origin: GET /scenarios/{kind} (the
 * planner's own generator, so a seed gives the field uavplan.scenarios gives), POST /missions
 * (receding horizon and, for the overlay, full knowledge) and POST /plan
 * (to show one window's look-ahead: the window is re-planned from the state
 * the mission reached at that window's start).
 */
"use strict";

(function () {
  const SVGNS = "http://www.w3.org/2000/svg";
  const $ = (id) => document.getElementById(id);

  // --- colour: cividis (blue -> yellow), readable for colour-blind readers ----------------------
  // viridis from 0.25 (blue) to 1.0 (yellow): perceptually ordered, colour-blind safe
  const RAMP = [
    [0.0, [59, 82, 139]], [0.125, [50, 102, 142]], [0.25, [40, 120, 142]], [0.375, [33, 138, 141]],
    [0.5, [33, 156, 135]], [0.625, [53, 183, 121]], [0.75, [94, 201, 98]],
    [0.875, [170, 220, 50]], [1.0, [253, 231, 37]],
  ];
  function speedColour(u) {
    u = Math.min(1, Math.max(0, Number.isFinite(u) ? u : 0));
    for (let i = 1; i < RAMP.length; i++) {
      const [t1, c1] = RAMP[i];
      const [t0, c0] = RAMP[i - 1];
      if (u <= t1) {
        const f = (u - t0) / (t1 - t0);
        const c = c0.map((v, k) => Math.round(v + f * (c1[k] - v)));
        return `rgb(${c[0]},${c[1]},${c[2]})`;
      }
    }
    return "rgb(253,231,37)";
  }

  // The defaults a loaded document or the empty field may leave out.
  const START = [0, 0];
  const GOAL = [100, 100];
  const LIMITS = { segment_time: 1.0, min_length: 10.0, max_length: 15.0, min_turn_radius: 5.0 };

  // The kind select's options as GET /scenarios/{kind} parameters; "empty" has no generator.
  const GENERATED = {
    random: { kind: "paper", seeded: true },
    dense: { kind: "dense", seeded: true },
    "fig9-paper": { kind: "figure9", variant: "paper" },
    "fig9-code": { kind: "figure9", variant: "code" },
    "fig10-paper": { kind: "figure10", variant: "paper" },
    "fig10-code": { kind: "figure10", variant: "code" },
  };

  function round3(x) {
    return Math.round(x * 1000) / 1000;
  }

  // --- state ---------------------------------------------------------------------------------
  const state = {
    scenario: null,
    result: null, // receding-horizon mission answer
    fk: null, // full-knowledge mission answer
    step: 0, // 0..W-1: window; W: whole mission
    lookahead: new Map(), // window index -> {segments, backup, status} | {error}
    playing: null,
    busy: false,
    view: null, // world -> pixel mapping
    planToken: 0,
    scenarioToken: 0,
  };

  // --- helpers -------------------------------------------------------------------------------
  function el(name, attrs, parent) {
    const e = document.createElementNS(SVGNS, name);
    for (const k in attrs || {}) e.setAttribute(k, attrs[k]);
    if (parent) parent.appendChild(e);
    return e;
  }
  function fmt(x, digits, unit) {
    if (x === null || x === undefined || !Number.isFinite(Number(x))) return "–";
    return `${Number(x).toFixed(digits)}${unit ? "\u2009" + unit : ""}`;
  }
  function bezier(p, u) {
    const a = (1 - u) * (1 - u);
    const b = 2 * u * (1 - u);
    const c = u * u;
    return [a * p[0][0] + b * p[1][0] + c * p[2][0], a * p[0][1] + b * p[1][1] + c * p[2][1]];
  }
  function segmentAt(segments, t) {
    for (const s of segments) {
      if (t >= s.start_time - 1e-9 && t <= s.end_time + 1e-9) {
        const u = (t - s.start_time) / Math.max(1e-12, s.end_time - s.start_time);
        return bezier(s.control_points, Math.min(1, Math.max(0, u)));
      }
    }
    return null;
  }
  function obstacleAt(o, t) {
    return [o.center[0] + o.velocity[0] * t, o.center[1] + o.velocity[1] * t];
  }
  function speedRange() {
    const lim = (state.scenario && state.scenario.limits) || LIMITS;
    const T = lim.segment_time || 1;
    return [lim.min_length / T, lim.max_length / T];
  }
  function windowsCount() {
    return state.result ? state.result.windows.length : 0;
  }
  function currentTime() {
    const r = state.result;
    if (!r) return 0;
    const W = r.windows.length;
    if (state.step < W) return r.windows[state.step].time;
    const segs = r.segments;
    return segs.length ? segs[segs.length - 1].end_time : 0;
  }

  // --- errors and status ---------------------------------------------------------------------
  function showError(title, items) {
    const box = $("error");
    box.replaceChildren();
    const h = document.createElement("strong");
    h.textContent = title;
    box.appendChild(h);
    if (items && items.length) {
      const ul = document.createElement("ul");
      for (const it of items) {
        const li = document.createElement("li");
        li.textContent = it.field ? `${it.field}: ${it.reason}` : String(it.reason);
        ul.appendChild(li);
      }
      box.appendChild(ul);
    }
    box.hidden = false;
  }
  function clearError() {
    $("error").hidden = true;
    $("error").replaceChildren();
  }
  function setStatus(text, kind) {
    const s = $("status");
    s.textContent = text;
    s.className = "status" + (kind ? " " + kind : "");
  }

  // A JSON answer of the service; an error answer is thrown as {title, items} for showError.
  async function request(path, init) {
    let resp;
    try {
      resp = await fetch(path, init);
    } catch (e) {
      throw { title: `Could not reach the service (${path})`, items: [{ field: null, reason: String(e) }] };
    }
    let doc = null;
    const text = await resp.text();
    try {
      doc = JSON.parse(text);
    } catch (e) {
      doc = null;
    }
    if (!resp.ok) {
      const items = doc && Array.isArray(doc.detail) ? doc.detail : [{ field: null, reason: text || resp.statusText }];
      throw { title: `${path} answered ${resp.status} ${resp.statusText}`.trim(), items };
    }
    if (doc === null) throw { title: `${path} answered something that is not JSON`, items: [] };
    return doc;
  }

  function post(path, body) {
    const headers = { "Content-Type": "application/json" };
    const key = $("api-key").value;
    if (key) headers["X-API-Key"] = key;
    return request(path, { method: "POST", headers, body: JSON.stringify(body) });
  }

  // --- scenario --------------------------------------------------------------------------------
  // The field comes from the service; the planner settings stay the page's controls'.
  async function newScenario() {
    const choice = GENERATED[$("scenario-kind").value];
    const token = ++state.scenarioToken;
    let doc;
    if (!choice) {
      doc = { name: "empty", static_obstacles: [], dynamic_obstacles: [] };
    } else {
      const params = new URLSearchParams({ objective: $("objective").value });
      // The seed goes as typed (a JS number would round seeds past 2^53); the service checks it.
      if (choice.seeded) params.set("seed", $("seed").value.trim() || "0");
      if (choice.variant) params.set("variant", choice.variant);
      try {
        doc = await request(`/scenarios/${choice.kind}?${params}`, { headers: { Accept: "application/json" } });
      } catch (e) {
        if (token !== state.scenarioToken) return;
        showError(e.title || "No scenario", e.items || []);
        setStatus("The service gave no scenario (see the error below).", "bad");
        return;
      }
    }
    if (token !== state.scenarioToken) return; // a later choice is on its way
    doc.guidance = $("guidance").value;
    doc.segments_per_window = Math.floor(Number($("segments").value)) || doc.segments_per_window;
    setScenario(doc);
  }

  function setScenario(doc) {
    doc.static_obstacles = doc.static_obstacles || [];
    doc.dynamic_obstacles = doc.dynamic_obstacles || [];
    doc.start = doc.start || START.slice();
    doc.goal = doc.goal || GOAL.slice();
    doc.limits = { ...LIMITS, ...(doc.limits || {}) };
    if (doc.objective) $("objective").value = doc.objective;
    if (doc.guidance) $("guidance").value = doc.guidance;
    if (doc.segments_per_window) $("segments").value = doc.segments_per_window;
    state.scenario = doc;
    invalidate();
    setStatus(`Scenario “${doc.name || "unnamed"}”: ${doc.static_obstacles.length} static, ` +
      `${doc.dynamic_obstacles.length} moving obstacles. Not planned yet.`);
  }

  function invalidate() {
    stopPlay();
    state.result = null;
    state.fk = null;
    state.lookahead = new Map();
    state.step = 0;
    state.planToken++;
    document.body.dataset.planned = "false";
    updatePanel();
    render();
  }

  function scenarioForRequest() {
    const doc = JSON.parse(JSON.stringify(state.scenario));
    doc.objective = $("objective").value;
    doc.guidance = $("guidance").value;
    doc.segments_per_window = Math.floor(Number($("segments").value));
    return doc;
  }

  // --- planning --------------------------------------------------------------------------------
  async function planMission() {
    if (state.busy || !state.scenario) return;
    clearError();
    stopPlay();
    const doc = scenarioForRequest();
    const token = ++state.planToken;
    state.busy = true;
    $("plan").disabled = true;
    $("plan").setAttribute("aria-busy", "true");
    setStatus("Planning…", "busy");
    try {
      const wantFk = $("full-knowledge").checked;
      const rh = await post("/missions", { ...doc, mode: "receding_horizon" });
      if (token !== state.planToken) return;
      state.result = rh;
      state.fk = null;
      state.lookahead = new Map();
      state.step = rh.windows.length; // whole mission first
      document.body.dataset.planned = "true";
      if (wantFk) await planFullKnowledge(doc, token);
      updatePanel();
      render();
    } catch (e) {
      if (token !== state.planToken) return;
      showError(e.title || "Planning failed", e.items || [{ field: null, reason: String(e) }]);
      setStatus("The service did not plan this scenario (see the error below).", "bad");
    } finally {
      state.busy = false;
      $("plan").disabled = false;
      $("plan").removeAttribute("aria-busy");
    }
  }

  async function planFullKnowledge(doc, token) {
    try {
      const fk = await post("/missions", { ...doc, mode: "full_knowledge" });
      if (token === state.planToken) state.fk = fk;
    } catch (e) {
      showError("Full-knowledge overlay: " + (e.title || "failed"), e.items || []);
    }
  }

  async function toggleFullKnowledge() {
    if ($("full-knowledge").checked && state.result && !state.fk && !state.busy) {
      const token = state.planToken;
      state.busy = true;
      setStatus("Planning the full-knowledge overlay…", "busy");
      await planFullKnowledge(scenarioForRequest(), token);
      state.busy = false;
    }
    updatePanel();
    render();
  }

  // The look-ahead of window k: POST /plan from the state the mission had at that window's start.
  function requestLookahead(k) {
    const r = state.result;
    if (!r || k >= r.windows.length || state.lookahead.has(k)) return;
    const seg = r.segments[k];
    if (!seg) return;
    const doc = state.scenario;
    const st = { position: seg.control_points[0], time: r.windows[k].time };
    if (k > 0) {
      const p = r.segments[k - 1];
      const T = p.end_time - p.start_time;
      st.velocity = [2 * (p.control_points[2][0] - p.control_points[1][0]) / T,
        2 * (p.control_points[2][1] - p.control_points[1][1]) / T];
    } else if (doc.start_velocity) {
      st.velocity = doc.start_velocity;
    }
    const body = {
      state: st,
      goal: doc.goal,
      static_obstacles: doc.static_obstacles,
      dynamic_obstacles: doc.dynamic_obstacles,
      objective: r.objective || $("objective").value,
      guidance: doc.guidance || $("guidance").value,
      limits: doc.limits,
      segments: Math.floor(Number($("segments").value)),
    };
    if (doc.field_of_view) body.field_of_view = doc.field_of_view;
    if (doc.aircraft) body.aircraft = doc.aircraft;
    if (doc.safety_margin !== undefined) body.safety_margin = doc.safety_margin;
    if (doc.backup !== undefined) body.backup = doc.backup;
    if (doc.hold_horizon !== undefined) body.hold_horizon = doc.hold_horizon;
    const token = state.planToken;
    state.lookahead.set(k, { pending: true });
    post("/plan", body).then(
      (ans) => {
        if (token !== state.planToken) return;
        state.lookahead.set(k, { segments: ans.segments || [], backup: ans.backup || [], status: ans.status });
        if (state.step === k) render();
      },
      (e) => {
        if (token !== state.planToken) return;
        state.lookahead.set(k, { error: e });
        if (state.step === k) render();
      },
    );
  }

  // --- stepping --------------------------------------------------------------------------------
  function setStep(s) {
    const W = windowsCount();
    state.step = Math.max(0, Math.min(W, s));
    updatePanel();
    render();
  }
  function stopPlay() {
    if (state.playing) clearInterval(state.playing);
    state.playing = null;
    $("play").textContent = "▶ Play";
    $("play").setAttribute("aria-label", "Play");
  }
  function togglePlay() {
    if (state.playing) return stopPlay();
    if (!state.result) return;
    if (state.step >= windowsCount()) setStep(0);
    $("play").textContent = "⏸ Pause";
    $("play").setAttribute("aria-label", "Pause");
    state.playing = setInterval(() => {
      if (state.step >= windowsCount()) return stopPlay();
      setStep(state.step + 1);
    }, 450);
  }

  // --- panel -----------------------------------------------------------------------------------
  function metricsCells(attr, res) {
    const m = (res && res.metrics) || {};
    const cells = document.querySelectorAll(`[${attr}]`);
    const wall = res ? res.wall_time_ms : null;
    for (const c of cells) {
      const k = c.getAttribute(attr);
      let v = "–";
      if (res) {
        if (k === "length") v = fmt(m.length, 1, "m");
        else if (k === "time") v = fmt(m.time, 1, "s");
        else if (k === "energy") v = fmt(m.energy, 0, "J");
        else if (k === "min_clearance") v = m.min_clearance === null || m.min_clearance === undefined ? "none in range" : fmt(m.min_clearance, 2, "m");
        else if (k === "segments") v = m.segments !== undefined ? String(m.segments) : String(res.segments.length);
        else if (k === "wall") v = fmt(wall, 0, "ms");
      }
      c.textContent = v;
    }
  }

  function startName(s) {
    if (typeof s === "string") return s.replace(/_/g, " ");
    if (s && typeof s === "object") return Object.keys(s).map((k) => k.replace(/_/g, " ")).join(", ");
    return String(s);
  }

  function updatePanel() {
    const r = state.result;
    const W = windowsCount();
    metricsCells("data-m", r);
    metricsCells("data-fk", state.fk);
    document.querySelectorAll(".fk").forEach((e) => e.classList.toggle("off", !$("full-knowledge").checked));
    const slider = $("step");
    slider.max = String(W);
    slider.value = String(state.step);
    slider.disabled = !r;
    for (const id of ["first", "prev", "play", "next", "last"]) $(id).disabled = !r || W === 0;
    const label = $("step-label");
    const wi = {};
    if (!r) {
      label.textContent = "no plan yet";
    } else if (state.step >= W) {
      label.textContent = `whole mission, t = ${fmt(currentTime(), 1, "s")}`;
      slider.setAttribute("aria-valuetext", "whole mission");
    } else {
      const w = r.windows[state.step];
      label.textContent = `window ${state.step + 1} / ${W}, t = ${fmt(w.time, 1, "s")}`;
      slider.setAttribute("aria-valuetext", label.textContent);
      wi.index = `${state.step + 1} of ${W}`;
      wi.time = fmt(w.time, 2, "s");
      wi.wall = fmt(w.wall_time_ms, 1, "ms");
      wi.outcome = w.outcome + (w.winning_start ? ` (${startName(w.winning_start)})` : "") + (w.reason ? ` – ${w.reason}` : "");
      wi.scp = String(w.scp_iterations ?? "–");
      wi.starts = w.starts_tried !== undefined ? `${w.starts_feasible} of ${w.starts_tried}` : "–";
      wi.view = String(w.obstacles_in_view ?? "–");
    }
    document.querySelectorAll("[data-w]").forEach((d) => (d.textContent = wi[d.dataset.w] || "–"));
    if (r) {
      const ok = r.status === "reached_goal";
      const txt = `Status: ${r.status.replace(/_/g, " ")}` + (r.reason ? ` – ${r.reason}` : "") +
        ` (${r.objective} objective, ${W} windows)`;
      setStatus(txt, ok ? "ok" : "bad");
    }
    renderBars();
  }

  function renderBars() {
    const svg = $("bars");
    svg.replaceChildren();
    const r = state.result;
    const w = svg.clientWidth || 280;
    const h = svg.clientHeight || 120;
    svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
    if (!r || !r.windows.length) {
      const t = el("text", { x: w / 2, y: h / 2, "text-anchor": "middle", class: "axis-label" }, svg);
      t.textContent = "plan a mission to see solve times";
      return;
    }
    const ms = r.windows.map((x) => Number(x.wall_time_ms) || 0);
    const top = Math.max(...ms) * 1.1 || 1;
    const L = 40, R = 6, T = 8, B = 22;
    const bw = (w - L - R) / ms.length;
    el("line", { x1: L, y1: h - B, x2: w - R, y2: h - B, class: "axis" }, svg);
    el("line", { x1: L, y1: T, x2: L, y2: h - B, class: "axis" }, svg);
    for (const v of [0, top / 1.1]) {
      const y = h - B - (v / top) * (h - T - B);
      const t = el("text", { x: L - 4, y: y + 4, "text-anchor": "end", class: "tick" }, svg);
      t.textContent = v.toFixed(v >= 10 ? 0 : 1);
    }
    const yl = el("text", { x: 10, y: (h - B + T) / 2, class: "tick", transform: `rotate(-90 10 ${(h - B + T) / 2})`, "text-anchor": "middle" }, svg);
    yl.textContent = "ms";
    const xl = el("text", { x: (L + w - R) / 2, y: h - 4, class: "tick", "text-anchor": "middle" }, svg);
    xl.textContent = "window";
    ms.forEach((v, i) => {
      const bh = (v / top) * (h - T - B);
      const rect = el("rect", {
        x: L + i * bw + bw * 0.12, y: h - B - bh, width: Math.max(1, bw * 0.76), height: Math.max(0.5, bh),
        class: "bar" + (i === state.step ? " current" : ""),
      }, svg);
      const tt = el("title", {}, rect);
      tt.textContent = `window ${i + 1}: ${v.toFixed(1)} ms`;
    });
  }

  // --- plot ------------------------------------------------------------------------------------
  function worldBounds() {
    const doc = state.scenario;
    let x0 = Math.min(0, doc.start[0], doc.goal[0]);
    let y0 = Math.min(0, doc.start[1], doc.goal[1]);
    let x1 = Math.max(100, doc.start[0], doc.goal[0]);
    let y1 = Math.max(100, doc.start[1], doc.goal[1]);
    const grow = (p) => {
      x0 = Math.min(x0, p[0]); x1 = Math.max(x1, p[0]);
      y0 = Math.min(y0, p[1]); y1 = Math.max(y1, p[1]);
    };
    for (const res of [state.result, state.fk]) {
      if (res) for (const s of [...res.segments, ...(res.backup || [])]) s.control_points.forEach(grow);
    }
    const pad = 6;
    return [x0 - pad, y0 - pad, x1 + pad, y1 + pad];
  }

  function niceStep(span) {
    const raw = span / 8;
    const p = Math.pow(10, Math.floor(Math.log10(raw)));
    for (const m of [1, 2, 2.5, 5, 10]) if (m * p >= raw) return m * p;
    return 10 * p;
  }

  function render() {
    const svg = $("plot");
    if (!state.scenario) return;
    const wrap = $("plot-wrap");
    const W = Math.max(300, wrap.clientWidth);
    const H = Math.max(300, wrap.clientHeight);
    svg.setAttribute("viewBox", `0 0 ${W} ${H}`);
    svg.setAttribute("width", W);
    svg.setAttribute("height", H);
    const keep = svg.querySelector("title");
    svg.replaceChildren(keep);
    const [bx0, by0, bx1, by1] = worldBounds();
    const roomy = W >= 760;
    const M = { l: 58, r: roomy ? 300 : 96, t: 18, b: 50 };
    const scale = Math.min((W - M.l - M.r) / (bx1 - bx0), (H - M.t - M.b) / (by1 - by0));
    const ox = M.l + ((W - M.l - M.r) - scale * (bx1 - bx0)) / 2;
    const oy = M.t + ((H - M.t - M.b) - scale * (by1 - by0)) / 2;
    const sx = (x) => ox + (x - bx0) * scale;
    const sy = (y) => oy + (by1 - y) * scale;
    state.view = { sx, sy, scale, inv: (px, py) => [bx0 + (px - ox) / scale, by1 - (py - oy) / scale] };
    const P = (p) => `${sx(p[0]).toFixed(2)},${sy(p[1]).toFixed(2)}`;

    // defs: clip to the axes box, arrow head
    const defs = el("defs", {}, svg);
    const clip = el("clipPath", { id: "clip" }, defs);
    el("rect", { x: sx(bx0), y: sy(by1), width: (bx1 - bx0) * scale, height: (by1 - by0) * scale }, clip);
    const mk = el("marker", { id: "arrow", viewBox: "0 0 10 10", refX: 8, refY: 5, markerWidth: 6, markerHeight: 6, orient: "auto-start-reverse" }, defs);
    el("path", { d: "M0,0 L10,5 L0,10 z", class: "arrowhead" }, mk);

    // axes box, grid and ticks in metres
    const axes = el("g", { class: "axes" }, svg);
    el("rect", { x: sx(bx0), y: sy(by1), width: (bx1 - bx0) * scale, height: (by1 - by0) * scale, class: "frame-bg" }, axes);
    const step = niceStep(Math.max(bx1 - bx0, by1 - by0));
    for (let x = Math.ceil(bx0 / step) * step; x <= bx1 + 1e-9; x += step) {
      el("line", { x1: sx(x), y1: sy(by0), x2: sx(x), y2: sy(by1), class: "grid" }, axes);
      el("line", { x1: sx(x), y1: sy(by0), x2: sx(x), y2: sy(by0) + 5, class: "axis" }, axes);
      const t = el("text", { x: sx(x), y: sy(by0) + 19, "text-anchor": "middle", class: "tick" }, axes);
      t.textContent = String(Math.round(x * 100) / 100);
    }
    for (let y = Math.ceil(by0 / step) * step; y <= by1 + 1e-9; y += step) {
      el("line", { x1: sx(bx0), y1: sy(y), x2: sx(bx1), y2: sy(y), class: "grid" }, axes);
      el("line", { x1: sx(bx0) - 5, y1: sy(y), x2: sx(bx0), y2: sy(y), class: "axis" }, axes);
      const t = el("text", { x: sx(bx0) - 9, y: sy(y) + 4, "text-anchor": "end", class: "tick" }, axes);
      t.textContent = String(Math.round(y * 100) / 100);
    }
    el("rect", { x: sx(bx0), y: sy(by1), width: (bx1 - bx0) * scale, height: (by1 - by0) * scale, class: "frame" }, axes);
    const xl = el("text", { x: (sx(bx0) + sx(bx1)) / 2, y: sy(by0) + 40, "text-anchor": "middle", class: "axis-label" }, axes);
    xl.textContent = "x [m]";
    const ylx = sx(bx0) - 42;
    const yly = (sy(by0) + sy(by1)) / 2;
    const yl = el("text", { x: ylx, y: yly, "text-anchor": "middle", class: "axis-label", transform: `rotate(-90 ${ylx} ${yly})` }, axes);
    yl.textContent = "y [m]";

    const hit = el("rect", { x: sx(bx0), y: sy(by1), width: (bx1 - bx0) * scale, height: (by1 - by0) * scale, class: "hit", "data-role": "field" }, svg);
    hit.addEventListener("pointerdown", onFieldDown);

    const world = el("g", { "clip-path": "url(#clip)" }, svg);
    const doc = state.scenario;
    const r = state.result;
    const Wn = windowsCount();
    const t = currentTime();
    const whole = r && state.step >= Wn;
    const T = (doc.limits && doc.limits.segment_time) || 1;
    const nSeg = Math.floor(Number($("segments").value)) || 3;

    // static obstacles
    const gs = el("g", { class: "static" }, world);
    doc.static_obstacles.forEach((o, i) => {
      const c = el("circle", {
        cx: sx(o.center[0]), cy: sy(o.center[1]), r: o.radius * scale, class: "obstacle",
        tabindex: "0", role: "button", "data-kind": "static", "data-index": String(i),
        "aria-label": `static obstacle ${i + 1} at (${o.center[0].toFixed(1)}, ${o.center[1].toFixed(1)}), radius ${o.radius.toFixed(1)} m`,
      }, gs);
      bindObstacle(c, "static", i);
    });

    // moving obstacles: track, ghosts, body at the current time
    const gd = el("g", { class: "dynamic" }, world);
    const tEnd = r && r.segments.length ? r.segments[r.segments.length - 1].end_time : Math.max(10, nSeg * T * 4);
    const placed = [];
    doc.dynamic_obstacles.forEach((o, i) => {
      const a = obstacleAt(o, 0);
      const b = obstacleAt(o, tEnd);
      el("line", { x1: sx(a[0]), y1: sy(a[1]), x2: sx(b[0]), y2: sy(b[1]), class: "track" }, gd);
      let ghostTimes;
      let bodyT = t;
      if (whole) {
        // whole mission: time-lapse every 2 segment times; body at the UAV's closest approach
        ghostTimes = lapseTimes(tEnd, T);
        bodyT = closestApproach(o, r.segments);
      } else {
        ghostTimes = [];
        for (let g = 1; g <= nSeg; g++) ghostTimes.push(t + g * T);
      }
      ghostTimes.forEach((g, gi) => {
        const p = obstacleAt(o, g);
        const op = whole ? 0.55 : 0.75 - (0.5 * gi) / Math.max(1, ghostTimes.length);
        el("circle", { cx: sx(p[0]), cy: sy(p[1]), r: o.radius * scale, class: "ghost", "stroke-opacity": op.toFixed(2) }, gd);
        if (whole) {
          const lt = el("text", { x: sx(p[0]), y: sy(p[1]) + 4, "text-anchor": "middle", class: "ghost-label" }, gd);
          lt.textContent = `${g.toFixed(0)} s`;
        }
      });
      const p = obstacleAt(o, bodyT);
      const c = el("circle", {
        cx: sx(p[0]), cy: sy(p[1]), r: o.radius * scale, class: "moving", tabindex: "0", role: "button",
        "data-kind": "dynamic", "data-index": String(i),
        "aria-label": `moving obstacle ${i + 1}, radius ${o.radius} m, velocity (${o.velocity[0]}, ${o.velocity[1]}) m/s`,
      }, gd);
      bindObstacle(c, "dynamic", i);
      const v = o.velocity;
      const sp = Math.hypot(v[0], v[1]);
      if (sp > 0) {
        const q = [p[0] + (v[0] / sp) * o.radius * 0.8, p[1] + (v[1] / sp) * o.radius * 0.8];
        el("line", { x1: sx(p[0]), y1: sy(p[1]), x2: sx(q[0]), y2: sy(q[1]), class: "velocity", "marker-end": "url(#arrow)" }, gd);
      }
      const lx = sx(p[0]) + o.radius * scale * 0.75 + 4;
      const ly = sy(p[1]) - o.radius * scale * 0.75 - 2;
      if (!placed.some(([qx, qy]) => Math.abs(qx - lx) < 60 && Math.abs(qy - ly) < 16)) {
        placed.push([lx, ly]);
        const lab = el("text", { x: lx, y: ly, class: "moving-label" }, gd);
        lab.textContent = `t = ${bodyT.toFixed(1)} s`;
      }
      if (whole && r) {
        const u = segmentAt(r.segments, bodyT);
        if (u) el("circle", { cx: sx(u[0]), cy: sy(u[1]), r: 4, class: "uav-at" }, world);
      }
    });

    // time marks on the path matching the ghosts (moved on top of the path below)
    const marks = el("g", { class: "marks" }, svg);
    if (whole && doc.dynamic_obstacles.length) {
      for (const g of lapseTimes(tEnd, T)) {
        const u = segmentAt(r.segments, g);
        if (!u) continue;
        el("circle", { cx: sx(u[0]), cy: sy(u[1]), r: 3.2, class: "time-mark" }, marks);
        const tl = el("text", { x: sx(u[0]) + 7, y: sy(u[1]) + 12, class: "time-label" }, marks);
        tl.textContent = `${g.toFixed(0)} s`;
      }
    }

    // full-knowledge overlay
    if (state.fk && $("full-knowledge").checked && state.fk.segments.length) {
      el("path", { d: pathD(state.fk.segments, P), class: "fk-path" }, world);
    }

    // committed path, coloured by speed
    const [vmin, vmax] = speedRange();
    if (r) {
      const upto = whole ? r.segments.length : Math.min(r.segments.length, state.step + 1);
      const gp = el("g", { class: "committed" }, world);
      for (let i = 0; i < upto; i++) {
        const s = r.segments[i];
        const speed = s.speed ?? s.length / Math.max(1e-9, s.end_time - s.start_time);
        const u = (speed - vmin) / Math.max(1e-9, vmax - vmin);
        const cp = s.control_points;
        el("path", { d: `M${P(cp[0])} Q${P(cp[1])} ${P(cp[2])}`, class: "seg-casing" }, gp);
        const e = el("path", { d: `M${P(cp[0])} Q${P(cp[1])} ${P(cp[2])}`, class: "seg", stroke: speedColour(u), "data-speed": speed.toFixed(3) }, gp);
        const tt = el("title", {}, e);
        tt.textContent = `segment ${i + 1}: ${s.length.toFixed(2)} m at ${speed.toFixed(2)} m/s`;
      }
      // joints
      for (let i = 0; i < upto; i++) {
        const p = r.segments[i].control_points[2];
        el("circle", { cx: sx(p[0]), cy: sy(p[1]), r: 2.2, class: "joint" }, gp);
      }
      // the backup (dashed): for the whole mission, what it is left committed to (empty when it
      // arrived); for a window, the verified way to hold its look-ahead plan branches into
      const backup = shownBackup();
      if (backup.length) el("path", { d: pathD(backup, P), class: "backup" }, world);
      // look-ahead of the current window (dashed)
      if (!whole) {
        requestLookahead(state.step);
        const la = state.lookahead.get(state.step);
        if (la && la.segments && la.segments.length) {
          el("path", { d: pathD(la.segments, P), class: "lookahead" }, world);
        }
        const seg = r.segments[state.step];
        if (seg) {
          const p0 = seg.control_points[0];
          el("circle", { cx: sx(p0[0]), cy: sy(p0[1]), r: viewRadius(doc, nSeg) * scale, class: "fov" }, world);
          el("circle", { cx: sx(p0[0]), cy: sy(p0[1]), r: 5.5, class: "uav" }, world);
        }
      }
    }

    svg.appendChild(marks);

    // start and goal
    const st = el("g", { class: "endpoints" }, svg);
    el("circle", { cx: sx(doc.start[0]), cy: sy(doc.start[1]), r: 6, class: "start" }, st);
    const gx = sx(doc.goal[0]);
    const gy = sy(doc.goal[1]);
    el("path", { d: starPath(gx, gy, 9, 4), class: "goal" }, st);
    const ls = el("text", { x: sx(doc.start[0]) + 10, y: sy(doc.start[1]) - 8, class: "point-label" }, st);
    ls.textContent = "start";
    const lg = el("text", { x: gx - 12, y: gy + 5, "text-anchor": "end", class: "point-label" }, st);
    lg.textContent = "goal";

    const axH = (by1 - by0) * scale;
    if (roomy) {
      const lh = drawLegend(svg, sx(bx1) + 16, sy(by1), doc, r, whole);
      drawColourbar(svg, sx(bx1) + 24, sy(by1) + lh + 24, Math.min(220, axH - lh - 40), vmin, vmax);
    } else {
      drawColourbar(svg, sx(bx1) + 18, sy(by1) + axH / 4, axH / 2, vmin, vmax);
      drawLegend(svg, sx(bx0) + 8, sy(by1) + 8, doc, r, whole);
    }
  }

  // The backup drawn now: the mission's (whole view) or the current window's look-ahead answer's.
  function shownBackup() {
    const r = state.result;
    if (!r) return [];
    if (state.step >= windowsCount()) return r.backup || [];
    const la = state.lookahead.get(state.step);
    return (la && la.backup) || [];
  }

  // The circle drawn round the aircraft: the scenario's field of view when it sets one, else the
  // reach of a window's plan, m x max_length (the default field of view adds, with backups, the
  // diameter of the smallest holding pattern, which answers do not report).
  function viewRadius(doc, nSeg) {
    return doc.field_of_view || nSeg * ((doc.limits && doc.limits.max_length) || 15);
  }

  function lapseTimes(tEnd, T) {
    const every = Math.max(T, Math.ceil(tEnd / 4 / T) * T);
    const out = [];
    for (let g = 0; g <= tEnd + 1e-9; g += every) out.push(g);
    return out;
  }

  function closestApproach(o, segments) {
    let best = 0;
    let bestD = Infinity;
    if (!segments.length) return 0;
    const t0 = segments[0].start_time;
    const t1 = segments[segments.length - 1].end_time;
    for (let k = 0; k <= 400; k++) {
      const tt = t0 + ((t1 - t0) * k) / 400;
      const u = segmentAt(segments, tt);
      const c = obstacleAt(o, tt);
      const d = Math.hypot(u[0] - c[0], u[1] - c[1]);
      if (d < bestD) {
        bestD = d;
        best = tt;
      }
    }
    return best;
  }

  function pathD(segments, P) {
    let d = "";
    segments.forEach((s, i) => {
      const cp = s.control_points;
      d += (i === 0 ? `M${P(cp[0])}` : ` L${P(cp[0])}`) + ` Q${P(cp[1])} ${P(cp[2])}`;
    });
    return d;
  }

  function starPath(cx, cy, R, r) {
    let d = "";
    for (let k = 0; k < 10; k++) {
      const a = -Math.PI / 2 + (k * Math.PI) / 5;
      const rr = k % 2 ? r : R;
      d += (k ? "L" : "M") + (cx + rr * Math.cos(a)).toFixed(2) + "," + (cy + rr * Math.sin(a)).toFixed(2);
    }
    return d + "z";
  }

  function drawColourbar(svg, x, y, h, vmin, vmax) {
    const g = el("g", { class: "colourbar" }, svg);
    const defs = svg.querySelector("defs");
    const grad = el("linearGradient", { id: "cbar", x1: "0", y1: "1", x2: "0", y2: "0" }, defs);
    for (let k = 0; k <= 10; k++) el("stop", { offset: `${k * 10}%`, "stop-color": speedColour(k / 10) }, grad);
    const bh = Math.max(60, h);
    const y0 = y;
    el("rect", { x, y: y0, width: 14, height: bh, fill: "url(#cbar)", class: "cbar" }, g);
    const n = 5;
    for (let k = 0; k <= n; k++) {
      const v = vmin + ((vmax - vmin) * k) / n;
      const yy = y0 + bh - (bh * k) / n;
      el("line", { x1: x + 14, y1: yy, x2: x + 18, y2: yy, class: "axis" }, g);
      const t = el("text", { x: x + 21, y: yy + 4, class: "tick" }, g);
      t.textContent = v.toFixed(1);
    }
    const lx = x + 62;
    const ly = y0 + bh / 2;
    const t = el("text", { x: lx, y: ly, "text-anchor": "middle", class: "axis-label", transform: `rotate(-90 ${lx} ${ly})` }, g);
    t.textContent = "speed [m/s]";
  }

  function drawLegend(svg, x, y, doc, r, whole) {
    const items = [];
    items.push(["seg", "committed path (colour: speed)"]);
    items.push(["start", "start"]);
    items.push(["goal", "goal"]);
    if (r && !whole) items.push(["lookahead", "look-ahead of this window"]);
    if (shownBackup().length) items.push(["backup", whole ? "backup it is left on" : "backup of the look-ahead"]);
    if (state.fk && $("full-knowledge").checked) items.push(["fk-path", "full knowledge"]);
    if (doc.static_obstacles.length) items.push(["obstacle", "static obstacle"]);
    if (doc.dynamic_obstacles.length) {
      items.push(["moving", whole ? "moving obstacle, closest approach" : "moving obstacle now"]);
      items.push(["ghost", whole ? "positions at the marked times" : "positions at the look-ahead times"]);
    }
    if (r && !whole) {
      items.push(["uav", "aircraft at this window"]);
      items.push(["fov", doc.field_of_view ? "field of view" : "reach of a window's plan"]);
    }
    const g = el("g", { class: "legend" }, svg);
    const lh = 18;
    const bg = el("rect", { x, y, width: 200, height: items.length * lh + 10, rx: 3, class: "legend-bg" }, g);
    let textW = 0;
    items.forEach(([cls, label], i) => {
      const yy = y + 12 + i * lh;
      if (cls === "seg") {
        el("line", { x1: x + 8, y1: yy, x2: x + 20, y2: yy, stroke: speedColour(0.1), class: "seg" }, g);
        el("line", { x1: x + 20, y1: yy, x2: x + 32, y2: yy, stroke: speedColour(0.9), class: "seg" }, g);
      } else if (cls === "lookahead" || cls === "fk-path" || cls === "backup") {
        el("line", { x1: x + 8, y1: yy, x2: x + 32, y2: yy, class: cls }, g);
      } else if (cls === "goal") {
        el("path", { d: starPath(x + 20, yy, 7, 3), class: cls }, g);
      } else {
        el("circle", { cx: x + 20, cy: yy, r: cls === "start" ? 4.5 : 6, class: cls }, g);
      }
      const t = el("text", { x: x + 40, y: yy + 4, class: "legend-text" }, g);
      t.textContent = label;
      try {
        textW = Math.max(textW, t.getComputedTextLength());
      } catch (e) {
        textW = Math.max(textW, label.length * 6.5);
      }
    });
    bg.setAttribute("width", String(Math.ceil(textW + 50)));
    return items.length * lh + 10;
  }

  // --- editing: click to add, drag to move, keyboard ---------------------------------------------
  let drag = null;
  function svgPoint(ev) {
    const svg = $("plot");
    const rect = svg.getBoundingClientRect();
    const vb = svg.viewBox.baseVal;
    const px = ((ev.clientX - rect.left) / rect.width) * vb.width;
    const py = ((ev.clientY - rect.top) / rect.height) * vb.height;
    return state.view.inv(px, py);
  }
  function onFieldDown(ev) {
    if (ev.button !== 0) return;
    const p = svgPoint(ev);
    const radius = Number($("new-radius").value);
    if (!(radius > 0)) {
      showError("Cannot add an obstacle", [{ field: "radius", reason: "must be a positive number" }]);
      return;
    }
    clearError();
    state.scenario.static_obstacles.push({ center: [round3(p[0]), round3(p[1])], radius });
    invalidate();
    setStatus(`Added an obstacle at (${p[0].toFixed(1)}, ${p[1].toFixed(1)}), radius ${radius} m. Not planned yet.`);
  }
  function obstacleOf(kind, i) {
    return kind === "static" ? state.scenario.static_obstacles[i] : state.scenario.dynamic_obstacles[i];
  }
  function bindObstacle(c, kind, i) {
    c.addEventListener("pointerdown", (ev) => {
      if (ev.button !== 0) return;
      ev.stopPropagation();
      ev.preventDefault();
      const o = obstacleOf(kind, i);
      const p = svgPoint(ev);
      drag = { kind, i, start: p, orig: o.center.slice(), moved: false, el: c, pointer: ev.pointerId };
      c.setPointerCapture(ev.pointerId);
    });
    c.addEventListener("pointermove", (ev) => {
      if (!drag || drag.el !== c) return;
      const p = svgPoint(ev);
      const o = obstacleOf(kind, i);
      o.center = [round3(drag.orig[0] + p[0] - drag.start[0]), round3(drag.orig[1] + p[1] - drag.start[1])];
      drag.moved = true;
      const shown = kind === "dynamic" ? obstacleAt(o, currentTime()) : o.center;
      c.setAttribute("cx", state.view.sx(shown[0]));
      c.setAttribute("cy", state.view.sy(shown[1]));
    });
    const end = () => {
      if (!drag || drag.el !== c) return;
      const moved = drag.moved;
      drag = null;
      if (moved) {
        invalidate();
        setStatus("Moved an obstacle. Not planned yet.");
      }
    };
    c.addEventListener("pointerup", end);
    c.addEventListener("pointercancel", end);
    c.addEventListener("keydown", (ev) => {
      const o = obstacleOf(kind, i);
      const d = ev.shiftKey ? 5 : 1;
      const moves = { ArrowLeft: [-d, 0], ArrowRight: [d, 0], ArrowUp: [0, d], ArrowDown: [0, -d] };
      if (moves[ev.key]) {
        ev.preventDefault();
        ev.stopPropagation();
        o.center = [round3(o.center[0] + moves[ev.key][0]), round3(o.center[1] + moves[ev.key][1])];
        invalidate();
        refocus(kind, i);
      } else if (ev.key === "Delete" || ev.key === "Backspace") {
        ev.preventDefault();
        ev.stopPropagation();
        (kind === "static" ? state.scenario.static_obstacles : state.scenario.dynamic_obstacles).splice(i, 1);
        invalidate();
        setStatus(`Removed ${kind} obstacle ${i + 1}. Not planned yet.`);
        $("plot").focus();
      }
    });
  }
  function refocus(kind, i) {
    const c = document.querySelector(`#plot [data-kind="${kind}"][data-index="${i}"]`);
    if (c) c.focus();
  }

  // --- load / save ---------------------------------------------------------------------------------
  function save() {
    const doc = scenarioForRequest();
    const blob = new Blob([JSON.stringify(doc, null, 2) + "\n"], { type: "application/json" });
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = `${doc.name || "scenario"}.json`;
    document.body.appendChild(a);
    a.click();
    setTimeout(() => {
      URL.revokeObjectURL(a.href);
      a.remove();
    }, 0);
  }
  async function load(ev) {
    const f = ev.target.files && ev.target.files[0];
    if (!f) return;
    clearError();
    try {
      const doc = JSON.parse(await f.text());
      if (!doc || typeof doc !== "object" || Array.isArray(doc)) throw new Error("the file must hold a JSON object (a scenario document)");
      for (const k of ["static_obstacles", "dynamic_obstacles"]) {
        if (doc[k] !== undefined && !Array.isArray(doc[k])) throw new Error(`${k} must be a list`);
      }
      delete doc.mode;
      delete doc.time_budget_ms;
      setScenario(doc);
    } catch (e) {
      showError(`Could not load ${f.name}`, [{ field: null, reason: e.message || String(e) }]);
    }
    ev.target.value = "";
  }

  // --- wiring ----------------------------------------------------------------------------------------
  function init() {
    $("generate").addEventListener("click", () => { clearError(); newScenario(); });
    $("scenario-kind").addEventListener("change", () => {
      $("seed").disabled = !(GENERATED[$("scenario-kind").value] || {}).seeded;
      clearError();
      newScenario();
    });
    $("seed").addEventListener("change", () => { clearError(); newScenario(); });
    $("objective").addEventListener("change", () => { if (state.scenario) state.scenario.objective = $("objective").value; invalidate(); });
    $("guidance").addEventListener("change", () => { if (state.scenario) state.scenario.guidance = $("guidance").value; invalidate(); });
    $("segments").addEventListener("change", () => { if (state.scenario) state.scenario.segments_per_window = Math.floor(Number($("segments").value)); invalidate(); });
    $("plan").addEventListener("click", planMission);
    $("full-knowledge").addEventListener("change", toggleFullKnowledge);
    $("save").addEventListener("click", save);
    $("load").addEventListener("change", load);
    $("first").addEventListener("click", () => { stopPlay(); setStep(0); });
    $("prev").addEventListener("click", () => { stopPlay(); setStep(state.step - 1); });
    $("next").addEventListener("click", () => { stopPlay(); setStep(state.step + 1); });
    $("last").addEventListener("click", () => { stopPlay(); setStep(windowsCount()); });
    $("play").addEventListener("click", togglePlay);
    $("step").addEventListener("input", () => { stopPlay(); setStep(Number($("step").value)); });
    document.addEventListener("keydown", (ev) => {
      const tag = (ev.target && ev.target.tagName) || "";
      if (["INPUT", "SELECT", "TEXTAREA"].includes(tag) || (ev.target && ev.target.getAttribute && ev.target.getAttribute("role") === "button")) return;
      if (!state.result) return;
      if (ev.key === "ArrowRight") { stopPlay(); setStep(state.step + 1); }
      else if (ev.key === "ArrowLeft") { stopPlay(); setStep(state.step - 1); }
      else if (ev.key === "Home") { stopPlay(); setStep(0); }
      else if (ev.key === "End") { stopPlay(); setStep(windowsCount()); }
      else if (ev.key === "p" || ev.key === "P") togglePlay();
      else return;
      ev.preventDefault();
    });
    let pending = null;
    window.addEventListener("resize", () => {
      if (pending) cancelAnimationFrame(pending);
      pending = requestAnimationFrame(() => { render(); renderBars(); });
    });
    updatePanel();
    newScenario().finally(() => {
      document.body.dataset.ready = "true";
    });
  }

  // exposed for tests and the console
  window.uavplanViewer = { state, newScenario, setScenario };
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", init);
  else init();
})();
