// The mixteam tablet: one WebSocket to the gateway, which is this page's member on the team.
// The gateway sends whole views ({type: "view"}); the page sends actions, allocations, starts and answers.
// Plain JavaScript, nothing fetched from elsewhere.
"use strict";

const $ = (sel) => document.querySelector(sel);
const el = (tag, attrs = {}, text = "") => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v !== null && v !== undefined) e.setAttribute(k, v);
  }
  if (text) e.textContent = text;
  return e;
};

// Make `nodes` the children of `parent`, keeping each child that is unchanged: a view comes with every tick,
// and a button replaced between its press and its release never gets the click (the person's tap is lost).
// A kept child takes the fresh one's click handlers, so no handler acts on an older view.
function patch(parent, nodes) {
  nodes.forEach((fresh, i) => {
    const old = parent.children[i];
    if (!old) parent.append(fresh);
    else if (!old.isEqualNode(fresh)) old.replaceWith(fresh);
    else {
      const from = [fresh, ...fresh.querySelectorAll("*")];
      [old, ...old.querySelectorAll("*")].forEach((e, j) => { e.onclick = from[j].onclick; });
    }
  });
  while (parent.children.length > nodes.length) parent.lastElementChild.remove();
}

let ws = null;
let view = null;
let everConnected = false;
let retry = 500;
let selected = null;  // the spot the person tapped ("W1-3")
let chosenColor = {};  // spot -> color the person picked for it
let alloc = {};  // subtask -> member (the allocation being made)
let allocKey = "";  // which request `alloc` belongs to
const log = [];
let frozen = false;  // a SAGAT probe is open: the displays of the team's state are blanked

function setStatus(connection, text) {
  const s = $("#status");
  s.dataset.connection = connection;
  const session = view ? view.status : "waiting";
  s.dataset.status = connection === "open" ? session : connection;
  s.textContent = text;
}

function notice(text) {
  const n = $("#notice");
  n.textContent = text;
  n.hidden = !text;
}

function addLog(text, cls) {
  log.unshift({ text, cls });
  log.length = Math.min(log.length, 30);
  if (!frozen) showLog();
}

function showLog() {
  for (const id of ["#log", "#fb-log"]) {
    const ul = $(id);
    ul.replaceChildren(...log.map((m) => el("li", m.cls ? { class: m.cls } : {}, m.text)));
  }
}

function send(frame) {
  if (!ws || ws.readyState !== WebSocket.OPEN) {
    notice("Not connected: your action was not sent. Waiting for the connection to come back…");
    return false;
  }
  ws.send(JSON.stringify(frame));
  return true;
}

function connect() {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  ws = new WebSocket(`${proto}//${location.host}/ws${location.search}`);
  setStatus("connecting", everConnected ? "Reconnecting…" : "Connecting…");
  ws.onopen = () => {
    retry = 500;
    if (everConnected) notice("Connected again.");
    everConnected = true;
    setStatus("open", "Connected");
  };
  ws.onmessage = (ev) => onFrame(JSON.parse(ev.data));
  ws.onclose = (ev) => {
    if (ev.code === 4401) {  // the gateway refused the login: trying again would not help
      setStatus("refused", "Not logged in");
      return;
    }
    if (view && view.status === "ended") {
      setStatus("ended", "Session over");
      $("#status").dataset.connection = "closed";
      return;
    }
    setStatus("lost", "Connection lost");
    notice("Connection lost. Trying again…");
    setTimeout(connect, retry);
    retry = Math.min(retry * 2, 5000);
  };
}

function onFrame(f) {
  if (f.type === "hello") {
    $("#title").textContent = `${f.member} — ${f.team} (${f.scenario})`;
    document.body.dataset.scenario = f.scenario;
  } else if (f.type === "view") {
    view = f;
    render();
  } else if (f.type === "error" && f.fatal) {
    notice(f.reason);
  } else if (f.type === "error") {
    if (frozen) $("#sagat-why").textContent = `Not sent: ${f.reason}`;
    addLog(`Not sent: ${f.reason}`, "rejected");
    $("#why").textContent = f.reason;
    $("#why").dataset.why = f.reason;
  } else if (f.type === "rejected") {
    addLog(`Rejected by the planner (${f.kind}): ${f.reason}`, "rejected");
    const r = $("#why");
    r.textContent = `Rejected: ${f.reason}`;
    r.dataset.why = f.reason;
    r.dataset.rejected = f.reason;
  }
}

function statusText(v) {
  if (v.status === "ended") return `Session over: ${v.end_reason || ""}`;
  if (v.status === "running") return "Connected — session running";
  if (v.status === "frozen") return "Connected — session frozen: answer the questions";
  return "Connected — waiting for the session to start";
}

function render() {
  const v = view;
  const s = $("#status");
  if (s.dataset.connection === "open") {
    s.dataset.status = v.status;
    s.textContent = statusText(v);
  }
  $("#clock").textContent = `t = ${Math.round(v.time)} s`;
  $("#clock").dataset.time = v.time;
  if (v.sagat) {  // SAGAT: nothing of the team's state is drawn while frozen, whatever the view carries
    freeze(v.sagat);
    return;
  }
  if (frozen) thaw();
  if (v.scenario === "kitting") renderKitting(v);
  else renderFetchBuild(v);
}

// --- the SAGAT probe (001 section 3.1.3, after Endsley 1988) -------------------------------------------
// The experimenter blanks the displays and the person answers from memory: every display of the team's state
// (board, robot's action, light, next actions, the allocation, own subtasks, schedule, messages) is hidden and
// emptied, not covered, so none of it can be read on the page or in its text; the next view after the probe
// draws them again from scratch.
const STATE_DISPLAYS = ["#board", "#robot-action", "#next-robot", "#my-action", "#next-me", "#selected",
  "#selected-state", "#colors", "#actions", "#why", "#log", "#alloc-mode", "#alloc-note", "#decision",
  "#alloc-table", "#dispatch", "#schedule", "#fb-log"];

function blank() {
  for (const id of ["#kitting", "#fetchbuild", "#allocation"]) $(id).hidden = true;
  for (const id of STATE_DISPLAYS) $(id).replaceChildren();
  const light = $("#light");
  light.dataset.light = "off";
  light.title = "";
  const ra = $("#robot-action");
  ra.dataset.robotSpot = "";
  ra.dataset.robotCode = "";
  $("#selected").dataset.selected = "";
  lastKitting = "";  // the board is drawn again after the probe
}

function freeze(sg) {
  if (!frozen) { frozen = true; blank(); }
  $("#sagat").hidden = false;
  if ($("#sagat").dataset.at !== String(sg.at)) showQuestions(sg);
}

function thaw() {
  frozen = false;
  $("#sagat").hidden = true;
  $("#sagat").dataset.at = "";
  $("#sagat-questions").replaceChildren();
  $("#sagat-why").textContent = "";
  showLog();
}

function showQuestions(sg) {
  $("#sagat").dataset.at = String(sg.at);
  $("#sagat-why").textContent = "";
  const objective = Object.fromEntries(sg.questions.map((q) => [q.question, q]));
  const likert = Object.fromEntries((sg.statements || []).map((q) => [q.question, q]));
  const taskBox = (q) => {
    const box = el("div", { class: "question", "data-question": q.question });
    box.append(el("h3", {}, `${q.question}. ${q.text}`));
    for (const m of sg.members) {
      const line = el("div", { class: "tasks", "data-agent": m });
      line.append(el("strong", {}, m));
      for (const t of sg.tasks) {  // Table 2's response form: the tasks by the paper's names
        const lab = el("label");
        lab.append(el("input", { type: "checkbox", "data-question": q.question, "data-agent": m, "data-task": t.id }),
          document.createTextNode(t.label));
        line.append(lab);
      }
      box.append(line);
    }
    return box;
  };
  const statementBox = (q) => {  // a Likert statement: one of five, required
    const box = el("div", { class: "statement", "data-statement": q.question, role: "radiogroup",
      "aria-required": "true", "aria-label": `${q.question}. ${q.text}` });
    box.append(el("p", {}, `${q.question}. ${q.text}`));
    const row = el("div", { class: "likert" });
    sg.scale.forEach((label, i) => {
      const lab = el("label");
      lab.append(el("input", { type: "radio", name: `statement-${q.question}`, "data-statement": q.question,
        "data-value": i + 1, value: i + 1 }), document.createTextNode(label));
      row.append(lab);
    });
    box.append(row);
    return box;
  };
  const parts = [];
  for (const sec of sg.sections || [{ title: "", items: [...Object.keys(objective), ...Object.keys(likert)].map(Number) }]) {
    if (sec.title) parts.push(el("h3", { class: "section-title" }, sec.title));
    for (const n of sec.items) {
      if (objective[n]) parts.push(taskBox(objective[n]));
      else if (likert[n]) parts.push(statementBox(likert[n]));
    }
  }
  $("#sagat-questions").replaceChildren(...parts);
  $("#send-sagat").onclick = () => {
    const responses = [];
    for (const q of sg.questions) for (const m of sg.members) {
      const tasks = [...document.querySelectorAll(`#sagat input[data-question="${q.question}"][data-agent="${m}"]:checked`)].map((i) => i.dataset.task);
      responses.push({ question: q.question, agent: m, tasks });
    }
    const ratings = [];
    const missing = [];
    for (const q of sg.statements || []) {
      const box = document.querySelector(`#sagat .statement[data-statement="${q.question}"]`);
      const pick = box.querySelector("input:checked");
      box.dataset.missing = pick ? "false" : "true";
      if (pick) ratings.push({ question: q.question, value: Number(pick.dataset.value) });
      else missing.push(q.question);
    }
    if (missing.length) {  // the paper's participants rated every statement
      $("#sagat-why").textContent = `Rate every statement first: ${missing.join(", ")} not rated.`;
      return;
    }
    $("#sagat-why").textContent = "";
    if (send({ type: "sagat", responses, ratings })) addLog("Sent the answers");
  };
}

// --- kitting (000 Fig. 7) ---------------------------------------------------------------------------
let lastKitting = "";
function renderKitting(v, force = false) {
  $("#kitting").hidden = false;
  if (!v.workspaces) return;
  // redraw only what changed (a view comes with every tick): controls stay put under the finger
  const sig = JSON.stringify([v.workspaces, v.controls, v.light, v.robot, v.mine, v.next, selected, chosenColor]);
  if (sig === lastKitting && !force) { logHistory(v); return; }
  lastKitting = sig;
  const board = $("#board");
  patch(board, v.workspaces.map((spots, w) => {
    const box = el("div", { class: "workspace", "data-workspace": `W${w + 1}` });
    box.append(el("h3", {}, `W${w + 1}`));
    for (const sp of spots) {
      const color = sp.on_spot || sp.known || sp.assigned;
      const b = el("button", {
        class: "spot", "data-spot": sp.spot, "data-state": sp.state, "data-color": color || "unknown",
        "data-known": sp.known || "", "data-busy": sp.busy ? "true" : "false", "aria-pressed": sp.spot === selected ? "true" : "false",
        title: sp.known ? `needs ${sp.known}` : `the sheet shows ${sp.choices.join(" or ")}`,
      });
      b.append(el("span", { class: `swatch c-${color || "unknown"}` }));
      b.append(document.createTextNode(`${sp.spot} ${sp.known || (sp.on_spot ? sp.on_spot : "?")}`));
      const state = sp.state.replaceAll("_", " ") + (sp.busy ? ` · ${sp.busy}` : "")
        + (sp.assigned ? ` · ${sp.assigned}` : "");
      b.append(el("span", { class: "state" }, state));
      b.onclick = () => { selected = sp.spot; $("#why").textContent = ""; renderKitting(view, true); };
      box.append(b);
    }
    return box;
  }));
  const light = $("#light");
  light.dataset.light = v.light ? "on" : "off";
  light.title = v.light ? "the robot is working in the shared area" : "the light is off";
  const ra = $("#robot-action");
  ra.textContent = v.robot ? v.robot.text : "idle";
  ra.dataset.robotSpot = v.robot ? v.robot.spot : "";
  ra.dataset.robotCode = v.robot ? v.robot.code : "";
  $("#my-action").textContent = v.mine ? v.mine.text : "idle";
  const nx = (n) => (n ? `${n.label} (${Math.round(n.start)}–${Math.round(n.finish)} s)` : "–");
  $("#next-robot").textContent = nx(v.next.robot);
  $("#next-me").textContent = nx(v.next.participant);
  renderActions(v);
  logHistory(v);
}

function logHistory(v) {
  for (const h of v.history || []) {
    if (h.outcome && h.outcome !== "sent" && !h.logged) {
      const key = `${h.seq}:${h.outcome}`;
      if (!renderKitting.seen) renderKitting.seen = new Set();
      if (!renderKitting.seen.has(key)) {
        renderKitting.seen.add(key);
        addLog(`${h.code} on ${h.spot}: ${h.outcome}`, h.outcome.startsWith("rejected") ? "rejected" : "");
      }
    }
  }
}

function renderActions(v) {
  const sel = $("#selected");
  const actions = $("#actions");
  const colors = $("#colors");
  if (!selected || !v.controls[selected]) {
    sel.textContent = "Tap a spot";
    sel.dataset.selected = "";
    patch(actions, []);
    patch(colors, []);
    return;
  }
  const spot = v.workspaces.flat().find((s) => s.spot === selected);
  sel.textContent = selected;
  sel.dataset.selected = selected;
  $("#selected-state").textContent = spot ? `(${spot.state.replaceAll("_", " ")}; sheet: ${spot.choices.join(" or ")})` : "";
  const row = v.controls[selected];
  const pick = chosenColor[selected];
  patch(colors, v.colors.map((c) => {
    const b = el("button", { class: `c-${c}`, "data-color": c, "data-spot": selected,
      "aria-pressed": pick === c ? "true" : "false", title: `use a ${c} block` }, c[0].toUpperCase());
    b.onclick = () => { chosenColor[selected] = c; renderKitting(view, true); };
    return b;
  }));
  patch(actions, Object.entries(row).map(([code, c]) => {
    const b = el("button", { "data-code": code, "data-spot": selected, "data-enabled": c.enabled ? "true" : "false",
      "aria-disabled": c.enabled ? "false" : "true", title: c.enabled ? c.title : `${c.title}: not now — ${c.why}`,
      "data-why": c.why || "" });
    b.append(el("span", { class: "code" }, code), document.createTextNode(c.title));
    b.onclick = () => {
      const why = $("#why");
      if (!c.enabled) {
        why.textContent = `${code} not possible: ${c.why}`;
        why.dataset.why = c.why;
        return;
      }
      const color = ["H1", "H2", "H4"].includes(code) ? (pick || c.color) : null;
      if (["H1", "H2", "H4"].includes(code) && !color) {
        why.textContent = `${code}: the sheet shows two colors for ${selected}; pick the block's color first`;
        why.dataset.why = why.textContent;
        return;
      }
      const frame = { type: "action", code, spot: selected };
      if (color) frame.color = color;
      if (send(frame)) {
        why.textContent = `Sent ${code} on ${selected}${color ? ` (${color})` : ""}`;
        why.dataset.why = "";
        delete why.dataset.rejected;
        addLog(why.textContent);
      }
    };
    return b;
  }));
}

// --- fetch/build (001, 003) ---------------------------------------------------------------------------
function renderFetchBuild(v) {
  $("#fetchbuild").hidden = false;
  const a = v.allocation;
  const panel = $("#allocation");
  panel.hidden = !a;
  if (a) {
    const key = `${a.attempt}:${a.mode}`;
    if (key !== allocKey) { allocKey = key; alloc = {}; }
    $("#alloc-mode").textContent = `(${a.mode}${a.attempt ? `, attempt ${a.attempt + 1}` : ""})`;
    $("#alloc-note").textContent = a.note ? `Your last allocation was refused: ${a.note}` : "";
    const dec = $("#decision");
    dec.textContent = Math.round(a.decision_s);
    dec.dataset.decision = a.decision_s;
    $("#prefers-label").hidden = a.mode === "manual";
    const members = a.mode === "semi" ? [v.member] : a.members;
    const head = el("tr");
    head.append(el("th", {}, "subtask"), ...members.map((m) => el("th", {}, m)));
    const rows = a.items.map((it) => {
      const tr = el("tr", { "data-subtask": it.subtask });
      tr.append(el("td", {}, `${it.subtask} (${it.kind})`));
      for (const m of members) {
        const td = el("td");
        if (m in it.durations) {
          const b = el("button", { "data-subtask": it.subtask, "data-member": m,
            "aria-pressed": alloc[it.subtask] === m ? "true" : "false" }, `${it.durations[m]} s`);
          b.onclick = () => {
            if (alloc[it.subtask] === m && a.mode === "semi") delete alloc[it.subtask];
            else alloc[it.subtask] = m;
            renderFetchBuild(view);
          };
          td.append(b);
        } else td.textContent = "–";
        tr.append(td);
      }
      return tr;
    });
    patch($("#alloc-table"), [head, ...rows]);
    $("#send-allocation").onclick = () => {
      const frame = { type: "allocate", assignments: alloc };
      const p = $("#prefers").value;
      if (p) frame.prefers = p;
      if (send(frame)) addLog(`Sent the ${a.mode} allocation (${Object.keys(alloc).length} subtasks)`);
    };
  }
  const head = el("tr");
  head.append(...["subtask", "window", "state", ""].map((t) => el("th", {}, t)));
  patch($("#dispatch"), [head, ...v.dispatch.map((d) => {
    const tr = el("tr", { "data-subtask": d.subtask, "data-dispatch": d.state });
    tr.append(el("td", {}, d.subtask), el("td", {}, `start ${d.earliest}–${d.latest} s`),
      el("td", {}, d.state + (d.started !== null ? ` (at ${d.started} s)` : "") + (d.finished !== null ? ` → ${d.finished} s` : "")));
    const td = el("td");
    if (d.state === "dispatched") {
      const b = el("button", { "data-subtask": d.subtask, "data-act": "start" }, "Start");
      b.onclick = () => send({ type: "start", subtask: d.subtask });
      td.append(b);
    } else if (d.state === "started" && v.world_body) {  // the avatar does it: the world says when it is done
      td.append(el("span", { "data-subtask": d.subtask, "data-act": "working" }, "your avatar is at it"));
    } else if (d.state === "started") {
      const b = el("button", { "data-subtask": d.subtask, "data-act": "finish" }, "Finished");
      b.onclick = () => send({ type: "finish", subtask: d.subtask });
      td.append(b);
    }
    tr.append(td);
    return tr;
  })]);
  const sh = el("tr");
  sh.append(...["subtask", "member", "start", "finish"].map((t) => el("th", {}, t)));
  patch($("#schedule"), [sh, ...v.schedule.map((e) => {
    const tr = el("tr", { "data-scheduled": e.subtask, "data-assignee": e.member, class: e.member === v.member ? "mine" : "" });
    tr.append(el("td", {}, e.subtask), el("td", {}, e.member), el("td", {}, String(e.start)), el("td", {}, String(e.finish)));
    return tr;
  })]);
  for (const h of v.history || []) {
    if (h.outcome && h.outcome !== "sent") {
      if (!renderFetchBuild.seen) renderFetchBuild.seen = new Set();
      const key = `${h.seq}:${h.outcome}`;
      if (!renderFetchBuild.seen.has(key)) {
        renderFetchBuild.seen.add(key);
        addLog(`${h.kind}: ${h.outcome}`, h.outcome.startsWith("rejected") ? "rejected" : "");
      }
    }
  }
}

connect();
