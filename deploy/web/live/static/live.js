// The experimenter's live view: polls /state and draws the board, the schedule ahead, the belief so far,
// each member's liveliness and lag, and every rejection and fault. Read-only: it sends nothing to the team.
"use strict";

const POLL_MS = 500;
let palette = null;
let incidentsSeen = 0;
let belief = [];  // every point so far (the server sends the new ones)
let memberColors = {};
let lastClock = null;
const SVGNS = "http://www.w3.org/2000/svg";

function el(tag, attrs = {}, text = "") {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
}
function svg(tag, attrs = {}, text = "") {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
}
function ink(hex) {  // black or white text, whichever reads on a fill
  const n = parseInt(hex.slice(1), 16), r = (n >> 16) / 255, g = ((n >> 8) & 255) / 255, b = (n & 255) / 255;
  return 0.299 * r + 0.587 * g + 0.114 * b > 0.5 ? "#111" : "#fff";
}
function fmt(x, d = 1) { return x === null || x === undefined ? "—" : Number(x).toFixed(d); }
function spotLabel(i, spots) { return `W${Math.floor(i / spots) + 1}-${(i % spots) + 1}`; }
function blockColor(c) { return (c && palette.blocks[c]) || palette.no_block; }

function assignMemberColors(members) {
  let h = 0, r = 0;
  for (const m of members) {
    if (memberColors[m.name]) continue;
    if (["fetch", "pr2", "robot"].includes(m.kind)) memberColors[m.name] = palette.robots[r++ % palette.robots.length];
    else if (["human", "fb-human", "tablet"].includes(m.kind)) memberColors[m.name] = palette.humans[h++ % palette.humans.length];
  }
}

function drawClock(s) {
  document.getElementById("team").textContent = `${s.team}: live view`;
  const c = s.clock;
  let rate = "";
  const now = performance.now() / 1000;
  if (lastClock && now > lastClock.wall) {
    const f = (c.time - lastClock.time) / (now - lastClock.wall);
    if (f >= 0) rate = `, running at x${f.toFixed(1)}`;
  }
  lastClock = { time: c.time, wall: now };
  document.getElementById("clock").textContent = c.tick < 0 ? "waiting for the team's clock…" :
    `t = ${fmt(c.time)} s (tick ${c.tick}, ${c.mode} clock${rate})`;
  const ended = document.getElementById("ended");
  if (s.ended) { ended.hidden = false; ended.textContent = `session ended at ${fmt(s.ended.time)} s: ${s.ended.reason}`; }
}

function drawBoard(s) {
  const root = document.getElementById("board");
  const b = s.board;
  root.replaceChildren();
  if (!b) {
    if (s.dispatched.length) {
      document.querySelector("#board-section h2").textContent = "Subtasks dispatched";
      return drawKits(s, root);
    }
    root.append(el("p", { class: "muted" }, "no task board yet"));
    return;
  }
  for (let w = 0; w < b.workspaces; w++) {
    const ws = el("div", { class: "ws" });
    ws.append(el("h3", {}, `W${w + 1}`));
    for (let k = 0; k < b.spots; k++) {
      const i = w * b.spots + k, state = b.states[i];
      const spot = el("div", { class: "spot", "data-spot": spotLabel(i, b.spots), "data-state": state,
                               title: `${spotLabel(i, b.spots)} needs ${b.pattern[i]}: ${palette.state_names[state] || state}` });
      spot.style.background = palette.states[state] || "#eee";
      spot.style.borderLeftColor = blockColor(b.pattern[i]);
      const block = el("span", { class: "block" });
      if (b.spot_colors[i]) { block.style.background = blockColor(b.spot_colors[i]); block.style.borderStyle = "solid"; }
      spot.append(block, document.createTextNode(spotLabel(i, b.spots)));
      ws.append(spot);
    }
    root.append(ws);
  }
  const legend = document.getElementById("board-legend");
  if (!legend.childElementCount) {
    for (const [st, c] of Object.entries(palette.states)) {
      const item = el("span"); const sw = el("span", { class: "swatch" }); sw.style.background = c;
      item.append(sw, document.createTextNode(palette.state_names[st] || st)); legend.append(item);
    }
    legend.append(el("span", {}, "left edge: the colour the spot needs; square: the block lying there"));
  }
}

function drawKits(s, root) {
  const t = el("table", { class: "kits" });
  t.append(el("tr")); t.firstChild.append(el("th", {}, "subtask"), el("th", {}, "member"), el("th", {}, "state"),
                                          el("th", {}, "start (s)"), el("th", {}, "finish (s)"));
  for (const d of s.dispatched) {
    const tr = el("tr", { "data-subtask": d.subtask });
    tr.append(el("td", {}, d.subtask), el("td", {}, d.member), el("td", { class: `state-${d.state}` }, d.state),
              el("td", { class: "num" }, fmt(d.start)), el("td", { class: "num" }, fmt(d.finish)));
    t.append(tr);
  }
  root.style.display = "block";
  root.append(t);
}

function drawGantt(s) {
  const root = document.getElementById("gantt");
  const sc = s.schedule;
  document.getElementById("schedule-note").textContent = sc ?
    `(schedule ${s.schedules}, made at t = ${fmt(sc.at)} s, makespan ${fmt(sc.makespan, 0)} s)` : "";
  root.replaceChildren();
  if (!sc) { root.append(el("p", { class: "muted" }, "no schedule yet")); return; }
  const lanes = [...new Set([...s.members.filter(m => memberColors[m.name]).map(m => m.name), ...sc.entries.map(e => e.member)])]
    .filter(n => sc.entries.some(e => e.member === n));
  const W = 1000, left = 90, laneH = 34, top = 8, H = top + lanes.length * laneH + 26;
  const t0 = Math.min(s.clock.time, ...sc.entries.map(e => e.start));
  const t1 = Math.max(t0 + 1, ...sc.entries.map(e => e.finish));
  const x = t => left + (t - t0) / (t1 - t0) * (W - left - 10);
  const g = svg("svg", { viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": "schedule ahead" });
  lanes.forEach((n, i) => {
    const lbl = svg("text", { x: left - 8, y: top + i * laneH + laneH / 2 + 4, "text-anchor": "end", "font-size": 13,
                              "font-weight": 600, fill: memberColors[n] || "#222", class: "lane" }, n);
    g.append(lbl);
  });
  const pattern = s.board ? s.board.pattern : null;
  for (const e of sc.entries) {
    const i = lanes.indexOf(e.member);
    const fill = pattern && typeof e.subtask === "number" ? blockColor(pattern[e.subtask - 1]) : (memberColors[e.member] || "#999");
    const bx = x(e.start), bw = Math.max(1, x(e.finish) - x(e.start)), by = top + i * laneH + 5;
    const past = e.finish < s.clock.time;  // done by the schedule's reckoning: drawn faint
    const r = svg("rect", { x: bx, y: by, width: bw, height: laneH - 10, fill, stroke: "#333", "stroke-width": 0.5,
                            class: past ? "bar past" : "bar", opacity: past ? 0.35 : 1 });
    r.append(svg("title", {}, `${e.member}: ${e.label || e.subtask} ${fmt(e.start)}–${fmt(e.finish)} s`));
    g.append(r);
    const label = e.label || String(e.subtask);
    if (label.length * 6.5 < bw - 4)
      g.append(svg("text", { x: bx + bw / 2, y: by + (laneH - 10) / 2 + 4, "text-anchor": "middle", "font-size": 11,
                             fill: ink(fill), opacity: past ? 0.5 : 1, "pointer-events": "none" }, label));
  }
  const now = x(s.clock.time);
  g.append(svg("line", { x1: now, x2: now, y1: top, y2: H - 22, stroke: "#c62828", "stroke-width": 1.5 }));
  g.append(svg("text", { x: now + 3, y: H - 8, "font-size": 11, fill: "#c62828" }, `now ${fmt(s.clock.time)} s`));
  g.append(svg("text", { x: W - 10, y: H - 8, "font-size": 11, "text-anchor": "end", fill: "#666" }, `${fmt(t1, 0)} s`));
  root.append(g);
}

function drawBelief(s) {
  const root = document.getElementById("belief");
  root.replaceChildren();
  const pts = belief;
  if (!pts.length) { root.append(el("p", { class: "muted" }, s.board ? "no belief yet" : "this team publishes no belief")); return; }
  const W = 600, H = 200, l = 36, b = 22;
  const tEnd = Math.max(s.clock.time, pts[pts.length - 1][0], 1);
  const x = t => l + t / tEnd * (W - l - 8), y = v => 8 + (1 - v) * (H - b - 8);
  const g = svg("svg", { viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": "belief traces" });
  for (const v of [0, 0.5, 1]) {
    g.append(svg("line", { x1: l, x2: W - 8, y1: y(v), y2: y(v), stroke: "#eee" }));
    g.append(svg("text", { x: l - 4, y: y(v) + 4, "font-size": 11, "text-anchor": "end", fill: "#666" }, v.toFixed(1)));
  }
  for (const [k, color, name] of [[1, "#4e79a7", "following preference E[α_f]"], [2, "#e15759", "error-proneness E[α_e]"]]) {
    let d = "";
    pts.forEach((p, i) => { d += (i ? ` H${x(p[0]).toFixed(1)} V${y(p[k]).toFixed(1)}` : `M${x(p[0]).toFixed(1)} ${y(p[k]).toFixed(1)}`); });
    d += ` H${x(tEnd).toFixed(1)}`;
    g.append(svg("path", { d, fill: "none", stroke: color, "stroke-width": 2, class: `trace trace-${k}` }));
    g.append(svg("text", { x: W - 10, y: y(pts[pts.length - 1][k]) - 5, "font-size": 11, "text-anchor": "end", fill: color }, name));
  }
  g.append(svg("text", { x: W - 8, y: H - 4, "font-size": 11, "text-anchor": "end", fill: "#666" }, `${fmt(tEnd, 0)} s`));
  root.append(g);
}

function drawMembers(s) {
  const body = document.querySelector("#members tbody");
  body.replaceChildren();
  for (const m of s.members) {
    const tr = el("tr", { "data-member": m.name });
    const name = el("td"); const sw = el("span", { class: "swatch" });
    sw.style.background = memberColors[m.name] || "transparent"; name.append(sw, document.createTextNode(m.name));
    const live = el("td"); live.append(el("span", { class: `dot ${m.alive ? "up" : "down"}`, title: m.alive ? "token up" : "token down" }));
    tr.append(name, el("td", {}, m.kind), live,
              el("td", { class: "num" }, m.heard_ago === null ? "—" : `${fmt(m.heard_ago)} s ago`),
              el("td", { class: "num" }, m.lag === null ? "—" : `${fmt(m.lag)} s`),
              el("td", { class: "num" }, `${fmt(m.lag_max)} s`), el("td", { class: "num" }, String(m.messages)));
    body.append(tr);
  }
}

function drawIncidents(s) {
  const list = document.getElementById("incidents");
  for (const inc of s.incidents) {
    const li = el("li", { class: `k-${inc.kind}`, "data-kind": inc.kind });
    li.append(el("span", { class: "kind" }, inc.kind.replace("_", " ")),
              document.createTextNode(` at ${fmt(inc.time)} s${inc.sender ? ` from ${inc.sender}` : ""}: ${inc.detail}`));
    list.prepend(li);
  }
  incidentsSeen = s.incident_count;
  document.getElementById("incident-count").textContent = `(${s.incident_count})`;
}

async function poll() {
  try {
    const r = await fetch(`/state?since=${incidentsSeen}&belief_since=${belief.length}`, { cache: "no-store" });
    const s = await r.json();
    belief = belief.concat(s.belief);
    assignMemberColors(s.members);
    drawClock(s); drawBoard(s); drawGantt(s); drawBelief(s); drawMembers(s); drawIncidents(s);
    document.body.dataset.tick = s.clock.tick;
  } catch (e) {
    document.getElementById("clock").textContent = `the live view is not answering (${e.message}): the session may be over`;
  }
  setTimeout(poll, POLL_MS);
}

fetch("/palette.json").then(r => r.json()).then(p => { palette = p; poll(); });
