// The participant's procedure page: it shows the step the study's database says the participant is on, sends
// each answer the moment it is given, and draws again whatever the server's view says (a reload resumes).
"use strict";
const token = new URLSearchParams(location.search).get("token") || "";
const $ = (s) => document.querySelector(s);
const el = (tag, attrs = {}, text = "") => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
};
let ws = null, view = null, drawn = "", timer = null;

function send(frame) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(frame)); }
function answer(item, value) { send({type: "answer", key: view.key, item, value}); }

function connect() {
  ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/p/ws?token=${encodeURIComponent(token)}`);
  ws.onopen = () => { $("#conn").dataset.connection = "open"; $("#conn").textContent = ""; };
  ws.onclose = () => {
    $("#conn").dataset.connection = "lost"; $("#conn").textContent = "connection lost: reconnecting";
    if (!ws.fatal) setTimeout(connect, 1000);
  };
  ws.onmessage = (m) => {
    const f = JSON.parse(m.data);
    if (f.type === "view") { view = f.view; draw(); }
    else if (f.type === "error") {
      $("#why").textContent = f.reason;
      if (f.fatal) { ws.fatal = true; $("#step").textContent = f.reason; $("#next").hidden = true; }
    } else if (f.type === "saved") {
      const row = document.querySelector(`.item[data-item="${f.item}"]`);
      if (row) { row.dataset.saved = "1"; row.removeAttribute("data-missing"); }
      $("#why").textContent = "";
    }
  };
}

function signature(v) {  // what makes the page draw anew (not each saved answer: a text being typed keeps its focus)
  const s = v.session || {};
  return [v.key, v.kind, v.status, s.status, s.url ? "url" : ""].join("|");
}

function draw() {
  const v = view;
  document.body.dataset.kind = v.kind;
  document.body.dataset.key = v.key || "";
  $("#progress").textContent = v.steps ? `step ${Math.min(v.index + 1, v.steps)} of ${v.steps}` : "";
  if (signature(v) === drawn) return;
  drawn = signature(v);
  clearInterval(timer);
  $("#why").textContent = "";
  $("#main").classList.toggle("wide", v.kind === "session");
  const box = $("#step");
  box.replaceChildren();
  $("#title").textContent = v.title || "mixteam study";
  const next = $("#next");
  next.hidden = false; next.disabled = false; next.textContent = "Continue";
  const text = (t, cls = "text") => { if (t) box.append(el("div", {class: cls + (t.startsWith("[placeholder]") ? " placeholder" : "")}, t)); };
  if (v.kind === "consent") {
    text(v.text);
    const row = el("div", {class: "item", "data-item": "agree"});
    row.append(el("div", {class: "q"}, v.agree));
    for (const [value, label] of [["yes", "Yes, I agree"], ["no", "No, I do not agree"]]) {
      const l = el("label"); const r = el("input", {type: "radio", name: "agree", value, "data-consent": value});
      r.checked = v.answers.agree === value; r.onchange = () => answer("agree", value);
      l.append(r, " " + label); row.append(l, el("br"));
    }
    box.append(row);
  } else if (v.kind === "info" || v.kind === "instructions") {
    text(v.text);
    if (v.video) {  // a URL, or a file of the study folder's media/ (served to this participant's token)
      const src = v.video.includes("://") ? v.video : `/p/media/${encodeURIComponent(v.video)}?token=${encodeURIComponent(token)}`;
      box.append(el("video", {src, controls: "", id: "video", style: "max-width:100%"}));
    }
  } else if (v.kind === "questionnaire") {
    text(v.instructions, "muted");
    for (const it of v.items) box.append(item(it, v));
  } else if (v.kind === "memorise") {
    text(v.text);
    const sheet = el("div", {class: "sheet", id: "sheet"}, v.sheet);
    const left = el("div", {class: "countdown", id: "countdown"});
    box.append(sheet, left);
    const end = Date.now() + v.left * 1000;
    const tick = () => {
      const s = Math.max(0, Math.ceil((end - Date.now()) / 1000));
      left.textContent = s ? `${s} s left` : "Time is up: give the sheet back.";
      sheet.hidden = !s; next.disabled = !!s;
      if (!s) clearInterval(timer);
    };
    tick(); timer = setInterval(tick, 250);
  } else if (v.kind === "session") {
    next.hidden = true;
    const s = v.session;
    if (s.url) {
      const u = new URL(s.url); u.hostname = location.hostname;  // the gateway runs where this page is served
      box.append(el("iframe", {id: "session-frame", src: u.toString(), title: "the team's session"}));
    } else {
      box.append(el("p", {id: "session-wait"}, s.status === "running" ? "The session is starting..."
        : "Please wait: the experimenter starts the session."));
    }
  } else if (v.kind === "done") {
    text(v.text); next.hidden = true;
  }
}

function item(it, v) {
  const row = el("div", {class: "item", "data-item": it.id, "data-kind": it.kind});
  row.append(el("div", {class: "q" + (it.placeholder ? " placeholder" : "")}, it.text + (it.required ? " *" : "")));
  const given = v.answers[it.id];
  if (it.kind === "likert") {
    const scale = el("div", {class: "likert"});
    v.labels.forEach((label, i) => {
      const l = el("label"); const r = el("input", {type: "radio", name: it.id, "data-item": it.id, "data-value": String(i + 1)});
      r.checked = given === String(i + 1); r.onchange = () => answer(it.id, i + 1);
      l.append(r, label); scale.append(l);
    });
    row.append(scale);
  } else if (it.kind === "choice") {
    const s = el("select", {"data-item": it.id}); s.append(el("option", {value: ""}, "—"));
    for (const o of it.options) { const opt = el("option", {value: o}, o); opt.selected = given === o; s.append(opt); }
    s.onchange = () => answer(it.id, s.value); row.append(s);
  } else {
    const t = it.kind === "number" ? el("input", {type: "number", "data-item": it.id}) : el("textarea", {"data-item": it.id});
    t.value = given || "";
    t.onchange = () => answer(it.id, it.kind === "number" && t.value !== "" ? Number(t.value) : t.value);
    row.append(t);
  }
  return row;
}

$("#next").onclick = () => {
  if (view.kind === "questionnaire") {
    const missing = view.items.filter((it) => it.required && !answered(it));
    document.querySelectorAll(".item").forEach((r) => r.removeAttribute("data-missing"));
    if (missing.length) {
      missing.forEach((it) => document.querySelector(`.item[data-item="${it.id}"]`).setAttribute("data-missing", ""));
      $("#why").textContent = `Please answer every question marked *: ${missing.length} not answered.`;
      return;
    }
  }
  send({type: "next", key: view.key});
};

function answered(it) {
  const row = document.querySelector(`.item[data-item="${it.id}"]`);
  if (it.kind === "likert") return !!row.querySelector("input:checked");
  const f = row.querySelector("[data-item]");
  return f && f.value !== "";
}

connect();
