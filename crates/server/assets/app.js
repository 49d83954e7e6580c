// consor's page: build a scene, send it to /v1/arrange (or, with a home named, to
// /v1/homes/{home}/arrange), show what came back; for a home, what it remembers,
// one-click corrections and forgetting.
"use strict";

const state = { bins: [], table: [], placed: new Map(), rules: {} }; // bins: [{name, items: [{name, placed?}]}]; rules: bin → what it holds
const $ = (id) => document.getElementById(id);
let dragged = null; // {from: binName|"" , index}

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

function listOf(bin) {
  return bin === "" ? state.table : state.bins.find((b) => b.name === bin).items;
}

function move(from, index, to) {
  const [item] = listOf(from).splice(index, 1);
  delete item.placed;
  listOf(to).push(item);
  state.rules = {};
  render();
}

function itemView(item, bin, index) {
  const li = el("li", { class: "item" + (item.placed ? " placed" : ""), draggable: "true", "data-object": item.name });
  li.addEventListener("dragstart", (ev) => { dragged = { from: bin, index }; ev.dataTransfer.setData("text/plain", item.name); });
  li.append(el("span", { class: "name" }, item.name));
  if (item.placed) {
    const p = item.placed;
    let why = (p.because.length ? "like " + p.because.join(", ") + ": " : "") + p.principle;
    if (p.remembered) why += " (" + p.remembered + ")";
    if (item.corrected) why = "you said it goes in the " + item.corrected + "; consor had " + p.container + ": " + why;
    li.title = why;
    const badge = item.corrected ? "yours" : p.probability == null ? "new" : Math.round(p.probability * 100) + "%";
    li.append(el("span", { class: "badge", title: why }, badge));
  }
  const select = el("select", { "aria-label": "Move " + item.name + " to" });
  select.append(el("option", { value: "" }, "table"));
  for (const b of state.bins) select.append(el("option", { value: b.name }, b.name));
  select.value = bin;
  select.addEventListener("change", () => move(bin, index, select.value));
  li.append(select);
  li.append(el("button", { type: "button", "aria-label": "Remove " + item.name, onclick: () => { listOf(bin).splice(index, 1); render(); } }, "×"));
  return li;
}

function dropTarget(box, bin) {
  box.addEventListener("dragover", (ev) => { ev.preventDefault(); box.classList.add("over"); });
  box.addEventListener("dragleave", () => box.classList.remove("over"));
  box.addEventListener("drop", (ev) => {
    ev.preventDefault();
    box.classList.remove("over");
    if (dragged && dragged.from !== bin) move(dragged.from, dragged.index, bin);
    dragged = null;
  });
}

function render() {
  const bins = $("bins");
  bins.replaceChildren();
  for (const b of state.bins) {
    const box = el("div", { class: "bin", "data-bin": b.name, "aria-label": "bin " + b.name });
    const remove = el("button", { type: "button", "aria-label": "Remove bin " + b.name, onclick: () => {
      state.table.push(...b.items.map((i) => ({ name: i.name })));
      state.bins = state.bins.filter((x) => x !== b);
      render();
    } }, "×");
    box.append(el("h3", {}, el("span", {}, b.name), remove));
    if (state.rules[b.name]) box.append(el("p", { class: "rule", title: "what consor read off the objects in " + b.name }, "holds " + state.rules[b.name]));
    const ul = el("ul", { class: "items" });
    b.items.forEach((item, i) => ul.append(itemView(item, b.name, i)));
    box.append(ul);
    dropTarget(box, b.name);
    bins.append(box);
  }
  const table = $("table").querySelector(".items");
  table.replaceChildren();
  state.table.forEach((item, i) => table.append(itemView(item, "", i)));
  const target = $("object-target");
  const keep = target.value;
  target.replaceChildren(el("option", { value: "" }, "the table"));
  for (const b of state.bins) target.append(el("option", { value: b.name }, b.name));
  target.value = state.bins.some((b) => b.name === keep) ? keep : "";
}

function scene() {
  const s = {};
  for (const b of state.bins) s[b.name] = b.items.map((i) => i.name);
  s.table = state.table.map((i) => i.name);
  return { scene: s };
}

function showError(message) {
  const box = $("error");
  box.textContent = message;
  box.hidden = !message;
}

// The home typed (trimmed; "" for none), and a home route's path.
const homeName = () => $("home-name").value.trim();
const homePath = (home, ...rest) => "/v1/homes/" + [home, ...rest].map(encodeURIComponent).join("/");

// The token is kept for this tab only (sessionStorage), and sent to the home routes only.
const TOKEN_KEY = "consor.home-token";
function token() { return $("home-token").value.trim(); }
function keepToken() {
  try {
    if (token()) sessionStorage.setItem(TOKEN_KEY, token());
    else sessionStorage.removeItem(TOKEN_KEY);
  } catch (_) { /* storage off: the field still works for this page */ }
}

async function call(method, path, body) {
  const headers = {};
  if (body !== undefined) headers["Content-Type"] = "application/json";
  if (token() && path.startsWith("/v1/homes/")) headers.Authorization = "Bearer " + token();
  const init = { method, headers };
  if (body !== undefined) init.body = JSON.stringify(body);
  const response = await fetch(path, init);
  if (!response.ok) {
    let message = response.status + " " + response.statusText;
    try { message = (await response.json()).error || message; } catch (_) { /* not JSON */ }
    const error = new Error(message);
    error.status = response.status;
    throw error;
  }
  return response;
}

const post = (path, body) => call("POST", path, body);

// `at` (Unix seconds) as a <time> showing its day (UTC, as the server's "remembered" texts).
function day(at) {
  const d = new Date(at * 1000);
  if (Number.isNaN(d.getTime())) return el("span", {}, "an unknown day");
  return el("time", { datetime: d.toISOString() }, d.toISOString().slice(0, 10));
}

// ---- what a home remembers ----

let memoryHome = ""; // the home the memory panel shows
let memorySeq = 0; // the latest refresh; older answers are dropped

function sourceText(o) {
  if (o.source === "placed") return "put here by consor" + (o.probability == null ? "" : " (" + Math.round(o.probability * 100) + "% sure)") + ", ";
  if (o.source === "corrected") return "corrected by a person, ";
  if (o.source === "seen") return "seen here, ";
  return o.source + ", ";
}

function renderMemory(home, view, note) {
  memoryHome = home;
  const list = $("memory-list");
  list.replaceChildren();
  const status = $("memory-status");
  const evicted = $("memory-evicted");
  const forgetHome = $("forget-home");
  evicted.hidden = true;
  forgetHome.hidden = true;
  const lead = note ? note + " " : "";
  if (!home) {
    status.textContent = lead + "Name a home above to see what it remembers.";
    return;
  }
  if (!view) {
    status.textContent = lead + "Nothing is remembered of " + home + " yet: put things away with it named to start.";
    return;
  }
  const count = view.receptacles.reduce((n, r) => n + r.objects.length, 0);
  status.textContent = lead + view.name + " remembers " + count + " object" + (count === 1 ? "" : "s") + " in " +
    view.receptacles.length + " receptacle" + (view.receptacles.length === 1 ? "" : "s") + ".";
  if (view.evicted > 0) {
    evicted.textContent = view.evicted + " older memor" + (view.evicted === 1 ? "y was" : "ies were") + " dropped to keep within the home's limits.";
    evicted.hidden = false;
  }
  forgetHome.textContent = "Forget everything " + view.name + " remembers";
  forgetHome.hidden = false;
  for (const r of view.receptacles) {
    const box = el("div", { class: "bin memory-receptacle", "data-receptacle": r.name, role: "group", "aria-label": "remembered in " + r.name });
    const forgetR = el("button", { type: "button", class: "forget", "aria-label": "Forget the " + r.name + " and what it holds",
      onclick: () => forget(homePath(home, "receptacles", r.name), "the " + r.name, "Forget the " + r.name + " and everything " + home + " remembers in it?") }, "Forget");
    box.append(el("h3", {}, el("span", {}, r.name), forgetR));
    const seen = el("p", { class: "sub" });
    if (r.last_seen == null) seen.append("never seen, only put into");
    else seen.append("last seen ", day(r.last_seen));
    box.append(seen);
    if (r.rule) box.append(el("p", { class: "rule", title: "what consor reads off what " + r.name + " is remembered to hold" }, "holds " + r.rule));
    const ul = el("ul", { class: "items" });
    if (!r.objects.length) ul.append(el("li", { class: "sub" }, "nothing remembered in it"));
    for (const o of r.objects) {
      const li = el("li", { class: "item memory-object " + o.source, "data-object": o.object, "data-source": o.source });
      li.append(el("span", { class: "name" }, o.object));
      li.append(el("button", { type: "button", class: "forget", "aria-label": "Forget the " + o.object,
        onclick: () => forget(homePath(home, "objects", o.object), "the " + o.object) }, "Forget"));
      li.append(el("span", { class: "source" }, sourceText(o), day(o.at)));
      ul.append(li);
    }
    box.append(ul);
    list.append(box);
  }
}

// Shows what `home` remembers ("" for none); `note` leads the panel's status line.
async function loadMemory(home, note) {
  const seq = ++memorySeq;
  if (!home) return renderMemory("", null, note);
  $("memory-status").textContent = "Reading what " + home + " remembers…";
  try {
    const view = await (await call("GET", homePath(home))).json();
    if (seq === memorySeq) renderMemory(home, view, note);
  } catch (e) {
    if (seq !== memorySeq) return;
    if (e.status === 404) return renderMemory(home, null, note);
    renderMemory("", null, note);
    $("memory-status").textContent = "";
    showError(e.message);
  }
}

async function forget(path, what, ask) {
  if (ask && !window.confirm(ask)) return;
  const home = memoryHome;
  showError("");
  let note;
  try {
    const f = await (await call("DELETE", path)).json();
    note = "Forgot " + what + " (" + f.removed + " memor" + (f.removed === 1 ? "y" : "ies") + ").";
  } catch (e) {
    showError(e.message);
  }
  await loadMemory(home, note);
}

// Moves a placed object of the scene into `bin`, as a person said.
function moveCorrected(object, bin) {
  for (const b of state.bins) {
    const i = b.items.findIndex((t) => t.name === object && t.placed);
    if (i < 0) continue;
    const [item] = b.items.splice(i, 1);
    item.corrected = bin;
    const to = state.bins.find((x) => x.name === bin);
    (to || b).items.push(item);
    render();
    return;
  }
}

// One placement in the list below the scene: why, what it remembered and, for a home,
// one button per other receptacle of the scene that corrects it there at once.
function placementView(p, home, receptacles) {
  const pct = p.probability == null ? "" : " (" + Math.round(p.probability * 100) + "% sure)";
  const because = p.because.length ? ", like " + p.because.join(", ") : "";
  const li = el("li", { class: "placement", "data-object": p.object, "data-container": String(p.container) },
    el("span", { class: "why" }, p.object + " → " + p.container + pct + because + ": " + p.principle));
  if (p.remembered) li.append(" ", el("span", { class: "remembered" }, p.remembered));
  if (!home) return li;
  const note = el("strong", { class: "corrected-note" });
  const fix = el("span", { class: "fix", role: "group", "aria-label": "Where the " + p.object + " goes instead" });
  const fill = (current) => {
    fix.replaceChildren(el("span", { class: "sub" }, current === String(p.container) ? "Wrong? It goes in:" : "Or in:"));
    for (const r of receptacles) {
      if (r === current) continue;
      fix.append(el("button", { type: "button", class: "correct", "data-receptacle": r, "aria-label": "The " + p.object + " goes in the " + r,
        onclick: () => correct(home, p.object, r, li, note, fix, fill) }, r));
    }
  };
  fill(String(p.container));
  li.append(" ", note, fix);
  return li;
}

async function correct(home, object, receptacle, li, note, fix, fill) {
  showError("");
  for (const b of fix.querySelectorAll("button")) b.disabled = true;
  try {
    await post(homePath(home, "corrections"), { corrections: { [object]: receptacle } });
  } catch (e) {
    for (const b of fix.querySelectorAll("button")) b.disabled = false;
    return showError(e.message);
  }
  li.classList.add("corrected");
  li.dataset.corrected = receptacle;
  note.textContent = "Corrected: the " + object + " goes in the " + receptacle + ".";
  fill(receptacle);
  moveCorrected(object, receptacle);
  $("status").textContent = "Corrected: " + home + " remembers the " + object + " goes in the " + receptacle + ".";
  const first = fix.querySelector("button");
  if (first) first.focus(); // the button pressed is gone: keep the keyboard in the list
  await loadMemory(home);
}

async function putAway() {
  showError("");
  $("questions").replaceChildren();
  $("explanations").replaceChildren();
  if (!state.bins.length) return showError("Add a bin first.");
  if (!state.table.length) return showError("Nothing is on the table to put away.");
  const ask = parseFloat($("ask-below").value);
  const body = scene();
  if (!Number.isNaN(ask) && ask > 0) body.ask_below = Math.min(1, ask);
  const home = homeName();
  const receptacles = state.bins.map((b) => b.name);
  $("status").textContent = "Putting away…";
  let answer;
  try {
    answer = await (await post(home ? homePath(home, "arrange") : "/v1/arrange", body)).json();
  } catch (e) {
    $("status").textContent = "";
    return showError(e.message);
  }
  state.rules = answer.rules || {};
  for (const p of answer.placements) {
    const i = state.table.findIndex((t) => t.name === p.object);
    if (i < 0) continue;
    const [item] = state.table.splice(i, 1);
    item.placed = p;
    state.bins.find((b) => b.name === String(p.container)).items.push(item);
    $("explanations").append(placementView(p, home, receptacles));
  }
  for (const q of answer.ask) {
    const box = el("div", { class: "question", "data-object": q.object }, el("p", {}, q.question));
    for (const option of q.options) {
      box.append(el("button", { type: "button", onclick: async () => {
        const i = state.table.findIndex((t) => t.name === q.object);
        if (i >= 0) move("", i, String(option));
        box.remove();
        if (!home) return;
        // An answer is a person saying where it goes: the home remembers it as a correction.
        try {
          await post(homePath(home, "corrections"), { corrections: { [q.object]: String(option) } });
        } catch (e) {
          return showError(e.message);
        }
        await loadMemory(home);
      } }, String(option)));
    }
    $("questions").append(box);
  }
  render();
  const asked = answer.ask.length ? "; " + answer.ask.length + " to ask you about" : "";
  const h = answer.home;
  const recalled = h ? " " + h.name + " recalled " + h.recalled + " memor" + (h.recalled === 1 ? "y" : "ies") +
    (h.overridden ? ", " + h.overridden + " overridden by what is in view today" : "") + "." : "";
  $("status").textContent = answer.placements.length + " put away" + asked + "." + recalled;
  if (home) await loadMemory(home);
}

async function downloadSvg() {
  showError("");
  try {
    const svg = await (await post("/v1/draw", Object.assign({ title: "my scene" }, scene()))).blob();
    const a = el("a", { href: URL.createObjectURL(svg), download: "scene.svg" });
    document.body.append(a);
    a.click();
    a.remove();
  } catch (e) {
    showError(e.message);
  }
}

$("bin-form").addEventListener("submit", (ev) => {
  ev.preventDefault();
  const name = $("bin-name").value.trim();
  if (!name) return;
  if (name.toLowerCase() === "table") return showError("\"table\" is where objects wait; give the bin another name.");
  if (state.bins.some((b) => b.name === name)) return showError("There is already a bin called " + name + ".");
  showError("");
  state.bins.push({ name, items: [] });
  $("bin-name").value = "";
  render();
  $("bin-name").focus();
});

$("object-form").addEventListener("submit", (ev) => {
  ev.preventDefault();
  const name = $("object-name").value.trim();
  if (!name) return;
  listOf($("object-target").value).push({ name });
  $("object-name").value = "";
  render();
  $("object-name").focus();
});

$("example").addEventListener("click", () => {
  const items = (xs) => xs.map((name) => ({ name }));
  state.bins = [
    { name: "pantry", items: items(["Folgers instant coffee", "rice", "canned tomatoes"]) },
    { name: "fridge shelf", items: items(["Greek yogurt", "cheddar cheese"]) },
    { name: "top drawer", items: items(["fork", "soup spoon"]) },
  ];
  state.table = items(["oat milk", "ground coffee", "butter knife", "black beans", "teaspoon", "mozzarella"]);
  render();
});
$("clear").addEventListener("click", () => { state.bins = []; state.table = []; render(); });
$("put-away").addEventListener("click", putAway);
$("home-name").addEventListener("change", () => { showError(""); loadMemory(homeName()); });
try { $("home-token").value = sessionStorage.getItem(TOKEN_KEY) || ""; } catch (_) { /* storage off */ }
$("home-token").addEventListener("input", keepToken);
$("home-token").addEventListener("change", () => { if (homeName()) loadMemory(homeName()); });
$("forget-home").addEventListener("click", () => {
  const home = memoryHome;
  if (home) forget(homePath(home), home, "Forget " + home + " and everything it remembers? This cannot be undone.");
});
$("download-svg").addEventListener("click", downloadSvg);
dropTarget($("table"), "");
render();
if (homeName()) loadMemory(homeName());
