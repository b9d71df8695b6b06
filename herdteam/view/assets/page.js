"use strict";
// herdteam view: draws one game from the JSON in #game-data (format: herdteam/view/encode.py).
(function () {
  const $ = (id) => document.getElementById(id);

  function fail(message) {
    const el = $("error");
    el.textContent = "cannot show this game: " + message;
    el.hidden = false;
    window.herdView = { ready: false, error: message };
  }

  let D, P;
  try {
    D = JSON.parse($("game-data").textContent);
    P = JSON.parse($("palette-data").textContent);
  } catch (e) {
    fail("the page's data is damaged (" + e.message + ")");
    return;
  }
  if (D.version !== 1) { fail("data version " + D.version + " (this page reads 1)"); return; }

  const W = D.width, H = D.height, T = D.frames;
  const A = D.agents.length, C = D.cows.length, E = A + C;
  const KEY = 128; // a full snapshot every KEY frames, for seeking
  const MOVES = [[1, 0], [1, -1], [0, -1], [-1, -1], [-1, 0], [-1, 1], [0, 1], [1, 1]];

  // --- the position stream -------------------------------------------------------------
  const bin = atob(D.stream);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  let at = 0;
  function next() {
    let v = 0, shift = 0, b;
    do {
      if (at >= bytes.length) throw new Error("position stream ends early");
      b = bytes[at++];
      v += (b & 127) * Math.pow(2, shift);
      shift += 7;
    } while (b & 128);
    return v;
  }
  const pos = new Int16Array(2 * E); // x, y per entity; -1 = not shown
  function place(e, code) {
    if (code === 0) { pos[2 * e] = -1; pos[2 * e + 1] = -1; }
    else { pos[2 * e] = (code - 1) % W; pos[2 * e + 1] = Math.floor((code - 1) / W); }
  }
  function applyStep() {
    const n = next();
    let e = -1;
    for (let i = 0; i < n; i++) {
      const code = next();
      const k = code % 9;
      e += (code - k) / 9 + 1;
      if (e >= E) throw new Error("position stream names entity " + e);
      if (k === 8) place(e, next());
      else { pos[2 * e] += MOVES[k][0]; pos[2 * e + 1] += MOVES[k][1]; }
    }
  }
  const offsets = new Uint32Array(T + 1);
  const keys = [];
  try {
    for (let e = 0; e < E; e++) place(e, next());
    keys.push(pos.slice());
    for (let t = 1; t < T; t++) {
      offsets[t] = at;
      applyStep();
      if (t % KEY === 0) keys.push(pos.slice());
    }
  } catch (e) {
    fail(e.message);
    return;
  }
  let shown = -1; // the frame pos holds
  function seekPositions(s) {
    if (s === shown) return;
    if (shown < 0 || !(s > shown && s - shown <= KEY)) {
      const k = Math.floor(s / KEY);
      pos.set(keys[k]);
      shown = k * KEY;
    }
    for (let t = shown + 1; t <= s; t++) { at = offsets[t]; applyStep(); }
    shown = s;
  }

  // --- scores, fog, annotations ---------------------------------------------------------
  const score = [new Int32Array(T).fill(-1), new Int32Array(T).fill(-1)];
  {
    const changes = D.scores;
    for (let i = 0; i < changes.length; i++) {
      const end = i + 1 < changes.length ? changes[i + 1][0] : T;
      for (let team = 0; team < 2; team++) {
        const v = changes[i][1 + team];
        score[team].fill(v === null ? -1 : v, changes[i][0], end);
      }
    }
  }
  const known = [score[0].some((v) => v >= 0), score[1].some((v) => v >= 0)];
  const seen = D.seen ? Int32Array.from(D.seen) : null;
  const notesBySlot = new Map(); // slot -> notes sorted by step
  for (const n of D.notes) {
    if (!notesBySlot.has(n[1])) notesBySlot.set(n[1], []);
    notesBySlot.get(n[1]).push({ step: n[0], behaviour: n[2], tx: n[3], ty: n[4], herd: n[5], role: n[6] });
  }
  function noteAt(slot, s) {
    const list = notesBySlot.get(slot);
    if (!list) return null;
    let lo = 0, hi = list.length - 1, found = null;
    while (lo <= hi) {
      const mid = (lo + hi) >> 1;
      if (list[mid].step <= s) { found = list[mid]; lo = mid + 1; } else hi = mid - 1;
    }
    return found;
  }
  function behaviourName(b) { return b >= 0 ? D.behaviours[b] : ""; }
  function behaviourColour(b) { return P.behaviour[behaviourName(b)] || P.other_behaviour; }
  function roleName(r) { return r >= 0 ? D.roles[r] : ""; }
  // as palette.note_label: the behaviour's label, then the role's unless it is "herding"
  function noteLabel(n) {
    const b = behaviourName(n.behaviour), r = roleName(n.role), parts = [];
    if (b) parts.push(P.label[b] || b.slice(0, 2).toUpperCase());
    if (r && !(b && r === "herding")) parts.push(P.role_label[r] || r.slice(0, 2).toUpperCase());
    return parts.join("/");
  }

  // --- the board ------------------------------------------------------------------------
  const CELL = D.cell; // pixels per cell, chosen in Python (palette.cell_size) like the PNGs
  const INSET = CELL >= 4 ? 1 : 0;
  const board = $("board");
  board.width = W * CELL;
  board.height = H * CELL;
  const ctx = board.getContext("2d");
  const ground = document.createElement("canvas");
  ground.width = board.width;
  ground.height = board.height;
  {
    const g = ground.getContext("2d");
    g.fillStyle = P.pasture;
    g.fillRect(0, 0, ground.width, ground.height);
    D.corrals.forEach((r, team) => {
      if (!r) return;
      g.fillStyle = P.corral[team];
      g.fillRect(r[0] * CELL, r[1] * CELL, (r[2] - r[0] + 1) * CELL, (r[3] - r[1] + 1) * CELL);
    });
    g.fillStyle = P.obstacle;
    for (const c of D.obstacles) g.fillRect((c % W) * CELL, Math.floor(c / W) * CELL, CELL, CELL);
  }
  function ring(x, y, width, colour) {
    ctx.fillStyle = colour;
    const px = x * CELL, py = y * CELL;
    ctx.fillRect(px, py, CELL, width);
    ctx.fillRect(px, py + CELL - width, CELL, width);
    ctx.fillRect(px, py, width, CELL);
    ctx.fillRect(px + CELL - width, py, width, CELL);
  }
  function drawBoard(s) {
    ctx.drawImage(ground, 0, 0);
    if (seen) {
      ctx.fillStyle = P.unseen;
      ctx.beginPath();
      for (let i = 0; i < seen.length; i++) {
        const f = seen[i];
        if (f < 0 || f > s) ctx.rect((i % W) * CELL, Math.floor(i / W) * CELL, CELL, CELL);
      }
      ctx.fill();
    }
    ctx.fillStyle = P.cow;
    for (let c = 0; c < C; c++) {
      const x = pos[2 * (A + c)], y = pos[2 * (A + c) + 1];
      if (x >= 0) ctx.fillRect(x * CELL + INSET, y * CELL + INSET, CELL - 2 * INSET, CELL - 2 * INSET);
    }
    const active = [];
    for (let a = 0; a < A; a++) {
      const n = noteAt(a, s);
      if (n && (n.behaviour >= 0 || n.role >= 0 || n.tx >= 0 || n.herd.length)) active.push([a, n]);
    }
    const thick = Math.max(1, Math.floor(CELL / 5));
    for (const [a, n] of active) {
      const colour = behaviourColour(n.behaviour);
      for (const c of n.herd) {
        const x = pos[2 * (A + c)], y = pos[2 * (A + c) + 1];
        if (x >= 0) ring(x, y, 1, colour);
      }
      const x = pos[2 * a], y = pos[2 * a + 1];
      if (n.tx >= 0) {
        ring(n.tx, n.ty, thick, colour);
        if (x >= 0) {
          ctx.strokeStyle = colour;
          ctx.lineWidth = 1;
          ctx.setLineDash([3, 3]);
          ctx.beginPath();
          ctx.moveTo((x + 0.5) * CELL, (y + 0.5) * CELL);
          ctx.lineTo((n.tx + 0.5) * CELL, (n.ty + 0.5) * CELL);
          ctx.stroke();
          ctx.setLineDash([]);
        }
      }
    }
    for (let a = 0; a < A; a++) {
      const x = pos[2 * a], y = pos[2 * a + 1];
      if (x < 0) continue;
      ctx.fillStyle = P.team[D.agents[a].team];
      if (CELL >= 5) {
        ctx.beginPath();
        ctx.arc((x + 0.5) * CELL, (y + 0.5) * CELL, CELL * 0.45, 0, 2 * Math.PI);
        ctx.fill();
      } else {
        ctx.fillRect(x * CELL, y * CELL, CELL, CELL);
      }
    }
    if (CELL >= 8) {
      ctx.font = "bold 9px system-ui, sans-serif";
      ctx.textBaseline = "bottom";
      for (const [a, n] of active) {
        const x = pos[2 * a], y = pos[2 * a + 1], label = noteLabel(n);
        if (x < 0 || !label) continue;
        ctx.fillStyle = behaviourColour(n.behaviour);
        ctx.fillText(label, (x + 1) * CELL, y * CELL + 2);
      }
    }
  }

  // --- the score chart ------------------------------------------------------------------
  const chart = $("chart");
  const cx = chart.getContext("2d");
  const PAD = { l: 34, r: 8, t: 8, b: 20 };
  const plotW = chart.width - PAD.l - PAD.r, plotH = chart.height - PAD.t - PAD.b;
  const maxScore = Math.max(1, ...score.map((a) => a.reduce((m, v) => Math.max(m, v), 0)));
  const chartBase = document.createElement("canvas");
  chartBase.width = chart.width;
  chartBase.height = chart.height;
  const frameX = (t) => PAD.l + (T > 1 ? (t / (T - 1)) * plotW : 0);
  const scoreY = (v) => PAD.t + plotH - (v / maxScore) * plotH;
  {
    const g = chartBase.getContext("2d");
    g.fillStyle = "#fff";
    g.fillRect(0, 0, chartBase.width, chartBase.height);
    g.strokeStyle = "#bbb";
    g.strokeRect(PAD.l, PAD.t, plotW, plotH);
    g.fillStyle = "#555";
    g.font = "11px system-ui, sans-serif";
    g.textAlign = "right";
    g.fillText(String(maxScore), PAD.l - 4, PAD.t + 9);
    g.fillText("0", PAD.l - 4, PAD.t + plotH);
    g.textAlign = "left";
    g.fillText("0", PAD.l, chart.height - 5);
    g.textAlign = "right";
    g.fillText("step " + (T - 1), PAD.l + plotW, chart.height - 5);
    for (let team = 0; team < 2; team++) {
      if (!known[team]) continue;
      g.strokeStyle = P.team[team];
      g.lineWidth = 2;
      g.beginPath();
      // one point per pixel column at most: the column's highest score
      const columns = Math.min(T, Math.max(1, Math.floor(plotW)));
      let started = false;
      for (let col = 0; col < columns; col++) {
        const t0 = Math.floor((col * T) / columns), t1 = Math.max(t0 + 1, Math.floor(((col + 1) * T) / columns));
        let v = -1;
        for (let t = t0; t < t1; t++) v = Math.max(v, score[team][t]);
        if (v < 0) { started = false; continue; }
        const x = frameX(t0), y = scoreY(v);
        if (started) g.lineTo(x, y); else { g.moveTo(x, y); started = true; }
      }
      g.stroke();
    }
  }
  function drawChart(s) {
    cx.drawImage(chartBase, 0, 0);
    cx.strokeStyle = "#333";
    cx.lineWidth = 1;
    cx.beginPath();
    cx.moveTo(Math.round(frameX(s)) + 0.5, PAD.t);
    cx.lineTo(Math.round(frameX(s)) + 0.5, PAD.t + plotH);
    cx.stroke();
  }

  // --- side panel -----------------------------------------------------------------------
  const scoreText = (team, s) => (score[team][s] < 0 ? "?" : String(score[team][s]));
  $("source").textContent = D.kind + " · " + T + " steps · " + W + "x" + H + " · " + C + " cows" +
    (D.simulations > 1 ? " · one of " + D.simulations + " simulations (--sim)" : "") +
    (D.seen ? " · grey: cells the team has not seen yet" : "");
  $("legend").innerHTML = "";
  for (let team = 0; team < 2; team++) {
    const span = document.createElement("span");
    const sw = document.createElement("i");
    sw.style.background = P.team[team];
    span.appendChild(sw);
    span.appendChild(document.createTextNode(D.teams[team] + (known[team] ? "" : " (score not recorded)")));
    $("legend").appendChild(span);
  }
  const tbody = $("agents").querySelector("tbody");
  const rows = [];
  for (let a = 0; a < A; a++) {
    const tr = document.createElement("tr");
    for (let i = 0; i < 6; i++) tr.appendChild(document.createElement("td"));
    tr.cells[0].textContent = D.agents[a].name;
    tr.cells[0].className = "swatch";
    tr.cells[0].style.color = P.team[D.agents[a].team];
    tbody.appendChild(tr);
    rows.push(tr);
  }
  if (!notesBySlot.size) {
    // no annotations in this recording: hide the columns that would stay empty
    for (const tr of $("agents").rows) for (let i = 5; i >= 2; i--) tr.cells[i].hidden = true;
  }
  function drawSide(s) {
    $("score").textContent = D.teams[0] + " " + scoreText(0, s) + " : " + scoreText(1, s) + " " + D.teams[1];
    $("step-label").textContent = "step " + s + " / " + (T - 1);
    for (let a = 0; a < A; a++) {
      const x = pos[2 * a], y = pos[2 * a + 1];
      const cells = rows[a].cells;
      cells[1].textContent = x < 0 ? "-" : x + "," + y;
      const n = noteAt(a, s);
      cells[2].textContent = n ? behaviourName(n.behaviour).replace("_", " ") : "";
      cells[2].style.color = n ? behaviourColour(n.behaviour) : "";
      cells[3].textContent = n ? roleName(n.role) : "";
      cells[4].textContent = n && n.tx >= 0 ? n.tx + "," + n.ty : "";
      cells[5].textContent = n && n.herd.length ? n.herd.length + " cows" : "";
    }
  }

  // --- controls and the play loop -------------------------------------------------------
  const slider = $("slider");
  slider.max = String(T - 1);
  const speed = $("speed");
  for (const v of [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000]) {
    const o = document.createElement("option");
    o.value = String(v);
    o.textContent = v + " steps/s";
    speed.appendChild(o);
  }
  // about a minute for the whole game by default
  speed.value = String([1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000].find((v) => v * 60 >= T) || 2000);
  let current = 0, playing = false, carry = 0, last = 0;
  function show(s) {
    s = Math.max(0, Math.min(T - 1, s | 0));
    current = s;
    seekPositions(s);
    drawBoard(s);
    drawChart(s);
    drawSide(s);
    if (String(s) !== slider.value) slider.value = String(s);
  }
  function setPlaying(on) {
    playing = on && T > 1;
    if (playing && current >= T - 1) show(0);
    $("play").textContent = playing ? "Pause" : "Play";
    carry = 0;
    last = performance.now();
    if (playing) requestAnimationFrame(tick);
  }
  function tick(now) {
    if (!playing) return;
    carry += ((now - last) / 1000) * Number(speed.value);
    last = now;
    const n = Math.floor(carry);
    if (n > 0) {
      carry -= n;
      show(current + n);
      if (current >= T - 1) { setPlaying(false); return; }
    }
    requestAnimationFrame(tick);
  }
  slider.addEventListener("input", () => show(Number(slider.value)));
  $("play").addEventListener("click", () => setPlaying(!playing));
  document.addEventListener("keydown", (ev) => {
    if (ev.target === slider || ev.target === speed) return; // they handle their own keys
    if (ev.key === " ") { ev.preventDefault(); setPlaying(!playing); }
    else if (ev.key === "ArrowRight") show(current + 1);
    else if (ev.key === "ArrowLeft") show(current - 1);
    else if (ev.key === "Home") show(0);
    else if (ev.key === "End") show(T - 1);
  });
  show(0);
  // for tests and the curious: geometry and state (the page works without it)
  window.herdView = {
    ready: true, cell: CELL, width: W, height: H, frames: T,
    step: () => current, playing: () => playing, show: show,
  };
  document.body.dataset.ready = "1";
})();
