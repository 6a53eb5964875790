// The experimenter's console: the study's state from the database (polled), and the experimenter's actions.
"use strict";
const $ = (s) => document.querySelector(s);
const el = (tag, attrs = {}, text = "") => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
};
let state = null, busy = false;

async function act(action, body = {}) {
  $("#why").textContent = "";
  const r = await fetch(`/api/console/${action}`, {method: "POST", headers: {"Content-Type": "application/json"},
                                                   body: JSON.stringify(body)});
  const out = await r.json();
  if (!r.ok) { $("#why").textContent = out.error || `${action} failed`; throw new Error(out.error); }
  await refresh();
  return out;
}

async function refresh() {
  const r = await fetch("/api/console/state");
  if (r.status === 403) { location.href = "/console/login"; return; }
  state = await r.json();
  draw();
}

function draw() {
  const s = state.study;
  $("#study-title").textContent = s.title || s.name;
  $("#design").textContent = `${s.paper} · ${s.design} over ${s.factor}: ${s.conditions.join(", ")}`;
  $("#next-order").textContent = state.next_order.join(" → ");
  const body = $("#participants tbody");
  const typing = document.activeElement;
  if (typing && typing.matches("#participants input[data-note]") && typing.value) return;  // a note being typed
  body.replaceChildren();
  for (const p of state.participants) {
    const tr = el("tr", {"data-participant": p.id, "data-status": p.status, "data-kind": p.kind, "data-step": p.step});
    tr.append(el("td", {}, `${p.id}${p.simulated ? " (simulated)" : ""}`));
    tr.append(el("td", {class: "order"}, p.conditions.join(" → ")));
    tr.append(el("td", {class: "step"}, p.status === "active" ? `${p.index + 1}/${p.steps} ${p.step} (${p.kind}${p.condition ? ", " + p.condition : ""})` : p.status));
    const sess = el("td", {class: "session"});
    if (p.running) {
      sess.append(el("span", {"data-running": p.running.session}, `running ${p.running.session} `));
      if (p.running.live) sess.append(el("a", {href: p.running.live, target: "_blank", "data-live": ""}, "live view"));
    } else if (p.sessions.length) {
      const last = p.sessions[p.sessions.length - 1];
      sess.append(el("span", {"data-last": last.status}, `${last.id}: ${last.status}`));
    }
    tr.append(sess);
    const acts = el("td", {class: "row"});
    const button = (label, action, body, cls = "") => {
      const b = el("button", {"data-action": action, class: cls}, label);
      b.onclick = () => act(action, {participant: p.id, ...body}).then((out) => {
        if (action === "code") showCode(out);
      }).catch(() => {});
      acts.append(b); return b;
    };
    if (p.status === "active") {
      button("Login code", "code", {});
      if (p.simulated && !p.running) button("Dry run", "dry-run", {}, "primary");
      else if (p.kind === "session" && !p.running) button("Start session", "start", {}, "primary");
      if (p.running) { button("End session", "end", {}); button("E-stop", "estop", {}, "danger"); }
    }
    const w = el("button", {"data-action": "withdraw", class: "danger"}, "Withdraw");
    w.onclick = () => {
      const typed = prompt(`Withdraw ${p.id}: every answer and recording of ${p.id} is deleted. Type ${p.id} to confirm.`);
      if (typed) act("withdraw", {participant: p.id, confirm: typed}).catch(() => {});
    };
    acts.append(w);
    tr.append(acts);
    const notes = el("td", {class: "notes"});
    for (const n of p.notes) notes.append(el("div", {class: "note muted"}, n.text));
    const input = el("input", {placeholder: "add a note", "data-note": p.id});
    input.onkeydown = (e) => {
      if (e.key === "Enter" && input.value.trim()) { const text = input.value; input.blur(); act("note", {participant: p.id, text}).catch(() => {}); }
    };
    notes.append(input);
    tr.append(notes);
    body.append(tr);
  }
}

function showCode(out) {
  $("#login-card").hidden = false;
  $("#login-pid").textContent = out.participant;
  $("#login-code").textContent = out.code;
  $("#login-minutes").textContent = out.minutes;
  $("#login-url").textContent = out.url;
  const qr = $("#login-qr");
  if (out.qr) qr.innerHTML = out.qr; else qr.textContent = out.qr_missing;
}

$("#enrol").onclick = () => act("enrol", {simulated: $("#simulated").checked}).catch(() => {});
refresh();
setInterval(() => { if (!busy) refresh().catch(() => {}); }, 1000);
