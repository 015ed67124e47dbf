/* uavplan fleet viewer: plays a fleet mission's answer in SVG.
 *
 * No build step, no dependencies. Talks to the same origin: GET /scenarios/paper (a field for
 * the crossing fleet) and POST /fleet/missions; or plays an answer loaded from a file. Each
 * aircraft's flown path is drawn in its own colour and what it is left committed to (its
 * backup) dashed; the slider moves every aircraft to its position at that mission time, with a
 * ring of half the separation around it (two rings touch at exactly the separation), and the
 * fleet's closest approach is marked where and when it happened.
 */
"use strict";

(function () {
  const SVGNS = "http://www.w3.org/2000/svg";
  const $ = (id) => document.getElementById(id);
  const state = { doc: null, answer: null, playing: null, view: null };

  function el(name, attrs, parent) {
    const e = document.createElementNS(SVGNS, name);
    for (const k in attrs || {}) e.setAttribute(k, attrs[k]);
    if (parent) parent.appendChild(e);
    return e;
  }
  function colour(i, n) {
    return `hsl(${Math.round((360 * i) / Math.max(n, 1))}, 70%, 42%)`;
  }
  function bezier(p, u) {
    const a = (1 - u) * (1 - u), b = 2 * (1 - u) * u, c = u * u;
    return [a * p[0][0] + b * p[1][0] + c * p[2][0], a * p[0][1] + b * p[1][1] + c * p[2][1]];
  }
  function chainOf(a) {
    return (a.segments || []).concat(a.backup || []);
  }
  /* Where an aircraft is at mission time t: on its flown path, then its commitment with its
   * lap repeating; null before it departs or after a path without a lap ends. */
  function positionAt(a, t) {
    const chain = chainOf(a);
    if (!chain.length || t < chain[0].start_time) return null;
    const dt = chain[0].end_time - chain[0].start_time;
    let k = Math.floor((t - chain[0].start_time) / dt);
    const lap = a.backup && a.backup.length ? a.backup_lap || 0 : 0;
    if (k >= chain.length) {
      if (!lap) return t - chain[chain.length - 1].end_time < 1e-9 ? chain[chain.length - 1].control_points[2] : null;
      k = chain.length - lap + ((k - chain.length) % lap);
    }
    const s = chain[k];
    const u = ((t - chain[0].start_time) / dt) - Math.floor((t - chain[0].start_time) / dt);
    return bezier(s.control_points, u);
  }
  function endTime(answer) {
    let end = 0;
    for (const a of answer.aircraft) {
      const chain = chainOf(a);
      if (chain.length) end = Math.max(end, chain[chain.length - 1].end_time);
    }
    return end;
  }
  function bounds(doc, answer) {
    const xs = [], ys = [];
    for (const a of answer.aircraft)
      for (const s of chainOf(a)) for (const p of s.control_points) { xs.push(p[0]); ys.push(p[1]); }
    for (const o of (doc && doc.static_obstacles) || []) {
      xs.push(o.center[0] - o.radius, o.center[0] + o.radius);
      ys.push(o.center[1] - o.radius, o.center[1] + o.radius);
    }
    if (!xs.length) return [0, 0, 100, 100];
    return [Math.min(...xs) - 10, Math.min(...ys) - 10, Math.max(...xs) + 10, Math.max(...ys) + 10];
  }

  function render() {
    const svg = $("plot");
    while (svg.lastChild && svg.lastChild.nodeName !== "title") svg.removeChild(svg.lastChild);
    const answer = state.answer;
    if (!answer) return;
    const W = svg.clientWidth || 640, H = svg.clientHeight || 640;
    const [x0, y0, x1, y1] = bounds(state.doc, answer);
    const scale = Math.min(W / (x1 - x0), H / (y1 - y0));
    const P = (p) => [(p[0] - x0) * scale, H - (p[1] - y0) * scale];
    const path = (segs) =>
      segs.map((s, i) => {
        const [a, b, c] = s.control_points.map(P);
        return `${i ? "" : `M${a[0]},${a[1]}`}Q${b[0]},${b[1]} ${c[0]},${c[1]}`;
      }).join("");
    for (const o of (state.doc && state.doc.static_obstacles) || []) {
      const [cx, cy] = P(o.center);
      el("circle", { cx, cy, r: o.radius * scale, class: "obstacle" }, svg);
    }
    const n = answer.aircraft.length;
    const t = Number($("time").value);
    const sep = answer.separation;
    answer.aircraft.forEach((a, i) => {
      const g = el("g", { class: "aircraft", "data-id": a.id }, svg);
      if (a.segments.length)
        el("path", { d: path(a.segments), fill: "none", stroke: colour(i, n), "stroke-width": 2, class: "flown" }, g);
      if (a.backup && a.backup.length)
        el("path", { d: path(a.backup), fill: "none", stroke: colour(i, n), "stroke-width": 1, "stroke-dasharray": "4 3", class: "backup" }, g);
      const p = positionAt(a, t);
      if (p) {
        const [cx, cy] = P(p);
        el("circle", { cx, cy, r: (sep / 2) * scale, fill: "none", stroke: colour(i, n), class: "ring" }, g);
        el("circle", { cx, cy, r: 3, fill: colour(i, n), class: "position", "data-x": p[0], "data-y": p[1] }, g);
      }
    });
    const c = answer.closest;
    if (c) {
      const ids = answer.aircraft.map((a) => a.id);
      const pa = positionAt(answer.aircraft[ids.indexOf(c.pair[0])], c.time);
      const pb = positionAt(answer.aircraft[ids.indexOf(c.pair[1])], c.time);
      if (pa && pb) {
        const [ax, ay] = P(pa), [bx, by] = P(pb);
        el("line", { x1: ax, y1: ay, x2: bx, y2: by, class: "closest", stroke: "black", "stroke-width": 2 }, svg);
        const label = el("text", { x: (ax + bx) / 2 + 6, y: (ay + by) / 2 - 6, class: "closest-label" }, svg);
        label.textContent = `${c.distance.toFixed(2)} m at t = ${c.time.toFixed(1)} s`;
      }
    }
    $("time-label").textContent = `t = ${t.toFixed(1)} s`;
    nearestNow(t);
  }

  function nearestNow(t) {
    const pts = state.answer.aircraft.map((a) => positionAt(a, t));
    let best = Infinity;
    for (let i = 0; i < pts.length; i++)
      for (let j = i + 1; j < pts.length; j++)
        if (pts[i] && pts[j]) best = Math.min(best, Math.hypot(pts[i][0] - pts[j][0], pts[i][1] - pts[j][1]));
    $("fleet-info").querySelector('[data-f="now"]').textContent = Number.isFinite(best) ? `${best.toFixed(2)} m` : "–";
  }

  function showAnswer(doc, answer) {
    state.doc = doc;
    state.answer = answer;
    const info = $("fleet-info");
    const set = (k, v) => (info.querySelector(`[data-f="${k}"]`).textContent = v);
    const arrived = answer.aircraft.filter((a) => a.status === "reached_goal").length;
    set("aircraft", String(answer.aircraft.length));
    set("arrived", String(arrived));
    set("min", answer.min_separation == null ? "–" : `${answer.min_separation.toFixed(3)} m (separation ${answer.separation} m)`);
    set("pair", answer.closest ? `${answer.closest.pair.join(" and ")} at t = ${answer.closest.time.toFixed(1)} s` : "–");
    set("steps", String((answer.steps || []).length));
    const steps = (answer.steps || []).map((s) => s.wall_time_ms).sort((a, b) => a - b);
    set("step", steps.length ? `${steps[Math.floor(steps.length / 2)].toFixed(1)} ms` : "–");
    const slider = $("time");
    slider.max = String(endTime(answer));
    slider.value = "0";
    $("status").textContent = `${arrived} of ${answer.aircraft.length} arrived.`;
    render();
  }

  function showError(text) {
    const box = $("error");
    box.hidden = false;
    box.textContent = text;
  }

  async function fleetDoc() {
    const n = Math.max(2, Math.min(64, Number($("fleet-size").value) || 8));
    const sep = Number($("separation").value) || 10;
    if ($("fleet-kind").value === "swap") {
      const radius = Math.max(60, (3 * sep * n) / (2 * Math.PI));
      const aircraft = [];
      for (let i = 0; i < n; i++) {
        const a = (2 * Math.PI * i) / n, p = [radius * Math.cos(a), radius * Math.sin(a)];
        aircraft.push({ id: `a${i}`, start: p, goal: [-p[0], -p[1]] });
      }
      return { aircraft, separation: sep };
    }
    const seed = Number($("fleet-seed").value) || 1;
    const field = await (await fetch(`/scenarios/paper?seed=${seed}`)).json();
    const aircraft = [];
    for (let i = 0; i < n; i++) {
      const a = (2 * Math.PI * i) / n, b = a + Math.PI * (0.75 + 0.5 * ((i * 7) % n) / n);
      aircraft.push({
        id: `c${i}`,
        start: [50 + 75 * Math.cos(a), 50 + 75 * Math.sin(a)],
        goal: [50 + 75 * Math.cos(b), 50 + 75 * Math.sin(b)],
      });
    }
    return { aircraft, separation: sep, static_obstacles: field.static_obstacles };
  }

  async function fly() {
    $("error").hidden = true;
    $("status").textContent = "Flying…";
    const doc = await fleetDoc();
    const headers = { "Content-Type": "application/json" };
    if ($("api-key").value) headers["X-API-Key"] = $("api-key").value;
    const r = await fetch("/fleet/missions", { method: "POST", headers, body: JSON.stringify(doc) });
    const body = await r.json();
    if (!r.ok) {
      $("status").textContent = "No answer.";
      showError((body.detail || []).map((d) => `${d.field}: ${d.reason}`).join("; ") || `HTTP ${r.status}`);
      return;
    }
    showAnswer(doc, body);
  }

  function togglePlay() {
    if (state.playing) {
      clearInterval(state.playing);
      state.playing = null;
      $("play").textContent = "▶ Play";
      return;
    }
    $("play").textContent = "❚❚ Pause";
    state.playing = setInterval(() => {
      const s = $("time"), t = Number(s.value) + 0.2;
      if (t > Number(s.max)) return togglePlay();
      s.value = String(t);
      render();
    }, 50);
  }

  async function load(ev) {
    const file = ev.target.files[0];
    if (!file) return;
    try {
      const answer = JSON.parse(await file.text());
      if (!Array.isArray(answer.aircraft)) throw new Error("not a fleet answer: no aircraft list");
      showAnswer(null, answer);
    } catch (e) {
      showError(String(e.message || e));
    }
  }

  document.addEventListener("DOMContentLoaded", () => {
    $("plan").addEventListener("click", () => fly().catch((e) => showError(String(e))));
    $("play").addEventListener("click", togglePlay);
    $("time").addEventListener("input", render);
    $("load").addEventListener("change", load);
    document.addEventListener("keydown", (e) => { if (e.key === "p" && e.target.tagName !== "INPUT") togglePlay(); });
    window.addEventListener("resize", render);
  });
})();
